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
import re
import subprocess
import sys
from pathlib import Path

import moderngl
import numpy as np
import pytest

import shadelab as sl
from shadelab.cli import main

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


def test_a_foreign_context_at_the_address_of_a_released_shadelab_context_is_restored(foreign):
    # EGL frees a released context once it is no longer current, and a context made later (by
    # anyone) may get its handle: Mesa's handles are heap addresses. Such a context is live, so it
    # is foreign, not the released one EGL still keeps current (tests/test_gl_state.py's
    # foreign-context test failed in long runs this way). The reuse is made certain here by
    # recording the new context's handle as released, which is what the reuse leaves behind.
    from shadelab.gl import current

    with sl.Renderer(SIZE, backend="egl") as r:
        reference = draw(r)
        f = foreign()
        current.RELEASED_EGL.add(f.handle)
        try:
            assert_lit(draw(r), reference)
            f.assert_current_and_intact()
            assert f.handle not in current.RELEASED_EGL   # known as live from now on
        finally:
            current.RELEASED_EGL.discard(f.handle)


def test_a_released_context_still_current_is_not_taken_for_a_foreign_one():
    # the other side of the rule: EGL keeps a context released while current until something else
    # is bound; shadelab must not "restore" it (EGL no longer knows it as a context of the display)
    from shadelab.gl import current

    context = sl.create_context("egl")
    handle = egl_current()
    assert handle and handle in current.OWN_EGL
    context.release()
    assert egl_current() == handle and handle in current.RELEASED_EGL
    assert current.foreign_egl() is None
    assert _libegl.eglGetError() == 0x3000          # EGL_SUCCESS: the query's EGL_BAD_CONTEXT was cleared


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


def test_render_stream_leaves_the_foreign_context_current_at_every_frame(foreign):
    with sl.Renderer(SIZE, backend="egl") as r:
        reference = draw(r)
        f = foreign()
        cameras = [CAMERA] * 5
        stream = r.render_stream(cameras, sl.uv_sphere(), lit_effect())
        for frame in stream:  # user code runs between frames: its context must be the current one
            f.assert_current_and_intact()
            assert_lit(frame.rgba, reference)
        f.assert_current_and_intact()
        stream = r.render_stream(cameras, sl.uv_sphere(), lit_effect())
        assert_lit(next(stream).rgba, reference)
        stream.close()  # the ring's targets are released in shadelab's context
        f.assert_current_and_intact()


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


_RELEASED_THEN_NEW = """
import shadelab as sl
a = sl.Renderer((16, 16))
a.render(sl.uv_sphere(), sl.BasicEffect())
a.release()
b = sl.Renderer((16, 16))
b.ctx.renderbuffer((8, 8), 4)  # raw moderngl on the new renderer's own context
frame = b.render(sl.uv_sphere(), sl.BasicEffect(), camera=sl.Camera(eye=(0, 0, 3)))
print("centre", *frame.rgba[8, 8])
"""


