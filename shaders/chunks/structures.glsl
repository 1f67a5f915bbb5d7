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

// The material at a vertex or pixel: a vertex colour (VERTEX_COLOR_ENABLED)
// multiplies diffuse and alpha, and replaces M_a too when the material has no
// ambient colour of its own (VERTEX_COLOR_ENABLED == 1; == 2 keeps M_a).
Material material_with_color(Material m, vec4 vc) {
#if VERTEX_COLOR_ENABLED
    m.diffuse *= vc.rgb;
    m.alpha *= vc.a;
#if VERTEX_COLOR_ENABLED == 1
    m.ambient = m.diffuse;
#endif
#endif
    return m;
}
