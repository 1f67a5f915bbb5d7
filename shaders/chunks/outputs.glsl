// Output buffers (shadelab/outputs.py, docs/SCENES.md "Output buffers"): what a frame reads back
// besides its colour, drawn in the same pass into extra integer attachments.  Each switch is the
// fragment output location of its buffer (absent or 0: not drawn); a frame without outputs has
// none of them, so its programs are those it always had.
//   OUTPUT_NORMAL       ivec4: floatBitsToInt of the view-space unit shading normal (w 0)
//   OUTPUT_OBJECT_ID    int: the draw's index in the list given (uniform output_object_id)
//   OUTPUT_TRIANGLE_ID  int: gl_PrimitiveID + the triangles of the draws before it (output_triangle_offset)
// Integer attachments are never blended, so with blended draws they hold the last fragment written.
// Twin: shadelab.reference's ReferenceFrame.normals / draw_id / triangle_id.
#ifndef OUTPUT_NORMAL
#define OUTPUT_NORMAL 0
#endif
#ifndef OUTPUT_OBJECT_ID
#define OUTPUT_OBJECT_ID 0
#endif
#ifndef OUTPUT_TRIANGLE_ID
#define OUTPUT_TRIANGLE_ID 0
#endif
#define ANY_OUTPUT (OUTPUT_NORMAL || OUTPUT_OBJECT_ID || OUTPUT_TRIANGLE_ID)

#if OUTPUT_NORMAL
layout(location = OUTPUT_NORMAL) out ivec4 f_normal;
#endif
#if OUTPUT_OBJECT_ID
layout(location = OUTPUT_OBJECT_ID) out int f_object_id;
uniform int output_object_id;
#endif
#if OUTPUT_TRIANGLE_ID
layout(location = OUTPUT_TRIANGLE_ID) out int f_triangle_id;
uniform int output_triangle_offset;
#endif

// v / |v| as lighting.glsl's safe_normalize (0 for a zero vector), for variants without lighting.glsl
vec3 output_normalize(vec3 v) {
    return v * inversesqrt(max(dot(v, v), 1e-36));
}

void write_outputs(vec3 N) {
#if OUTPUT_NORMAL
    f_normal = ivec4(floatBitsToInt(N), 0);
#endif
#if OUTPUT_OBJECT_ID
    f_object_id = output_object_id;
#endif
#if OUTPUT_TRIANGLE_ID
    f_triangle_id = gl_PrimitiveID + output_triangle_offset;
#endif
}
