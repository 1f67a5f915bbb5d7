"""shadelab.set_raster_threads / ContextInfo.raster_threads: llvmpipe's rasteriser threads, chosen before the
first context, reported after, and never changing an image (docs/BENCHMARKS.md, "Streaming many frames").

llvmpipe starts its threads once per process, so every case that needs a fresh llvmpipe runs in a child process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import shadelab as sl
from shadelab.errors import InvalidArgumentError
from shadelab.gl import llvmpipe

ROOT = Path(__file__).resolve().parents[1]

# one frame (colour and depth, 4x MSAA and not) of a lit, textured-free sphere that covers many 64x64 tiles,
# plus render_stream's frames of a short orbit, as SHA-256 digests; and the thread counts seen
_CHILD = textwrap.dedent("""
    import hashlib, json, os, sys
    import numpy as np
    import shadelab as sl
    setting = sys.argv[1]
    if setting != "default":
        sl.set_raster_threads(int(setting))
    backend = sys.argv[2]
    e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.8, 0.4, 0.2),
                       specular_color=(1, 1, 1), specular_power=32.0)
    e.enable_default_lighting()
    mesh = sl.uv_sphere(48, 96)
    cams = [sl.Camera(eye=(3 * np.sin(a), 0.7, 3 * np.cos(a)), near=0.5, far=20.0)
            for a in np.linspace(0, 2 * np.pi, 5, endpoint=False)]
    h = hashlib.sha256()
    out = {"env_after": os.environ.get("LP_NUM_THREADS")}
    for samples in (0, 4):
        with sl.Renderer((320, 256), samples=samples, backend=backend) as r:
            frames = [r.render(mesh, e, camera=c, with_depth=True) for c in cams]
            for f in frames:
                h.update(f.rgba.tobytes()); h.update(f.depth.tobytes())
            streamed = list(r.render_stream(cams, mesh, e, with_depth=True))
            out["stream_equal_%d" % samples] = all(
                np.array_equal(a.rgba, b.rgba) and np.array_equal(a.depth, b.depth)
                for a, b in zip(streamed, frames))
            out["info"] = r.info.raster_threads
    out["running"] = sl.raster_threads()
    out["sha"] = h.hexdigest()
    out["env_after"] = os.environ.get("LP_NUM_THREADS")
    print(json.dumps(out))
