"""render_many on a local process pool and on Dask; the render-many and turntable CLI."""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import shadelab as sl
from shadelab.cli import main
from shadelab.scene.batch import lp_threads_for, turntable_jobs

ROOT = Path(__file__).resolve().parent.parent
TORUS = ROOT / "examples" / "torus.toml"


@pytest.fixture(scope="module")
def scene():
    s = sl.Scene.load(TORUS)
    s.size = (32, 32)
    return s


def _jobs(scene, n=5):
    jobs = [(scene, {"camera.eye": [3 * math.sin(a), 2.0, 3 * math.cos(a)],
                     "effect.diffuse_color": [0.2 * i, 0.5, 0.8]})
            for i, a in enumerate(np.linspace(0, 2, n))]
    jobs.insert(2, (scene, {"meshes[0].effect.specular_power": -1}))  # fails in the worker
    jobs.insert(4, (scene, {"camera..eye": 1}))                      # fails in the parent
    return jobs


def _expected(gl_context, job):
    s, ov = job
    with sl.Renderer((8, 8), context=gl_context) as r:
        return s.with_overrides(ov).render(r).rgba


def test_local_pool_streams_results_in_order_and_reports_failures(scene, gl_context):
    jobs = _jobs(scene)
    results = list(sl.render_many(jobs, workers=2))
    assert [r.index for r in results] == list(range(len(jobs)))
    bad = {r.index: r for r in results if not r.ok}
    assert set(bad) == {2, 4}
    assert str(bad[2].error) == "meshes[0].effect.specular_power: expected >= 0, got -1"
    assert isinstance(bad[2].error, sl.InvalidArgumentError) and "Traceback" in bad[2].traceback
    assert "cannot parse" in str(bad[4].error) and bad[4].worker == "parent"
    for r in results:
        if r.ok:
            assert r.path is None and r.frame.rgba.shape == (32, 32, 4)
            assert np.array_equal(r.frame.rgba, _expected(gl_context, jobs[r.index])), r.index
    good = [r for r in results if r.ok]
    assert len({r.worker for r in good}) <= 2
    # one renderer per worker, created once and reused: its job counter runs 1, 2, ... per worker
    for w in {r.worker for r in good}:
        counts = sorted(r.worker_jobs for r in good if r.worker == w)
        assert counts == list(range(counts[0], counts[0] + len(counts)))
    assert max(r.worker_jobs for r in good) >= 2
    lp = int(os.environ.get("LP_NUM_THREADS") or lp_threads_for(2))
    assert {r.lp_threads for r in results if r.worker != "parent"} == {lp}
    assert all(r.max_rss and r.max_rss > 10 * 2**20 for r in good)


def test_as_completed_and_straight_to_files(scene, tmp_path, gl_context):
    jobs = _jobs(scene, 4)
    with sl.render_many(iter(jobs), workers=1, ordered=False, output_dir=tmp_path / "png", max_in_flight=2) as res:
        got = list(res)
    assert sorted(r.index for r in got) == list(range(len(jobs)))
    for r in got:
        if r.ok:
            assert r.frame is None and r.path == tmp_path / "png" / f"{r.index:05d}.png"
            assert r.path.stat().st_size > 100
    assert not (tmp_path / "png" / "00002.png").exists()  # the failed job wrote nothing
    out = list(sl.render_many(jobs[:2], workers=1, output_dir=tmp_path / "npy", fmt="npy", name="f{index}"))
    arr = np.load(out[1].path)
    assert out[1].path.name == "f1.npy" and np.array_equal(arr, _expected(gl_context, jobs[1]))


def test_bad_batch_arguments_fail_before_any_work(scene):
    for kw, msg in [({"fmt": "jpg"}, "fmt: expected one of 'png', 'npy'"),
                    ({"workers": 0}, "workers: expected an integer >= 1"),
                    ({"mp_context": "fork"}, "mp_context: expected 'spawn' or 'forkserver'"),
                    ({"name": "{idx}"}, "name: expected a format string")]:
        with pytest.raises(sl.InvalidArgumentError, match=msg):
            sl.render_many([scene], **kw)
    with pytest.raises(sl.InvalidArgumentError, match="executor: expected a concurrent.futures.Executor"):
        sl.render_many([scene], executor="tcp://localhost:8786")
    assert lp_threads_for(2, cores=2) == 1 and lp_threads_for(3, cores=16) == 5 and lp_threads_for(4, cores=2) == 1


