// SpotLight (shadelab/lights.py): its uniforms and its term of shade().
#if NUM_SPOT_LIGHTS > 0
uniform SpotLight spot_lights[NUM_SPOT_LIGHTS];

void add_spot_lights(inout vec3 acc, vec3 P, vec3 N, vec3 V, Material m) {
    for (int i = 0; i < NUM_SPOT_LIGHTS; ++i) {
        float d;
        vec3 L = light_vector(spot_lights[i].position, P, N, d);
        float scale = LIGHT_BIT(SPOT_ATTENUATION_MASK, i) ? attenuation_factor(spot_lights[i].attenuation, d) : 1.0;
        if (LIGHT_BIT(SPOT_CONE_MASK, i)) scale *= spot_factor(spot_lights[i], L);
#ifdef NUM_SHADOW_MAPS
        if (LIGHT_BIT(SPOT_SHADOW_MASK, i))
            shadow_vis = shadow_visibility(SHADOW_SLOT(SPOT_SHADOW_SLOTS, i), P, N, L);
#endif
        add_light(acc, scale, N, L, V, spot_lights[i].ambient_color, spot_lights[i].diffuse_color,
                  spot_lights[i].specular_color, m,
                  LIGHT_BIT(SPOT_AMBIENT_MASK, i), LIGHT_BIT(SPOT_SPECULAR_MASK, i));
    }
}
#endif
