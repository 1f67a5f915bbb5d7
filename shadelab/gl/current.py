"""Which GL context is current: shadelab's per-thread record, the EGL calls that ask, and the foreign-context rule.

Split out of ``shadelab/gl/context.py`` (issue 11).  GL's current context is per-thread state;
:data:`CURRENT` mirrors it for shadelab's contexts (``context``: a weak reference to the current
:class:`~shadelab.gl.context.Context`; ``binds``: how often one was made current), so that
``Context.ensure_current`` is cheap.  A context current on entry that shadelab did not make (raw
moderngl, another library: its native handle is not in :data:`OWN_EGL`) is *foreign*;
:func:`keeps_foreign_context` makes it current again when a shadelab call that bound its own
context returns (docs/HARD_CASES.md: other GL code in the same thread).
"""

from __future__ import annotations

import ctypes
import functools
import os
import sys
import threading
from typing import Any

__all__ = ["EGL_LIBRARY_ENV", "CURRENT", "EGL_DRAW", "EGL_READ", "EGL_CONFIG_ID", "EglApi", "EGL_APIS", "OWN_EGL",
           "RELEASED_EGL", "EGL_MADE", "egl_api",
           "foreign_egl", "restore_egl", "keeps_foreign_context", "egl_library", "system_egl"]

EGL_LIBRARY_ENV = "SHADELAB_EGL_LIBRARY"

# Which shadelab Context is current on each thread (GL's current context is
# per-thread state; this mirrors it so that ensure_current() is cheap).
CURRENT = threading.local()

#: EGL_DRAW and EGL_READ, the surfaces eglGetCurrentSurface reports.
EGL_DRAW, EGL_READ = 0x3059, 0x305A
#: EGL_CONFIG_ID, the attribute :meth:`EglApi.is_live` asks a context for.
EGL_CONFIG_ID = 0x3028


class EglApi:
    """The few EGL calls that say (and restore) which context is current, from one libEGL."""

    def __init__(self, lib: ctypes.CDLL) -> None:
        vp = ctypes.c_void_p
        self.get_current_context = lib.eglGetCurrentContext
        self.get_current_context.restype, self.get_current_context.argtypes = vp, []
        self.get_current_display = lib.eglGetCurrentDisplay
        self.get_current_display.restype, self.get_current_display.argtypes = vp, []
        self.get_current_surface = lib.eglGetCurrentSurface
        self.get_current_surface.restype, self.get_current_surface.argtypes = vp, [ctypes.c_int]
        self.make_current = lib.eglMakeCurrent
        self.make_current.restype, self.make_current.argtypes = ctypes.c_uint, [vp, vp, vp, vp]
        self.query_context = lib.eglQueryContext
        self.query_context.restype = ctypes.c_uint
        self.query_context.argtypes = [vp, vp, ctypes.c_int, ctypes.POINTER(ctypes.c_int)]
        self.get_error = lib.eglGetError
        self.get_error.restype, self.get_error.argtypes = ctypes.c_int, []

    def is_live(self, display: int, context: int) -> bool:
        """Whether ``context`` is a context of ``display`` that was not destroyed (``eglQueryContext`` answers).

        A context destroyed while it was current stays current until it is unbound, but EGL no
        longer knows it as a context of the display: the query fails (EGL_BAD_CONTEXT, cleared here).
        """
        value = ctypes.c_int()
        if self.query_context(display, context, EGL_CONFIG_ID, ctypes.byref(value)):
            return True
        self.get_error()   # clear EGL_BAD_CONTEXT: the thread's EGL error is the user's
        return False


EGL_APIS: dict[str, EglApi | None] = {}
# Native handles (EGLContext) of the live EGL contexts shadelab made: any other
# current EGL context is a foreign one.
OWN_EGL: set[int] = set()
# Native handles of shadelab contexts since released.  EGL defers destroying a
# context that is still current, so after Renderer.release() the released one
# may stay current on the thread: it is not a foreign context to restore.  Once
# destroyed, its handle (a heap address in Mesa) may be given to a context made
# later, by anyone: foreign_egl() asks EGL whether such a handle is a live context.
RELEASED_EGL: set[int] = set()
# The libEGL of the newest EGL context shadelab made: the per-frame foreign-context
# check asks it without reading the environment (os.environ costs ~4 us a call here).
EGL_MADE: list[EglApi] = []


