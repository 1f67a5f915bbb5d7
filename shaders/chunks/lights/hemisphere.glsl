// HemisphereLight (shadelab/lights.py; three.js's HemisphereLight): a sky / ground ambient
// term, colour += mix(ground, sky, 0.5 + 0.5 N.up) (x) M_a.  `up` is a unit view-space
// direction; with a premultiplied variant the colours already hold (x) M_a and m.ambient
// is 1 (or the vertex colour that replaces M_a).
#ifndef NUM_HEMISPHERE_LIGHTS
#define NUM_HEMISPHERE_LIGHTS 0
#endif
#if NUM_HEMISPHERE_LIGHTS > 0
struct HemisphereLight {
    vec3 up;              // unit, towards the sky (view space)
    vec3 sky_color;
    vec3 ground_color;
};
uniform HemisphereLight hemisphere_lights[NUM_HEMISPHERE_LIGHTS];

void add_hemisphere_lights(inout vec3 acc, vec3 P, vec3 N, vec3 V, Material m) {
    for (int i = 0; i < NUM_HEMISPHERE_LIGHTS; ++i) {
        float t = 0.5 + 0.5 * dot(N, hemisphere_lights[i].up);
        acc += mix(hemisphere_lights[i].ground_color, hemisphere_lights[i].sky_color, t) * m.ambient;
    }
}
#endif
