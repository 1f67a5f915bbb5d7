#version 330 core
// shadelab BasicEffect, fragment stage (see basic_effect.vert for the defines).
// Per-pixel (Phong) shading lights every pixel with the interpolated,
// renormalised normal; otherwise the vertex stage's colour is passed on.

#include "chunks/structures.glsl"
#if LIGHTING_ENABLED && PER_PIXEL_LIGHTING
#include "chunks/lighting.glsl"
uniform Material material;
in vec3 v_position;
in vec3 v_normal;
#endif
#include "chunks/fog.glsl"

#if FLAT_SHADING
flat in vec4 v_color;
#else
in vec4 v_color;
#endif
in float v_depth;

out vec4 f_color;

void main() {
#if LIGHTING_ENABLED && PER_PIXEL_LIGHTING
    Material m = material_with_color(material, v_color);
    vec4 c = vec4(shade(v_position, safe_normalize(v_normal), m), m.alpha);
#else
    vec4 c = v_color;
#endif
#if FOG_MODE > 0
    c.rgb = mix(fog_color, c.rgb, fog_visibility(v_depth));
#endif
#if HALF_FLOAT_OUTPUT
    c = clamp(c, -65504.0, 65504.0);   // a float16 target saturates instead of overflowing to inf
#endif
    f_color = c;
}
