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


# ----------------------------------------------------------------------------- review regressions

TORUS = ROOT / "examples" / "torus.toml"


def test_render_a_demo_to_npy_as_the_help_says(tmp_path, capsys):
    out = tmp_path / "cc.npy"
    assert main(["render", "colorcube", "-o", str(out), "--size", "16x16"]) == 0
    arr = np.load(out)
    assert arr.dtype == np.uint8 and arr.ndim == 3 and arr.shape[2] == 4


@pytest.mark.parametrize("args", [
    ["render", str(TORUS), "-o", "x.frob", "--size", "16x16"],
    ["render", str(TORUS), "-o", "x", "--size", "16x16"],
    ["render", "colorcube", "-o", "x.frob", "--size", "16x16"],
    ["turntable", str(TORUS), "-o", "s.gif", "--frames", "2", "--fps", "nan", "--size", "16x16", "--no-progress"],
    ["turntable", str(TORUS), "-o", "s.gif", "--frames", "2", "--fps", "inf", "--size", "16x16", "--no-progress"],
])
def test_unwritable_output_or_bad_fps_exit_2_with_one_line(args, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("shadelab: error:"), err


def test_render_a_scene_file_that_is_not_utf8_exits_2(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_bytes(b"\xff\xfe\x00")
    assert main(["render", str(p), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "UTF-8" in err


def test_turntable_closes_its_batch_when_a_frame_fails(tmp_path, capsys, monkeypatch):
    import shadelab as sl

    scene = tmp_path / "missing.toml"
    scene.write_text('size = [16, 16]\n[[meshes]]\nfile = "nowhere.obj"\n')
    closed = []
    real = sl.render_many

    def spy(*a, **kw):
        res = real(*a, **kw)
        orig = res.close
        res.close = lambda: (closed.append(True), orig())[1]
        return res

    monkeypatch.setattr(sl, "render_many", spy)
    code = main(["turntable", str(scene), "-o", str(tmp_path / "s.gif"), "--frames", "3", "--workers", "1",
                 "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1 and "frame 0 failed" in err and "no such file" in err
    assert not (tmp_path / "s.gif").exists()
    assert closed, "the pool of a failed turntable was left running"


def test_a_failed_frame_whose_error_has_no_message_still_exits_1(tmp_path, capsys, monkeypatch):
    import shadelab as sl
    from shadelab.scene.batch import Result

    class Fake:
        def __iter__(self):
            yield Result(0, error=MemoryError())

        def close(self):
            pass

    monkeypatch.setattr(sl, "render_many", lambda *a, **kw: Fake())
    code = main(["turntable", str(TORUS), "-o", str(tmp_path / "s.gif"), "--frames", "2", "--no-progress"])
    assert code == 1 and "frame 0 failed: MemoryError" in capsys.readouterr().err


EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_verify_holds_a_scene_file_to_the_reference(tmp_path, capsys):
    assert main(["verify", str(EXAMPLES / "glass.toml"), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.strip().endswith("PASS") and "0 fail the 3x3 neighbourhood compare" in out
    assert {p.name for p in tmp_path.iterdir()} == {"gpu.png", "reference.png", "diff.png"}
    assert main(["verify", str(EXAMPLES / "lights.toml"), "--size", "48x36", "--threshold", "1/255"]) == 0


def test_verify_fails_when_the_images_differ(capsys, monkeypatch):
    import shadelab.reference as R

    real = R.render_reference

    def brighter(*a, **kw):
        ref = real(*a, **kw)
        ref.rgba = ref.rgba.copy()
        ref.rgba[10:14, 20:24, :3] += 0.05            # a 4x4 patch 13 codes brighter
        return ref

    monkeypatch.setattr(R, "render_reference", brighter)
    assert main(["verify", str(EXAMPLES / "torus.toml"), "--size", "64x64"]) == 1
    out = capsys.readouterr().out
    assert out.strip().endswith("FAIL")


@pytest.mark.parametrize("args, needle", [
    (["verify", "scene.yaml"], "scene: expected a .toml or .json file"),
    (["verify", str(EXAMPLES / "torus.toml"), "--threshold", "lots"], "--threshold: expected a number"),
    (["verify", str(EXAMPLES / "torus.toml"), "--threshold", "1/0"], "--threshold: expected a number"),
    (["verify", str(EXAMPLES / "torus.toml"), "--out", str(EXAMPLES / "torus.toml")],
     "--out: expected a folder, got the file"),
    (["verify", str(EXAMPLES / "torus.toml"), "--out", str(EXAMPLES / "torus.toml" / "sub")],
     "--out: cannot create the folder"),
])
def test_verify_bad_arguments_exit_2_with_one_line(args, needle, capsys):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(args))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1, err


def test_verify_a_reversed_z_msaa_scene(tmp_path, capsys):
    text = (EXAMPLES / "torus.toml").read_text().replace(
        "fov_y = 45.0", "fov_y = 45.0\nnear = 0.001\nfar = 1000.0\nreversed_z = true")
    text = text.replace("samples = 0", "samples = 4")
    assert "reversed_z = true" in text and "samples = 4" in text
    p = tmp_path / "rz.toml"
    p.write_text(text)
    assert main(["verify", str(p), "--size", "64x64"]) == 0, capsys.readouterr().out
    assert "samples 4" in capsys.readouterr().out


def test_verify_leaves_out_texel_knife_edges_and_says_how_many(tmp_path, capsys):
    # a nearest-filtered checker whose texel boundary falls exactly on pixel centres (97 px wide)
    text = (EXAMPLES / "glass.toml").read_text().replace(
        'texture = { file = "checker.png", mipmaps = true }',
        f'texture = {{ file = "{(EXAMPLES / "checker.png").as_posix()}", mipmaps = true, filter = "nearest" }}')
    assert 'filter = "nearest"' in text
    p = tmp_path / "nearest.toml"
    p.write_text(text)
    assert main(["verify", str(p), "--size", "97x61"]) == 0
    out = capsys.readouterr().out
    assert "texel knife-edge pixels" in out and out.strip().endswith("PASS")


def test_texel_knife_edges_marks_pixels_on_a_texel_boundary():
    import numpy as np

    import shadelab as sl
    from shadelab.reference import render_reference, texel_knife_edges

    # a quad whose 4 texels span 8 pixels: boundaries at u = 1/4, 1/2, 3/4 fall between pixel centres,
    # except when the quad is 7 pixels wide and the middle one lands on a centre
    quad = sl.Mesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]],
                   texcoords=[[0, 0], [1, 0], [1, 1], [0, 1]])
    tex = sl.Texture(np.random.default_rng(0).integers(0, 255, (2, 2, 4), dtype=np.uint8), filter="nearest")
    e = sl.BasicEffect(texture_enabled=True, texture=tex, view=sl.look_at((0, 0, 5), (0, 0, 0)),
                       projection=sl.orthographic(-1, 1, -1, 1, 0.1, 10))
    for w, want_cols in ((8, set()), (7, {3})):
        ref = render_reference(quad, e, (w, 6))
        cols = set(np.nonzero(texel_knife_edges(ref, [(quad, e)]).any(axis=0))[0].tolist())
        assert cols == want_cols, (w, cols)


@pytest.mark.parametrize("sweep, needle", [
    ("camera.eyes[0]=-1:1:3", "camera.eyes: unknown key; did you mean 'eye'?"),
    ("effect.specular_power=-1:15:3", "meshes[0].effect.specular_power: expected >= 0, got -1"),
    ("camera.fov_y=10:200:3", "camera.fov_y: expected degrees in (0, 180), got 200.0"),
    ("transform.scale=0:1:3", "meshes[0].transform.scale: expected non-zero factors"),
])
def test_a_bad_sweep_is_reported_once_before_any_job_exit_2(sweep, needle, tmp_path, capsys, monkeypatch):
    import shadelab as sl

    def no_jobs(*a, **kw):
        raise AssertionError("render_many was called for a sweep that cannot work")

    monkeypatch.setattr(sl, "render_many", no_jobs)
    out = tmp_path / "sweep"
    code = main(["render-many", str(ROOT / "examples" / "torus.toml"), "--sweep", sweep, "--size", "16x16",
                 "--workers", "1", "--no-progress", "-o", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("shadelab: error: --sweep "), err
    assert needle in err
    assert not out.exists()


def test_a_command_builds_only_its_own_parser(tmp_path, monkeypatch):
    """A cold `shadelab render` pays for the render subcommand's arguments alone (issue 14's cold start)."""
    import shadelab.cliparse as cliparse

    built = []

    def recording(name, add):
        def add_and_record(sub):
            built.append(name)
            add(sub)
        return add_and_record

    monkeypatch.setattr(cliparse, "COMMANDS", {name: recording(name, add) for name, add in cliparse.COMMANDS.items()})
    assert main(["render", "nosuchdemo", "-o", str(tmp_path / "x.png")]) == 2   # parsed, then refused
    assert built == ["render"]
    built.clear()
    with pytest.raises(SystemExit) as exc:     # the top-level help still lists every command
        main(["--help"])
    assert exc.value.code == 0 and built == list(cliparse.COMMANDS)


ONE_COMMAND_ARGV = [
    ["info", "--json"], ["demos"], ["render", "colorcube", "-o", "x.png", "--size", "64x48", "--samples", "4"],
    ["render-many", "a.toml", "b.toml", "-o", "out", "--sweep", "camera.eye[0]=-1:1:3", "--workers", "2"],
    ["turntable", "a.toml", "-o", "a.gif", "--frames", "12", "--fps", "10"],
    ["verify", "a.toml", "--threshold", "0.01"], ["compare", "a.png", "b.png", "--x"], ["bench", "sweep", "--quick"],
]


@pytest.mark.parametrize("argv", ONE_COMMAND_ARGV, ids=lambda a: a[0])
def test_one_commands_parser_parses_and_helps_as_the_whole_tree(argv):
    from shadelab.cliparse import COMMANDS, build_parser

    assert list(COMMANDS) == ["info", "demos", "render", "render-many", "turntable", "verify", "compare", "bench"]
    whole, one = build_parser(), build_parser(argv[0])
    assert vars(one.parse_args(argv)) == vars(whole.parse_args(argv))
    [whole_sub], [one_sub] = whole._subparsers._group_actions, one._subparsers._group_actions
    assert list(one_sub.choices) == [argv[0]]
    assert one_sub.choices[argv[0]].format_help() == whole_sub.choices[argv[0]].format_help()


@pytest.mark.parametrize("argv", [["render", "colorcube"], ["render", "-o", "x.png", "--samples", "many"],
                                  ["verify"], ["turntable", "a.toml", "-o", "a.gif", "--fps", "x"]])
def test_one_commands_parser_fails_as_the_whole_tree(argv, capsys):
    from shadelab.cliparse import build_parser

    errors = []
    for parser in (build_parser(), build_parser(argv[0])):
        with pytest.raises(SystemExit) as exc:
            parser.parse_args(argv)
        errors.append((exc.value.code, capsys.readouterr().err))
    assert errors[0] == errors[1] and errors[0][0] == 2 and errors[0][1].startswith("shadelab: error: ")


#: What a cold `shadelab render <demo>` must not import (issue 14, cold start under 0.4 s): the float64
#: reference, scene files (TOML, JSON, the worker pool), the HLSL ports, the test and bench helpers, pyrr
#: (the projections are written out in shadelab.camera), importlib.resources (the shaders are plain files
#: here), Pillow's plugins beyond PNG's (its preinit imports BMP, GIF, JPEG and PPM too), pkgutil (the demos
#: are listed from their files), the other demos, difflib (did-you-mean only), shadelab.color (its class and
#: 141 named colours: a clear colour of plain floats is converted without it), shadelab.light_views (the
#: float64 view-space light records: the colour cube is unlit; a lit draw loads them with its first light).
NOT_IMPORTED_BY_A_DEMO_RENDER = (
    "shadelab.reference", "shadelab.scene", "shadelab.hlsl_effects", "shadelab.testing", "shadelab.bench",
    "pyrr", "multipledispatch", "importlib.resources", "tomllib", "tomli_w", "multiprocessing",
    "concurrent.futures", "PIL.TiffImagePlugin", "PIL.WebPImagePlugin", "shadelab_demo_shading", "difflib",
    "pkgutil", "PIL.BmpImagePlugin", "PIL.GifImagePlugin", "PIL.JpegImagePlugin", "PIL.PpmImagePlugin",
    "shadelab.color", "shadelab.color_names", "shadelab.color_parse", "shadelab.light_views",
)


def test_a_cold_demo_render_imports_only_what_it_uses(tmp_path):
    code = ("import sys; from shadelab.cli import main; "
            f"assert main(['render', 'colorcube', '-o', {str(tmp_path / 'c.png')!r}]) == 0; "
            f"print(sorted(m for m in {NOT_IMPORTED_BY_A_DEMO_RENDER!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"
    assert Image.open(tmp_path / "c.png").format == "PNG"
