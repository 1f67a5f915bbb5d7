// DirectionalLight (shadelab/lights.py): its uniforms and its term of shade().
#if NUM_DIR_LIGHTS > 0
uniform DirectionalLight dir_lights[NUM_DIR_LIGHTS];

void add_dir_lights(inout vec3 acc, vec3 P, vec3 N, vec3 V, Material m) {
    for (int i = 0; i < NUM_DIR_LIGHTS; ++i) {
#ifdef NUM_SHADOW_MAPS
        if (LIGHT_BIT(DIR_SHADOW_MASK, i))
            shadow_vis = shadow_visibility(SHADOW_SLOT(DIR_SHADOW_SLOTS, i), P, N, -dir_lights[i].direction);
#endif
        add_light(acc, 1.0, N, -dir_lights[i].direction, V, dir_lights[i].ambient_color,
                  dir_lights[i].diffuse_color, dir_lights[i].specular_color, m,
                  LIGHT_BIT(DIR_AMBIENT_MASK, i), LIGHT_BIT(DIR_SPECULAR_MASK, i));
    }
}
#endif
