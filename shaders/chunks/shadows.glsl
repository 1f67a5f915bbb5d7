// Shadow maps (shadelab/shadows.py; docs/SHADOWS.md): only in variants with NUM_SHADOW_MAPS; a point
// light's cube: chunks/shadows_cube.glsl.
// Map slot k's filter is the define SHADOW_FILTER_k (0 hard | 1 pcf | 2 pcf_poisson) and its kernel
// SHADOW_KERNEL_k: compile-time constants, so a variant runs only its own filter's taps.
// The float64 reference (shadelab/reference/shadowmap.py) models the same lookup, taps and
// comparison rule.
#ifdef NUM_SHADOW_MAPS
uniform mat4 shadow_matrix[NUM_SHADOW_MAPS];   // the draw's view space -> the light's clip space
uniform vec4 shadow_params[NUM_SHADOW_MAPS];   // (bias, slope bias, normal offset, map size in texels)
uniform sampler2D shadow_map0;                 // GL_DEPTH_COMPONENT32F, compare mode off, texelFetch
#if NUM_SHADOW_MAPS > 1
uniform sampler2D shadow_map1;
#endif
#if NUM_SHADOW_MAPS > 2
uniform sampler2D shadow_map2;
#endif
#if NUM_SHADOW_MAPS > 3
uniform sampler2D shadow_map3;
#endif
#define SHADOW_SLOT(slots, i) (((slots) >> (3 * (i))) & 7)

// The visibility of the light being added (add_light multiplies its diffuse and specular by it).
float shadow_vis = 1.0;

const vec2 POISSON_DISC[16] = vec2[16](
    vec2(0.3855, 0.6316), vec2(-0.6458, -0.6017), vec2(0.4290, -0.7609), vec2(-0.7286, 0.3990),
    vec2(0.7015, -0.0579), vec2(-0.0893, -0.0056), vec2(-0.1045, -0.9433), vec2(-0.2777, 0.7018),
    vec2(-0.8865, -0.0291), vec2(0.7682, -0.4992), vec2(0.2370, -0.3399), vec2(0.9217, 0.3433),
    vec2(-0.2263, -0.4855), vec2(0.2985, 0.0482), vec2(-0.6331, 0.7637), vec2(-0.3756, 0.2764));

// One tap: 1 where the texel lies outside the map or z (biased) is not behind what it stores.
float shadow_tap(int k, ivec2 t, float z, int n) {
    if (t.x < 0 || t.y < 0 || t.x >= n || t.y >= n) return 1.0;
    float d = 1.0;
    if (k == 0) d = texelFetch(shadow_map0, t, 0).r;
#if NUM_SHADOW_MAPS > 1
    else if (k == 1) d = texelFetch(shadow_map1, t, 0).r;
#endif
#if NUM_SHADOW_MAPS > 2
    else if (k == 2) d = texelFetch(shadow_map2, t, 0).r;
#endif
#if NUM_SHADOW_MAPS > 3
    else if (k == 3) d = texelFetch(shadow_map3, t, 0).r;
#endif
    return z <= d ? 1.0 : 0.0;
}

// The mean of the taps of filter `mode` (constant per slot) around texel coordinate uv.
float shadow_filtered(int k, int mode, int kernel, vec2 uv, float z, int n) {
    if (mode == 0) return shadow_tap(k, ivec2(floor(uv)), z, n);
    float sum = 0.0;
    if (mode == 1) {
        int r = kernel / 2;
        ivec2 t0 = ivec2(floor(uv));
        for (int dy = -r; dy <= r; ++dy) {
            for (int dx = -r; dx <= r; ++dx) sum += shadow_tap(k, t0 + ivec2(dx, dy), z, n);
        }
        return sum / float(kernel * kernel);
    }
    float radius = 0.5 * float(kernel);
    for (int j = 0; j < 16; ++j) sum += shadow_tap(k, ivec2(floor(uv + radius * POISSON_DISC[j])), z, n);
    return sum / 16.0;
}

// The visibility of map k at view-space point P with unit normal N and light vector L, in [0, 1].
float shadow_visibility(int k, vec3 P, vec3 N, vec3 L) {
    vec4 params = shadow_params[k];
    vec4 s = shadow_matrix[k] * vec4(P + params.z * N, 1.0);
    if (!(s.w > 0.0)) return 1.0;                       // behind a spot light
    vec3 ndc = s.xyz / s.w;
    float z = ndc.z * 0.5 + 0.5;
    if (z > 1.0) return 1.0;                            // beyond the far plane: lit
    float c = dot(N, L);
    float slope = sqrt(max(1.0 - c * c, 0.0)) / max(c, 0.01);
    z -= params.x + params.y * slope;
    int n = int(params.w);
    vec2 uv = vec2(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * params.w;   // row 0: y_ndc = 1 (drawn y-negated)
    if (k == 0) return shadow_filtered(0, SHADOW_FILTER_0, SHADOW_KERNEL_0, uv, z, n);
#if NUM_SHADOW_MAPS > 1
    if (k == 1) return shadow_filtered(1, SHADOW_FILTER_1, SHADOW_KERNEL_1, uv, z, n);
#endif
#if NUM_SHADOW_MAPS > 2
    if (k == 2) return shadow_filtered(2, SHADOW_FILTER_2, SHADOW_KERNEL_2, uv, z, n);
#endif
#if NUM_SHADOW_MAPS > 3
    if (k == 3) return shadow_filtered(3, SHADOW_FILTER_3, SHADOW_KERNEL_3, uv, z, n);
#endif
    return 1.0;
}
#include "chunks/shadows_cube.glsl"
#endif
