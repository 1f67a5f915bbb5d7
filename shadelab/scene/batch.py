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
import math
import numbers
import os
import traceback as _tb
from pathlib import Path
from typing import Any, Callable, Collection, Iterable, Iterator, Mapping

import numpy as np

from .._validate import show
from ..errors import InvalidArgumentError, LimitExceededError
from .model import Scene
from .overrides import apply_overrides
from .workers import (
    FORMATS,
    JobError,
    JobTimeout,
    OutputError,
    ProcessPool,
    Result,
    WorkerDied,
    lp_env,
    lp_threads_for,
    run_job,
)

__all__ = ["render_many", "Result", "BatchResults", "JobError", "WorkerDied", "JobTimeout", "OutputError",
           "lp_threads_for", "turntable_jobs"]

# ----------------------------------------------------------------------------- parent side

def _wire(job: Any) -> tuple[dict, str | None]:
    """A job -> (scene dict with overrides applied, base_dir)."""
    overrides: Mapping[str, Any] | None = None
    if isinstance(job, (tuple, list)):
        if len(job) != 2:
            raise InvalidArgumentError(f"expected a Scene or (Scene, overrides), got a {len(job)}-tuple")
        job, overrides = job
        if overrides is not None and not isinstance(overrides, Mapping):
            raise InvalidArgumentError(
                f"overrides: expected a dict of key path -> value, got {type(overrides).__name__}")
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
        if fmt not in FORMATS:
            raise InvalidArgumentError(f"fmt: expected one of {', '.join(map(repr, FORMATS))}, got {fmt!r}")
        workers = _count("workers", workers, "")
        if workers is not None and executor is None and workers > _max_local_workers():
            raise LimitExceededError(
                f"workers: at most {MAX_WORKERS_PER_CPU} per CPU in the local pool (os.cpu_count()="
                f"{os.cpu_count()}: {_max_local_workers()}), each a process with its own GL context; got {workers}")
        if output_dir is not None and not isinstance(output_dir, (str, os.PathLike)):
            raise InvalidArgumentError(f"output_dir: expected a folder path or None, got {show(output_dir)}")
        if executor is not None and not isinstance(executor, cf.Executor):
            raise InvalidArgumentError(
                f"executor: expected a concurrent.futures.Executor (e.g. dask's client.get_executor()), "
                f"got {type(executor).__name__}")
        try:
            distinct = name.format(index=0) != name.format(index=1)
        except (KeyError, IndexError, ValueError, AttributeError) as exc:
            raise InvalidArgumentError(
                f"name: expected a format string using {{index}}, got {name!r} ({exc})") from None
        if not distinct:  # every job would write (and race on) the same file
            raise InvalidArgumentError(f"name: expected a format string using {{index}}, got {name!r}")
        max_in_flight = _count("max_in_flight", max_in_flight)
        lp_threads = _count("lp_threads", lp_threads)
        if timeout is not None:
            if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not math.isfinite(timeout) \
                    or timeout <= 0:
                raise InvalidArgumentError(f"timeout: expected a number of seconds > 0 or None, got {timeout!r}")
            if executor is not None:
                raise InvalidArgumentError(
                    "timeout: needs the local pool (executor=None); a job running on another executor "
                    f"cannot be stopped, got executor={type(executor).__name__}")
        self._skip = _skip_set(skip)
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
        self._pool: ProcessPool | None = None
        self.executor: cf.Executor | None
        if self._own:
            n = workers or min(os.cpu_count() or 1, self.total or os.cpu_count() or 1) or 1
            self.workers: int | None = n
            self.lp_threads: int | None = lp_threads or lp_env() or lp_threads_for(n)
            self.executor = None
            self._pool = ProcessPool(n, mp_context, self.lp_threads, backend, _job or run_job, self.timeout)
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
                fut = self.executor.submit(run_job, index, d, base, out, self.lp_threads, self.backend)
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


