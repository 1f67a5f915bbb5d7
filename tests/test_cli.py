"""The thin CLI: exit codes, one-line errors, demos rendered through the public API."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from shadelab.cli import main
from shadelab.demos import list_demos

ROOT = Path(__file__).resolve().parent.parent


def _run(*args, env=None):
    e = dict(os.environ, PYTHONPATH=str(ROOT))
    e.update(env or {})
    return subprocess.run([sys.executable, "-m", "shadelab", *args], capture_output=True, text=True, env=e, timeout=120)


def test_info_prints_backend_renderer_and_limits(capsys):
    assert main(["info", "--backend", "egl"]) == 0
    out = capsys.readouterr().out
    for key in ("backend", "renderer", "max_samples", "max_renderbuffer_size", "glsl_version"):
        assert key in out
    assert "egl" in out


def test_demos_lists_every_demo(capsys):
    assert main(["demos"]) == 0
    out = capsys.readouterr().out
    expected = {"colorcube", "shading", "components", "light_types", "attenuation", "vertex_normals",
                "default_lighting", "custom_lighting", "per_pixel"}
    assert expected <= set(list_demos())
    for name in expected:
        assert name in out


def test_render_a_demo_to_png(tmp_path, capsys):
    out = tmp_path / "cc.png"
    assert main(["render", "colorcube", "-o", str(out), "--size", "64x48", "--samples", "4"]) == 0
    img = np.asarray(Image.open(out))
    assert img.shape[0] == 48 + 8  # one row of panels plus the montage border
    assert img.dtype == np.uint8 and (img[..., :3] > 40).any()


@pytest.mark.parametrize("args, needle", [
    (["render", "nosuchdemo", "-o", "x.png"], "demo: expected one of"),
    (["render", "colorcube", "-o", "x.png", "--size", "big"], "expected WIDTHxHEIGHT"),
    (["render", "colorcube", "-o", "x.png", "--samples", "-2"], "--samples: expected >= 0"),
    (["render", "colorcube", "-o", "/nonexistent/dir/x.png"], "does not exist"),
    (["render", "colorcube", "-o", "x.png", "--backend", "vulkan"], "invalid choice"),
    (["frobnicate"], "invalid choice"),
])
def test_bad_arguments_exit_2_with_one_line(args, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        code = main(args)
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert needle in err
    assert len(err.splitlines()) == 1


def test_no_context_exits_2_with_the_fix():
    r = _run("info", "--backend", "egl", env={"SHADELAB_EGL_LIBRARY": "/nonexistent/libEGL.so.1"})
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("shadelab: error:")
    assert "libEGL" in lines[0]


def test_console_entry_point_runs_as_module():
    r = _run("demos")
    assert r.returncode == 0 and "colorcube" in r.stdout
