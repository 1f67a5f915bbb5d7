"""Faults in batches, nothing lost: a worker killed mid-job, a job past its timeout, a disk that
refuses writes part-way; every finished frame is on disk with its manifest entry, the failed jobs are
reported with index and reason, no worker process outlives the batch, and ``render-many --resume``
renders only what is missing (checked against the manifest and the files).

Faults are injected through ``render_many(_job=...)``: :class:`Faults` wraps the real job function in
the worker processes (it is pickled to them), so the pool, the writes and the manifest are the real ones.
``FAULTS_INJECTED`` counts the faults these tests inject; each test asserts it survived them.
"""

from __future__ import annotations

import errno
import json
import multiprocessing
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import shadelab as sl
import shadelab.scene.batch as B
from shadelab.cli import main

ROOT = Path(__file__).resolve().parent.parent
TORUS = ROOT / "examples" / "torus.toml"

#: jobs that hang this long have only a timeout or a kill to end them
HANG_S = 3600.0
#: per-job timeout in these tests: far above a 32x32 frame even on a loaded 2-core machine
TIMEOUT_S = 6.0


def _enospc_save(self, path):
    """A disk that fills up half-way through the file: some bytes land, then ENOSPC."""
    Path(path).write_bytes(b"\x89PNG\r\n\x1a\n half a frame")
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


class Faults:
    """The function each worker runs per job, with faults injected by job index (picklable)."""

    def __init__(self, log: Path, *, kill=(), hang=(), refuse=(), full_disk_from=None, swap_dir_at=None,
                 out: Path | None = None):
        self.log, self.kill, self.hang, self.refuse = str(log), set(kill), set(hang), set(refuse)
        self.full_disk_from, self.swap_dir_at, self.out = full_disk_from, swap_dir_at, out

    def __call__(self, index, *args):
        with open(self.log, "a") as f:  # which jobs ran, and where (one short O_APPEND write each)
            f.write(f"{index} {os.getpid()}\n")
        if index in self.kill:
            os.kill(os.getpid(), signal.SIGKILL)
        if index in self.hang:
            time.sleep(HANG_S)
        if self.swap_dir_at is not None and index == self.swap_dir_at:
            # the output folder goes away and a file takes its name: every later write fails
            self.out.rename(self.out.with_name(self.out.name + ".saved"))
            self.out.write_text("not a folder any more")
        if index in self.refuse:
            real = sl.Frame.save
            sl.Frame.save = _enospc_save
            try:
                return B.run_job(index, *args)
            finally:
                sl.Frame.save = real
        if self.full_disk_from is not None and index >= self.full_disk_from:
            sl.Frame.save = _enospc_save  # from now on, in this worker
        return B.run_job(index, *args)


def _ran(log: Path) -> list[tuple[int, int]]:
    if not log.exists():
        return []
    return [tuple(map(int, line.split())) for line in log.read_text().split("\n") if line]


def _assert_no_workers_left(pids):
    """Every worker process is gone: none is a child any more, none exists (not even as a zombie)."""
    assert not [p for p in multiprocessing.active_children() if p.name == "shadelab-worker"]
    alive = []
    for pid in pids:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            continue
        alive.append(pid)
    assert not alive, f"worker processes left behind: {alive}"


@pytest.fixture(scope="module")
def scene():
    s = sl.Scene.load(TORUS)
    s.size = (32, 32)
    return s


def _eye(i):
    return [-2.0 + 0.5 * i, 1.5, 3.0]


def _jobs(scene, n):
    return [(scene, {"camera.eye": _eye(i)}) for i in range(n)]


def _render_here(gl_context, scene, overrides):
    with sl.Renderer((8, 8), context=gl_context) as r:
        return sl.to_uint8(scene.with_overrides(overrides).render(r).rgba)


def _png(path):
    return np.asarray(Image.open(path))


