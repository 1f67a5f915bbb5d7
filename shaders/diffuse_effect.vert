#version 330 core
// shadelab DiffuseEffect, vertex stage: the course's second HLSL effect
// ("HLSL: Ambient and Diffuse Light"), per-vertex lit in WORLD space like the
// original:
//
//     N = normalize(world_inverse_transpose * normal)
//     L = -light_direction              (unit, normalised in float64 on the CPU)
//     colour = ambient_intensity * ambient_color + max(N.L, 0) * diffuse_color
//
// Python twin: shadelab.hlsl_effects.DiffuseEffect (uniform names match its
// properties; HLSL LightDirection -> light_direction, DiffuseColor -> diffuse_color).
//
// Defects of the printed HLSL that this port fixes:
//  * worldNormal = normalize(mul(input.Normal, World)) is wrong under a
//    non-uniform scale (the normal leans towards the stretched axis): the
//    port uses the inverse transpose of World's 3x3, world_inverse_transpose,
//    computed once per change of World in float64 on the CPU.
//  * `ambientIntensity` (lower case) is not the declared AmbientIntensity
//    parameter (HLSL is case sensitive): the port uses the uniform
//    ambient_intensity.
//  * LightDirection is used unnormalised, so a non-unit direction scaled the
//    diffuse term: the CPU uploads it normalised (and rejects a zero or
//    non-finite direction before any draw).
//  * A zero or degenerate normal made normalize() return NaN: safe_normalize
//    gives 0 (the vertex then gets only the ambient term).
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

void main() {
    vec4 world_position = world * vec4(in_position, 1.0);
    gl_Position = to_framebuffer(projection * (view * world_position));
    vec3 N = safe_normalize(world_inverse_transpose * in_normal);
    vec3 L = -light_direction;
    vec3 ambient = ambient_intensity * ambient_color;
    vec3 diffuse = max(dot(N, L), 0.0) * diffuse_color;
    vec3 c = diffuse + ambient;
#if CLAMP_VERTEX_COLOR
    c = clamp(c, 0.0, 1.0);
#endif
    v_color = vec4(c, 1.0);
}
