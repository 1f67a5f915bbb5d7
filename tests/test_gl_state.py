"""The GL state a frame sets and leaves, and the per-frame work the renderer keeps (issue 14 item 4).

``Renderer.render`` calls GL for culling, front face, blending and depth
writes only where a draw needs something other than what the frame has set so
far; no GL state is trusted across frames (each starts from
``enable_only(DEPTH_TEST)`` and the target's framebuffer), and every frame
leaves the same state.  What the renderer does keep between frames (the
default target's format, the last program looked up, the libEGL the
foreign-context check asks) must follow a resize, an hdr switch, a release and
a changed environment.  GL state is read here straight from the driver
(``glIsEnabled`` / ``glGetIntegerv`` / ``glGetBooleanv``), not from moderngl.
"""

from __future__ import annotations

import ctypes

import moderngl
import numpy as np
import pytest

import shadelab as sl

pytestmark = pytest.mark.gl

GL_CULL_FACE, GL_BLEND, GL_DEPTH_TEST = 0x0B44, 0x0BE2, 0x0B71
GL_FRONT_FACE, GL_CW = 0x0B46, 0x0900
GL_DEPTH_WRITEMASK = 0x0B72

VIEW = sl.look_at((0, 0, 5), (0, 0, 0))
ORTHO = sl.orthographic(-1.5, 1.5, -1.0, 1.0, 0.1, 10)
QUAD = sl.Mesh([[-0.3, -0.3, 0], [0.3, -0.3, 0], [0.3, 0.3, 0], [-0.3, 0.3, 0]], [[0, 1, 2], [0, 2, 3]],
               normals=[[0, 0, 1]] * 4)   # counter-clockwise seen from +Z: its front faces the camera
TURNED = sl.rotation_y(180.0)              # the back faces the camera
MIRROR_X = sl.scaling((-1.0, 1.0, 1.0))    # det < 0: the renderer flips GL's front face
CELLS = [(x, y) for y in (0.5, -0.5) for x in (-1.125, -0.375, 0.375, 1.125)]  # a 4 x 2 grid, no overlap


class DriverState:
    """Raster state read from GL itself through the context's own loader."""

    def __init__(self, ctx: moderngl.Context) -> None:
        load = ctx.mglo._context.load_opengl_function
        self._enabled = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(load("glIsEnabled"))
        self._int = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.POINTER(ctypes.c_int))(load("glGetIntegerv"))
        self._bool = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.POINTER(ctypes.c_ubyte))(load("glGetBooleanv"))

    def read(self) -> dict[str, object]:
        i, b = ctypes.c_int(), ctypes.c_ubyte()
        self._int(GL_FRONT_FACE, ctypes.byref(i))
        self._bool(GL_DEPTH_WRITEMASK, ctypes.byref(b))
        return {"cull": bool(self._enabled(GL_CULL_FACE)), "blend": bool(self._enabled(GL_BLEND)),
                "depth_test": bool(self._enabled(GL_DEPTH_TEST)), "front_face": i.value, "depth_write": bool(b.value)}


#: what every frame leaves (whatever it drew)
LEFT = {"cull": False, "blend": False, "depth_test": True, "front_face": GL_CW, "depth_write": True}


def quad_effect(cell: int, orient=None, **kw) -> sl.BasicEffect:
    e = sl.BasicEffect(view=VIEW, projection=ORTHO, lighting_enabled=True, shading="phong", local_viewer=False,
                       ambient_light_color=(0.2, 0.2, 0.2), **kw)
    d = e.directional_light0
    d.direction, d.diffuse_color, d.specular_color = (0.3, -0.2, -1), (0.7, 0.7, 0.7), (0.0, 0.0, 0.0)
    x, y = CELLS[cell]
    e.world = (np.eye(4) if orient is None else orient) @ sl.translation((x, y, 0.0))
    return e


