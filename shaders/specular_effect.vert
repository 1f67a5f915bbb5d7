#version 330 core
// shadelab SpecularEffect, vertex stage: the course's third HLSL effect
// ("HLSL: Ambient, Diffuse, Specular Light"), per-vertex lit in WORLD space
// like the original, with the Phong reflection vector:
//
//     P = world * position              N = normalize(world_inverse_transpose * normal)
//     L = -light_direction              (unit, normalised in float64 on the CPU)
//     R = reflect(-L, N) = 2(N.L)N - L  E = normalize(eye_position - P.xyz)
//     s = [N.L > 0] * (p == 0 ? 1 : max(R.E, 0)^p)
//     colour = ambient_intensity * ambient_color
//            + max(N.L, 0) * diffuse_color
//            + s * specular_intensity * specular_color
//
// Python twin: shadelab.hlsl_effects.SpecularEffect (uniform names match its
// properties; eye_position is derived from the inverted view unless set).
//
// Defects of the printed HLSL that this port fixes:
//  * worldNormal = normalize(mul(input.Normal, World)) is wrong under a
//    non-uniform scale: the port uses world_inverse_transpose, the inverse
//    transpose of World's 3x3, computed once per change in float64 on the CPU.
//  * directionToLight = normalize(LightDirection - worldPosition.xyz) treats
//    the light *direction* as a light *position*: for a directional light the
//    light vector is the same everywhere, L = -light_direction.
//  * worldPos is computed (and divided by w) but worldPosition, which does
//    not exist in this function, is used: the port uses the one world position.
//  * The final sum `specularLightColor + diffuseLightColor + ambientLightColor`
//    names variables that do not exist: the port sums specular + diffuse + ambient.
//  * The slide writes R = L - 2(L.N)N, which is reflect(L, N) = -R, the
//    mirror vector negated (max(V.R, 0) would then light the wrong side);
//    reflect(-L, N) = 2(N.L)N - L is what the code means and what the port
//    computes (unit already, so the extra normalize() is dropped).
//  * `ambientIntensity` (lower case) is not the declared AmbientIntensity
//    parameter: the port uses the uniform ambient_intensity.
//  * Nothing guards pow(0, 0) (undefined in HLSL and GLSL; drivers disagree)
//    or a highlight on the unlit side (R.E can be > 0 where N.L <= 0): the
//    port gives s = 1 for p = 0 on the lit side (OpenGL's limit) and s = 0
//    wherever N.L <= 0, as chunks/lighting.glsl does.
//  * A zero normal or an eye on the surface made normalize() return NaN:
//    safe_normalize gives N = 0 (ambient only) and E = N (head-on view).
//
// Conventions: see ambient_effect.vert (row-vector matrices uploaded as they
// are, D3D9-style clamp of the vertex colour unless the target is HDR float).
//
// Defines: CLAMP_VERTEX_COLOR, HALF_FLOAT_OUTPUT (fragment stage).

#include "chunks/framebuffer.glsl"
uniform mat4 world;
uniform mat4 view;
uniform mat4 projection;
uniform mat3 world_inverse_transpose;   // inverse transpose of World's 3x3 (float64 on the CPU)
uniform vec3 ambient_color;
uniform float ambient_intensity;
uniform vec3 diffuse_color;
uniform vec3 light_direction;           // unit; the way the light travels
uniform vec3 eye_position;              // world space
uniform vec3 specular_color;
uniform float specular_intensity;
uniform float specular_power;

in vec3 in_position;
in vec3 in_normal;

out vec4 v_color;

// As chunks/lighting.glsl: normalize() that survives tiny (1e-20) and huge
// (1e20) vectors and returns 0 for a zero vector instead of NaN.
vec3 safe_normalize(vec3 v) {
    float m = max(max(abs(v.x), abs(v.y)), abs(v.z));
    if (!(m > 0.0) || isinf(m)) return vec3(0.0);
    v /= m;
    return v * inversesqrt(dot(v, v));
}

// As chunks/lighting.glsl: max(x, 0)^p with p = 0 -> 1 (undefined in GLSL).
float guarded_pow(float x, float p) {
    if (p == 0.0) return 1.0;
    return pow(max(x, 0.0), p);
}

void main() {
    vec4 world_position = world * vec4(in_position, 1.0);
    gl_Position = to_framebuffer(projection * (view * world_position));
    vec3 P = world_position.xyz / world_position.w;     // the HLSL's worldPos / worldPos.w
    vec3 N = safe_normalize(world_inverse_transpose * in_normal);
    vec3 L = -light_direction;
    float n_dot_l = dot(N, L);

    vec3 ambient = ambient_intensity * ambient_color;
    vec3 diffuse = max(n_dot_l, 0.0) * diffuse_color;
    vec3 specular = vec3(0.0);
    if (n_dot_l > 0.0) {
        vec3 R = reflect(-L, N);
        vec3 E = safe_normalize(eye_position - P);
        if (!(dot(E, E) > 0.0)) E = N;
        specular = specular_intensity * specular_color * guarded_pow(dot(R, E), specular_power);
    }
    vec3 c = specular + diffuse + ambient;
#if CLAMP_VERTEX_COLOR
    c = clamp(c, 0.0, 1.0);
#endif
    v_color = vec4(c, 1.0);
}
