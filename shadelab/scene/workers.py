"""The worker side of :func:`shadelab.render_many`.

Job results and errors, one job run in a worker (its renderer, the atomic frame write) and the local
process pool that survives a crashed or hung worker.
"""

from __future__ import annotations

import contextlib
import hashlib
import multiprocessing
import multiprocessing.connection as _mpc
import os
import pickle
import signal
import socket
import threading
import time
import traceback as _tb
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from ..errors import ShadelabError
from ..frame import Frame
from .model import Scene

__all__ = ["Result", "JobError", "WorkerDied", "JobTimeout", "OutputError", "lp_threads_for"]

FORMATS = ("png", "npy")


class JobError(ShadelabError):
    """A job's exception that could not travel back from its worker as itself."""


class WorkerDied(ShadelabError):
    """The worker process running a job died (a signal, a crash, an exit) before it finished."""


class JobTimeout(ShadelabError):
    """A job ran past ``timeout`` seconds; its worker process was stopped."""


class OutputError(ShadelabError):
    """A frame could not be written to ``output_dir`` (nothing was left under its name)."""


@dataclass
class Result:
    """The outcome of one job.

    Attributes
    ----------
    index : position of the job in ``jobs``
    frame : the :class:`~shadelab.Frame` (None when written to ``path`` or on error)
    path : the file written (with ``output_dir``)
    error : the exception, or None
    traceback : the worker's traceback text (on error)
    worker : ``"host:pid"`` of the process that ran it
    seconds : time the job took in the worker (build + render + save)
    max_rss : peak resident memory of that worker process so far, bytes (Linux)
    lp_threads : ``LP_NUM_THREADS`` in that worker (None: Mesa's default)
    worker_jobs : how many jobs that worker's renderer has rendered, this one included
        (the renderer is created once per worker and reused)
    nbytes, sha256 : size and SHA-256 hex digest of the file written (with ``output_dir``)
    """

    index: int
    frame: Frame | None = None
    path: Path | None = None
    error: BaseException | None = None
    traceback: str | None = None
    worker: str | None = None
    seconds: float = 0.0
    max_rss: int | None = None
    lp_threads: int | None = None
    worker_jobs: int = 0
    nbytes: int | None = None
    sha256: str | None = None

    @property
    def ok(self) -> bool:
        """Whether the job succeeded (``error`` is None)."""
        return self.error is None


# ----------------------------------------------------------------------------- worker side

_local = threading.local()


