"""A reversed-Z target's float depth buffer: allocated once, as GL_DEPTH_COMPONENT32F, deleted on release.

``RenderTarget(depth_dtype="f4")`` (what ``Renderer(reversed_z=True)`` makes) on GL 4.3+: its depth texture
(and with MSAA its multisampled depth renderbuffer) is made by ONE raw allocation of
GL_DEPTH_COMPONENT32F, attached to moderngl's framebuffers; on older GLs (forced here by lowering the
context's ``version_code``, as the shadow-map test does) moderngl's DEPTH_COMPONENT24 buffer is made and
re-specified, two allocations.  What each framebuffer has attached is asked of GL
(``glGetFramebufferAttachmentParameteriv``), not of shadelab's bookkeeping; whether a name is still
live is asked with ``glIsTexture`` / ``glIsRenderbuffer`` and by counting live names.
"""

from __future__ import annotations

import ctypes

import moderngl
import numpy as np
import pytest
from test_reliability import gl_name_bound, live_gl_names
from test_robustness_gl import Foreign

import shadelab as sl
from shadelab.gl import rawgl
from shadelab.gl.rawgl import GL_DEPTH_COMPONENT32F, gl_functions
from shadelab.transforms import translation

pytestmark = pytest.mark.gl

GL_DEPTH_COMPONENT24 = 0x81A6
GL_FRAMEBUFFER = 0x8D40
GL_DEPTH_ATTACHMENT = 0x8D00
GL_FRAMEBUFFER_ATTACHMENT_OBJECT_TYPE = 0x8CD0
GL_FRAMEBUFFER_ATTACHMENT_OBJECT_NAME = 0x8CD1
GL_TEXTURE, GL_RENDERBUFFER = 0x1702, 0x8D41
SIZE = (48, 32)
CAMERA = sl.Camera(eye=(0.4, 0.9, 3.2), reversed_z=True)


def allocation_spy(monkeypatch) -> list[tuple]:
    """Record each allocation of a depth buffer's storage: moderngl's depth_texture / depth_renderbuffer
    (a DEPTH_COMPONENT24 image of their size) and shadelab's raw glTexImage2D / glRenderbufferStorageMultisample
    (internal format, size; samples for a renderbuffer)."""
    made: list[tuple] = []
    real_fn = rawgl.GLFunctions._fn
    real_tex, real_rb = moderngl.Context.depth_texture, moderngl.Context.depth_renderbuffer

    def fn(self, name):
        f = real_fn(self, name)
        if name == "glTexImage2D":
            return lambda *a: (made.append(("glTexImage2D", a[2], (a[3], a[4]))), f(*a))[1]
        if name == "glRenderbufferStorageMultisample":
            return lambda *a: (made.append(("glRenderbufferStorageMultisample", a[2], (a[3], a[4]), a[1])),
                               f(*a))[1]
        return f

    def depth_texture(self, size, *a, **kw):
        made.append(("depth_texture", GL_DEPTH_COMPONENT24, tuple(size)))
        return real_tex(self, size, *a, **kw)

    def depth_renderbuffer(self, size, samples=0):
        made.append(("depth_renderbuffer", GL_DEPTH_COMPONENT24, tuple(size), samples))
        return real_rb(self, size, samples=samples)

    monkeypatch.setattr(rawgl.GLFunctions, "_fn", fn)
    monkeypatch.setattr(moderngl.Context, "depth_texture", depth_texture)
    monkeypatch.setattr(moderngl.Context, "depth_renderbuffer", depth_renderbuffer)
    return made


def _gl(context: sl.Context, name: str, restype, *argtypes):
    return ctypes.CFUNCTYPE(restype, *argtypes)(int(context.ctx.mglo._context.load_opengl_function(name)))


