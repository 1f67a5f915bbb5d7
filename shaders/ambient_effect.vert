#version 330 core
// shadelab AmbientEffect, vertex stage: the course's first HLSL effect
// ("HLSL: Ambient Light"), per-vertex lit like the original:
//
//     colour = ambient_intensity * ambient_color
//
// Python twin: shadelab.hlsl_effects.AmbientEffect (uniform names match its
// properties; HLSL World/View/Projection/AmbientColor/AmbientIntensity ->
// world/view/projection/ambient_color/ambient_intensity).
//
// Defects of the printed HLSL that this port fixes:
//  * `float ambientIntensity = 1.0f;` is a local that shadows the effect
//    parameter, so AmbientIntensity could never change the output: the port
//    uses the uniform ambient_intensity.
//  * (The other defects of the printed effects -- the world normal by
//    mul(normal, World), the light direction used as a position, worldPos vs
//    worldPosition, the undeclared names in the final sum, R = L - 2(L.N)N and
//    the unguarded pow(0, 0) -- concern normals and lights, which this effect
//    does not use; see diffuse_effect.vert and specular_effect.vert.)
//
// Conventions: the matrices are XNA/pyrr row-vector matrices uploaded as they
// are; read column-major they are the column-vector matrices GLSL wants, so
// p_clip = projection * view * world * p (HLSL: mul(mul(mul(p, World), View), Projection)).
// D3D9 clamps a vertex shader's COLOR output to [0, 1]; so does this port
// (CLAMP_VERTEX_COLOR) unless the target is a float target that asks for HDR.
//
// Defines: CLAMP_VERTEX_COLOR, HALF_FLOAT_OUTPUT (fragment stage).

#include "chunks/framebuffer.glsl"
uniform mat4 world;
uniform mat4 view;
uniform mat4 projection;
uniform vec3 ambient_color;
uniform float ambient_intensity;

in vec3 in_position;

out vec4 v_color;

void main() {
    vec4 world_position = world * vec4(in_position, 1.0);
    gl_Position = to_framebuffer(projection * (view * world_position));
    vec3 c = ambient_intensity * ambient_color;
#if CLAMP_VERTEX_COLOR
    c = clamp(c, 0.0, 1.0);
#endif
    v_color = vec4(c, 1.0);
}
