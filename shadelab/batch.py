"""Render many scenes on any ``concurrent.futures.Executor``.

::

    import shadelab as sl

    scene = sl.Scene.load("examples/torus.toml")
    jobs = [(scene, {"camera.eye": [3 * math.sin(a), 1.5, 3 * math.cos(a)]}) for a in angles]
    for r in sl.render_many(jobs, workers=2, output_dir="frames"):
        print(r.index, r.path, r.error)

By default the jobs run on a local process pool (``spawn`` context: a worker
never inherits a GL context by ``fork``).  Each worker creates one
:class:`~shadelab.Renderer` the first time it needs one and reuses it (its
context, compiled programs and mesh buffers) for every later job; llvmpipe's
raster threads are split across the workers (``LP_NUM_THREADS = cores //
workers``).  Any other executor works the same way, including Dask
distributed's ``client.get_executor()`` (the ``dask`` extra) for running on
a cluster: the workers need shadelab installed, and mesh files and
``output_dir`` must be reachable from them under the same paths.

Jobs travel as the scene's dictionary form (plain data), overrides applied
in the parent; a job that fails (a bad override, a mesh file that is
missing, a GL error) comes back as a :class:`Result` with ``error`` set and
the others carry on.

Faults are contained (see docs/SCENES.md, "Faults"): with the default local
pool a worker process that dies (a crash, the OOM killer, ``kill -9``) fails
only the job it was running (:class:`WorkerDied`) and is replaced; a job
running past ``timeout`` seconds has its worker stopped (:class:`JobTimeout`)
and is replaced likewise; a frame that cannot be written (a full or
read-only disk) fails that job (:class:`OutputError`).  Frames are written to
a temporary name and renamed, so a file with a frame's name is always whole.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import hashlib
import math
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
from typing import Any, Callable, Collection, Iterable, Iterator, Mapping

from .errors import InvalidArgumentError, ShadelabError
from .frame import Frame
from .scene import Scene, apply_overrides

__all__ = ["render_many", "Result", "BatchResults", "JobError", "WorkerDied", "JobTimeout", "OutputError",
           "lp_threads_for", "turntable_jobs"]

_FORMATS = ("png", "npy")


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
        return self.error is None


# ----------------------------------------------------------------------------- worker side

_local = threading.local()


def lp_threads_for(workers: int, cores: int | None = None) -> int:
    """llvmpipe raster threads per worker: ``max(1, cores // workers)``."""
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
    """This thread's renderer (one per reversed-Z setting), created on first use and kept."""
    rs = getattr(_local, "renderers", None)
    if rs is None:
        rs = _local.renderers = {}
    entry = rs.get((reversed_z, backend))
    if entry is None:
        from .renderer import Renderer

        entry = rs[(reversed_z, backend)] = [Renderer((64, 64), backend=backend, reversed_z=reversed_z), 0]
    return entry


def _lp_env() -> int | None:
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


def _run_job(index: int, scene_dict: dict, base_dir: str | None, out_path: str | None,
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
                      _lp_env(), entry[1], nbytes, digest)
    except Exception as exc:  # a failing job reports, the batch goes on
        return Result(index, None, None, _portable(exc), _tb.format_exc(), worker,
                      time.perf_counter() - t0, _max_rss(), _lp_env())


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


class _ProcessPool:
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


# ----------------------------------------------------------------------------- parent side

def _wire(job: Any) -> tuple[dict, str | None]:
    """A job -> (scene dict with overrides applied, base_dir)."""
    overrides: Mapping[str, Any] | None = None
    if isinstance(job, (tuple, list)):
        if len(job) != 2:
            raise InvalidArgumentError(f"expected a Scene or (Scene, overrides), got a {len(job)}-tuple")
        job, overrides = job
        if overrides is not None and not isinstance(overrides, Mapping):
            raise InvalidArgumentError(f"overrides: expected a dict of key path -> value, got {type(overrides).__name__}")
    if isinstance(job, Scene):
        d = job._to_dict(full=bool(overrides), arrays="numpy")  # noqa: SLF001
        base = job.base_dir
    elif isinstance(job, Mapping):
        d, base = dict(job), None
    else:
        raise InvalidArgumentError(f"expected a Scene, a scene dict or (Scene, overrides), got {type(job).__name__}")
    if overrides:
        d = apply_overrides(d, overrides)
    return d, (None if base is None else os.path.abspath(base))


class BatchResults(Iterator[Result]):
    """The iterator :func:`render_many` returns: results as they are ready.

    At most ``max_in_flight`` jobs are submitted or waiting to be yielded at
    any time, so ``jobs`` may be a long (lazy) iterable.  ``total`` is
    ``len(jobs)`` when it has one.  Closing it (or leaving a ``with`` block,
    or exhausting it) cancels what has not started and shuts down the pool
    it created (a job still running there is killed, not waited for, and
    every worker process is joined); an executor that was passed in is left
    running.
    """

    def __init__(self, jobs: Iterable[Any], executor: cf.Executor | None, *, workers: int | None,
                 ordered: bool, output_dir: str | os.PathLike | None, fmt: str, name: str,
                 max_in_flight: int | None, lp_threads: int | None, backend: str,
                 mp_context: str, timeout: float | None = None, skip: Collection[int] | None = None,
                 _job: Callable[..., Result] | None = None) -> None:
        if fmt not in _FORMATS:
            raise InvalidArgumentError(f"fmt: expected one of {', '.join(map(repr, _FORMATS))}, got {fmt!r}")
        if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
            raise InvalidArgumentError(f"workers: expected an integer >= 1, got {workers!r}")
        if executor is not None and not isinstance(executor, cf.Executor):
            raise InvalidArgumentError(
                f"executor: expected a concurrent.futures.Executor (e.g. dask's client.get_executor()), "
                f"got {type(executor).__name__}")
        try:
            distinct = name.format(index=0) != name.format(index=1)
        except (KeyError, IndexError, ValueError, AttributeError) as exc:
            raise InvalidArgumentError(f"name: expected a format string using {{index}}, got {name!r} ({exc})") from None
        if not distinct:  # every job would write (and race on) the same file
            raise InvalidArgumentError(f"name: expected a format string using {{index}}, got {name!r}")
        for arg, v in (("max_in_flight", max_in_flight), ("lp_threads", lp_threads)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise InvalidArgumentError(f"{arg}: expected an integer >= 1 or None, got {v!r}")
        if timeout is not None:
            if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not math.isfinite(timeout) \
                    or timeout <= 0:
                raise InvalidArgumentError(f"timeout: expected a number of seconds > 0 or None, got {timeout!r}")
            if executor is not None:
                raise InvalidArgumentError(
                    "timeout: needs the local pool (executor=None); a job running on another executor "
                    f"cannot be stopped, got executor={type(executor).__name__}")
        self._skip = frozenset(int(i) for i in skip) if skip else frozenset()
        self.total = len(jobs) if hasattr(jobs, "__len__") else None  # type: ignore[arg-type]
        if self.total is not None and self._skip:
            self.total -= sum(1 for i in self._skip if 0 <= i < self.total)
        self.ordered = bool(ordered)
        self.output_dir = None if output_dir is None else Path(output_dir).resolve()
        self.fmt, self.name = fmt, name
        self.backend = backend
        self.timeout = None if timeout is None else float(timeout)
        self._own = executor is None
        if self.output_dir is not None:  # before any worker starts
            try:
                self.output_dir.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise InvalidArgumentError(f"output_dir: cannot create {self.output_dir}: {exc}") from None
        self._pool: _ProcessPool | None = None
        self.executor: cf.Executor | None
        if self._own:
            n = workers or min(os.cpu_count() or 1, self.total or os.cpu_count() or 1) or 1
            self.workers: int | None = n
            self.lp_threads: int | None = lp_threads or _lp_env() or lp_threads_for(n)
            self.executor = None
            self._pool = _ProcessPool(n, mp_context, self.lp_threads, backend, _job or _run_job, self.timeout)
        else:
            self.workers = workers
            self.lp_threads = lp_threads or (lp_threads_for(workers) if workers else None)
            self.executor = executor
        self.max_in_flight = max_in_flight or 4 * (self.workers or 16)
        self._jobs = enumerate(iter(jobs))
        self._exhausted = False
        self._pending: dict[cf.Future, int] = {}
        self._running: set[int] = set()  # submitted to the local pool, not yet back
        self._ready: dict[int, Result] = {}
        self._next = 0
        self._closed = False
        self._fill()

    # -- submission -----------------------------------------------------------
    def _out_path(self, index: int) -> str | None:
        if self.output_dir is None:
            return None
        return str(self.output_dir / f"{self.name.format(index=index)}.{self.fmt}")

    def _fill(self) -> None:
        while not self._exhausted and len(self._pending) + len(self._running) + len(self._ready) < self.max_in_flight:
            try:
                index, job = next(self._jobs)
            except StopIteration:
                self._exhausted = True
                break
            if index in self._skip:
                continue
            try:
                d, base = _wire(job)
            except Exception as exc:
                self._ready[index] = Result(index, error=exc, traceback=_tb.format_exc(), worker="parent")
                continue
            out = self._out_path(index)
            if self._pool is not None:
                self._pool.submit(index, (d, base, out, self.lp_threads, self.backend), out)
                self._running.add(index)
                continue
            try:
                assert self.executor is not None
                fut = self.executor.submit(_run_job, index, d, base, out, self.lp_threads, self.backend)
            except Exception as exc:  # e.g. a broken pool
                self._ready[index] = Result(index, error=exc, traceback=_tb.format_exc(), worker="parent")
                continue
            self._pending[fut] = index

    def _collect(self, fut: cf.Future) -> None:
        index = self._pending.pop(fut)
        try:
            res = fut.result()
        except BaseException as exc:  # the worker died, the future was cancelled, ...
            res = Result(index, error=exc, traceback="".join(_tb.format_exception(exc)), worker=None)
        if not isinstance(res, Result):
            res = Result(index, error=JobError(f"worker returned {type(res).__name__}, not a Result"))
        self._ready[index] = res

    def _wait(self, head: int | None) -> None:
        if self._pool is not None:
            for res in self._pool.poll():
                self._running.discard(res.index)
                self._ready[res.index] = res
            return
        futs = list(self._pending)
        if head is not None:
            futs = [f for f, i in self._pending.items() if i == head] or futs
        done, _ = cf.wait(futs, return_when=cf.FIRST_COMPLETED)
        for f in done:
            if f in self._pending:
                self._collect(f)
        # harvest everything else that is already finished, cheaply
        for f in [f for f in self._pending if f.done()]:
            self._collect(f)

    # -- iteration ------------------------------------------------------------
    def __iter__(self) -> "BatchResults":
        return self

    def __next__(self) -> Result:
        if self._closed:
            raise StopIteration
        while True:
            if self.ordered:
                while self._next in self._skip:
                    self._next += 1
                if self._next in self._ready:
                    res = self._ready.pop(self._next)
                    self._next += 1
                    self._fill()
                    return res
            elif self._ready:
                res = self._ready.pop(min(self._ready))
                self._fill()
                return res
            if not self._pending and not self._running:
                self._fill()
                if not self._pending and not self._running and not self._ready:
                    self.close()
                    raise StopIteration
                continue
            self._wait(self._next if self.ordered else None)

    def close(self) -> None:
        """Cancel jobs not yet started and shut down the pool this batch created (killing running jobs)."""
        if self._closed:
            return
        self._closed = True
        for f in self._pending:
            f.cancel()
        if self._pool is not None:
            self._pool.shutdown()

    def __enter__(self) -> "BatchResults":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            if not self._closed and self._pool is not None:
                self._closed = True
                self._pool.shutdown()
        except Exception:
            pass


def render_many(jobs: Iterable[Any], executor: cf.Executor | None = None, *, workers: int | None = None,
                ordered: bool = True, output_dir: str | os.PathLike | None = None, fmt: str = "png",
                name: str = "{index:05d}", max_in_flight: int | None = None, lp_threads: int | None = None,
                backend: str = "auto", mp_context: str = "spawn", progress: bool = False,
                timeout: float | None = None, skip: Collection[int] | None = None,
                _job: Callable[..., Result] | None = None) -> BatchResults:
    """Render many scenes; returns an iterator of :class:`Result` (work starts at once).

    Parameters
    ----------
    jobs : iterable
        Each a :class:`~shadelab.Scene`, a scene dict (the file form), or a
        ``(scene, overrides)`` pair, ``overrides`` a dict of key path ->
        value (``{"camera.eye": [0, 1, 4], "effect.diffuse_color": [1, 0, 0]}``;
        see :func:`shadelab.scene.apply_overrides`).
    executor : concurrent.futures.Executor, optional
        Where to run.  None: a local process pool of ``workers`` processes
        (default: the number of cores), shut down when the results are
        exhausted or :meth:`BatchResults.close` is called.  Dask:
        ``distributed.Client(address).get_executor()``.
    ordered : bool
        True: results in job order; False: as they complete.
    output_dir : path, optional
        Write each frame there from the worker (``name.format(index=i)`` +
        ``.png`` or ``.npy`` by ``fmt``) and return only its ``path``; the
        folder must be reachable from the workers.
    max_in_flight : int
        Jobs submitted but not yet yielded (default 4 per worker, 64 for an
        executor of unknown size).
    lp_threads : int
        ``LP_NUM_THREADS`` for the workers; default: an ``LP_NUM_THREADS``
        already in the environment, else ``cores // workers``.  With a
        foreign executor it is only set when ``workers`` is given (and only
        in workers whose environment has none).
    backend : passed to each worker's Renderer.
    mp_context : "spawn" (default) or "forkserver"; never "fork" (unsafe after GL init).
    progress : show a tqdm progress bar (the ``progress`` extra).
    timeout : float, optional
        Seconds a job may run in its worker (local pool only).  Past it the
        worker process is killed, the job comes back with a :class:`JobTimeout`
        error and a fresh worker takes the next job.
    skip : collection of int, optional
        Indices of jobs not to run (already done, e.g. by an earlier run); they
        are neither rendered nor yielded, and the others keep their indices
        (and so their file names).

    With the local pool, a worker process that dies fails only the job it was
    running (:class:`WorkerDied`, naming the signal or exit code) and is
    replaced; a frame that cannot be written fails its job
    (:class:`OutputError`).  Frames are written under a temporary name and
    renamed into place, so no file under a frame's name is ever partial.
    ``_job`` (tests only) replaces the function a worker runs for each job:
    a picklable ``f(index, *args) -> Result`` that may wrap ``_run_job``.
    """
    if mp_context not in ("spawn", "forkserver"):
        raise InvalidArgumentError(f"mp_context: expected 'spawn' or 'forkserver', got {mp_context!r}")
    if progress:
        _tqdm()  # fail before any worker starts when the extra is missing
    if _job is not None and executor is not None:
        raise InvalidArgumentError("_job: only with the local pool (executor=None)")
    res = BatchResults(jobs, executor, workers=workers, ordered=ordered, output_dir=output_dir, fmt=fmt,
                       name=name, max_in_flight=max_in_flight, lp_threads=lp_threads, backend=backend,
                       mp_context=mp_context, timeout=timeout, skip=skip, _job=_job)
    if progress:
        return _with_progress(res)  # type: ignore[return-value]
    return res


def _tqdm():
    try:
        from tqdm import tqdm
    except ImportError:
        raise ImportError("a progress bar needs tqdm: pip install 'shadelab[progress]'") from None
    return tqdm


class _Progress(Iterator[Result]):
    def __init__(self, inner: BatchResults, bar: Any) -> None:
        self.inner, self.bar = inner, bar
        self.total = inner.total

    def __iter__(self):
        return self

    def __next__(self) -> Result:
        try:
            r = next(self.inner)
        except StopIteration:
            self.bar.close()
            raise
        self.bar.update(1)
        return r

    def close(self) -> None:
        self.bar.close()
        self.inner.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _with_progress(res: BatchResults, **kw: Any) -> _Progress:
    tqdm = _tqdm()
    bar = tqdm(total=res.total, unit="frame", desc="render", **kw)
    return _Progress(res, bar)


def turntable_jobs(scene: Scene, frames: int, degrees: float = 360.0) -> list[tuple[Scene, dict[str, Any]]]:
    """Jobs orbiting the camera's eye around its target, about its ``up`` axis.

    Frame ``i`` turns the eye by ``degrees * i / frames`` (so a full turn
    loops without repeating the first frame); pass the result to
    :func:`render_many`.
    """
    import numpy as np

    from .transforms import rotation

    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
        raise InvalidArgumentError(f"frames: expected an integer >= 1, got {frames!r}")
    if not isinstance(scene, Scene):
        raise InvalidArgumentError(f"scene: expected a shadelab.Scene, got {type(scene).__name__}")
    cam = scene.camera
    target = np.asarray(cam.target, dtype=np.float64)
    v = np.append(np.asarray(cam.eye, dtype=np.float64) - target, 0.0)
    jobs = []
    for i in range(frames):
        eye = (v @ rotation(cam.up, degrees * i / frames))[:3] + target
        jobs.append((scene, {"camera.eye": [float(x) for x in eye]}))
    return jobs
