#version 330 core
// shadelab AmbientEffect, fragment stage: the HLSL PixelShaderFunction, which returns
// the per-vertex colour (Gouraud-interpolated).  The HLSL does all its work in
// the vertex stage; the defects of the printed HLSL that this port fixes are
// listed in ambient_effect.vert.  HALF_FLOAT_OUTPUT clamps to the float16 range
// so that an f2 target saturates instead of overflowing to inf.

in vec4 v_color;

out vec4 f_color;

void main() {
    vec4 c = v_color;
#if HALF_FLOAT_OUTPUT
    c = clamp(c, -65504.0, 65504.0);
#endif
    f_color = c;
}