def depth_attachment(context: sl.Context, fbo: moderngl.Framebuffer) -> tuple[str, int, int, int]:
    """What GL has attached as ``fbo``'s depth: ("texture" | "renderbuffer", name, internal format, samples)."""
    context.ensure_current()
    bind = _gl(context, "glBindFramebuffer", None, ctypes.c_uint, ctypes.c_uint)
    query = _gl(context, "glGetFramebufferAttachmentParameteriv", None, ctypes.c_uint, ctypes.c_uint, ctypes.c_uint,
                ctypes.POINTER(ctypes.c_int))
    kind, name = ctypes.c_int(0), ctypes.c_int(0)
    gl = gl_functions(context.ctx)
    prev = gl.get_int(0x8CA6)      # GL_FRAMEBUFFER_BINDING
    bind(GL_FRAMEBUFFER, fbo.glo)
    query(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_FRAMEBUFFER_ATTACHMENT_OBJECT_TYPE, ctypes.byref(kind))
    query(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_FRAMEBUFFER_ATTACHMENT_OBJECT_NAME, ctypes.byref(name))
    bind(GL_FRAMEBUFFER, prev)
    if kind.value == 0:
        return "none", name.value, 0, 0
    if kind.value == GL_RENDERBUFFER:
        return ("renderbuffer", name.value, *gl.renderbuffer_format(name.value))
    assert kind.value == GL_TEXTURE, hex(kind.value)
    return "texture", name.value, gl.texture_internal_format(name.value), 0


def is_live(context: sl.Context, kind: str, name: int) -> bool:
    context.ensure_current()
    fn = _gl(context, "glIsTexture" if kind == "texture" else "glIsRenderbuffer", ctypes.c_ubyte, ctypes.c_uint)
    return bool(fn(name))


@pytest.mark.parametrize("single", [True, False], ids=["gl43", "older-gl"])
@pytest.mark.parametrize("samples", [0, 4])
def test_a_float_depth_buffer_is_allocated_once_as_32f_and_deleted_on_release(gl_context, monkeypatch, samples,
                                                                              single):
    # GL 4.3+: the drawn depth (a texture, or with MSAA a 4-sample renderbuffer) and the resolved depth
    # texture are each GL_DEPTH_COMPONENT32F as GL reports it, each allocated ONCE (one raw call; moderngl's
    # depth_texture / depth_renderbuffer, which allocate a DEPTH_COMPONENT24 image first, not called); their
    # names are deleted by release() and no GL name of any kind is left behind.  Older GL: moderngl's buffers,
    # re-specified (two allocations each), 32F all the same.
    if not single:
        monkeypatch.setattr(gl_context.ctx, "version_code", 330)
    gl_context.ensure_current()
    bound = gl_name_bound(gl_context)
    before = live_gl_names(gl_context, bound)
    made = allocation_spy(monkeypatch)
    t = sl.RenderTarget(gl_context, SIZE, samples=samples, dtype="f4", depth_dtype="f4")
    monkeypatch.undo()
    assert t.single_allocation is single
    tex_once = [("glTexImage2D", GL_DEPTH_COMPONENT32F, SIZE)]
    tex_twice = [("depth_texture", GL_DEPTH_COMPONENT24, SIZE)] + tex_once
    rb_once = [("glRenderbufferStorageMultisample", GL_DEPTH_COMPONENT32F, SIZE, samples)]
    rb_twice = [("depth_renderbuffer", GL_DEPTH_COMPONENT24, SIZE, samples)] + rb_once
    if samples:
        assert made == (rb_once + tex_once if single else rb_twice + tex_twice), made
    else:
        assert made == (tex_once if single else tex_twice), made
    drawn, resolved = depth_attachment(gl_context, t.fbo), depth_attachment(gl_context, t.resolve_fbo)
    if samples:
        assert drawn[0] == "renderbuffer" and drawn[2:] == (GL_DEPTH_COMPONENT32F, samples)
        assert resolved[0] == "texture" and resolved[2:] == (GL_DEPTH_COMPONENT32F, 0)
        assert depth_attachment(gl_context, t._resolve_color_fbo)[:2] == ("none", 0)   # the colour-only resolve
    else:
        assert drawn == resolved and drawn[0] == "texture" and drawn[2:] == (GL_DEPTH_COMPONENT32F, 0)
    t.clear(depth=0.25)          # RenderTarget.clear writes the depth (moderngl's clear applies the depth mask)
    np.testing.assert_array_equal(t.read_depth(), np.full(SIZE[::-1], 0.25, np.float32))
    assert live_gl_names(gl_context, bound) != before
    t.release()
    assert not is_live(gl_context, *drawn[:2]) and not is_live(gl_context, *resolved[:2])
    assert live_gl_names(gl_context, bound) == before
    assert gl_context.ctx.error == "GL_NO_ERROR"


