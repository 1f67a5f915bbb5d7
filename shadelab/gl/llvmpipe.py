"""llvmpipe's rasteriser threads: how many run in this process, and choosing them before the first context.

Mesa's llvmpipe rasterises each frame on a pool of threads (named ``llvmpipe-0``,
``llvmpipe-1``, ...) that it starts when it creates its screen, i.e. with the
process's first llvmpipe context (EGL or OSMesa), reading ``LP_NUM_THREADS``
then (default: one thread per CPU; Mesa 22.3 caps it at 32).  The screen, and
its threads, outlive the contexts made on it, so the setting is process-wide
and fixed from the first context on.

:func:`set_raster_threads` asks for a thread count for the contexts shadelab
creates: :func:`shadelab.create_context` (and so every ``Renderer``) puts
``LP_NUM_THREADS`` into the environment only while it creates the native
context and restores the environment right after, so child processes (the
workers of :func:`shadelab.render_many`) do not inherit it.  It must be called
before the first context of the process; it refuses (``ShadelabError``) once
shadelab has made a context or llvmpipe threads already run (another GL
library made a screen), and when the user's own ``LP_NUM_THREADS`` says
something else (the user's setting wins).  On a GPU driver the variable means
nothing, so the call changes nothing there.  The thread count never changes
an image: llvmpipe rasterises the same tiles with the same code whichever
thread takes them (``tests/test_raster_threads.py`` compares images across
counts).  What it changes is speed: docs/BENCHMARKS.md, "Streaming many frames".
"""

from __future__ import annotations

import contextlib
import numbers
import os
import re
from collections.abc import Iterator

from ..errors import InvalidArgumentError, ShadelabError

__all__ = ["set_raster_threads", "raster_threads", "MAX_RASTER_THREADS", "LP_ENV"]

LP_ENV = "LP_NUM_THREADS"
#: Mesa 22.3's ``LP_MAX_THREADS``: llvmpipe starts at most this many rasteriser threads.
MAX_RASTER_THREADS = 32
_THREAD_NAME = re.compile(r"llvmpipe-\d+$")

# what set_raster_threads asked for (None: nothing) and whether shadelab has created a context yet
_requested: list[int | None] = [None]
_contexts_made: list[bool] = [False]


def raster_threads() -> int | None:
    """Count the llvmpipe rasteriser threads running in this process.

    Returns
    -------
    int or None
        The number of threads named ``llvmpipe-N`` (0 before the first llvmpipe
        context, with ``LP_NUM_THREADS=0``, or on a GPU driver); None where
        ``/proc/self/task`` cannot be read (not Linux).
    """
    try:
        tids = os.listdir("/proc/self/task")
    except OSError:
        return None
    n = 0
    for tid in tids:
        try:
            with open(f"/proc/self/task/{tid}/comm", encoding="utf-8", errors="replace") as fh:
                name = fh.read().strip()
        except OSError:  # the thread ended meanwhile
            continue
        n += bool(_THREAD_NAME.match(name))
    return n


def check_raster_threads(threads: object, name: str = "threads") -> int:
    """``threads`` as an int in ``0 .. MAX_RASTER_THREADS``, or an :class:`InvalidArgumentError` naming ``name``."""
    if isinstance(threads, bool) or not isinstance(threads, numbers.Integral):
        raise InvalidArgumentError(
            f"{name}: expected an integer from 0 to {MAX_RASTER_THREADS} (llvmpipe rasteriser threads; "
            f"0 rasterises on the calling thread), got {threads!r} of type {type(threads).__name__}")
    value = int(threads)
    if not 0 <= value <= MAX_RASTER_THREADS:
        raise InvalidArgumentError(
            f"{name}: expected an integer from 0 to {MAX_RASTER_THREADS} (llvmpipe rasteriser threads; "
            f"Mesa starts at most {MAX_RASTER_THREADS}), got {value}")
    return value


def set_raster_threads(threads: int) -> None:
    """Choose how many threads llvmpipe rasterises with, for every context shadelab creates in this process.

    Call it before the first :class:`~shadelab.Renderer` or :func:`~shadelab.create_context`
    of the process: llvmpipe starts its threads with its first context and keeps them.
    On a GPU driver it changes nothing; images are the same for every count.

    Parameters
    ----------
    threads : int
        Rasteriser threads, 0 to 32 (``LP_NUM_THREADS``; 0 rasterises on the thread
        that flushes).  llvmpipe's default is one per CPU.

    Raises
    ------
    InvalidArgumentError
        ``threads`` is not an integer from 0 to 32 (checked first: nothing changes).
    ShadelabError
        Too late or overridden: shadelab already created a context in this process
        (with another count), llvmpipe threads already run (another GL library
        started llvmpipe), or the environment sets ``LP_NUM_THREADS`` to another
        value (the user's setting is kept).

    Examples
    --------
    >>> import shadelab
    >>> shadelab.set_raster_threads(4)   # doctest: +SKIP
    >>> shadelab.Renderer((512, 512)).info.raster_threads   # doctest: +SKIP
    4
    """
    value = check_raster_threads(threads)
    env = os.environ.get(LP_ENV)
    if env is not None and env.strip() != str(value):
        raise ShadelabError(
            f"set_raster_threads({value}): the environment already sets {LP_ENV}={env!r}, which llvmpipe "
            f"reads instead; unset {LP_ENV} to choose the count here, or leave the environment's setting")
    if _contexts_made[0]:
        if _requested[0] == value or (_requested[0] is None and env is not None):
            return
        raise ShadelabError(
            f"set_raster_threads({value}): shadelab already created an OpenGL context in this process, and "
            "llvmpipe keeps the rasteriser threads it started with its first context; call "
            "set_raster_threads before the first Renderer / create_context, or in a new process")
    running = raster_threads()
    if running:
        raise ShadelabError(
            f"set_raster_threads({value}): {running} llvmpipe rasteriser threads already run in this process "
            "(another GL library created an llvmpipe context first), and llvmpipe keeps them; call "
            "set_raster_threads before any GL context is created, or in a new process")
    _requested[0] = value


def requested() -> int | None:
    """The count :func:`set_raster_threads` asked for (None: llvmpipe's default or the user's environment)."""
    return _requested[0]


@contextlib.contextmanager
def applied() -> Iterator[None]:
    """Around the creation of a native context: ``LP_NUM_THREADS`` as asked, only while it is made.

    The user's own ``LP_NUM_THREADS`` is never touched.  Marks that shadelab has made a context.
    """
    value = _requested[0]
    put = value is not None and LP_ENV not in os.environ
    if put:
        os.environ[LP_ENV] = str(value)
    try:
        yield
    finally:
        if put:
            os.environ.pop(LP_ENV, None)
        _contexts_made[0] = True
