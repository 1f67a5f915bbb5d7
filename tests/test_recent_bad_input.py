"""Bad input to recently landed helpers: each refused with an error naming the argument, before any work.

Primitive vertex counts that cannot be built, ``save_output`` given a name or an array that is not a
buffer's, and ``bench/bench_core.py``'s counts and ``--compare-with``.  Before these checks they raised
NumPy's ``MemoryError`` (or ran into the out-of-memory killer), Pillow's ``TypeError`` ("Cannot handle
this data type"), or printed a table of NaN medians / silently ignored the option.
"""

from __future__ import annotations

import numpy as np
import pytest
from bench_scripts import load_bench_script

import shadelab as sl
from shadelab.outputs import save_output
from shadelab.primitives import MAX_PRIMITIVE_VERTICES


# Counts whose arrays could never be allocated (10^12 vertices): without the check NumPy refuses them at
# once; counts that just fit memory would instead be built, or end in the out-of-memory killer.
@pytest.mark.parametrize(("make", "match"), [
    (lambda: sl.plane(segments=10**6), r"^segments: plane\(segments=1000000\) has 1000002000001 vertices"),
    (lambda: sl.uv_sphere(stacks=10**6, slices=10**6),
     r"^stacks, slices: uv_sphere\(stacks=1000000, slices=1000000\) has 1000001999999 vertices"),
    (lambda: sl.torus(major_segments=10**6, minor_segments=10**6),
     r"^major_segments, minor_segments: torus\(major_segments=1000000, minor_segments=1000000\) has 1000002000001"),
])
def test_a_primitive_too_big_to_build_names_its_counts(make, match):
    with pytest.raises(sl.LimitExceededError, match=match):
        make()


def test_the_largest_primitive_counts_still_build():
    """The limit is the vertex count itself: a plane of exactly MAX_PRIMITIVE_VERTICES is refused one row up."""
    assert MAX_PRIMITIVE_VERTICES == 2**24
    assert sl.plane(segments=255).n_vertices == 256 ** 2
    with pytest.raises(sl.LimitExceededError, match=r"has 16785409 vertices; at most MAX_PRIMITIVE_VERTICES=16777216"):
        sl.plane(segments=4096)          # 4097^2, one row and column past 4096^2


def test_a_scene_file_primitive_too_big_names_the_key_path():
    scene = {"meshes": [{"primitive": "uv_sphere", "params": {"stacks": 10**6, "slices": 10**6}}]}
    with pytest.raises(sl.LimitExceededError, match=r"^meshes\[0\]\.params: stacks, slices: uv_sphere\(stacks=1000"):
        sl.Scene.from_dict(scene).draws()


@pytest.mark.parametrize(("name", "array", "match"), [
    ("rgba", np.zeros((2, 2, 4), np.uint8),
     r"^name: expected one of depth, normal, object_id, triangle_id .*got 'rgba'"),
    ("colour", np.zeros((2, 2)), r"^name: expected one of .*got 'colour'"),
    (3, np.zeros((2, 2)), r"^name: expected one of .*got 3"),
    ("object_id", np.zeros((2, 2, 3), np.int32),
     r"^object_id: expected an \(H, W\) integer array, got a int32 array of shape \(2, 2, 3\)"),
    ("object_id", np.full((2, 2), 1.5), r"^object_id: expected an \(H, W\) integer array, got a float64 array"),
    ("normal", np.zeros((2, 2), np.float32),
     r"^normal: expected an \(H, W, 3\) float array, got a float32 array of shape \(2, 2\)"),
    ("depth", np.zeros((2, 2, 1), np.float32), r"^depth: expected an \(H, W\) float array"),
])
@pytest.mark.parametrize("ext", [".png", ".npy"])
def test_save_output_refuses_a_name_or_array_that_is_not_a_buffers(tmp_path, name, array, match, ext):
    with pytest.raises(sl.InvalidArgumentError, match=match):
        save_output(name, array, tmp_path / f"x{ext}")
    assert list(tmp_path.iterdir()) == []          # nothing written


def test_save_outputs_writes_nothing_when_a_buffer_was_not_rendered(tmp_path, renderer):
    from shadelab.outputs import save_outputs

    frame = renderer.render(sl.cube(), sl.BasicEffect(), outputs=("rgba", "depth", "normal"))
    with pytest.raises(sl.ShadelabError, match=r"Frame\.object_id: render with outputs=\(\.\.\., 'object_id'\)"):
        save_outputs(frame, ("rgba", "depth", "normal", "object_id"), tmp_path / "f.png")
    assert list(tmp_path.iterdir()) == []
    written = save_outputs(frame, ("rgba", "depth", "normal"), tmp_path / "f.png")
    assert [p.name for p in written] == ["f.depth.png", "f.normal.png", "f.normal.npy"]