@pytest.mark.parametrize("single", [True, False], ids=["gl43", "older-gl"])
def test_a_target_dropped_without_release_is_freed_by_the_context_gc(gl_context, monkeypatch, single):
    # as moderngl's own objects are (gc_mode="context_gc"): after the target is dropped, Context.gc() deletes
    # every name it made, the raw depth buffers included; a released target queues nothing
    import gc

    if not single:
        monkeypatch.setattr(gl_context.ctx, "version_code", 330)
    gl_context.ensure_current()
    gl_context.gc()
    bound = gl_name_bound(gl_context)
    before = live_gl_names(gl_context, bound)
    t = sl.RenderTarget(gl_context, SIZE, samples=4, dtype="f4", depth_dtype="f4")
    assert live_gl_names(gl_context, bound) != before
    del t
    gc.collect()
    assert gl_context.gc() > 0
    assert live_gl_names(gl_context, bound) == before
    t = sl.RenderTarget(gl_context, SIZE, samples=4, dtype="f4", depth_dtype="f4")
    t.release()
    del t
    gc.collect()
    assert gl_context.gc() == 0 and live_gl_names(gl_context, bound) == before
    assert gl_context.ctx.error == "GL_NO_ERROR"


def _scene() -> list:
    """Two overlapping lit quads and a sphere: the nearer surface must win at every pixel (the depth test)."""
    out = []
    for mesh, world, colour in ((sl.plane(2.0, 1), translation((0.2, 0.0, -0.3)), (0.2, 0.8, 0.3)),
                                (sl.plane(1.4, 1), translation((-0.2, 0.1, 0.2)), (0.9, 0.3, 0.2)),
                                (sl.uv_sphere(12, 24, 0.5), translation((0.1, 0.0, 0.0)),
                                 (0.3, 0.4, 0.9))):
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=colour)
        e.enable_default_lighting()
        e.world = world
        out.append((mesh, e))
    return out


@pytest.mark.parametrize("samples", [0, 4])
def test_the_single_allocation_draws_and_reads_back_what_the_older_path_does(make_renderer, gl_context, monkeypatch,
                                                                               samples):
    # image, depth read-back and the extra outputs' framebuffer (which shares the target's depth:
    # framebuffer_with_depth) identical on both paths, the depth really tested (the nearer quad wins)
    frames = {}
    for single in (True, False):
        if not single:
            monkeypatch.setattr(gl_context.ctx, "version_code", 330)
        r = make_renderer(SIZE, dtype="f4", reversed_z=True, samples=samples)
        monkeypatch.undo()
        assert r.target.single_allocation is single
        f = r.render(_scene(), camera=CAMERA, with_depth=True)
        out = r.render(_scene(), camera=CAMERA, outputs=("rgba", "depth", "normal", "object_id"))
        frames[single] = (f.rgba.copy(), f.depth.copy(),
                          {"rgba": out.rgba.copy(), "depth": out.depth.copy(), "normal": out.normal.copy(),
                           "object_id": out.object_id.copy()})
        r.release()
    (rgba, depth, out), (rgba0, depth0, out0) = frames[True], frames[False]
    np.testing.assert_array_equal(rgba, rgba0)
    np.testing.assert_array_equal(depth, depth0)
    assert out.keys() == out0.keys()
    for k in out:
        np.testing.assert_array_equal(out[k], out0[k])
    # all three surfaces seen, each only where it is nearest: the sphere pokes through the nearer quad,
    # which hides part of the farther one
    assert set(np.unique(out["object_id"])) == {-1, 0, 1, 2}
    assert ((depth > 0) & (depth < 1)).sum() > 200
    np.testing.assert_array_equal(out["rgba"], rgba)
    np.testing.assert_array_equal(out["depth"], depth)