def test_a_released_renderer_is_not_restored_as_a_foreign_context():
    """EGL keeps a released context current until something else is bound: it is not foreign."""
    # A fresh interpreter: no other context of the session is current before the first Renderer.
    out = subprocess.run([sys.executable, "-c", _RELEASED_THEN_NEW], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    centre = [int(v) for v in out.stdout.split("centre")[1].split()]
    assert centre[3] == 255 and max(centre[:3]) > 0, centre  # the lit sphere, not a cleared or garbage pixel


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


# ----------------------------------------------------------------- item 2: unsupported sample counts

EXAMPLES = ROOT / "examples"


def supported_counts(max_samples: int) -> str:
    # GL: 0 (none) and power-of-two counts up to GL_MAX_SAMPLES (moderngl refuses other counts)
    return ", ".join(str(n) for n in [0, 2, 4, 8, 16, 32, 64] if n <= max_samples)


def gl_object_names(context: sl.Context) -> dict[str, int]:
    """How many of the names 1..256 GL itself says are live textures, renderbuffers, framebuffers."""
    context.ensure_current()
    load = context.ctx.mglo._context.load_opengl_function
    out = {}
    for name in ("glIsTexture", "glIsRenderbuffer", "glIsFramebuffer", "glIsBuffer"):
        fn = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(int(load(name)))
        out[name] = sum(1 for i in range(1, 257) if fn(i))
    return out


@pytest.mark.parametrize("samples", [3, 6, 12])
def test_renderer_refuses_a_sample_count_that_is_not_a_power_of_two(gl_context, samples):
    before = gl_object_names(gl_context)
    want = (f"samples: expected 0 (no MSAA) or a power of two, got {samples}; "
            f"supported: {supported_counts(gl_context.info.max_samples)}")
    with pytest.raises(sl.InvalidArgumentError, match=re.escape(want)):
        sl.Renderer((16, 16), context=gl_context, samples=samples)
    assert gl_object_names(gl_context) == before  # no GL object was created
    with pytest.raises(sl.InvalidArgumentError, match=re.escape(want)):
        sl.Renderer((16, 16), backend="egl", samples=samples)  # its own context, released again


def test_cli_samples_3_exits_2_with_one_line(tmp_path, capsys):
    out = tmp_path / "x.png"
    assert main(["render", "colorcube", "-o", str(out), "--samples", "3", "--size", "16x16"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("shadelab: error: --samples: expected 0 (no MSAA) or a power of two, got 3; "
                          "supported: 0, 2, 4"), err
    assert main(["render", str(EXAMPLES / "torus.toml"), "-o", str(out), "--samples", "3"]) == 2
    assert "--samples: expected 0 (no MSAA) or a power of two, got 3" in capsys.readouterr().err
    assert not out.exists()


def test_a_scene_file_with_samples_3_is_refused_on_load(tmp_path, capsys):
    scene = tmp_path / "s3.toml"
    scene.write_text((EXAMPLES / "torus.toml").read_text().replace("samples = 0", "samples = 3"))
    assert "samples = 3" in scene.read_text()
    with pytest.raises(sl.InvalidArgumentError, match=r"^samples: expected 0 \(no MSAA\) or a power of two, got 3"):
        sl.Scene.load(scene)
    for args in (["render", str(scene), "-o", str(tmp_path / "x.png")], ["verify", str(scene)],
                 ["render-many", str(scene), "-o", str(tmp_path / "many"), "--no-progress"]):
        assert main(args) == 2, args
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "samples: expected 0 (no MSAA) or a power of two, got 3" in err, err


# ----------------------------------------------------------------- item 3: verify --out creates its folder

def test_verify_out_creates_the_folder(tmp_path, capsys):
    out = tmp_path / "check" / "deeper"
    assert main(["verify", str(EXAMPLES / "torus.toml"), "--size", "32x32", "--out", f"{out}/"]) == 0
    assert capsys.readouterr().out.strip().endswith("PASS")
    assert {p.name for p in out.iterdir()} == {"gpu.png", "reference.png", "diff.png"}


# ----------------------------------------------------------------- item 8: outputs checked before the work

def frame_of(rgba: np.ndarray) -> sl.Frame:
    h, w = rgba.shape[:2]
    return sl.Frame(rgba, "test", "egl", (w, h), "u1" if rgba.dtype == np.uint8 else "f4")


def test_frame_save_jpeg_and_other_formats_without_alpha_drop_it(tmp_path):
    from PIL import Image

    rgba = np.zeros((8, 12, 4), np.uint8)
    rgba[..., 0], rgba[..., 1], rgba[..., 2], rgba[..., 3] = 10, 200, 30, 128
    rgba[:4, :, 0] = 250
    frame = frame_of(rgba)
    jpg = Image.open(frame_of(rgba[4:]).save(tmp_path / "x.jpg"))  # one colour: JPEG keeps it within a few codes
    assert jpg.format == "JPEG" and jpg.mode == "RGB" and jpg.size == (12, 4)
    assert np.abs(np.asarray(jpg).astype(int) - rgba[4:, :, :3]).max() <= 4
    ppm = np.asarray(Image.open(frame.save(tmp_path / "x.ppm")))  # lossless, RGB only
    np.testing.assert_array_equal(ppm, rgba[..., :3])
    png = np.asarray(Image.open(frame.save(tmp_path / "x.png")))  # alpha kept
    np.testing.assert_array_equal(png, rgba)
    f = frame_of(rgba.astype(np.float32) / 255.0)  # a float frame, quantised
    np.testing.assert_array_equal(np.asarray(Image.open(f.save(tmp_path / "f.ppm"))), rgba[..., :3])


def test_a_rendered_frame_saves_as_jpeg(renderer, tmp_path):
    from PIL import Image

    frame = renderer.render(sl.uv_sphere(), lit_effect(), camera=CAMERA, clear_color=(0, 0, 0, 1))
    img = np.asarray(Image.open(frame.save(tmp_path / "sphere.jpeg")))
    assert img.shape == (64, 64, 3)
    assert np.abs(img.astype(int) - frame.rgba[..., :3].astype(int)).mean() < 4


@pytest.mark.parametrize("name", ["x.frob", "x", "x.mp4"])
def test_frame_save_refuses_an_unknown_format_before_writing(tmp_path, name):
    with pytest.raises(sl.InvalidArgumentError, match=r"^path: expected \.png, \.jpg, .* or \.npy; "):
        frame_of(np.zeros((4, 4, 4), np.uint8)).save(tmp_path / name)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def no_rendering(monkeypatch):
    """Fail the test if the CLI starts rendering (sl.render_many is where every turntable frame starts)."""
    calls = []

    def refuse(*a, **kw):
        calls.append(a)
        raise AssertionError("rendering started before the output was checked")

    monkeypatch.setattr(sl, "render_many", refuse)
    return calls


@pytest.mark.parametrize("output, fps, needle", [
    ("t.gif", "0", "--fps: expected > 0, got 0.0"),
    ("t.gif", "-5", "--fps: expected > 0"),
    ("t.xyz", "30", "-o: expected a file name ending in .gif or .mp4, got"),
    ("t.png", "30", "-o: expected a file name ending in .gif or .mp4, got"),
    ("t", "30", "-o: expected a file name ending in .gif or .mp4, got"),
])
def test_turntable_bad_output_or_fps_is_refused_before_any_frame(tmp_path, capsys, no_rendering, output, fps, needle):
    code = main(["turntable", str(EXAMPLES / "torus.toml"), "-o", str(tmp_path / output), "--fps", fps,
                 "--frames", "2", "--size", "16x16", "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and needle in err, err
    assert no_rendering == [] and list(tmp_path.iterdir()) == []


def test_turntable_mp4_without_ffmpeg_is_refused_before_any_frame(tmp_path, capsys, no_rendering, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import imageio_ffmpeg now raises ImportError
    code = main(["turntable", str(EXAMPLES / "torus.toml"), "-o", str(tmp_path / "t.mp4"),
                 "--frames", "2", "--size", "16x16", "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "-o: writing .mp4 needs ffmpeg" in err and "pip install 'shadelab[video]'" in err, err
    assert no_rendering == [] and list(tmp_path.iterdir()) == []


def test_render_refuses_an_unknown_extension_before_rendering(tmp_path, capsys, monkeypatch):
    import shadelab.demos

    monkeypatch.setattr(sl, "Renderer", lambda *a, **kw: (_ for _ in ()).throw(AssertionError("rendered")))
    for args in (["render", "colorcube", "-o", str(tmp_path / "x.frob")],
                 ["render", str(EXAMPLES / "torus.toml"), "-o", str(tmp_path / "x.frob")]):
        assert main(args) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "-o: expected .png, .jpg" in err and "'.frob'" in err, err
    assert list(tmp_path.iterdir()) == []
    assert shadelab.demos  # the demo module is the one the CLI renders through