""")


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k != "LP_NUM_THREADS"}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra)
    return env


def _child(setting, backend="egl", **env):
    p = subprocess.run([sys.executable, "-c", _CHILD, setting, backend], env=_env(**env), capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def _run(code, **env):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=_env(**env), capture_output=True,
                          text=True, timeout=120)


def test_images_are_identical_at_every_raster_thread_count():
    # the same frames (colour and depth, with and without MSAA, render() and render_stream) whether llvmpipe
    # rasterises on the flushing thread (0), on 1, 3 or 5 threads or on its default (one per CPU); and the count
    # asked for is the count that runs, reported in ContextInfo.raster_threads; the environment is left clean
    runs = {s: _child(s) for s in ("default", "0", "1", "3", "5")}
    for s, res in runs.items():
        assert res["stream_equal_0"] and res["stream_equal_4"], s
        assert res["env_after"] is None, s
        if s != "default":
            assert res["running"] == int(s) and res["info"] == int(s), (s, res)
    assert runs["default"]["info"] == (os.cpu_count() if (os.cpu_count() or 1) > 1 else 0)
    assert len({res["sha"] for res in runs.values()}) == 1, {s: res["sha"][:12] for s, res in runs.items()}


def test_osmesa_fallback_takes_the_count_too():
    res = _child("3", backend="osmesa")
    assert res["running"] == 3 and res["info"] == 3 and res["env_after"] is None
    assert res["sha"] == _child("default", backend="osmesa")["sha"]


@pytest.mark.parametrize("bad", [-1, 33, 2.0, "4", True, None, 10**20])
def test_bad_counts_are_refused_naming_the_argument_before_anything_changes(bad):
    before = (llvmpipe.requested(), os.environ.get("LP_NUM_THREADS"))
    with pytest.raises(InvalidArgumentError, match=r"^threads: expected an integer from 0 to 32"):
        sl.set_raster_threads(bad)
    assert (llvmpipe.requested(), os.environ.get("LP_NUM_THREADS")) == before


def test_too_late_once_shadelab_made_a_context():
    # llvmpipe keeps the threads it started with its first context: a later request is refused, not ignored
    p = _run("""
        import os, shadelab as sl
        with sl.Renderer((16, 16)) as r:
            n = r.info.raster_threads
        try:
            sl.set_raster_threads(n + 1)
        except sl.ShadelabError as exc:
            print("refused:", exc)
        os.environ["LP_NUM_THREADS"] = str(n + 1)      # a new screen would read it: the old one is kept
        with sl.Renderer((16, 16)) as r2:
            print("kept", r2.info.raster_threads == n)
        del os.environ["LP_NUM_THREADS"]
        print("threads", sl.raster_threads(), n, os.environ.get("LP_NUM_THREADS"))
    """)
    assert p.returncode == 0, p.stderr
    assert "refused: set_raster_threads(" in p.stdout and "already created an OpenGL context" in p.stdout
    assert "kept True" in p.stdout
    last = p.stdout.strip().splitlines()[-1].split()
    assert last[0] == "threads" and last[1] == last[2] and last[3] == "None", last


def test_the_same_count_again_is_fine_and_a_new_one_is_refused():
    p = _run("""
        import shadelab as sl
        sl.set_raster_threads(3)
        r = sl.Renderer((16, 16))
        sl.set_raster_threads(3)
        try:
            sl.set_raster_threads(2)
        except sl.ShadelabError as exc:
            print("refused", exc)
        print("threads", r.info.raster_threads, sl.raster_threads())
    """)
    assert p.returncode == 0, p.stderr
    assert "refused set_raster_threads(2)" in p.stdout and p.stdout.strip().endswith("threads 3 3")


def test_the_users_environment_wins():
    p = _run("""
        import shadelab as sl
        try:
            sl.set_raster_threads(5)
        except sl.ShadelabError as exc:
            print("refused", exc)
        sl.set_raster_threads(3)              # what the environment says: fine
        print("threads", sl.Renderer((16, 16)).info.raster_threads)
    """, LP_NUM_THREADS="3")
    assert p.returncode == 0, p.stderr
    assert "refused set_raster_threads(5): the environment already sets LP_NUM_THREADS='3'" in p.stdout
    assert p.stdout.strip().endswith("threads 3")


def test_refused_when_another_gl_library_started_llvmpipe_first():
    # a raw moderngl context (any other GL library) made before: llvmpipe's threads already run
    p = _run("""
        import os, moderngl, shadelab as sl
        os.environ["LP_NUM_THREADS"] = "2"
        ctx = moderngl.create_context(standalone=True, backend="egl")
        del os.environ["LP_NUM_THREADS"]
        try:
            sl.set_raster_threads(3)
        except sl.ShadelabError as exc:
            print("refused", exc)
        print("requested", sl.gl.llvmpipe.requested())
    """)
    assert p.returncode == 0, p.stderr
    assert "refused set_raster_threads(3): 2 llvmpipe rasteriser threads already run" in p.stdout
    assert p.stdout.strip().endswith("requested None")


def test_child_processes_do_not_inherit_the_setting():
    # LP_NUM_THREADS is in the environment only while the native context is made (render_many's workers, a
    # subprocess the user starts, see the user's environment, not shadelab's choice)
    p = _run("""
        import os, subprocess, sys, shadelab as sl
        sl.set_raster_threads(3)
        r = sl.Renderer((16, 16))
        print("child", subprocess.run([sys.executable, "-c", "import os; print(os.environ.get('LP_NUM_THREADS'))"],
                                      capture_output=True, text=True).stdout.strip(), r.info.raster_threads)
    """)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "child None 3"


def test_raster_threads_is_none_for_a_gpu_renderer():
    # ContextInfo reads the count for llvmpipe only: a hardware renderer's info says None
    from shadelab.gl import context as context_mod

    class FakeGL:
        version_code = 460
        info = {"GL_RENDERER": "NVIDIA H100 PCIe/PCIe/SSE2", "GL_VERSION": "4.6.0 NVIDIA 550.54", "GL_VENDOR": "NVIDIA",
                "GL_MAX_TEXTURE_SIZE": 32768, "GL_MAX_RENDERBUFFER_SIZE": 32768, "GL_MAX_VIEWPORT_DIMS": (32768, 32768),
                "GL_MAX_SAMPLES": 32, "GL_MAX_VERTEX_UNIFORM_COMPONENTS": 4096,
                "GL_MAX_FRAGMENT_UNIFORM_COMPONENTS": 4096}

    seen = list(context_mod.RENDERERS_SEEN)
    try:
        info = sl.ContextInfo.from_moderngl(FakeGL(), "egl")
    finally:
        context_mod.RENDERERS_SEEN[:] = seen
    assert info.raster_threads is None and not info.is_software
    with sl.Renderer((8, 8)) as r:
        assert r.info.raster_threads == sl.raster_threads() and r.info.raster_threads is not None


def test_cli_flag(tmp_path):
    env = _env()
    p = subprocess.run([sys.executable, "-m", "shadelab", "info", "--json", "--raster-threads", "3"], env=env,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["raster_threads"] == 3
    for bad in ("-1", "33", "many"):
        p = subprocess.run([sys.executable, "-m", "shadelab", "render", "colorcube", "-o", str(tmp_path / "x.png"),
                            "--raster-threads", bad], env=env, capture_output=True, text=True, timeout=120)
        assert p.returncode == 2 and "--raster-threads" in p.stderr and "from 0 to 32" in p.stderr, p.stderr
        assert not (tmp_path / "x.png").exists()


def _bench_stream():
    import importlib.util

    path = ROOT / "bench" / "bench_stream.py"
    spec = importlib.util.spec_from_file_location("bench_stream", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_stream_threads_sweep_runs_and_checks_frames(capsys, monkeypatch):
    # a smoke run of bench_stream.py --threads (no timing asserted): one child process per setting, each checking
    # its streamed frames against render() and running the count asked for; the frames agree across settings
    monkeypatch.delenv("LP_NUM_THREADS", raising=False)
    res = _bench_stream().main(["--threads", "3", "--reps", "1", "--child-reps", "1", "--frames", "3",
                                "--size", "24x16"])
    assert res["settings"] == ["default", "3"] and res["frames identical across settings"] is True
    assert res["table"]["3"]["raster threads"] == 3
    assert res["table"]["default"]["raster threads"] == (os.cpu_count() if (os.cpu_count() or 1) > 1 else 0)
    for s in res["settings"]:
        row = res["table"][s]
        assert all(row[k]["fps"] > 0 for k in ("render() loop", "render_stream (deferred)", "shadelab draw only"))
        assert row["render() loop"]["same process"] == 1.0
        assert all(c["frames identical to render()"] for c in res["runs"][s])
    assert res["table"]["default"]["render() loop"]["vs default render() paired"] == 1.0
    assert "| 3 | render_stream (deferred) |" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--threads: expected an integer from 0 to 32"):
        _bench_stream().main(["--threads", "default,40", "--frames", "3", "--size", "24x16"])