def mixed_draws() -> list[tuple[sl.Mesh, sl.BasicEffect]]:
    """Seven quads in separate cells whose draws need, in turn, different culling, front faces and blending."""
    back = sl.Material(diffuse_color=(0.1, 0.9, 0.2), specular_color=(0, 0, 0))
    effects = [
        quad_effect(0, cull="back", diffuse_color=(1.0, 0.5, 0.2)),                       # seen
        quad_effect(1, TURNED, cull="front", diffuse_color=(0.2, 0.5, 1.0)),              # its back: seen
        quad_effect(2, TURNED, cull="back", diffuse_color=(1.0, 1.0, 1.0)),               # culled
        quad_effect(3, MIRROR_X, cull="back", two_sided=True, back_material=back,
                    diffuse_color=(0.9, 0.9, 0.1)),                                       # mirrored, front seen
        quad_effect(4, TURNED, two_sided=True, back_material=back, diffuse_color=(1, 0, 1)),  # back material
        quad_effect(5, blend="alpha", alpha=0.5, diffuse_color=(0.3, 1.0, 0.3)),
        quad_effect(6, cull="back", blend="premultiplied", alpha=0.25, diffuse_color=(1.0, 0.2, 0.6)),
    ]
    return [(QUAD, e) for e in effects]


CLEAR = (0.05, 0.1, 0.15, 1.0)


def test_draws_needing_different_state_in_one_frame_equal_each_drawn_alone(make_renderer):
    # The quads do not overlap, so the frame must be each quad's own frame where that one drew
    # (alone, a draw starts from a clean state): a culling, front face or blending state
    # carried wrongly from one draw to the next changes a cell.
    r = make_renderer((96, 64), dtype="f4")
    draws = mixed_draws()
    frame = r.render(draws, clear_color=CLEAR).rgba
    expected = np.empty_like(frame)
    expected[...] = CLEAR
    covered = []
    for pair in draws:
        alone = r.render([pair], clear_color=CLEAR).rgba
        drawn = np.any(alone != np.asarray(CLEAR, dtype=np.float32), axis=-1)
        covered.append(int(drawn.sum()))
        expected[drawn] = alone[drawn]
    assert covered[2] == 0 and min(covered[:2] + covered[3:]) > 50, covered  # the culled one only is empty
    np.testing.assert_array_equal(frame, expected)


@pytest.mark.parametrize("kind", ["culled", "mirrored", "blended", "mixed", "empty", "unculled"])
def test_every_frame_leaves_the_same_state(renderer, kind):
    gl = DriverState(renderer.ctx)
    draws = {"culled": [(QUAD, quad_effect(0, cull="back"))],
             "mirrored": [(QUAD, quad_effect(0, MIRROR_X, cull="front"))],
             "blended": [(QUAD, quad_effect(0, blend="alpha", alpha=0.5))],
             "mixed": mixed_draws(),
             "empty": [(sl.Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int32), normals=np.zeros((0, 3))),
                        quad_effect(0, cull="back"))],
             "unculled": [(QUAD, quad_effect(0))]}[kind]
    renderer.render(mixed_draws())   # (a frame that draws nothing sets no front face: one that drew first)
    renderer.render(draws)
    assert gl.read() == LEFT


def test_gl_state_a_user_sets_between_frames_does_not_reach_the_image(make_renderer):
    r = make_renderer((96, 64))
    draws = mixed_draws()
    reference = r.render(draws, clear_color=CLEAR).rgba
    ctx = r.ctx
    gl = DriverState(ctx)
    for mess in range(3):
        # what a user's own moderngl code on the renderer's context may leave behind
        ctx.enable(moderngl.BLEND | moderngl.CULL_FACE)
        ctx.blend_func = moderngl.ONE, moderngl.ONE
        ctx.cull_face = "front_and_back" if mess != 1 else "front"
        ctx.front_face = "ccw"
        ctx.disable(moderngl.DEPTH_TEST)
        r.target.fbo.depth_mask = False
        ctx.viewport = (0, 0, 8, 8)
        np.testing.assert_array_equal(r.render(draws, clear_color=CLEAR).rgba, reference)
        assert gl.read() == LEFT
    # and a frame of one culled draw after the user's state, then the mixed one again
    ctx.enable(moderngl.CULL_FACE)
    ctx.cull_face = "front_and_back"
    one = r.render([draws[0]], clear_color=CLEAR).rgba
    assert (one != reference).any() and (one[:32, :24] == reference[:32, :24]).all()   # cell 0 alone
    np.testing.assert_array_equal(r.render(draws, clear_color=CLEAR).rgba, reference)