def test_a_broken_future_becomes_an_error_result(scene):
    class Failing(cf.Executor):
        def submit(self, fn, *args, **kwargs):
            f = cf.Future()
            f.set_exception(RuntimeError("worker lost"))
            return f

    (r,) = list(sl.render_many([scene], Failing()))
    assert r.index == 0 and isinstance(r.error, RuntimeError) and "worker lost" in str(r.error)


@pytest.fixture(scope="module")
def dask_cluster():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=1, processes=True, threads_per_worker=1, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        yield cluster, client


def test_dask_distributed_executor(scene, dask_cluster, gl_context, capsys):
    _, client = dask_cluster
    jobs = _jobs(scene, 3)
    results = list(sl.render_many(jobs, client.get_executor(), ordered=False, progress=True))
    assert "5/5" in capsys.readouterr().err  # the tqdm bar
    assert sorted(r.index for r in results) == list(range(len(jobs)))
    for r in results:
        if r.index in (2, 4):
            assert not r.ok
        else:
            assert r.ok, r.traceback
            assert np.array_equal(r.frame.rgba, _expected(gl_context, jobs[r.index]))
    assert len({r.worker for r in results if r.worker != "parent"}) == 1


def test_cli_render_many_over_dask_scheduler(scene, dask_cluster, tmp_path, capsys):
    cluster, _ = dask_cluster
    out = tmp_path / "d"
    assert main(["render-many", str(TORUS), "--sweep", "camera.eye[0]=-1:1:3", "--size", "24x24",
                 "--scheduler", cluster.scheduler_address, "-o", str(out), "--no-progress"]) == 0
    assert sorted(p.name for p in out.glob("*.png")) == ["00000.png", "00001.png", "00002.png"]
    assert "rendered 3 of 3 frames" in capsys.readouterr().out


def test_cli_render_many_sweeps_a_grid_with_progress_and_a_manifest(tmp_path, capsys):
    out = tmp_path / "sweep"
    # each sweep is valid at both ends (checked before any job); one combination is not: far 10 < near 20
    code = main(["render-many", str(TORUS), "--sweep", "camera.near=0.5:20:2",
                 "--sweep", "camera.far=10:100:2", "--size", "16x16", "--workers", "1", "-o", str(out)])
    assert code == 1
    captured = capsys.readouterr()
    assert "frame/s" in captured.err and "4/4" in captured.err  # tqdm: frames done, rate, ETA
    assert captured.err.count("camera.far: expected > near (20.0), got 10.0") == 1
    manifest = json.loads((out / "manifest.json").read_text())
    assert [m["index"] for m in manifest] == [0, 1, 2, 3]
    assert manifest[3]["overrides"] == {"camera.near": 20.0, "camera.far": 100.0, "size": [16, 16]}
    assert [m["error"] is None for m in manifest] == [True, True, False, True]
    assert sorted(p.name for p in out.glob("*.png")) == ["00000.png", "00001.png", "00003.png"]
    assert "rendered 3 of 4 frames" in captured.out


@pytest.mark.parametrize("args, needle", [
    (["render-many", "x.toml", "-o", "d", "--sweep", "camera.eye[0]=1:2"], "expected PARAM=START:STOP:N"),
    (["render-many", "scene.png", "-o", "d"], "SCENE: expected a .toml or .json file"),
    (["render-many", str(TORUS), "-o", "d", "--workers", "0"], "--workers: expected >= 1"),
    (["turntable", str(TORUS), "-o", "spin"], "-o: expected a file name ending in .gif or .mp4"),
])
def test_batch_cli_bad_arguments_exit_2(args, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(args))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_turntable_writes_a_looping_gif(tmp_path, capsys, gl_context):
    import imageio.v3 as iio

    out = tmp_path / "spin.gif"
    assert main(["turntable", str(TORUS), "--frames", "6", "--size", "24x24", "--workers", "1", "-o", str(out),
                 "--no-progress"]) == 0
    frames = iio.imread(out, index=None)
    assert frames.shape[:3] == (6, 24, 24)
    assert not np.array_equal(frames[0], frames[3])  # the camera moved
    s = sl.Scene.load(TORUS)
    eyes = [ov["camera.eye"] for _, ov in turntable_jobs(s, 4)]
    np.testing.assert_allclose(eyes[0], s.camera.eye, atol=1e-12)
    np.testing.assert_allclose(eyes[2], [-s.camera.eye[0], s.camera.eye[1], -s.camera.eye[2]], atol=1e-12)