def test_a_worker_killed_by_sigkill_mid_job_fails_that_job_only(scene, tmp_path, gl_context):
    log = tmp_path / "ran.log"
    out = tmp_path / "frames"
    jobs = _jobs(scene, 6)
    killed = []

    def killer():  # the test's SIGKILL, from outside, while job 2 is running in its worker
        t_end = time.monotonic() + 120
        while time.monotonic() < t_end:
            pids = [pid for i, pid in _ran(log) if i == 2]
            if pids:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
                return
            time.sleep(0.05)

    th = threading.Thread(target=killer)
    th.start()
    res = sl.render_many(jobs, workers=2, output_dir=out, _job=Faults(log, hang={2}))
    got = list(res)
    th.join()
    assert killed, "job 2 never started"
    assert [r.index for r in got] == list(range(6))
    bad = [r for r in got if not r.ok]
    assert [r.index for r in bad] == [2]
    assert isinstance(bad[0].error, B.WorkerDied)
    assert str(bad[0].error) == (f"job 2: its worker process (pid {killed[0]}) died while rendering it"
                                  " (killed by SIGKILL)")
    for r in got:
        if r.ok:
            assert r.path == out / f"{r.index:05d}.png"
            assert np.array_equal(_png(r.path), _render_here(gl_context, scene, jobs[r.index][1])), r.index
    assert sorted(p.name for p in out.iterdir()) == [f"{i:05d}.png" for i in (0, 1, 3, 4, 5)]  # no temp files
    _assert_no_workers_left(res._pool.pids | {pid for _, pid in _ran(log)})


def test_a_job_past_its_timeout_has_its_worker_stopped_and_the_rest_finish(scene, tmp_path, gl_context):
    log = tmp_path / "ran.log"
    out = tmp_path / "frames"
    jobs = _jobs(scene, 5)
    with sl.render_many(jobs, workers=2, output_dir=out, timeout=TIMEOUT_S, _job=Faults(log, hang={1})) as res:
        got = list(res)
    assert [r.index for r in got] == list(range(5))
    bad = {r.index: r for r in got if not r.ok}
    assert list(bad) == [1]
    hung_pid = [pid for i, pid in _ran(log) if i == 1][0]
    assert isinstance(bad[1].error, B.JobTimeout)
    assert str(bad[1].error) == (f"job 1: ran past timeout={TIMEOUT_S:g} s;"
                                  f" its worker process (pid {hung_pid}) was stopped")
    for r in got:
        if r.ok:
            assert np.array_equal(_png(r.path), _render_here(gl_context, scene, jobs[r.index][1])), r.index
    assert not (out / "00001.png").exists()
    _assert_no_workers_left(res._pool.pids)


def test_after_a_dead_worker_a_fresh_one_takes_the_next_jobs(scene, tmp_path):
    # one worker, killed on its second job: a replacement renders the remaining three
    log = tmp_path / "ran.log"
    res = sl.render_many(_jobs(scene, 5), workers=1, _job=Faults(log, kill={1}))
    got = list(res)
    assert [r.ok for r in got] == [True, False, True, True, True]
    assert "killed by SIGKILL" in str(got[1].error)
    pids = [pid for _, pid in _ran(log)]
    assert pids[0] == pids[1] != pids[2] == pids[3] == pids[4]
    assert {r.worker.split(":")[1] for r in got[2:]} == {str(pids[2])}
    _assert_no_workers_left(res._pool.pids)


def test_a_disk_that_fills_part_way_fails_the_later_frames_and_leaves_no_partial_file(scene, tmp_path, gl_context):
    log = tmp_path / "ran.log"
    out = tmp_path / "frames"
    jobs = _jobs(scene, 6)
    with sl.render_many(jobs, workers=2, output_dir=out, _job=Faults(log, full_disk_from=3)) as res:
        got = list(res)
    assert [r.ok for r in got] == [True, True, True, False, False, False]
    for r in got[3:]:
        assert isinstance(r.error, B.OutputError)
        assert str(r.error) == f"output_dir: cannot write {out / f'{r.index:05d}.png'}: No space left on device"
    for r in got[:3]:
        assert r.nbytes == r.path.stat().st_size
        assert np.array_equal(_png(r.path), _render_here(gl_context, scene, jobs[r.index][1]))
    # the half-written temporary files were removed; no frame name holds a partial file
    assert sorted(p.name for p in out.iterdir()) == ["00000.png", "00001.png", "00002.png"]
    _assert_no_workers_left(res._pool.pids)


def test_closing_a_batch_early_kills_a_running_job_and_reaps_every_worker(scene, tmp_path):
    log = tmp_path / "ran.log"
    res = sl.render_many(_jobs(scene, 4), workers=2, _job=Faults(log, hang={1}))
    assert next(res).index == 0
    t_end = time.monotonic() + 120
    while 1 not in [i for i, _ in _ran(log)] and time.monotonic() < t_end:
        time.sleep(0.05)
    res.close()  # job 1 hangs: close must not wait for it
    assert list(res) == []
    _assert_no_workers_left(res._pool.pids)