def egl_api() -> EglApi | None:
    """The libEGL that glcontext uses (``SHADELAB_EGL_LIBRARY`` or the system one), None if it cannot load."""
    path = egl_library()[0]
    if path not in EGL_APIS:
        try:
            EGL_APIS[path] = EglApi(ctypes.CDLL(path))
        except (OSError, AttributeError):
            EGL_APIS[path] = None
    return EGL_APIS[path]


def foreign_egl() -> tuple[int, int, int, int] | None:
    """``(display, draw, read, context)`` of the thread's current EGL context when shadelab did not make it."""
    egl = EGL_MADE[0] if EGL_MADE else egl_api()
    if egl is None:
        return None
    current = egl.get_current_context()
    if not current or current in OWN_EGL:
        return None
    display = egl.get_current_display()
    if current in RELEASED_EGL:
        if not egl.is_live(display, current):
            return None   # the released shadelab context, still current: not foreign
        # a context made since, at the address of one shadelab released (and EGL freed): foreign
        RELEASED_EGL.discard(current)
    return (display, egl.get_current_surface(EGL_DRAW), egl.get_current_surface(EGL_READ), current)


def restore_egl(saved: tuple[int, int, int, int] | None) -> None:
    """Make the foreign EGL context that :func:`foreign_egl` saw current again (no-op for None)."""
    if saved is None:
        return
    egl = EGL_MADE[0] if EGL_MADE else egl_api()
    if egl is None:
        return
    display, draw, read, context = saved
    # Unbind first: after an OSMesa context took over Mesa's dispatch, EGL still
    # records the foreign context as current and would skip a plain rebind.
    egl.make_current(display, None, None, None)
    egl.make_current(display, draw, read, context)
    CURRENT.context = None  # shadelab's context is no longer current on this thread


def keeps_foreign_context(method: Any) -> Any:
    """Decorate a method doing GL work so that a foreign EGL context current on entry is current on exit.

    During interpreter shutdown (``sys.is_finalizing()``) the method is not run: the process exit frees
    the GL objects, and this module's globals may already be None (a weak-reference callback dropping
    a GPU mesh then ran into them and printed "Exception ignored ... TypeError").

    Parameters
    ----------
    method : callable
        The method doing GL work.

    Returns
    -------
    callable
        The wrapped method.
    """
    finalizing = sys.is_finalizing   # bound now: at shutdown the name ``sys`` may be None here

    @functools.wraps(method)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if finalizing():
            return None
        saved = foreign_egl()
        if saved is None:
            return method(*args, **kwargs)
        binds = getattr(CURRENT, "binds", 0)
        try:
            return method(*args, **kwargs)
        finally:
            if getattr(CURRENT, "binds", 0) != binds:  # shadelab made a context current meanwhile
                restore_egl(saved)

    return wrapper


def egl_library() -> tuple[str, str]:
    """The libEGL to load and where that choice came from (``SHADELAB_EGL_LIBRARY`` or the system one)."""
    env = os.environ.get(EGL_LIBRARY_ENV)
    if env:
        return env, f" (from {EGL_LIBRARY_ENV})"
    return system_egl(), ""


@functools.lru_cache(maxsize=None)
def system_egl() -> str:
    """The system's libEGL: ``libEGL.so.1`` when the loader opens it, else ``ctypes.util.find_library``'s answer.

    ``find_library`` runs ``ldconfig -p`` in a subprocess (~15 ms of a cold start, more on a busy
    machine) to find the same soname on Linux; it is asked only where ``libEGL.so.1`` does not load.
    """
    try:
        ctypes.CDLL("libEGL.so.1")  # glcontext dlopens it next: already mapped then
        return "libEGL.so.1"
    except OSError:
        pass
    from ctypes.util import find_library

    return find_library("EGL") or "libEGL.so.1"
