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
import os
import subprocess
import sys
from pathlib import Path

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


# ----------------------------------------------------------------- item 10: no libOSMesa here

ROOT = Path(__file__).resolve().parent.parent
OSMESA_TESTS = ["tests/test_context.py::test_osmesa_context_reports_sensible_info",
                "tests/test_renderer.py::test_egl_and_osmesa_render_the_colour_cube_identically"]


def run_pytest_without_osmesa(ci: bool) -> subprocess.CompletedProcess:
    """Run two OSMesa tests in a fresh pytest with libOSMesa pointed at a file that does not exist."""
    env = {k: v for k, v in os.environ.items() if k not in ("CI", "PYTEST_ADDOPTS")}
    env["SHADELAB_OSMESA_LIBRARY"] = "/nonexistent/libOSMesa.so.8"
    if ci:
        env["CI"] = "true"
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", *OSMESA_TESTS],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


def test_without_libosmesa_the_osmesa_tests_skip_with_the_install_command():
    run = run_pytest_without_osmesa(ci=False)
    out = run.stdout + run.stderr
    summary = out.strip().splitlines()[-1]
    assert run.returncode == 0, out
    assert "2 skipped" in summary and "failed" not in summary and "error" not in summary, out
    assert "apt-get install libosmesa6" in out and "/nonexistent/libOSMesa.so.8" in out, out


def test_without_libosmesa_in_ci_the_osmesa_tests_fail():
    run = run_pytest_without_osmesa(ci=True)
    out = run.stdout + run.stderr
    summary = out.strip().splitlines()[-1]
    assert run.returncode == 1, out
    # the CI rule turns the skip in setup into a failure (pytest reports it as an error of the setup)
    assert ("2 failed" in summary or "2 errors" in summary) and "skipped" not in summary, out
    assert out.count("skipped in CI, which must run everything") == 2, out
