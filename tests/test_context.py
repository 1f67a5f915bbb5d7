"""Tests for :mod:`shadelab.gl.context` (EGL and OSMesa contexts).

Both backends must work where these run (CI installs libegl1, libgl1-mesa-dri
and libosmesa6), so nothing here is skipped in CI; elsewhere the tests marked
``osmesa`` skip, with the install command, when libOSMesa cannot load.  What depends on the machine --
a software renderer or a GPU -- is read from a plain context first and the
expectation follows from it, never from a hard-coded renderer name.
"""

from __future__ import annotations

import dataclasses
import gc
import re

import moderngl
import numpy as np
import pytest

from shadelab.errors import ContextUnavailable, InvalidArgumentError, ShadelabError
from shadelab.gl.context import Context, ContextInfo, create_context

pytestmark = pytest.mark.gl

SOFTWARE_MARKERS = ("llvmpipe", "softpipe", "swrast", "software rasterizer", "swiftshader")

VERTEX_SHADER = """
#version 330 core
in vec2 in_position;
in vec3 in_color;
out vec3 v_color;
void main() {
    v_color = in_color;
    gl_Position = vec4(in_position, 0.0, 1.0);
}
"""

FRAGMENT_SHADER = """
#version 330 core
in vec3 v_color;
out vec4 f_color;
void main() {
    f_color = vec4(v_color, 1.0);
}
"""

# x, y, r, g, b: a triangle that leaves background in every corner.
TRIANGLE = np.array(
    [
        [-0.8, -0.7, 1.0, 0.0, 0.0],
        [0.7, -0.6, 0.0, 1.0, 0.0],
        [-0.1, 0.8, 0.0, 0.0, 1.0],
    ],
    dtype="f4",
)
SIZE = 32
# "osmesa" tests skip (outside CI) where libOSMesa cannot load: tests/conftest.py
BACKENDS = ["egl", pytest.param("osmesa", marks=pytest.mark.osmesa)]


def render_triangle(context: Context) -> np.ndarray:
    """Draw TRIANGLE over a grey background; return (H, W, 4) uint8, top row first."""
    context.make_current()
    ctx = context.ctx
    assert ctx.error == "GL_NO_ERROR"
    prog = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
    vbo = ctx.buffer(TRIANGLE.tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "2f 3f", "in_position", "in_color")])
    fbo = ctx.simple_framebuffer((SIZE, SIZE), components=4)
    try:
        fbo.use()
        fbo.clear(0.25, 0.25, 0.25, 1.0)
        vao.render()
        data = fbo.read(components=4, alignment=1)
        assert ctx.error == "GL_NO_ERROR"
    finally:
        # moderngl 5.13 remembers the bound framebuffer even after it is
        # released and re-binds it when the next framebuffer is made
        # (GL_INVALID_OPERATION); bind framebuffer 0 before releasing.
        ctx.detect_framebuffer(0).use()
        for obj in (vao, fbo, vbo, prog):
            obj.release()
    assert ctx.error == "GL_NO_ERROR"
    return np.frombuffer(data, dtype=np.uint8).reshape(SIZE, SIZE, 4)[::-1]


def expected_software(renderer: str) -> bool:
    return any(marker in renderer.lower() for marker in SOFTWARE_MARKERS)


# --------------------------------------------------------------------- EGL


def test_egl_context_reports_sensible_info():
    with create_context("egl") as context:
        info = context.info
        assert isinstance(context.ctx, moderngl.Context)
        assert context.backend == info.backend == "egl"
        assert info.vendor and info.renderer and info.version
        assert re.match(r"\d+\.\d+", info.version), info.version
        assert info.glsl_version >= 330
        assert info.glsl_version == context.ctx.version_code
        assert info.is_software is expected_software(info.renderer)
        # OpenGL 3.3 minimums.
        assert info.max_texture_size >= 1024
        assert info.max_renderbuffer_size >= 1024
        assert isinstance(info.max_viewport_dims, tuple)
        assert len(info.max_viewport_dims) == 2
        assert all(isinstance(v, int) and v >= 1024 for v in info.max_viewport_dims)
        assert info.max_samples >= 4
        assert info.max_vertex_uniform_components >= 1024
        assert info.max_fragment_uniform_components >= 1024
        if "Mesa" in info.version:
            assert info.mesa_version is not None
            assert info.mesa_version in info.version
            assert re.fullmatch(r"\d+\.\d+(\.\d+)?(-\w+)?", info.mesa_version)
        else:
            assert info.mesa_version is None


