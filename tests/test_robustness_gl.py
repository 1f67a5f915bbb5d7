"""Robustness as a user meets it (issue 13, items 1, 2, 3, 8 and 10).

Foreign GL contexts in the same thread: a raw moderngl context made after a
Renderer, a ``with ctx:`` block on it, a Renderer made while it is current.
shadelab must render the lit colour regardless, and leave the foreign context
current (and intact) for the user's own code afterwards.  What is current is
read here straight from libEGL with ctypes, independently of shadelab.
"""

from __future__ import annotations

import ctypes
import gc

import moderngl
import numpy as np
import pytest

import shadelab as sl

pytestmark = pytest.mark.gl

SIZE = (32, 32)
CAMERA = sl.Camera(eye=(0.0, 0.0, 3.0))
FOREIGN_BYTES = b"foreign!" * 8

_libegl = ctypes.CDLL("libEGL.so.1")
_libegl.eglGetCurrentContext.restype = ctypes.c_void_p
_libegl.eglGetCurrentContext.argtypes = []


def egl_current() -> int | None:
    """The thread's current EGLContext handle (None when none is current), asked of libEGL directly."""
    return _libegl.eglGetCurrentContext()


def lit_effect() -> sl.BasicEffect:
    e = sl.BasicEffect(diffuse_color=(0.8, 0.3, 0.2))
    e.enable_default_lighting()
    return e


def draw(r: sl.Renderer, mesh: sl.Mesh | None = None) -> np.ndarray:
    return r.render(mesh if mesh is not None else sl.uv_sphere(), lit_effect(), camera=CAMERA).rgba


def assert_lit(image: np.ndarray, reference: np.ndarray) -> None:
    centre = image[SIZE[1] // 2, SIZE[0] // 2]
    assert centre[3] == 255 and centre[:3].max() > 60, f"centre pixel {centre} is not the lit sphere"
    np.testing.assert_array_equal(image, reference)


class Foreign:
    """A raw moderngl EGL context (as another library would make one) and a buffer of its own."""

    def __init__(self) -> None:
        self.ctx = moderngl.create_context(standalone=True, backend="egl")
        self.handle = egl_current()
        assert self.handle
        self.buffer = self.ctx.buffer(FOREIGN_BYTES)

    def assert_current_and_intact(self) -> None:
        assert egl_current() == self.handle, "the foreign context is no longer current"
        # GL calls now go to the foreign context: its buffer (GL name 1, a name shadelab's
        # context uses too) still holds its bytes
        assert self.buffer.read() == FOREIGN_BYTES

    def release(self) -> None:
        self.buffer.release()
        self.ctx.release()


@pytest.fixture
def foreign():
    made: list[Foreign] = []

    def make() -> Foreign:
        f = Foreign()
        made.append(f)
        return f

    yield make
    for f in made:
        f.release()


@pytest.fixture(params=["egl", pytest.param("osmesa", marks=pytest.mark.osmesa)])
def backend(request):
    return request.param


# ----------------------------------------------------------------- item 1: foreign contexts

def test_render_after_a_raw_moderngl_context_gives_the_lit_colour(foreign, backend):
    with sl.Renderer(SIZE, backend=backend) as r:
        reference = draw(r)
        foreign()
        assert_lit(draw(r), reference)
        assert_lit(draw(r, sl.uv_sphere()), reference)  # a fresh upload too


def test_render_after_a_with_block_on_a_foreign_context(foreign, backend):
    with sl.Renderer(SIZE, backend=backend) as r:
        reference = draw(r)
        f = foreign()
        with f.ctx:
            f.ctx.buffer(b"x" * 16).release()
        assert_lit(draw(r, sl.uv_sphere()), reference)  # a new mesh: buffers are created
        assert_lit(draw(r), reference)


def test_the_foreign_context_is_current_again_after_render(foreign, backend):
    with sl.Renderer(SIZE, backend=backend) as r:
        reference = draw(r)
        f = foreign()
        for _ in range(2):
            assert_lit(draw(r), reference)
            f.assert_current_and_intact()
    f.assert_current_and_intact()  # release() too


def test_a_renderer_made_while_a_foreign_context_is_current_leaves_it_current(foreign, backend):
    f = foreign()
    r = sl.Renderer(SIZE, backend=backend)
    try:
        f.assert_current_and_intact()
        image = draw(r)
        f.assert_current_and_intact()
        r.resize((16, 16))
        f.assert_current_and_intact()
        r.resize(SIZE)
        assert_lit(draw(r), image)
    finally:
        r.release()
    f.assert_current_and_intact()


def test_a_dropped_mesh_freed_while_a_foreign_context_is_current(foreign):
    # the mesh's buffers are deleted in shadelab's context, not by GL name in the foreign one
    with sl.Renderer(SIZE, backend="egl") as r:
        mesh = sl.uv_sphere()
        reference = draw(r, mesh)
        f = foreign()
        del mesh
        gc.collect()
        f.assert_current_and_intact()
        tex = sl.Texture(np.full((4, 4, 4), 200, np.uint8))
        e = lit_effect()
        e.texture_enabled = True
        e.texture = tex
        r.render(sl.uv_sphere(), e, camera=CAMERA)
        r.forget(tex)
        f.assert_current_and_intact()
        assert_lit(draw(r), reference)


def test_ensure_current_rebinds_after_a_foreign_context():
    context = sl.create_context("egl")
    try:
        own = egl_current()
        raw = moderngl.create_context(standalone=True, backend="egl")
        assert egl_current() != own
        context.ensure_current()
        assert egl_current() == own
        with raw:
            pass
        assert egl_current() is None
        context.ensure_current()
        assert egl_current() == own
        raw.release()
    finally:
        context.release()