def bright_effect() -> sl.BasicEffect:
    """Per-vertex lighting brighter than 1: an hdr float target keeps it, a plain one clamps first."""
    e = sl.BasicEffect(view=VIEW, projection=ORTHO, lighting_enabled=True, shading="gouraud",
                       ambient_light_color=(0.1, 0.1, 0.1), diffuse_color=(1.0, 0.8, 0.6))
    d = e.directional_light0
    d.direction, d.diffuse_color, d.specular_color = (0.0, 0.0, -1.0), (3.0, 3.0, 3.0), (0.0, 0.0, 0.0)
    return e


def test_the_kept_target_format_follows_resize_hdr_srgb_and_msaa(make_renderer):
    # The renderer keeps its default target's TargetFormat between frames: each frame must still
    # be the one a renderer made with those settings draws.
    mesh, size = sl.uv_sphere(), (48, 32)

    def fresh(**kw):
        return make_renderer(size, **kw).render(mesh, bright_effect()).rgba

    r = make_renderer(size)
    plain = r.render(mesh, bright_effect()).rgba
    np.testing.assert_array_equal(plain, fresh())
    r.resize(size, dtype="f4")
    f4 = r.render(mesh, bright_effect()).rgba
    assert f4.dtype == np.float32 and f4.max() == 1.0       # per-vertex colours clamped before interpolation
    np.testing.assert_array_equal(f4, fresh(dtype="f4"))
    r.hdr = True
    hdr = r.render(mesh, bright_effect()).rgba
    np.testing.assert_array_equal(hdr, fresh(dtype="f4", hdr=True))
    assert hdr.max() > 1.0                                  # hdr keeps them
    r.hdr = False
    np.testing.assert_array_equal(r.render(mesh, bright_effect()).rgba, f4)
    r.resize(size, dtype="u1", srgb=True)
    srgb = r.render(mesh, bright_effect()).rgba
    np.testing.assert_array_equal(srgb, fresh(srgb=True))
    assert (srgb != plain).any()
    r.resize(size, srgb=False, samples=4)
    msaa = r.render(mesh, bright_effect()).rgba
    np.testing.assert_array_equal(msaa, fresh(samples=4))
    r.resize(size, samples=0)
    np.testing.assert_array_equal(r.render(mesh, bright_effect()).rgba, plain)


def test_the_last_program_looked_up_is_not_kept_past_a_release(renderer):
    e = quad_effect(0)
    key = e.prepare().key
    cache = renderer.programs
    first = cache.get(key)
    assert cache.get(key) is first                       # the same key object: the entry looked up last
    other = sl.BasicEffect(view=VIEW, projection=ORTHO)     # unlit: another variant
    assert cache.get(other.prepare().key) is not first
    assert cache.get(key) is first
    compiles = cache.compiles
    cache.release()
    again = cache.get(key)
    assert again is not first and cache.compiles == compiles + 1
    assert (renderer.render(QUAD, e).rgba[..., 3] == 255).sum() > 50   # the new program draws


def test_a_foreign_context_is_current_again_when_the_environment_names_another_libegl(renderer, monkeypatch):
    # The per-frame foreign-context check asks the libEGL shadelab's contexts were made with; it
    # does not read SHADELAB_EGL_LIBRARY again (which names the libEGL for contexts made later).
    monkeypatch.setenv("SHADELAB_EGL_LIBRARY", "/nonexistent/libEGL.so.1")
    lib = ctypes.CDLL("libEGL.so.1")
    lib.eglGetCurrentContext.restype = ctypes.c_void_p
    reference = renderer.render(QUAD, quad_effect(0)).rgba
    foreign = moderngl.create_context(standalone=True, backend="egl")
    try:
        handle = lib.eglGetCurrentContext()
        buf = foreign.buffer(b"foreign!" * 4)
        np.testing.assert_array_equal(renderer.render(QUAD, quad_effect(0)).rgba, reference)
        assert lib.eglGetCurrentContext() == handle, "the foreign context is no longer current"
        assert buf.read() == b"foreign!" * 4
        buf.release()
    finally:
        foreign.release()
