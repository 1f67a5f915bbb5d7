#version 330 core
// shadelab shadow maps, depth pass (shadelab/gl/shadowmap.py): a caster's positions to the
// light's clip space (float64 product on the CPU: translation(origin) @ world @ light view @
// light projection), y negated like every shadelab target so that map row 0 is y_ndc = 1.
#include "chunks/framebuffer.glsl"

uniform mat4 to_light_clip;
in vec3 in_position;

void main() {
    gl_Position = to_framebuffer(to_light_clip * vec4(in_position, 1.0));
}
