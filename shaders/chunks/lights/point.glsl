// PointLight (shadelab/lights.py): its uniforms and its term of shade().
#if NUM_POINT_LIGHTS > 0
uniform PointLight point_lights[NUM_POINT_LIGHTS];

void add_point_lights(inout vec3 acc, vec3 P, vec3 N, vec3 V, Material m) {
    for (int i = 0; i < NUM_POINT_LIGHTS; ++i) {
        float d;
        vec3 L = light_vector(point_lights[i].position, P, N, d);
        float scale = LIGHT_BIT(POINT_ATTENUATION_MASK, i) ? attenuation_factor(point_lights[i].attenuation, d) : 1.0;
#ifdef POINT_SHADOW_MASK
        if (LIGHT_BIT(POINT_SHADOW_MASK, i))
            shadow_vis = shadow_cube_visibility(SHADOW_SLOT(POINT_SHADOW_SLOTS, i), P, N, L);
#endif
        add_light(acc, scale, N, L, V, point_lights[i].ambient_color, point_lights[i].diffuse_color,
                  point_lights[i].specular_color, m,
                  LIGHT_BIT(POINT_AMBIENT_MASK, i), LIGHT_BIT(POINT_SPECULAR_MASK, i));
    }
}
#endif
