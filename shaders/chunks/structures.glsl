// Uniform structures shared by BasicEffect's stages.  Names match the Python
// side (shadelab/effects.py): effect.<name> <-> uniform <name>.
// All positions and directions are in VIEW space (eye at the origin, looking
// down -Z): the CPU folds world and view in float64, which keeps lighting
// accurate for scenes far from the origin.

#ifndef NUM_DIR_LIGHTS
#define NUM_DIR_LIGHTS 0
#endif
#ifndef NUM_POINT_LIGHTS
#define NUM_POINT_LIGHTS 0
#endif
#ifndef NUM_SPOT_LIGHTS
#define NUM_SPOT_LIGHTS 0
#endif
#ifndef TEXTURE_ENABLED
#define TEXTURE_ENABLED 0
#endif
#ifndef TEXTURE_PREMULTIPLIED
#define TEXTURE_PREMULTIPLIED 0
#endif
#ifndef TWO_SIDED
#define TWO_SIDED 0
#endif
#ifndef SRGB_OUTPUT
#define SRGB_OUTPUT 0
#endif
#ifndef PREMULTIPLY_ALPHA
#define PREMULTIPLY_ALPHA 0
#endif
#ifndef ALPHA_TEST
#define ALPHA_TEST 0
#endif

// Terms of the equation (docs/LIGHTING.md) that the variant computes; shadelab/effects.py
// leaves out every term whose inputs are exactly zero in the effect's state.  Without a
// define a term is computed (the full equation).  Masks: bit i is light i of that type.
//   EMISSIVE          M_e is not black
//   GLOBAL_AMBIENT    A_global and M_a are not black
//   *_AMBIENT_MASK    L_a,i and M_a are not black
//   *_SPECULAR_MASK   L_s,i and M_s are not black (and SPECULAR_ENABLED)
//   *_ATTENUATION_MASK  attenuation is not (1, 0, 0)
//   SPOT_CONE_MASK    the cutoff is not 180 degrees
#ifndef EMISSIVE
#define EMISSIVE 1
#endif
#ifndef GLOBAL_AMBIENT
#define GLOBAL_AMBIENT 1
#endif
#ifndef DIR_AMBIENT_MASK
#define DIR_AMBIENT_MASK 255
#endif
#ifndef POINT_AMBIENT_MASK
#define POINT_AMBIENT_MASK 255
#endif
#ifndef SPOT_AMBIENT_MASK
#define SPOT_AMBIENT_MASK 255
#endif
#ifndef DIR_SPECULAR_MASK
#define DIR_SPECULAR_MASK 255
#endif
#ifndef POINT_SPECULAR_MASK
#define POINT_SPECULAR_MASK 255
#endif
#ifndef SPOT_SPECULAR_MASK
#define SPOT_SPECULAR_MASK 255
#endif
#ifndef POINT_ATTENUATION_MASK
#define POINT_ATTENUATION_MASK 255
#endif
#ifndef SPOT_ATTENUATION_MASK
#define SPOT_ATTENUATION_MASK 255
#endif
#ifndef SPOT_CONE_MASK
#define SPOT_CONE_MASK 255
#endif
#define LIGHT_BIT(mask, i) ((((mask) >> (i)) & 1) != 0)

// Varyings the fragment stage reads (the vertex stage writes no others):
//   COLOR_VARYING     v_color: the lit (Gouraud/flat) colour, or the vertex colour, or the
//                     unlit colour times the vertex colour; not for per-pixel lighting without
//                     vertex colours, nor unlit without them (the fragment stage reads the material)
//   POSITION_VARYING  v_position (per-pixel): only a local viewer, a positional light or a shadow map reads it
//   v_depth           only with fog (FOG_MODE > 0)
#ifndef LIGHTING_ENABLED
#define LIGHTING_ENABLED 0
#endif
#ifndef PER_PIXEL_LIGHTING
#define PER_PIXEL_LIGHTING 0
#endif
#ifndef VERTEX_COLOR_ENABLED
#define VERTEX_COLOR_ENABLED 0
#endif
#ifndef LOCAL_VIEWER
#define LOCAL_VIEWER 0
#endif
#if VERTEX_COLOR_ENABLED || (LIGHTING_ENABLED && !PER_PIXEL_LIGHTING)
#define COLOR_VARYING 1
#else
#define COLOR_VARYING 0
#endif
#if LIGHTING_ENABLED && PER_PIXEL_LIGHTING && (LOCAL_VIEWER || NUM_POINT_LIGHTS > 0 || NUM_SPOT_LIGHTS > 0)
#define POSITION_VARYING 1
#elif LIGHTING_ENABLED && PER_PIXEL_LIGHTING && defined(NUM_SHADOW_MAPS)
#define POSITION_VARYING 1
#else
#define POSITION_VARYING 0
#endif

