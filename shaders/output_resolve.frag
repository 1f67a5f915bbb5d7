#version 330 core
// shadelab's MSAA resolve of the output buffers (shadelab/gl/outputs.py), fragment stage: each
// pixel takes SAMPLE 0 of each multisample integer attachment (ids cannot be averaged, and one
// sample's normal is a real normal; glBlitFramebuffer would pick an implementation-dependent
// sample).  The switches are those of chunks/outputs.glsl less one (the resolve target holds only
// the extra outputs, from location 0; shadelab.gl.outputs.resolve_key).  The reference's twin:
// shadelab/reference/pipeline.py records its per-pixel fields at the driver's sample 0.

#if defined(OUTPUT_NORMAL)
uniform isampler2DMS normal_samples;
layout(location = OUTPUT_NORMAL) out ivec4 f_normal;
#endif
#if defined(OUTPUT_OBJECT_ID)
uniform isampler2DMS object_id_samples;
layout(location = OUTPUT_OBJECT_ID) out int f_object_id;
#endif
#if defined(OUTPUT_TRIANGLE_ID)
uniform isampler2DMS triangle_id_samples;
layout(location = OUTPUT_TRIANGLE_ID) out int f_triangle_id;
#endif

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
#if defined(OUTPUT_NORMAL)
    f_normal = texelFetch(normal_samples, p, 0);
#endif
#if defined(OUTPUT_OBJECT_ID)
    f_object_id = texelFetch(object_id_samples, p, 0).r;
#endif
#if defined(OUTPUT_TRIANGLE_ID)
    f_triangle_id = texelFetch(triangle_id_samples, p, 0).r;
#endif
}
