// Fog on the view-space depth z = -P.z (BasicEffect's linear fog; OpenGL's
// exp and exp2).  Returns the visibility f in [0, 1]; colour = mix(fog_color, colour, f).
// FOG_MODE: 0 none, 1 linear, 2 exp, 3 exp2.  fog_start == fog_end is a hard
// step: nearer than fog_start is clear, at or beyond it fully fogged.
#if FOG_MODE > 0
uniform vec3 fog_color;
uniform float fog_start;
uniform float fog_end;
uniform float fog_density;

float fog_visibility(float z) {
#if FOG_MODE == 1
    if (fog_end == fog_start) return z < fog_start ? 1.0 : 0.0;
    return clamp((fog_end - z) / (fog_end - fog_start), 0.0, 1.0);
#elif FOG_MODE == 2
    return clamp(exp(-fog_density * z), 0.0, 1.0);
#else
    float t = fog_density * z;
    return clamp(exp(-t * t), 0.0, 1.0);
#endif
}
#endif