// Separate specular (OpenGL's GL_SEPARATE_SPECULAR_COLOR, BasicEffect's
// AddSpecular): with a texture, the specular term is kept apart (shade()
// leaves it in `shade_specular`) and added after the texel has multiplied the
// rest (emissive + ambient + diffuse).  Without a texture the sum is one
// colour, as before.
#if TEXTURE_ENABLED && SPECULAR_ENABLED
#define SEPARATE_SPECULAR 1
#else
#define SEPARATE_SPECULAR 0
#endif

struct DirectionalLight {
    vec3 direction;       // unit vector the light travels along (view space)
    vec3 ambient_color;
    vec3 diffuse_color;
    vec3 specular_color;
};

struct PointLight {
    vec3 position;        // view space
    vec3 ambient_color;
    vec3 diffuse_color;
    vec3 specular_color;
    vec3 attenuation;     // (k0, k1, k2): att = 1 / (k0 + k1 d + k2 d^2)
};

struct SpotLight {
    vec3 position;        // view space
    vec3 direction;       // unit spot axis (view space)
    vec3 ambient_color;
    vec3 diffuse_color;
    vec3 specular_color;
    vec3 attenuation;
    float cos_cutoff;     // cos(outer cutoff); -1 means cutoff 180 (no cone)
    float cos_inner;      // cos(inner cone); <= cos_cutoff means a hard edge
    float exponent;       // OpenGL GL_SPOT_EXPONENT on cos(angle to the axis)
};

struct Material {
    vec3 emissive;        // M_e
    vec3 ambient;         // M_a
    vec3 diffuse;         // M_d
    vec3 specular;        // M_s
    float specular_power; // p
    float alpha;
};

// Premultiplied variants (lit, one-sided): the light uniforms hold the light colour times
// the material colour (L_a (x) M_a, L_d (x) M_d, L_s (x) M_s, multiplied in float64 by
// shadelab/effects.py), material.emissive holds M_e + A_global (x) M_a (VERTEX_COLOR_ENABLED
// != 1; with 1, ambient_light_color holds A_global (x) M_a), and the material that
// shade() sees carries only what varies per vertex: its colours are 1, or the vertex colour
// where it replaces M_d (and M_a).  The uniform-only products are not recomputed per pixel.
#if LIGHTING_ENABLED && !TWO_SIDED
#define PREMULTIPLIED 1
#else
#define PREMULTIPLIED 0
#endif

// The material at a vertex or pixel: a vertex colour (VERTEX_COLOR_ENABLED)
// multiplies diffuse and alpha, and replaces M_a too when the material has no
// ambient colour of its own (VERTEX_COLOR_ENABLED == 1; == 2 keeps M_a).
Material material_with_color(Material m, vec4 vc) {
#if PREMULTIPLIED
    Material r;
    r.emissive = m.emissive;
    r.specular = vec3(1.0);
    r.specular_power = m.specular_power;
#if VERTEX_COLOR_ENABLED
    r.diffuse = vc.rgb;
    r.alpha = m.alpha * vc.a;
#if VERTEX_COLOR_ENABLED == 1
    r.ambient = vc.rgb;
#else
    r.ambient = vec3(1.0);
#endif
#else
    r.diffuse = vec3(1.0);
    r.ambient = vec3(1.0);
    r.alpha = m.alpha;
#endif
    return r;
#else
#if VERTEX_COLOR_ENABLED
    m.diffuse *= vc.rgb;
    m.alpha *= vc.a;
#if VERTEX_COLOR_ENABLED == 1
    m.ambient = m.diffuse;
#endif
#endif
    return m;
#endif
}
