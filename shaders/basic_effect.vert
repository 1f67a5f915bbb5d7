#version 330 core
// shadelab BasicEffect, vertex stage.  A port of XNA 4.0's BasicEffect
// generalised to counts of directional / point / spot lights.  The variant is
// chosen by the define header that shadelab/effects.py prepends:
//   LIGHTING_ENABLED, FLAT_SHADING, PER_PIXEL_LIGHTING (Phong shading),
//   NUM_DIR_LIGHTS, NUM_POINT_LIGHTS, NUM_SPOT_LIGHTS, SPECULAR_ENABLED,
//   SPECULAR_BLINN, LOCAL_VIEWER, VERTEX_COLOR_ENABLED, FOG_MODE,
//   CLAMP_VERTEX_COLOR, TEXTURE_ENABLED, TWO_SIDED (fragment: HALF_FLOAT_OUTPUT,
//   SRGB_OUTPUT, PREMULTIPLY_ALPHA; the output buffers: chunks/outputs.glsl).
// Textures (TEXTURE_ENABLED): the texcoord is passed on; with specular the
// lit colour is split into primary (v_color) and specular (v_specular), the
// fragment stage multiplies the texel into the primary only (separate specular).
// Two-sided lighting per vertex (TWO_SIDED, Gouraud/flat): both sides are lit
// here -- the front with N and `material`, the back with -N and
// `back_material` -- and the fragment stage picks one by gl_FrontFacing.
// Flat shading: the mesh is de-indexed with float64 face normals on the CPU
// and the colour varying is `flat` with the FIRST vertex as provoking vertex,
// so each triangle takes its first vertex's (lit) colour.

#include "chunks/framebuffer.glsl"
#include "chunks/structures.glsl"
#if LIGHTING_ENABLED
#include "chunks/lighting.glsl"
#endif

uniform mat4 world_view;            // world * view, folded in float64 on the CPU
uniform mat4 projection;
#if LIGHTING_ENABLED
uniform mat3 world_view_normal;     // inverse transpose of world_view's 3x3
#endif
uniform Material material;
#if LIGHTING_ENABLED && TWO_SIDED && !PER_PIXEL_LIGHTING
uniform Material back_material;
#endif

in vec3 in_position;
#if LIGHTING_ENABLED
in vec3 in_normal;
#endif
#if VERTEX_COLOR_ENABLED
in vec4 in_color;
#endif
#if TEXTURE_ENABLED
in vec2 in_texcoord;
out vec2 v_texcoord;
#endif

#if FLAT_SHADING
#define SHADE_OUT flat out
#else
#define SHADE_OUT out
#endif
#if COLOR_VARYING
SHADE_OUT vec4 v_color;
#endif
#if LIGHTING_ENABLED && !PER_PIXEL_LIGHTING
#if SEPARATE_SPECULAR
SHADE_OUT vec3 v_specular;
#endif
#if TWO_SIDED
SHADE_OUT vec4 v_color_back;
#if SEPARATE_SPECULAR
SHADE_OUT vec3 v_specular_back;
#endif
#endif
#endif
#if FOG_MODE > 0
out float v_depth;
#endif
#if POSITION_VARYING
out vec3 v_position;
#endif
#if LIGHTING_ENABLED && PER_PIXEL_LIGHTING
out vec3 v_normal;
#elif LIGHTING_ENABLED && defined(OUTPUT_NORMAL)
SHADE_OUT vec3 v_normal;            // only for the normal output buffer (chunks/outputs.glsl)
#endif

void main() {
    vec4 P = world_view * vec4(in_position, 1.0);
    gl_Position = to_framebuffer(projection * P);
#if FOG_MODE > 0
    v_depth = -P.z;
#endif
#if TEXTURE_ENABLED
    v_texcoord = in_texcoord;
#endif
#if VERTEX_COLOR_ENABLED
    vec4 vc = in_color;
#else
    vec4 vc = vec4(1.0);
#endif
#if !LIGHTING_ENABLED
    // XNA: unlit colour = (diffuse + emissive) * vertex colour; the Python side
    // folds emissive into material.diffuse for this variant.  Without vertex
    // colours the fragment stage reads the material itself (no varying).
#if COLOR_VARYING
    v_color = vec4(material.diffuse, material.alpha) * vc;
#endif
#elif PER_PIXEL_LIGHTING
#if POSITION_VARYING
    v_position = P.xyz;
#endif
    v_normal = world_view_normal * in_normal;
#if COLOR_VARYING
    v_color = vc;
#endif
#else
    Material m = material_with_color(material, vc);
    vec3 N = safe_normalize(world_view_normal * in_normal);
#if defined(OUTPUT_NORMAL)
    v_normal = world_view_normal * in_normal;
#endif
    vec3 c = shade(P.xyz, N, m);
#if CLAMP_VERTEX_COLOR
    c = clamp(c, 0.0, 1.0);
#endif
    v_color = vec4(c, m.alpha);
#if SEPARATE_SPECULAR
#if CLAMP_VERTEX_COLOR
    v_specular = clamp(shade_specular, 0.0, 1.0);
#else
    v_specular = shade_specular;
#endif
#endif
#if TWO_SIDED
    Material mb = material_with_color(back_material, vc);
    vec3 cb = shade(P.xyz, -N, mb);
#if CLAMP_VERTEX_COLOR
    cb = clamp(cb, 0.0, 1.0);
#endif
    v_color_back = vec4(cb, mb.alpha);
#if SEPARATE_SPECULAR
#if CLAMP_VERTEX_COLOR
    v_specular_back = clamp(shade_specular, 0.0, 1.0);
#else
    v_specular_back = shade_specular;
#endif
#endif
#endif
#endif
}
