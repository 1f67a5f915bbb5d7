// shadelab's framebuffers store the image top row first (docs/CONVENTIONS.md):
// clip-space y is negated on its way to the rasteriser, so glReadPixels hands
// back rows in top-left-origin order and readback is one straight copy, with
// no vertical flip on the CPU.  The negation turns counter-clockwise triangles
// clockwise in window space; the renderer sets GL's front face to match.
vec4 to_framebuffer(vec4 clip) {
    return vec4(clip.x, -clip.y, clip.z, clip.w);
}
