// The fragment stage of the three seed HLSL ports (AmbientEffect, DiffuseEffect,
// SpecularEffect): the HLSL PixelShaderFunction, which returns the per-vertex colour
// (Gouraud-interpolated).  The HLSL does all its work in the vertex stage; the defects
// of the printed HLSL that the ports fix are listed in each *_effect.vert.
#include "chunks/half_float.glsl"

in vec4 v_color;

out vec4 f_color;

void main() {
    f_color = saturate_half(v_color);
}