def lp_threads_for(workers: int, cores: int | None = None) -> int:
    """Llvmpipe raster threads per worker: ``max(1, cores // workers)``."""
    if cores is None:
        try:
            cores = len(os.sched_getaffinity(0))
        except AttributeError:  # pragma: no cover - not Linux
            cores = os.cpu_count() or 1
    return max(1, cores // max(1, workers))


def _set_lp_threads(lp_threads: int | None) -> None:
    # Mesa reads LP_NUM_THREADS when it creates the screen, i.e. before the first context.
    if lp_threads and "LP_NUM_THREADS" not in os.environ:
        os.environ["LP_NUM_THREADS"] = str(int(lp_threads))


def _worker_init(lp_threads: int | None, backend: str) -> None:
    """ProcessPoolExecutor initializer: set LP_NUM_THREADS, then create this worker's renderer once."""
    if lp_threads:
        os.environ["LP_NUM_THREADS"] = str(int(lp_threads))
    _renderer(False, backend)


def _renderer(reversed_z: bool, backend: str):
    """The renderer of this thread (one per reversed-Z setting), created on first use and kept."""
    rs = getattr(_local, "renderers", None)
    if rs is None:
        rs = _local.renderers = {}
    entry = rs.get((reversed_z, backend))
    if entry is None:
        from ..gl.renderer import Renderer

        entry = rs[(reversed_z, backend)] = [Renderer((64, 64), backend=backend, reversed_z=reversed_z), 0]
    return entry


def lp_env() -> int | None:
    try:
        return int(os.environ["LP_NUM_THREADS"])
    except (KeyError, ValueError):
        return None


def _portable(exc: BaseException) -> BaseException:
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:
        return JobError(f"{type(exc).__name__}: {exc}")


def _max_rss() -> int | None:
    try:
        import resource

        return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024
    except Exception:  # pragma: no cover
        return None


def _tmp_path(path: Path, pid: int) -> Path:
    """The temporary name a process writes ``path`` under before renaming it (same folder, same suffix)."""
    return path.with_name(f".{path.stem}.{pid}.tmp{path.suffix}")


def atomic_write(path: str | os.PathLike, write: Callable[[Path], Any]) -> None:
    """Call ``write(tmp)`` on a temporary name next to ``path``, then rename it to ``path``.

    A reader (or a later ``--resume``) sees the old file or the whole new one, never
    a part; on any error the temporary file is removed and the error raised.
    """
    path = Path(path)
    tmp = _tmp_path(path, os.getpid())
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def _write_frame(frame: Frame, path: Path) -> tuple[int, str]:
    """Write ``frame`` to ``path`` atomically; (bytes, sha256) of what is on disk."""
    digest: list[Any] = []

    def write(tmp: Path) -> None:
        frame.save(tmp)
        data = tmp.read_bytes()
        digest.extend((len(data), hashlib.sha256(data).hexdigest()))

    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write(path, write)
    except OSError as exc:
        raise OutputError(f"output_dir: cannot write {path}: {exc.strerror or exc}") from exc
    return digest[0], digest[1]


def run_job(index: int, scene_dict: dict, base_dir: str | None, out_path: str | None,
             lp_threads: int | None, backend: str) -> Result:
    """Build, render and (optionally) save one job; never raises."""
    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        _set_lp_threads(lp_threads)
        scene = Scene.from_dict(scene_dict, base_dir=base_dir)
        entry = _renderer(scene.camera.reversed_z, backend)
        frame = scene.render(entry[0])
        entry[1] += 1
        path = nbytes = digest = None
        if out_path is not None:
            p = Path(out_path)
            nbytes, digest = _write_frame(frame, p)
            path, frame = p, None
        return Result(index, frame, path, None, None, worker, time.perf_counter() - t0, _max_rss(),
                      lp_env(), entry[1], nbytes, digest)
    except Exception as exc:  # a failing job reports, the batch goes on
        return Result(index, None, None, _portable(exc), _tb.format_exc(), worker,
                      time.perf_counter() - t0, _max_rss(), lp_env())


#: how often a local worker checks that its parent is still there (seconds)
_ORPHAN_CHECK_S = 1.0


def _exit_when_orphaned(parent: int) -> None:
    """Worker watchdog thread: the parent died (``kill -9``): leave, even from inside a hung job."""
    while os.getppid() == parent:
        time.sleep(_ORPHAN_CHECK_S)
    os._exit(3)


def _worker_main(conn: Any, lp_threads: int | None, backend: str, job: Callable[..., Result]) -> None:
    """A local pool worker: set up once, then run the jobs the parent sends until it sends None."""
    threading.Thread(target=_exit_when_orphaned, args=(os.getppid(),), daemon=True,
                     name="shadelab-orphan-watch").start()
    try:
        _worker_init(lp_threads, backend)
    except Exception:  # no context here: every job reports the error itself
        pass
    conn.send(("ready", os.getpid()))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the parent went away
            return
        if msg is None:
            return
        index, args = msg
        res = job(index, *args)
        try:
            conn.send(res)
        except (EOFError, OSError):
            return
        except Exception as exc:  # the result did not pickle
            conn.send(Result(index, error=JobError(f"the result of job {index} could not be sent back: {exc}"),
                             worker=f"{socket.gethostname()}:{os.getpid()}"))


def _how_it_ended(exitcode: int | None) -> str:
    if exitcode is None:
        return "still running"
    if exitcode < 0:
        try:
            return f"killed by {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"killed by signal {-exitcode}"
    return f"exit code {exitcode}"


class _Worker:
    __slots__ = ("proc", "conn", "state", "index", "out", "deadline")

    def __init__(self, proc: Any, conn: Any) -> None:
        self.proc, self.conn = proc, conn
        self.state = "starting"  # -> "idle" <-> "busy"
        self.index: int | None = None
        self.out: str | None = None
        self.deadline: float | None = None


class ProcessPool:
    """The default local pool: ``n`` worker processes, one job at a time each.

    Unlike ``ProcessPoolExecutor`` (where one dead worker breaks the whole
    pool and fails every pending job), the parent knows which job each worker
    runs: a worker that dies fails that job only (:class:`WorkerDied`), a job
    past ``timeout`` has its worker killed (:class:`JobTimeout`), and either
    way a fresh worker takes its place.  Driven by :meth:`poll` from the
    thread iterating the results; no thread of its own.
    """

    #: workers that die before they are ready, in a row, before the queued jobs are failed
    STARTUP_DEATHS = 3

    def __init__(self, n: int, mp_context: str, lp_threads: int | None, backend: str,
                 job: Callable[..., Result], timeout: float | None) -> None:
        self.n = n
        self._ctx: Any = multiprocessing.get_context(mp_context)  # Spawn/ForkServer context
        self._args = (lp_threads, backend, job)
        self.timeout = timeout
        self._workers: list[_Worker] = []
        self._queue: deque[tuple[int, tuple, str | None]] = deque()
        self._done: list[Result] = []
        self._startup_deaths = 0
        self._closed = False
        self.pids: set[int] = set()  # every worker process this pool started
        for _ in range(n):
            self._spawn()

    # -- workers --------------------------------------------------------------
    def _spawn(self) -> None:
        parent, child = self._ctx.Pipe()
        proc = self._ctx.Process(target=_worker_main, args=(child, *self._args), name="shadelab-worker",
                                 daemon=True)
        proc.start()
        child.close()
        self.pids.add(proc.pid)
        self._workers.append(_Worker(proc, parent))

    def _retire(self, w: _Worker, error: BaseException | None) -> None:
        """Remove a dead (or to be killed) worker; its job, if any, fails with ``error``."""
        if w.proc.is_alive():
            w.proc.kill()
        w.proc.join()
        w.conn.close()
        self._workers.remove(w)
        if w.state == "busy":
            if w.out is not None:  # what it was writing when it stopped
                with contextlib.suppress(OSError):
                    _tmp_path(Path(w.out), w.proc.pid).unlink()
            assert w.index is not None
            self._done.append(Result(w.index, error=error, traceback=None,
                                     worker=f"{socket.gethostname()}:{w.proc.pid}"))
        elif w.state == "starting":
            self._startup_deaths += 1
            if self._startup_deaths >= self.STARTUP_DEATHS and not any(x.state != "starting" for x in self._workers):
                why = ShadelabError(f"worker processes die at start-up ({_how_it_ended(w.proc.exitcode)}, "
                                    f"{self._startup_deaths} in a row); their stderr says why")
                while self._queue:
                    index = self._queue.popleft()[0]
                    self._done.append(Result(index, error=why, worker="parent"))

    def _died(self, w: _Worker) -> None:
        w.proc.join(5.0)
        how = _how_it_ended(w.proc.exitcode)
        self._retire(w, WorkerDied(f"job {w.index}: its worker process (pid {w.proc.pid}) died while "
                                   f"rendering it ({how})"))

    def _read(self, w: _Worker) -> None:
        """Take every message waiting from ``w``; a closed pipe means it died."""
        try:
            while w.conn.poll():
                msg = w.conn.recv()
                if isinstance(msg, Result):
                    self._done.append(msg)
                    w.state, w.index, w.out, w.deadline = "idle", None, None, None
                elif isinstance(msg, tuple) and msg[:1] == ("ready",):
                    w.state = "idle"
                    self._startup_deaths = 0
        except (EOFError, OSError):
            self._died(w)

    def _dispatch(self) -> None:
        if self._closed:
            return
        busy = sum(w.state == "busy" for w in self._workers)
        while len(self._workers) < min(self.n, busy + len(self._queue)) and \
                self._startup_deaths < self.STARTUP_DEATHS:
            self._spawn()  # a replacement for a worker that died or was stopped
        for w in list(self._workers):
            if not self._queue:
                break
            if w.state != "idle":
                continue
            index, args, out = self._queue.popleft()
            try:
                w.conn.send((index, args))
            except (OSError, EOFError):  # died while idle: the job goes back, the worker is reaped
                self._queue.appendleft((index, args, out))
                self._read(w)
                if w in self._workers:
                    self._died(w)
                continue
            except Exception as exc:  # the job did not pickle
                self._done.append(Result(index, error=exc, traceback=_tb.format_exc(), worker="parent"))
                continue
            w.state, w.index, w.out = "busy", index, out
            w.deadline = None if self.timeout is None else time.monotonic() + self.timeout

    def submit(self, index: int, args: tuple, out: str | None) -> None:
        self._queue.append((index, args, out))
        self._dispatch()

    def poll(self) -> list[Result]:
        """Wait until a job finishes, fails or times out (or a worker becomes ready); the results so far."""
        self._dispatch()
        if not self._workers and self._queue:  # none left and none may be started: say so, do not spin
            why = ShadelabError(f"worker processes die at start-up ({self._startup_deaths} in a row); "
                                "their stderr says why")
            while self._queue:
                self._done.append(Result(self._queue.popleft()[0], error=why, worker="parent"))
        if not self._done and self._workers:
            objs: dict[Any, _Worker] = {}
            for w in self._workers:
                objs[w.conn] = w
                objs[w.proc.sentinel] = w
            deadlines = [w.deadline for w in self._workers if w.state == "busy" and w.deadline is not None]
            wait = None if not deadlines else max(0.0, min(deadlines) - time.monotonic())
            ready = _mpc.wait(list(objs), timeout=wait)
            for obj in ready:  # messages first: a worker may have sent its result and then exited
                w = objs[obj]
                if obj is w.conn and w in self._workers:
                    self._read(w)
            for obj in ready:
                w = objs[obj]
                if obj is w.proc.sentinel and w in self._workers:
                    self._read(w)
                    if w in self._workers:
                        self._died(w)
            now = time.monotonic()
            for w in list(self._workers):
                if w.state == "busy" and w.deadline is not None and now >= w.deadline:
                    self._read(w)  # its result may have arrived just in time
                    if w in self._workers and w.state == "busy":
                        self._retire(w, JobTimeout(
                            f"job {w.index}: ran past timeout={self.timeout:g} s; its worker process "
                            f"(pid {w.proc.pid}) was stopped"))
            self._dispatch()
        done, self._done = self._done, []
        return done

    def shutdown(self) -> None:
        """Stop every worker (a job still running is killed, not waited for) and reap them all."""
        if self._closed:
            return
        self._closed = True
        self._queue.clear()
        for w in self._workers:
            if w.state == "busy":
                w.proc.kill()
            else:
                with contextlib.suppress(OSError, EOFError, ValueError):
                    w.conn.send(None)
        for w in list(self._workers):
            w.proc.join(10.0)
            if w.proc.is_alive():
                w.proc.kill()
                w.proc.join()
            if w.state == "busy" and w.out is not None:
                with contextlib.suppress(OSError):
                    _tmp_path(Path(w.out), w.proc.pid).unlink()
            w.conn.close()
        self._workers.clear()
        self._done.clear()