@pytest.mark.parametrize("fails", ["glRenderbufferStorageMultisample", "glTexImage2D", "attach"])
def test_a_gl_error_while_making_the_depth_leaves_nothing_half_made(gl_context, monkeypatch, fails):
    # a real GL error (GL_INVALID_VALUE / GL_INVALID_OPERATION: an impossible size or sample count) in either
    # allocation, or an incomplete framebuffer after the attach: ShadelabError, and every GL name made so far is gone
    gl_context.ensure_current()
    bound = gl_name_bound(gl_context)
    before = live_gl_names(gl_context, bound)
    real_fn = rawgl.GLFunctions._fn

    def fn(self, name):
        f = real_fn(self, name)
        if name == "glRenderbufferStorageMultisample" == fails:
            return lambda target, samples, fmt, w, h: f(target, 1 << 20, fmt, w, h)
        if name == "glTexImage2D" == fails:
            return lambda t, lvl, fmt, w, h, *rest: f(t, lvl, fmt, -1, h, *rest)
        if name == "glCheckFramebufferStatus" and fails == "attach":
            return lambda target: (f(target), 0x8CD6)[1]     # GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT
        return f

    monkeypatch.setattr(rawgl.GLFunctions, "_fn", fn)
    match = ("incomplete" if fails == "attach"
             else rf"{fails}\(GL_DEPTH_COMPONENT32F\) failed with GL error 0x050[12]")
    with pytest.raises(sl.ShadelabError, match=match):
        sl.RenderTarget(gl_context, SIZE, samples=4, dtype="f4", depth_dtype="f4")
    monkeypatch.undo()
    assert live_gl_names(gl_context, bound) == before
    assert gl_context.ctx.error == "GL_NO_ERROR"


@pytest.mark.parametrize("samples", [0, 4])
def test_a_foreign_context_keeps_its_objects_while_a_reversed_z_target_comes_and_goes(samples):
    # the raw allocations and deletes go to shadelab's context: a foreign context current throughout keeps its
    # own texture and renderbuffer (low names, which shadelab's context uses too), and is current again after
    # Renderer(), render(), resize() and release(); the image is the one made without it
    with sl.Renderer(SIZE, dtype="f4", reversed_z=True, samples=samples) as r:
        want = r.render(_scene(), camera=CAMERA, with_depth=True)
        want_rgba, want_depth = want.rgba.copy(), want.depth.copy()
    f = Foreign()
    try:
        tex, rb = f.ctx.texture((4, 4), 4), f.ctx.depth_renderbuffer((4, 4))
        r = sl.Renderer(SIZE, dtype="f4", reversed_z=True, samples=samples)
        f.assert_current_and_intact()
        got = r.render(_scene(), camera=CAMERA, with_depth=True)
        f.assert_current_and_intact()
        np.testing.assert_array_equal(got.rgba, want_rgba)
        np.testing.assert_array_equal(got.depth, want_depth)
        r.resize((16, 16))
        f.assert_current_and_intact()
        r.release()
        f.assert_current_and_intact()
        live_tex = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(int(f.ctx.mglo._context.load_opengl_function(
            "glIsTexture")))
        live_rb = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(int(f.ctx.mglo._context.load_opengl_function(
            "glIsRenderbuffer")))
        assert live_tex(tex.glo) and live_rb(rb.glo)
        tex.release()
        rb.release()
    finally:
        f.release()


def test_bench_targets_times_both_paths_and_refuses_differing_pixels(capsys, monkeypatch):
    from bench_scripts import load_bench_script

    mod = load_bench_script("bench_targets.py", "bench_targets_under_test")
    assert mod.main(["--sizes", "300", "--samples", "0,4", "--reps", "2"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| 300^2")]
    assert [row.split(" | ")[1] for row in rows] == ["0", "4"]
    assert all(float(v) > 0 for row in rows for v in row.strip("| ").split(" | ")[2:])
    real = mod.first_frame

    def older_path_differs(ctx, n, samples, mode):
        make, frame, colour, depth = real(ctx, n, samples, mode)
        return make, frame, colour, depth + (mode == "twice")

    monkeypatch.setattr(mod, "first_frame", older_path_differs)
    with pytest.raises(AssertionError, match="different pixels"):
        mod.sweep([300], [0], 1)
