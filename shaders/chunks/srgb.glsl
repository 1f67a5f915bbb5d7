// Output encoding (docs/COLOR.md).  SRGB_OUTPUT: the exact sRGB transfer
// function of IEC 61966-2-1 (not a 2.2 gamma), applied to the final linear
// colour after clamping it to [0, 1]; the target stores the encoded value as
// it is (no GL_FRAMEBUFFER_SRGB).  shadelab.colorspace.linear_to_srgb is the
// same curve in float64.
#if SRGB_OUTPUT
vec3 linear_to_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    vec3 lo = 12.92 * c;
    vec3 hi = 1.055 * pow(max(c, vec3(0.0031308)), vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, lessThanEqual(c, vec3(0.0031308)));
}
#endif
