// A point light's shadow cube (shadelab/shadow_cube.py; docs/SHADOWS.md): only in variants with
// POINT_SHADOW_MASK.  The six faces lie side by side in the slot's map (face f: texel columns
// f*n .. f*n + n - 1, rows 0 .. n - 1); shadow_matrix[k] takes the draw's view space to light
// space (world axes, origin at the light).  The float64 reference (shadelab/reference/shadowcube.py)
// models the same face rule, texel addressing, clamp and comparison.
#ifdef POINT_SHADOW_MASK
uniform vec2 shadow_cube_depth[NUM_SHADOW_MAPS];   // per slot: (A, B), the faces' projection [2][2], [3][2]

float shadow_cube_fetch(int k, ivec2 t) {
    if (k == 0) return texelFetch(shadow_map0, t, 0).r;
#if NUM_SHADOW_MAPS > 1
    if (k == 1) return texelFetch(shadow_map1, t, 0).r;
#endif
#if NUM_SHADOW_MAPS > 2
    if (k == 2) return texelFetch(shadow_map2, t, 0).r;
#endif
#if NUM_SHADOW_MAPS > 3
    if (k == 3) return texelFetch(shadow_map3, t, 0).r;
#endif
    return 1.0;
}

// One tap of face `face`: the texel clamped into the face (no wrap to its neighbour), 1 where z is not behind it.
float shadow_cube_tap(int k, ivec2 t, int face, float z, int n) {
    t = clamp(t, ivec2(0), ivec2(n - 1));
    return z <= shadow_cube_fetch(k, ivec2(t.x + face * n, t.y)) ? 1.0 : 0.0;
}

float shadow_cube_filtered(int k, int mode, int kernel, vec2 uv, int face, float z, int n) {
    if (mode == 0) return shadow_cube_tap(k, ivec2(floor(uv)), face, z, n);
    float sum = 0.0;
    if (mode == 1) {
        int r = kernel / 2;
        ivec2 t0 = ivec2(floor(uv));
        for (int dy = -r; dy <= r; ++dy) {
            for (int dx = -r; dx <= r; ++dx) sum += shadow_cube_tap(k, t0 + ivec2(dx, dy), face, z, n);
        }
        return sum / float(kernel * kernel);
    }
    float radius = 0.5 * float(kernel);
    for (int j = 0; j < 16; ++j) sum += shadow_cube_tap(k, ivec2(floor(uv + radius * POISSON_DISC[j])), face, z, n);
    return sum / 16.0;
}

// The visibility of cube slot k at view-space point P with unit normal N and light vector L, in [0, 1].
float shadow_cube_visibility(int k, vec3 P, vec3 N, vec3 L) {
    vec4 params = shadow_params[k];
    vec3 q = (shadow_matrix[k] * vec4(P + params.z * N, 1.0)).xyz;
    vec3 a = abs(q);
    int face;
    float ma;
    vec2 st;
    if (a.x >= a.y && a.x >= a.z) {                    // the major axis; ties: X before Y before Z
        face = q.x >= 0.0 ? 0 : 1; ma = a.x; st = q.x >= 0.0 ? vec2(-q.z, -q.y) : vec2(q.z, -q.y);
    } else if (a.y >= a.z) {
        face = q.y >= 0.0 ? 2 : 3; ma = a.y; st = q.y >= 0.0 ? vec2(q.x, q.z) : vec2(q.x, -q.z);
    } else {
        face = q.z >= 0.0 ? 4 : 5; ma = a.z; st = q.z >= 0.0 ? vec2(q.x, -q.y) : vec2(-q.x, -q.y);
    }
    if (!(ma > 0.0)) return 1.0;                        // at the light
    vec2 ab = shadow_cube_depth[k];
    float z = ((ab.y - ab.x * ma) / ma) * 0.5 + 0.5;    // the face's window depth
    if (z > 1.0) return 1.0;                            // beyond the far plane: lit
    float c = dot(N, L);
    float slope = sqrt(max(1.0 - c * c, 0.0)) / max(c, 0.01);
    z -= params.x + params.y * slope;
    int n = int(params.w);
    vec2 uv = vec2(st.x / ma * 0.5 + 0.5, 0.5 - st.y / ma * 0.5) * params.w;   // row 0: y_ndc = 1
    if (k == 0) return shadow_cube_filtered(0, SHADOW_FILTER_0, SHADOW_KERNEL_0, uv, face, z, n);
#if NUM_SHADOW_MAPS > 1
    if (k == 1) return shadow_cube_filtered(1, SHADOW_FILTER_1, SHADOW_KERNEL_1, uv, face, z, n);
#endif
#if NUM_SHADOW_MAPS > 2
    if (k == 2) return shadow_cube_filtered(2, SHADOW_FILTER_2, SHADOW_KERNEL_2, uv, face, z, n);
#endif
#if NUM_SHADOW_MAPS > 3
    if (k == 3) return shadow_cube_filtered(3, SHADOW_FILTER_3, SHADOW_KERNEL_3, uv, face, z, n);
#endif
    return 1.0;
}
#endif