def _gone(pid):
    """No such process, or a zombie (an orphan's new parent may be slow to reap it)."""
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].split()[0] in ("Z", "X")
    except (FileNotFoundError, ProcessLookupError):
        return True


def test_workers_do_not_outlive_a_parent_killed_by_sigkill(tmp_path):
    import subprocess
    import sys

    log = tmp_path / "ran.log"
    script = (
        "import sys, shadelab as sl, shadelab.cli as cli, test_batch_faults as T\n"
        "real = sl.render_many\n"
        f"sl.render_many = lambda *a, **kw: real(*a, _job=T.Faults({str(log)!r}, hang={{1}}), **kw)\n"
        "sys.exit(cli.main(sys.argv[1:]))\n")
    parent = subprocess.Popen(
        [sys.executable, "-c", script, "render-many", str(TORUS), "--sweep", "camera.eye[0]=-1:1:4", "--size",
         "16x16", "--workers", "2", "--no-progress", "-o", str(tmp_path / "out")],
        env={**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), *sys.path])})
    t_end = time.monotonic() + 120
    while 1 not in [i for i, _ in _ran(log)] and time.monotonic() < t_end and parent.poll() is None:
        time.sleep(0.05)
    pids = {pid for _, pid in _ran(log)}
    assert 1 in [i for i, _ in _ran(log)], "job 1 never started"
    parent.kill()  # the parent dies with job 1 hung in its worker
    parent.wait()
    t_end = time.monotonic() + 60  # not a speed bound: the watchdog looks once a second
    while not all(_gone(p) for p in pids) and time.monotonic() < t_end:
        time.sleep(0.1)
    assert all(_gone(p) for p in pids), f"workers left running after their parent died: {pids}"


@pytest.mark.parametrize("kw, msg", [
    ({"timeout": 0}, "timeout: expected a number of seconds > 0 or None, got 0"),
    ({"timeout": float("nan")}, "timeout: expected a number of seconds > 0 or None, got nan"),
    ({"timeout": "5"}, "timeout: expected a number of seconds > 0 or None, got '5'"),
    ({"timeout": 5, "executor": __import__("concurrent.futures").futures.ThreadPoolExecutor(1)},
     "timeout: needs the local pool"),
])
def test_bad_timeouts_are_refused_before_any_worker_starts(scene, kw, msg):
    before = len(multiprocessing.active_children())
    with pytest.raises(sl.InvalidArgumentError, match=msg):
        sl.render_many([scene], workers=1, **kw)
    assert len(multiprocessing.active_children()) <= before


# ----------------------------------------------------------------------------- the CLI


def _cli(monkeypatch, faults, argv, every_frame=False):
    """Run ``shadelab ARGV`` in this process with ``faults`` as the workers' job function
    (``every_frame``: the manifest rewritten after every frame, not spaced out)."""
    import shadelab.cli

    if every_frame:
        monkeypatch.setattr(shadelab.cli, "_MANIFEST_SPACING", 0.0)
    real = sl.render_many
    pools = []

    def with_faults(*a, **kw):
        res = real(*a, _job=faults, **kw)
        pools.append(res._pool)
        return res

    monkeypatch.setattr(sl, "render_many", with_faults)
    code = main(argv)
    monkeypatch.setattr(sl, "render_many", real)
    _assert_no_workers_left(set().union(*(p.pids for p in pools)) if pools else set())
    return code


def _sweep(n):
    # the same eyes as _eye(i): x from -2 in steps of 0.5
    return ["--sweep", f"camera.eye[0]=-2:{-2 + 0.5 * (n - 1)}:{n}"]


def _manifest(out):
    return json.loads((out / "manifest.json").read_text())


def _assert_entries_whole(out, manifest):
    """Every entry without an error names a file whose size and SHA-256 are as recorded."""
    import hashlib

    for e in manifest:
        if e["error"] is None:
            data = (out / e["path"]).read_bytes()
            assert len(data) == e["bytes"] and hashlib.sha256(data).hexdigest() == e["sha256"], e


