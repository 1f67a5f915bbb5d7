// The one float16 saturation (HALF_FLOAT_OUTPUT, an f2 target): +-65504, the largest
// finite half, so that a float16 target saturates instead of overflowing to inf.
// Twin: shadelab.formats.HALF_MAX in the reference's fragment tail.
vec4 saturate_half(vec4 c) {
#if HALF_FLOAT_OUTPUT
    return clamp(c, -65504.0, 65504.0);
#else
    return c;
#endif
}
