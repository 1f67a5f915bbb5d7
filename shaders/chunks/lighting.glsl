// The lighting equation of docs/LIGHTING.md, one function per term.  The
// float64 reference (shadelab/reference.py) implements the same functions with
// the same names and guards.
//
//   colour = M_e + A_global (x) M_a
//          + sum_i att_i spot_i ( L_a,i (x) M_a
//                               + v_i max(N.L_i, 0) L_d,i (x) M_d
//                               + v_i [N.L_i > 0] s_i(p) L_s,i (x) M_s )
//   (v_i: light i's shadow visibility, chunks/shadows.glsl; 1 without shadows)
//
// Guards (docs/HARD_CASES.md): pow(0, 0) never reaches the driver (p = 0 gives
// s = 1 on the lit side, OpenGL's limit); a zero-length light, view or half
// vector never reaches normalize(); the attenuation denominator is clamped
// to ATTENUATION_MIN_DENOM.

#define ATTENUATION_MIN_DENOM 1e-6

// normalize() that returns 0 for a zero vector instead of NaN; branchless
// (a fast path costs measurably more on llvmpipe).  Exact for lengths in
// about [1e-18, 1e18]: normals arrive unit length (normalised in float64 at
// upload) and the normal matrix is scaled to a largest entry of 1 on the CPU,
// so tiny (1e-20) and huge (1e20) normal attributes behave like unit ones;
// light and view vectors are view-space differences of float32 positions.
vec3 safe_normalize(vec3 v) {
    return v * inversesqrt(max(dot(v, v), 1e-36));
}

// max(x, 0)^p with p = 0 -> 1 (defined here, undefined in GLSL).
float guarded_pow(float x, float p) {
    if (p == 0.0) return 1.0;
    return pow(max(x, 0.0), p);
}

float lambert(vec3 N, vec3 L) {
    return max(dot(N, L), 0.0);
}

// s(p) for one light, lit side only.  Blinn: max(N.H, 0)^p; Phong: max(R.V, 0)^p
// with R = reflect(-L, N).
float specular_term(vec3 N, vec3 L, vec3 V, float p) {
    if (!(dot(N, L) > 0.0)) return 0.0;
#if SPECULAR_BLINN
    vec3 h = L + V;
    float hh = dot(h, h);
    if (!(hh > 0.0)) return 0.0;
    return guarded_pow(dot(N, h * inversesqrt(hh)), p);
#else
    vec3 R = reflect(-L, N);
    return guarded_pow(dot(R, V), p);
#endif
}

float attenuation_factor(vec3 k, float d) {
    return 1.0 / max(k.x + k.y * d + k.z * d * d, ATTENUATION_MIN_DENOM);
}

float spot_factor(SpotLight s, vec3 L) {
    if (s.cos_cutoff <= -1.0) return 1.0;               // cutoff 180: no cone
    float c = dot(-L, s.direction);
    if (c < s.cos_cutoff) return 0.0;
    float f = guarded_pow(c, s.exponent);
    if (s.cos_inner > s.cos_cutoff) f *= smoothstep(s.cos_cutoff, s.cos_inner, c);
    return f;
}

#if SEPARATE_SPECULAR
// The specular (secondary) colour of the last shade() call; shade() returns
// the primary colour (emissive + ambient + diffuse) alone in this variant.
vec3 shade_specular;
#endif

// Accumulates one light's contribution.  `scale` = att * spot.  `ambient` and
// `specular` are compile-time constants after the light loops unroll (LIGHT_BIT of the
// variant's masks): a term whose inputs are zero is not computed at all.
#include "chunks/shadows.glsl"

void add_light(inout vec3 acc, float scale, vec3 N, vec3 L, vec3 V,
               vec3 la, vec3 ld, vec3 ls, Material m, bool ambient, bool specular) {
#ifdef NUM_SHADOW_MAPS
    // shadow_vis (the light chunk sets it) scales diffuse and specular, never the light's ambient
    vec3 c = lambert(N, L) * ld * m.diffuse;
#if SEPARATE_SPECULAR
    if (specular) shade_specular += scale * (shadow_vis * (specular_term(N, L, V, m.specular_power) * ls * m.specular));
#elif SPECULAR_ENABLED
    if (specular) c += specular_term(N, L, V, m.specular_power) * ls * m.specular;
#endif
    c *= shadow_vis;
    if (ambient) c = la * m.ambient + c;
    acc += scale * c;
    shadow_vis = 1.0;
#else
    vec3 c = lambert(N, L) * ld * m.diffuse;
    if (ambient) c = la * m.ambient + c;
#if SEPARATE_SPECULAR
    if (specular) shade_specular += scale * (specular_term(N, L, V, m.specular_power) * ls * m.specular);
#elif SPECULAR_ENABLED
    if (specular) c += specular_term(N, L, V, m.specular_power) * ls * m.specular;
#endif
    acc += scale * c;
#endif
}

// Light vector towards a positional light; a light exactly on the surface
// (d = 0) is taken as head-on (L = N).
vec3 light_vector(vec3 light_pos, vec3 P, vec3 N, out float d) {
    vec3 toL = light_pos - P;
    d = length(toL);
    vec3 L = safe_normalize(toL);
    return (dot(L, L) > 0.0) ? L : N;
}

vec3 view_vector(vec3 P, vec3 N) {
#if LOCAL_VIEWER
    vec3 V = safe_normalize(-P);
    return (dot(V, V) > 0.0) ? V : N;
#else
    return vec3(0.0, 0.0, 1.0);
#endif
}

// Each light type's uniforms and its term, one chunk per type under chunks/lights/, put
// together from shadelab.lights.LIGHT_TYPES (a generated file: add_lights() calls each type's
// function where the variant has lights of that type).
#include "chunks/lights/all.glsl"

#if GLOBAL_AMBIENT
uniform vec3 ambient_light_color;   // A_global
#endif

// Full equation at view-space point P with unit normal N (or zero), less the terms
// the variant leaves out (their inputs are zero: structures.glsl).
// (SEPARATE_SPECULAR: without the specular term, which goes to shade_specular.)
vec3 shade(vec3 P, vec3 N, Material m) {
#if SEPARATE_SPECULAR
    shade_specular = vec3(0.0);
#endif
#if EMISSIVE && GLOBAL_AMBIENT
    vec3 acc = m.emissive + ambient_light_color * m.ambient;
#elif EMISSIVE
    vec3 acc = m.emissive;
#elif GLOBAL_AMBIENT
    vec3 acc = ambient_light_color * m.ambient;
#else
    vec3 acc = vec3(0.0);
#endif
    vec3 V = view_vector(P, N);
    add_lights(acc, P, N, V, m);
    return acc;
}