#: The local pool's limit: this many worker processes per CPU (``workers`` above it is refused).
MAX_WORKERS_PER_CPU = 4


def _max_local_workers() -> int:
    """The most ``workers`` the local pool starts: :data:`MAX_WORKERS_PER_CPU` per CPU.

    Returns
    -------
    int
        ``MAX_WORKERS_PER_CPU * os.cpu_count()``.
    """
    return MAX_WORKERS_PER_CPU * (os.cpu_count() or 1)


def _count(name: str, value: Any, none: str = " or None") -> int | None:
    """A count setting: None or an integer >= 1 (a NumPy integer too; a bool is not one)."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or int(value) < 1:
        raise InvalidArgumentError(f"{name}: expected an integer >= 1{none}, got {show(value)}")
    return int(value)


def _skip_set(skip: Any) -> frozenset[int]:
    """``skip``: None or a collection of job indices (integers)."""
    if skip is None:
        return frozenset()
    if isinstance(skip, (str, bytes, Mapping)) or not isinstance(skip, Iterable):
        raise InvalidArgumentError(f"skip: expected a collection of job indices (integers), got {show(skip)}")
    items = list(skip)
    bad = [i for i in items if isinstance(i, (bool, np.bool_)) or not isinstance(i, numbers.Integral)]
    if bad:
        raise InvalidArgumentError(f"skip: expected job indices (integers), got {show(bad[0])} among them")
    return frozenset(int(i) for i in items)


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
    workers : int, optional
        The local pool's processes (default: the number of cores).
    ordered : bool
        True: results in job order; False: as they complete.
    output_dir : path, optional
        Write each frame there from the worker (``name.format(index=i)`` +
        ``.png`` or ``.npy`` by ``fmt``) and return only its ``path``; the
        folder must be reachable from the workers.
    fmt : {"png", "npy"}
        The format of the written frames.
    name : str
        The file stem of frame ``i``: ``name.format(index=i)``.
    max_in_flight : int
        Jobs submitted but not yet yielded (default 4 per worker, 64 for an
        executor of unknown size).
    lp_threads : int
        ``LP_NUM_THREADS`` for the workers; default: an ``LP_NUM_THREADS``
        already in the environment, else ``cores // workers``.  With a
        foreign executor it is only set when ``workers`` is given (and only
        in workers whose environment has none).
    backend : str
        Passed to each worker's Renderer.
    mp_context : {"spawn", "forkserver"}
        How the local pool starts its workers; never "fork" (unsafe after GL init).
    progress : bool
        Show a tqdm progress bar (the ``progress`` extra).
    timeout : float, optional
        Seconds a job may run in its worker (local pool only).  Past it the
        worker process is killed, the job comes back with a :class:`JobTimeout`
        error and a fresh worker takes the next job.
    skip : collection of int, optional
        Indices of jobs not to run (already done, e.g. by an earlier run); they
        are neither rendered nor yielded, and the others keep their indices
        (and so their file names).
    _job : callable, optional
        Tests only: replaces the function a worker runs for each job, a picklable
        ``f(index, *args) -> Result`` that may wrap ``_run_job``.

    Returns
    -------
    BatchResults
        An iterator of :class:`Result`, one per job not skipped (a failed job's carries its error).

    Raises
    ------
    InvalidArgumentError
        When a setting is not valid (before any worker starts); a bad job fails only its own result.
    ImportError
        With ``progress=True`` when tqdm is not installed.

    Notes
    -----
    With the local pool, a worker process that dies fails only the job it was
    running (:class:`WorkerDied`, naming the signal or exit code) and is
    replaced; a frame that cannot be written fails its job
    (:class:`OutputError`).  Frames are written under a temporary name and
    renamed into place, so no file under a frame's name is ever partial.
    ``_job`` (tests only) replaces the function a worker runs for each job:
    a picklable ``f(index, *args) -> Result`` that may wrap ``run_job``.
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

    from ..transforms import rotation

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