def test_info_is_frozen_and_as_dict_has_every_field():
    with create_context("egl") as context:
        info = context.info
    assert isinstance(info, ContextInfo)
    with pytest.raises(dataclasses.FrozenInstanceError):
        info.renderer = "other"  # type: ignore[misc]
    d = info.as_dict()
    assert list(d) == [f.name for f in dataclasses.fields(ContextInfo)]
    assert d["renderer"] == info.renderer
    assert d["max_viewport_dims"] == info.max_viewport_dims
    assert ContextInfo(**d) == info


def test_egl_renders_a_triangle():
    with create_context("egl") as context:
        pixels = render_triangle(context)
    background = np.array([64, 64, 64, 255], dtype=np.uint8)
    for corner in (pixels[0, 0], pixels[0, -1], pixels[-1, 0], pixels[-1, -1]):
        np.testing.assert_array_equal(corner, background)
    inside = pixels[SIZE // 2, SIZE // 2 - 2]
    assert not np.array_equal(inside, background)
    assert inside[3] == 255


def test_device_index_zero_is_the_default_device():
    with create_context("egl", device_index=0) as first, create_context("egl") as default:
        assert first.info.renderer == default.info.renderer


def test_auto_picks_egl():
    with create_context() as context:
        assert context.backend == "egl"
        assert context.info.backend == "egl"


# ------------------------------------------------------------------ OSMesa


@pytest.mark.osmesa
def test_osmesa_context_reports_sensible_info():
    with create_context("osmesa") as context:
        info = context.info
        assert context.backend == info.backend == "osmesa"
        assert info.glsl_version >= 330
        assert info.is_software is expected_software(info.renderer)
        # Mesa's gallium OSMesa has no hardware driver.
        assert info.is_software
        assert info.mesa_version is not None


@pytest.mark.osmesa
def test_osmesa_renders_the_same_pixels_as_egl():
    # Both alive at once: make_current() must route each draw to its context.
    with create_context("egl") as egl, create_context("osmesa") as osmesa:
        egl_pixels = render_triangle(egl)
        osmesa_pixels = render_triangle(osmesa)
        egl_again = render_triangle(egl)
        software = egl.info.is_software
    np.testing.assert_array_equal(egl_again, egl_pixels)
    assert not np.array_equal(osmesa_pixels[SIZE // 2], osmesa_pixels[0])
    if software:  # same rasteriser (llvmpipe): bit-identical
        np.testing.assert_array_equal(osmesa_pixels, egl_pixels)
    else:  # a GPU may round edges and gradients differently
        diff = np.abs(osmesa_pixels.astype(int) - egl_pixels.astype(int)).max(axis=2)
        assert np.mean(diff > 2) < 0.05


@pytest.mark.osmesa
def test_make_current_switches_between_backends():
    with create_context("egl") as egl, create_context("osmesa") as osmesa:
        egl.make_current()
        egl_buffer = egl.ctx.buffer(b"E" * 16)
        osmesa.make_current()
        osmesa_buffer = osmesa.ctx.buffer(b"O" * 16)
        # Both got GL name 1 in their own context.
        egl.make_current()
        assert egl_buffer.read() == b"E" * 16
        osmesa.make_current()
        assert osmesa_buffer.read() == b"O" * 16
        egl_buffer.release()
        osmesa_buffer.release()


# --------------------------------------------------------- lifetime, gc_mode


@pytest.mark.parametrize("backend", BACKENDS)
def test_release_twice_is_fine(backend):
    context = create_context(backend)
    assert not context.released
    context.release()
    context.release()
    assert context.released


@pytest.mark.parametrize("backend", BACKENDS)
def test_use_after_release_raises(backend):
    context = create_context(backend)
    context.release()
    with pytest.raises(ShadelabError, match="context already released"):
        _ = context.ctx
    with pytest.raises(ShadelabError, match="context already released"):
        context.make_current()
    with pytest.raises(ShadelabError, match="context already released"):
        context.gc()
    # What the context reported stays readable.
    assert context.info.backend == backend


def test_context_manager_releases():
    with create_context() as context:
        assert isinstance(context, Context)
        assert context.ctx.buffer(reserve=4).size == 4
    assert context.released
    with pytest.raises(ShadelabError, match="context already released"):
        _ = context.ctx


def test_context_manager_releases_on_error():
    with pytest.raises(KeyError):
        with create_context() as context:
            raise KeyError("boom")
    assert context.released


@pytest.mark.osmesa
def test_repr_names_backend_and_renderer():
    context = create_context("osmesa")
    text = repr(context)
    assert "osmesa" in text and context.info.renderer in text
    context.release()
    assert "released" in repr(context)


def test_gc_mode_is_context_gc_and_gc_deletes_dropped_objects():
    with create_context() as context:
        ctx = context.ctx
        assert ctx.gc_mode == "context_gc"
        for _ in range(5):
            ctx.buffer(reserve=1024)  # dropped without release()
        gc.collect()
        assert len(ctx.objects) == 5
        assert context.gc() == 5
        assert len(ctx.objects) == 0
        assert context.gc() == 0
        assert ctx.error == "GL_NO_ERROR"


def test_gc_deletes_in_its_own_context_not_the_current_one():
    # With moderngl's gc_mode="auto" a dropped buffer is deleted in whatever
    # context is current, here destroying b's buffer that has the same GL name.
    with create_context("egl") as a, create_context("egl") as b:
        a.make_current()
        a.ctx.buffer(b"A" * 16)  # dropped at once
        b.make_current()
        kept = b.ctx.buffer(b"B" * 16)
        gc.collect()
        assert a.gc() == 1
        b.make_current()
        assert kept.read() == b"B" * 16
        kept.release()


@pytest.mark.osmesa
def test_moderngl_context_outlives_a_dropped_wrapper():
    # Releasing is tied to the moderngl context, not to the wrapper.
    ctx = create_context("osmesa").ctx
    gc.collect()
    buffer = ctx.buffer(b"xyzw")
    assert buffer.read() == b"xyzw"
    buffer.release()
    ctx.release()


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
def test_fifty_contexts_in_a_loop(backend):
    for i in range(50):
        context = create_context(backend)
        buffer = context.ctx.buffer(reserve=1 << 16)
        if i % 2:
            buffer.release()
        context.release()
    with create_context(backend) as context:
        assert render_triangle(context)[SIZE // 2, SIZE // 2 - 2, 3] == 255


# ------------------------------------------------------------- require_gpu


def test_require_gpu_refuses_software_and_accepts_hardware():
    with create_context() as plain:
        software = plain.info.is_software
    if software:
        with pytest.raises(ContextUnavailable, match="only a software renderer") as err:
            create_context(require_gpu=True)
        message = str(err.value)
        assert "require_gpu=True" in message
        assert "require_gpu=False" in message  # the way out
        assert "device_index" in message
    else:
        with create_context(require_gpu=True) as context:
            assert not context.info.is_software


@pytest.mark.osmesa
def test_require_gpu_with_osmesa_raises():
    with pytest.raises(ContextUnavailable, match="only a software renderer") as err:
        create_context("osmesa", require_gpu=True)
    assert "OSMesa" in str(err.value)


# ----------------------------------------------------------- bad arguments


@pytest.mark.parametrize("backend", ["vulkan", "EGL", "", None, 3])
def test_unknown_backend_is_rejected(backend):
    with pytest.raises(InvalidArgumentError) as err:
        create_context(backend)  # type: ignore[arg-type]
    message = str(err.value)
    assert "backend must be one of 'auto', 'egl', 'osmesa'" in message
    assert repr(backend) in message
    assert isinstance(err.value, ValueError)


@pytest.mark.parametrize("device_index", [-1, 1.0, "0", True, [0]])
def test_bad_device_index_is_rejected(device_index):
    with pytest.raises(InvalidArgumentError, match="device_index must be an int") as err:
        create_context("egl", device_index=device_index)  # type: ignore[arg-type]
    assert repr(device_index) in str(err.value) or str(device_index) in str(err.value)


def test_numpy_integer_device_index_is_accepted():
    with create_context("egl", device_index=np.int64(0)) as context:
        assert context.backend == "egl"


def test_device_index_with_osmesa_is_rejected():
    with pytest.raises(InvalidArgumentError, match="applies to the 'egl' backend only"):
        create_context("osmesa", device_index=0)


@pytest.mark.parametrize("gl_version", [320, 331, 500, 3.3, "330"])
def test_bad_gl_version_is_rejected(gl_version):
    with pytest.raises(InvalidArgumentError, match="gl_version must be"):
        create_context(gl_version=gl_version)  # type: ignore[arg-type]


def test_bad_require_gpu_is_rejected():
    with pytest.raises(InvalidArgumentError, match="require_gpu must be True or False, got 'yes'"):
        create_context(require_gpu="yes")  # type: ignore[arg-type]


# ------------------------------------------------- unavailable: names the fix


@pytest.mark.parametrize("backend", ["egl", "auto"])
def test_missing_device_index_raises_context_unavailable(backend):
    with pytest.raises(ContextUnavailable) as err:
        create_context(backend, device_index=999)
    message = str(err.value)
    assert "device index 999 does not exist" in message
    assert re.search(r"\d+ EGL device\(s\) found", message)
    assert "Fix:" in message
    if backend == "auto":
        assert "OSMesa was not tried" in message


def test_missing_egl_library_raises_with_fix(monkeypatch):
    monkeypatch.setenv("SHADELAB_EGL_LIBRARY", "/nonexistent/libEGL.so")
    with pytest.raises(ContextUnavailable) as err:
        create_context("egl")
    message = str(err.value)
    assert "EGL backend" in message
    assert "/nonexistent/libEGL.so" in message  # what was tried
    assert "No such file or directory" in message  # the underlying error
    assert "apt-get install libegl1" in message  # the fix
    assert "libgl1-mesa-dri" in message


def test_missing_osmesa_library_raises_with_fix(monkeypatch):
    monkeypatch.setenv("SHADELAB_OSMESA_LIBRARY", "/nonexistent/libOSMesa.so")
    with pytest.raises(ContextUnavailable) as err:
        create_context("osmesa")
    message = str(err.value)
    assert "OSMesa backend" in message
    assert "/nonexistent/libOSMesa.so" in message
    assert "No such file or directory" in message
    assert "apt-get install libosmesa6" in message


def test_a_library_that_is_not_osmesa_raises(monkeypatch):
    monkeypatch.setenv("SHADELAB_OSMESA_LIBRARY", "libc.so.6")
    with pytest.raises(ContextUnavailable, match="not a usable OSMesa library"):
        create_context("osmesa")


@pytest.mark.osmesa
def test_auto_falls_back_to_osmesa_when_egl_fails(monkeypatch):
    monkeypatch.setenv("SHADELAB_EGL_LIBRARY", "/nonexistent/libEGL.so")
    with create_context() as context:
        assert context.backend == "osmesa"
        assert render_triangle(context)[SIZE // 2, SIZE // 2 - 2, 3] == 255


def test_auto_lists_both_failures(monkeypatch):
    monkeypatch.setenv("SHADELAB_EGL_LIBRARY", "/nonexistent/libEGL.so")
    monkeypatch.setenv("SHADELAB_OSMESA_LIBRARY", "/nonexistent/libOSMesa.so")
    with pytest.raises(ContextUnavailable) as err:
        create_context("auto")
    message = str(err.value)
    assert "either backend" in message
    assert "/nonexistent/libEGL.so" in message and "apt-get install libegl1" in message
    assert "/nonexistent/libOSMesa.so" in message and "apt-get install libosmesa6" in message
    assert message.index("EGL backend") < message.index("OSMesa backend")


def test_auto_does_not_fall_back_to_osmesa_for_require_gpu(monkeypatch):
    monkeypatch.setenv("SHADELAB_EGL_LIBRARY", "/nonexistent/libEGL.so")
    with pytest.raises(ContextUnavailable, match="OSMesa was not tried because require_gpu=True"):
        create_context(require_gpu=True)