@pytest.fixture(scope="module")
def core():
    return load_bench_script("bench_core.py", "bench_core_bad_args")


@pytest.mark.parametrize(("argv", "message"), [
    (["--cold", "0"], "argument --cold: expected an integer >= 1, got 0"),
    (["--cold", "-2"], "argument --cold: expected an integer >= 1, got -2"),
    (["--frames", "0"], "argument --frames: expected an integer >= 1, got 0"),
    (["--warmup", "-1"], "argument --warmup: expected an integer >= 0, got -1"),
    (["--batch-reps", "0"], "argument --batch-reps: expected an integer >= 1, got 0"),
    (["--compare-with", "."], "--compare-with: only with --cold N"),
    (["--cold", "1", "--compare-with", "/no/such/tree"], "--compare-with: expected a shadelab checkout"),
])
def test_bench_core_refuses_bad_counts_and_compare_with_before_running(core, monkeypatch, capsys, argv, message):
    def ran(*a, **k):
        raise AssertionError("a benchmark ran")

    for name in ("cold_cli", "machine_info"):
        monkeypatch.setattr(core, name, ran)
    monkeypatch.setattr(core.sl, "Renderer", ran)
    with pytest.raises(SystemExit) as exc:
        core.main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


# -- render_many's settings: checked before any worker process starts ---------------------------------

@pytest.fixture
def no_pool(monkeypatch):
    """render_many's local pool replaced by one that fails the test if it is started."""
    from shadelab.scene import batch

    def started(*a, **k):
        raise AssertionError("a worker pool was started")

    monkeypatch.setattr(batch, "ProcessPool", started)


@pytest.mark.parametrize(("kw", "error", "match"), [
    (dict(workers=np.int64(0)), sl.InvalidArgumentError, r"^workers: expected an integer >= 1, got 0$"),
    (dict(workers=10**6), sl.LimitExceededError,
     r"^workers: at most 4 per CPU in the local pool \(os\.cpu_count\(\)="),
    (dict(max_in_flight=np.int32(-1)), sl.InvalidArgumentError,
     r"^max_in_flight: expected an integer >= 1 or None, got -1$"),
    (dict(lp_threads=2.0), sl.InvalidArgumentError, r"^lp_threads: expected an integer >= 1 or None, got 2\.0$"),
    (dict(skip=5), sl.InvalidArgumentError, r"^skip: expected a collection of job indices \(integers\), got 5$"),
    (dict(skip=["a"]), sl.InvalidArgumentError, r"^skip: expected job indices \(integers\), got 'a' among them$"),
    (dict(skip=[1.5]), sl.InvalidArgumentError, r"^skip: expected job indices \(integers\), got 1\.5 among them$"),
    (dict(output_dir=5), sl.InvalidArgumentError, r"^output_dir: expected a folder path or None, got 5$"),
])
def test_render_many_settings_are_refused_before_a_worker_starts(no_pool, kw, error, match):
    with pytest.raises(error, match=match):
        sl.render_many([], **kw)


def test_render_many_takes_numpy_integer_counts(no_pool):
    """NumPy integers are numbers (docs/CONVENTIONS.md): taken as the ints they hold, on a foreign executor."""
    import concurrent.futures as cf

    with cf.ThreadPoolExecutor(1) as ex:
        res = sl.render_many([], ex, workers=np.int64(3), max_in_flight=np.uint8(5), skip=[np.int64(2)])
        assert (res.workers, res.max_in_flight, res.total) == (3, 5, 0)
        assert list(res) == []


# -- Renderer.resize: a refused setting keeps the old target ------------------------------------------

@pytest.mark.parametrize(("args", "kw", "match"), [
    (((64, 64),), dict(srgb=1), r"^srgb: expected True or False, got 1$"),
    (((64, 64),), dict(srgb="yes"), r"^srgb: expected True or False, got 'yes'$"),
    ((5,), {}, r"^size: expected \(width, height\), got 5$"),
    (((64.0, 64),), {}, r"^size: expected integer width, got 64\.0$"),
])
def test_resize_refuses_a_bad_setting_and_keeps_its_target(renderer, args, kw, match):
    mesh, effect = sl.cube(), sl.BasicEffect()
    want = renderer.render(mesh, effect).rgba
    target = renderer.target
    with pytest.raises(sl.InvalidArgumentError, match=match):
        renderer.resize(*args, **kw)
    assert renderer.target is target and not target.srgb
    assert np.array_equal(renderer.render(mesh, effect).rgba, want)