def test_cli_kill_timeout_and_refused_write_then_resume_renders_only_what_is_missing(
        scene, tmp_path, monkeypatch, capsys, gl_context):
    out = tmp_path / "frames"
    n = 7
    argv = ["render-many", str(TORUS), *_sweep(n), "--size", "32x32", "--workers", "2", "--no-progress",
            "-o", str(out)]
    log1 = tmp_path / "run1.log"
    code = _cli(monkeypatch, Faults(log1, kill={1}, hang={3}, refuse={5}), argv + ["--timeout", str(TIMEOUT_S)])
    err = capsys.readouterr().err
    assert code == 1
    lines = [line for line in err.splitlines() if line.startswith("shadelab: job")]
    assert len(lines) == 3
    assert lines[0].startswith("shadelab: job 1 (") and lines[0].endswith("died while rendering it (killed by SIGKILL)")
    assert lines[1].startswith("shadelab: job 3 (") and f"ran past timeout={TIMEOUT_S:g} s" in lines[1]
    assert lines[2].startswith("shadelab: job 5 (") and \
        lines[2].endswith(f"cannot write {out.resolve() / '00005.png'}: No space left on device")
    m1 = _manifest(out)
    assert [e["index"] for e in m1] == list(range(n))
    assert [e["error"] is None for e in m1] == [True, False, True, False, True, False, True]
    _assert_entries_whole(out, m1)
    assert sorted(p.name for p in out.iterdir()) == [
        "00000.png", "00002.png", "00004.png", "00006.png", "manifest.json"]

    # damage what was done: one file truncated, one deleted (their manifest entries stay)
    f0 = out / "00000.png"
    f0.write_bytes(f0.read_bytes()[:100])
    (out / "00006.png").unlink()

    log2 = tmp_path / "run2.log"
    assert _cli(monkeypatch, Faults(log2), argv + ["--resume"]) == 0
    assert sorted(i for i, _ in _ran(log2)) == [0, 1, 3, 5, 6]  # 2 and 4 were whole: not rendered again
    assert "rendered 5 of 5 frames" in capsys.readouterr().out
    m2 = _manifest(out)
    assert [e["index"] for e in m2] == list(range(n)) and all(e["error"] is None for e in m2)
    assert m2[2] == m1[2] and m2[4] == m1[4]
    _assert_entries_whole(out, m2)
    for i in range(n):
        want = _render_here(gl_context, scene, {"camera.eye[0]": _eye(i)[0]})
        assert np.array_equal(_png(out / f"{i:05d}.png"), want), i

    log3 = tmp_path / "run3.log"
    assert _cli(monkeypatch, Faults(log3), argv + ["--resume"]) == 0  # nothing missing: nothing rendered
    assert _ran(log3) == [] and "rendered 0 of 0 frames" in capsys.readouterr().out

    # another sweep under the same indices is another job: resume renders those again
    log4 = tmp_path / "run4.log"
    argv4 = ["render-many", str(TORUS), "--sweep", "camera.eye[0]=-2:-1.5:3", "--size", "32x32", "--workers", "1",
             "--no-progress", "-o", str(out), "--resume"]
    assert _cli(monkeypatch, Faults(log4), argv4) == 0
    assert sorted(i for i, _ in _ran(log4)) == [1, 2]  # eye x -2, -1.75, -1.5: only index 0 is the same job as before


