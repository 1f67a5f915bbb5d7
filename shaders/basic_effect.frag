#version 330 core
// shadelab BasicEffect, fragment stage (see basic_effect.vert for the defines).
// Per-pixel (Phong) shading lights every pixel with the interpolated,
// renormalised normal; otherwise the vertex stage's colour is passed on.
//
// After lighting, in this order (docs/COLOR.md):
//   TEXTURE_ENABLED   c *= texel (rgb and alpha); with specular, the specular
//                     colour is added after the texel (separate specular);
//                     TEXTURE_PREMULTIPLIED: texel.rgb /= texel.a after filtering
//   ALPHA_TEST        discard when c.a < alpha_cutoff (c.a: material x vertex colour x
//                     texel alpha; equal is kept); defined only with effect.alpha_cutoff
//   TWO_SIDED         back faces (gl_FrontFacing false) use -N and back_material
//                     (per pixel) or the vertex stage's back colour
//   FOG_MODE          c.rgb = mix(fog_color, c.rgb, f), in linear space
//   HALF_FLOAT_OUTPUT saturate at +-65504
//   SRGB_OUTPUT       c.rgb = encode(clamp(c.rgb, 0, 1)), alpha clamped (not encoded)
//   PREMULTIPLY_ALPHA c.rgb *= c.a (blend = "premultiplied", XNA 4's AlphaBlend)
// and then the output buffers a frame asks for (chunks/outputs.glsl: normal, object and triangle ids).

#include "chunks/structures.glsl"
#if LIGHTING_ENABLED && PER_PIXEL_LIGHTING
#include "chunks/lighting.glsl"
uniform Material material;
#if TWO_SIDED
uniform Material back_material;
#endif
#if POSITION_VARYING
in vec3 v_position;
#else
const vec3 v_position = vec3(0.0);   // read by nothing: no local viewer, no positional light
#endif
in vec3 v_normal;
#elif !LIGHTING_ENABLED && !COLOR_VARYING
uniform Material material;           // the unlit colour, constant over the draw
#endif
#include "chunks/fog.glsl"
#include "chunks/srgb.glsl"
#include "chunks/half_float.glsl"

#if FLAT_SHADING
#define SHADE_IN flat in
#else
#define SHADE_IN in
#endif
#if COLOR_VARYING
SHADE_IN vec4 v_color;
#elif LIGHTING_ENABLED
const vec4 v_color = vec4(1.0);      // no vertex colours: material_with_color ignores it
#else
#define v_color vec4(material.diffuse, material.alpha)
#endif
#if LIGHTING_ENABLED && !PER_PIXEL_LIGHTING && defined(OUTPUT_NORMAL)
SHADE_IN vec3 v_normal;              // the vertex normal, for the normal output buffer only
#endif
#if LIGHTING_ENABLED && !PER_PIXEL_LIGHTING
#if SEPARATE_SPECULAR
SHADE_IN vec3 v_specular;
#endif
#if TWO_SIDED
SHADE_IN vec4 v_color_back;
#if SEPARATE_SPECULAR
SHADE_IN vec3 v_specular_back;
#endif
#endif
#endif
#if FOG_MODE > 0
in float v_depth;
#endif
#if TEXTURE_ENABLED
uniform sampler2D texture_sampler;   // effect.texture (GLSL reserves the name `texture`)
in vec2 v_texcoord;
#endif
#if ALPHA_TEST
uniform float alpha_cutoff;          // effect.alpha_cutoff (shadelab/alpha_test.py)
#endif

#if defined(OUTPUT_NORMAL) || defined(OUTPUT_OBJECT_ID) || defined(OUTPUT_TRIANGLE_ID)
#include "chunks/outputs.glsl"
layout(location = 0) out vec4 f_color;
#else
out vec4 f_color;
#endif

void main() {
#if LIGHTING_ENABLED && PER_PIXEL_LIGHTING
#if TWO_SIDED
    Material m;
    vec3 N = safe_normalize(v_normal);
    if (gl_FrontFacing) {
        m = material_with_color(material, v_color);
    } else {
        m = material_with_color(back_material, v_color);
        N = -N;
    }
    vec4 c = vec4(shade(v_position, N, m), m.alpha);
#else
    Material m = material_with_color(material, v_color);
    vec4 c = vec4(shade(v_position, safe_normalize(v_normal), m), m.alpha);
#endif
#if SEPARATE_SPECULAR
    vec3 specular = shade_specular;
#endif
#elif LIGHTING_ENABLED && TWO_SIDED
    vec4 c = gl_FrontFacing ? v_color : v_color_back;
#if SEPARATE_SPECULAR
    vec3 specular = gl_FrontFacing ? v_specular : v_specular_back;
#endif
#else
    vec4 c = v_color;
#if SEPARATE_SPECULAR
    vec3 specular = v_specular;
#endif
#endif
#if TEXTURE_ENABLED
    vec4 texel = texture(texture_sampler, v_texcoord);
#if TEXTURE_PREMULTIPLIED
    // filtered as stored (premultiplied), then made straight: a texel with alpha 0 has no colour
    texel.rgb = texel.a > 0.0 ? texel.rgb / texel.a : vec3(0.0);
#endif
    c *= texel;
#endif
#if ALPHA_TEST
    if (c.a < alpha_cutoff) discard;  // glTF alphaMode MASK: alpha >= cutoff is drawn
#endif
#if SEPARATE_SPECULAR
    c.rgb += specular;
#endif
#if FOG_MODE > 0
    c.rgb = mix(fog_color, c.rgb, fog_visibility(v_depth));
#endif
    c = saturate_half(c);   // HALF_FLOAT_OUTPUT: a float16 target saturates instead of overflowing to inf
#if SRGB_OUTPUT
    c.rgb = linear_to_srgb(c.rgb);
    c.a = clamp(c.a, 0.0, 1.0);
#endif
#if PREMULTIPLY_ALPHA
    c.rgb *= c.a;
#endif
    f_color = c;
#if defined(OUTPUT_NORMAL) || defined(OUTPUT_OBJECT_ID) || defined(OUTPUT_TRIANGLE_ID)
    // the normal the variant shades with (the reference's ReferenceFrame.normals)
#if LIGHTING_ENABLED && PER_PIXEL_LIGHTING && TWO_SIDED
    write_outputs(N);
#elif LIGHTING_ENABLED && PER_PIXEL_LIGHTING
    write_outputs(safe_normalize(v_normal));
#elif LIGHTING_ENABLED && OUTPUT_NORMAL
    write_outputs(output_normalize(v_normal));
#else
    write_outputs(vec3(0.0));            // unlit: no shading normal
#endif
#endif
}