def test_turntable_without_imageio_names_the_extra(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio", None)
    monkeypatch.setitem(sys.modules, "imageio.v3", None)
    assert main(["turntable", str(TORUS), "--frames", "2", "-o", str(tmp_path / "s.gif")]) == 2
    assert "pip install 'shadelab[anim]'" in capsys.readouterr().err


def test_a_name_without_index_would_overwrite_one_file_and_is_refused(scene, tmp_path):
    with pytest.raises(sl.InvalidArgumentError, match=r"name: .*\{index\}"):
        sl.render_many([scene, scene], output_dir=tmp_path, name="frame")


@pytest.mark.parametrize("kw", [{"max_in_flight": -1}, {"max_in_flight": 1.5}, {"lp_threads": -2}])
def test_bad_max_in_flight_or_lp_threads_is_refused_not_an_empty_batch(scene, kw):
    key = next(iter(kw))
    with pytest.raises(sl.InvalidArgumentError, match=rf"{key}: expected an integer >= 1"):
        sl.render_many([scene], **kw)


def test_an_output_dir_that_cannot_be_created_is_refused_and_starts_no_pool(tmp_path):
    import multiprocessing

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    before = len(multiprocessing.active_children())
    with pytest.raises(sl.InvalidArgumentError, match="output_dir: cannot create"):
        sl.render_many([], output_dir=blocker / "sub", workers=1)
    assert len(multiprocessing.active_children()) <= before


def test_turntable_writes_an_mp4_whose_frames_are_the_renders(tmp_path, gl_context):
    import imageio.v3 as iio

    out = tmp_path / "spin.mp4"
    assert main(["turntable", str(TORUS), "--frames", "8", "--size", "64x48", "--workers", "1", "-o", str(out),
                 "--fps", "10", "--no-progress"]) == 0
    video = iio.imread(out, index=None)
    assert video.shape == (8, 48, 64, 3)
    s = sl.Scene.load(TORUS)
    s.size = (64, 48)
    with sl.Renderer(s.size, context=gl_context) as r:
        renders = []
        for _, ov in turntable_jobs(s, 8):
            s.camera.eye = ov["camera.eye"]
            renders.append(sl.to_uint8(s.render(r).rgba)[..., :3])
    # H.264 with 4:2:0 chroma is lossy: each decoded frame is close to its own render, far from the others
    errs = np.array([[np.abs(v.astype(float) - q.astype(float)).mean() for q in renders] for v in video])
    assert np.all(np.diag(errs) < 6.0), np.diag(errs)
    assert np.all(np.argmin(errs, axis=1) == np.arange(8)), errs.round(1)


def test_a_worker_uploads_a_scene_texture_once_across_its_jobs(gl_context):
    # what a process worker sees: each job pickled on its own; the texture must not be re-uploaded
    import pickle

    import shadelab.scene.batch as B
    import shadelab.scene.workers as W

    sc = sl.Scene.load(Path(__file__).resolve().parent.parent / "examples" / "glass.toml")
    sc.size = (32, 24)
    before = None
    for i, (scene, ov) in enumerate(turntable_jobs(sc, 4)):
        # with a sampler override too: the derived texture is one object per source and settings
        d, base = B._wire((scene, {**ov, "meshes[0].effect.texture.filter": "nearest"}))
        r = B.run_job(i, pickle.loads(pickle.dumps(d)), base, None, None, "egl")
        assert r.error is None, r.error
        uploads = W._renderer(False, "egl")[0].texture_uploads
        before = uploads if before is None else before
        assert uploads == before, f"job {i} uploaded the texture again"