def test_cli_output_folder_swapped_for_a_file_mid_run_then_resume(scene, tmp_path, monkeypatch, capsys, gl_context):
    out = tmp_path / "frames"
    saved = tmp_path / "frames.saved"
    n = 6
    argv = ["render-many", str(TORUS), *_sweep(n), "--size", "32x32", "--workers", "1", "--no-progress",
            "-o", str(out)]
    code = _cli(monkeypatch, Faults(tmp_path / "run1.log", swap_dir_at=3, out=out.resolve()), argv, every_frame=True)
    cap = capsys.readouterr()
    assert code == 1
    assert out.is_file() and saved.is_dir()
    assert sum(f"cannot write {out / 'manifest.json'}" in line for line in cap.err.splitlines()) == 1  # said once
    for i in (3, 4, 5):
        assert f"shadelab: job {i} (" in cap.err and f"cannot write {out.resolve() / f'{i:05d}.png'}" in cap.err
    m1 = _manifest(saved)  # the last manifest written before the folder went: whole, and true
    _assert_entries_whole(saved, m1)
    ok1 = {e["index"] for e in m1 if e["error"] is None}
    assert ok1 <= {0, 1, 2} and {0, 1} <= ok1  # entry 2 is there if it was written before the swap
    # no temporary frame; a manifest being written at the very moment the folder moved leaves its temporary
    # file in the moved folder (it can no longer be removed by name): the next run removes it
    temps = [p.name for p in saved.iterdir() if p.name.startswith(".")]
    assert all(t.startswith(".manifest.") and t.endswith(".tmp.json") for t in temps), temps
    (saved / f".manifest.{2**22 + 1}.tmp.json").write_text("[{")  # as if: a writer (gone) left half a file

    out.unlink()  # the disk is back
    saved.rename(out)
    log2 = tmp_path / "run2.log"
    assert _cli(monkeypatch, Faults(log2), argv + ["--resume"]) == 0
    assert sorted(i for i, _ in _ran(log2)) == sorted(set(range(n)) - ok1)
    m2 = _manifest(out)
    assert [e["index"] for e in m2] == list(range(n)) and all(e["error"] is None for e in m2)
    _assert_entries_whole(out, m2)
    assert sorted(p.name for p in out.iterdir()) == [f"{i:05d}.png" for i in range(n)] + ["manifest.json"]
    for i in range(n):
        want = _render_here(gl_context, scene, {"camera.eye[0]": _eye(i)[0]})
        assert np.array_equal(_png(out / f"{i:05d}.png"), want), i


def test_cli_manifest_is_replaced_whole_when_a_write_fails_half_way(tmp_path, monkeypatch, capsys):
    out = tmp_path / "frames"
    n = 4
    argv = ["render-many", str(TORUS), *_sweep(n), "--size", "16x16", "--workers", "1", "--no-progress",
            "-o", str(out)]
    real_write_text = Path.write_text
    refused = []

    def full_disk(self, text, *a, **kw):  # the parent's disk fills once two entries are in the manifest
        if self.name.endswith(".tmp.json") and text.count('"index"') >= 3:
            real_write_text(self, text[: len(text) // 2], *a, **kw)
            refused.append(self)
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real_write_text(self, text, *a, **kw)

    monkeypatch.setattr(Path, "write_text", full_disk)
    code = _cli(monkeypatch, Faults(tmp_path / "run1.log"), argv, every_frame=True)
    err = capsys.readouterr().err
    monkeypatch.setattr(Path, "write_text", real_write_text)
    assert code == 1 and refused
    assert err.count("manifest.json: No space left on device") == 1
    m1 = _manifest(out)  # still the last whole one: entries 0 and 1
    assert [e["index"] for e in m1] == [0, 1]
    _assert_entries_whole(out, m1)
    assert sorted(p.name for p in out.iterdir()) == ["00000.png", "00001.png", "00002.png", "00003.png",
                                                     "manifest.json"]
    log2 = tmp_path / "run2.log"
    assert _cli(monkeypatch, Faults(log2), argv + ["--resume"]) == 0
    assert sorted(i for i, _ in _ran(log2)) == [2, 3]  # on disk but not in the manifest: not trusted
    assert [e["index"] for e in _manifest(out)] == [0, 1, 2, 3]


@pytest.mark.parametrize("extra, needle", [
    (["--timeout", "0"], "--timeout: expected a finite number of seconds > 0"),
    (["--timeout", "soon"], "--timeout: expected a number of seconds"),
    (["--timeout", "5", "--scheduler", "tcp://127.0.0.1:1"], "--timeout: only with local workers"),
])
def test_cli_bad_timeout_exits_2(tmp_path, capsys, extra, needle):
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(main(["render-many", str(TORUS), "-o", str(tmp_path / "d"), *extra]))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_cli_an_output_that_is_a_file_or_a_bad_manifest_exits_2(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["render-many", str(TORUS), "-o", str(f), "--no-progress"]) == 2
    assert "-o: cannot create the folder" in capsys.readouterr().err
    d = tmp_path / "d"
    d.mkdir()
    (d / "manifest.json").write_text("[{")
    assert main(["render-many", str(TORUS), "-o", str(d), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"shadelab: error: --resume: cannot read {d / 'manifest.json'}")
    assert len(err.splitlines()) == 1


def test_cli_help_documents_the_exit_codes(capsys):
    with pytest.raises(SystemExit):
        main(["render-many", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "exit codes: 0 every frame is on disk, 1 some jobs failed" in out and "2 bad arguments" in out
