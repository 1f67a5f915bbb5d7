"""The one place shadelab creates OpenGL contexts.

:func:`create_context` makes a headless OpenGL core-profile context through
one of two backends and wraps it in a :class:`Context`:

``"egl"``
    moderngl's standalone context through glcontext's EGL backend
    (``libEGL.so.1``, Mesa or a vendor driver such as NVIDIA's).
``"osmesa"``
    Mesa's off-screen renderer (``libOSMesa.so.8``) through shadelab's own
    ctypes loader, :mod:`shadelab.gl.osmesa`.  Always software.
``"auto"``
    EGL, then OSMesa when EGL fails.  OSMesa is not tried when a
    ``device_index`` or ``require_gpu=True`` was asked for: it has no devices
    and no GPU, so using it would be a silent fallback.

The environment variables ``SHADELAB_EGL_LIBRARY`` and
``SHADELAB_OSMESA_LIBRARY`` name the libEGL / libOSMesa to load instead of
the system ones.

Current context
---------------
A new context is current on the calling thread.  When several are alive
(for instance an EGL and an OSMesa one), call :meth:`Context.make_current`
before using one: moderngl does not switch contexts by itself, and GL calls
go to whichever context is current.  :meth:`Context.ensure_current` (which a
:class:`~shadelab.Renderer` calls before every frame, upload, readback and
release) asks the driver which context is actually current
(``eglGetCurrentContext``, ``OSMesaGetCurrentContext``) and makes its own
current again when another one -- made by raw moderngl, pyrender, vispy, ...
-- has taken over the thread.

Foreign contexts
----------------
A Renderer leaves the thread's foreign EGL context as it found it: when a
context that shadelab did not make was current on entry to ``Renderer()``,
``render()``, ``resize()``, ``forget()``, ``release()``, a frame of
``render_stream()`` or the freeing of a
dropped mesh or texture, shadelab makes that context (its display, draw and
read surfaces) current again on the way out, so the user's own GL code keeps
drawing into its own context.  A foreign *OSMesa* context is detected (when
its libOSMesa is the one shadelab loaded) but not made current again: OSMesa
cannot report the pixel type its buffer was bound with; call
``OSMesaMakeCurrent`` again after shadelab's calls.  docs/HARD_CASES.md has
the cases tested.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import dataclasses
import functools
import numbers
import os
import re
import sys
import threading
import weakref
from types import TracebackType
from typing import Any

import moderngl

from ..errors import ContextUnavailable, InvalidArgumentError, ShadelabError
from ..reference.drivers import note_renderer
from . import osmesa as _osmesa

__all__ = ["create_context", "Context", "ContextInfo"]

BACKENDS = ("auto", "egl", "osmesa")
GL_VERSIONS = (330, 400, 410, 420, 430, 440, 450, 460)
EGL_LIBRARY_ENV = "SHADELAB_EGL_LIBRARY"
OSMESA_LIBRARY_ENV = "SHADELAB_OSMESA_LIBRARY"

# Lower-case substrings of GL_RENDERER that mark a CPU rasteriser.
_SOFTWARE_MARKERS = ("llvmpipe", "softpipe", "swrast", "software rasterizer", "swiftshader")
# How many EGL devices require_gpu=True scans for a hardware one.
_MAX_EGL_DEVICES = 16
# glcontext's EGL backend: "requested device index %d, but found %d devices".
_NO_SUCH_DEVICE = re.compile(r"requested device index (-?\d+), but found (\d+) devices")

_EGL_FIX = (
    "install libEGL, libGL and the Mesa drivers "
    "(Debian/Ubuntu: apt-get install libegl1 libgl1 libgl1-mesa-dri), "
    f"or point {EGL_LIBRARY_ENV} at a working libEGL.so.1, or use backend='osmesa'"
)
_OSMESA_FIX = (
    "install OSMesa (Debian/Ubuntu: apt-get install libosmesa6), "
    f"or point {OSMESA_LIBRARY_ENV} at a working libOSMesa.so.8, or use backend='egl'"
)
_GPU_FIX = (
    "run on a machine with a GPU and its OpenGL/EGL driver (NVIDIA: the driver's "
    "libEGL_nvidia.so.0; AMD/Intel: libgl1-mesa-dri with /dev/dri/renderD* readable), "
    "choose that GPU with device_index=N, or pass require_gpu=False to accept "
    "software rendering"
)


def _is_software(renderer: str) -> bool:
    low = renderer.lower()
    return any(marker in low for marker in _SOFTWARE_MARKERS)


def _glsl_version(version_code: int) -> int:
    # GLSL's #version equals the GL version from 3.3 on; older GLs map by table.
    older = {200: 110, 210: 120, 300: 130, 310: 140, 320: 150}
    return older.get(version_code, version_code)


def _mesa_version(gl_version: str) -> str | None:
    # GL_VERSION looks like "4.5 (Core Profile) Mesa 22.3.6".
    match = re.search(r"\bMesa (\d+\.\d+(?:\.\d+)?(?:-\w+)?)", gl_version)
    return match.group(1) if match else None


@dataclasses.dataclass(frozen=True)
class ContextInfo:
    """What the OpenGL implementation behind a :class:`Context` reports.

    Attributes
    ----------
    backend : str
        ``"egl"`` or ``"osmesa"``.
    vendor, renderer, version : str
        ``GL_VENDOR``, ``GL_RENDERER`` and ``GL_VERSION``, e.g. ``"Mesa"``,
        ``"llvmpipe (LLVM 15.0.6, 256 bits)"``, ``"4.5 (Core Profile) Mesa 22.3.6"``.
    glsl_version : int
        Highest GLSL ``#version`` the context accepts, e.g. 450 (derived from
        the GL version: equal to it from GL 3.3 on).
    is_software : bool
        True when the renderer is a CPU rasteriser (llvmpipe, softpipe,
        swrast, "Software Rasterizer", SwiftShader).
    max_texture_size, max_renderbuffer_size : int
        Largest texture / renderbuffer side in pixels.
    max_viewport_dims : tuple of int
        Largest viewport ``(width, height)`` in pixels.
    max_samples : int
        Largest multisample count.
    max_vertex_uniform_components, max_fragment_uniform_components : int
        Uniform floats available to the vertex / fragment stage.
    mesa_version : str or None
        Mesa's version from ``GL_VERSION`` (``"22.3.6"``), None for non-Mesa drivers.
    """

    backend: str
    vendor: str
    renderer: str
    version: str
    glsl_version: int
    is_software: bool
    max_texture_size: int
    max_renderbuffer_size: int
    max_viewport_dims: tuple[int, int]
    max_samples: int
    max_vertex_uniform_components: int
    max_fragment_uniform_components: int
    mesa_version: str | None

    @classmethod
    def from_moderngl(cls, ctx: moderngl.Context, backend: str) -> ContextInfo:
        """Read the info of a live moderngl context.

        Parameters
        ----------
        ctx : moderngl.Context
            The context to query; it must be current.
        backend : str
            The backend that created it.

        Returns
        -------
        ContextInfo
        """
        info = ctx.info
        renderer = str(info["GL_RENDERER"])
        note_renderer(renderer)   # the reference's default driver model (shadelab.reference.drivers)
        version = str(info["GL_VERSION"])
        return cls(
            backend=backend,
            vendor=str(info["GL_VENDOR"]),
            renderer=renderer,
            version=version,
            glsl_version=_glsl_version(int(ctx.version_code)),
            is_software=_is_software(renderer),
            max_texture_size=int(info["GL_MAX_TEXTURE_SIZE"]),
            max_renderbuffer_size=int(info["GL_MAX_RENDERBUFFER_SIZE"]),
            max_viewport_dims=tuple(int(v) for v in info["GL_MAX_VIEWPORT_DIMS"]),  # type: ignore[arg-type]
            max_samples=int(info["GL_MAX_SAMPLES"]),
            max_vertex_uniform_components=int(info["GL_MAX_VERTEX_UNIFORM_COMPONENTS"]),
            max_fragment_uniform_components=int(info["GL_MAX_FRAGMENT_UNIFORM_COMPONENTS"]),
            mesa_version=_mesa_version(version),
        )

    def as_dict(self) -> dict[str, Any]:
        """Return the fields as a plain ``dict``.

        Returns
        -------
        dict
            Field name -> value.
        """
        return dataclasses.asdict(self)


# Which shadelab Context is current on each thread (GL's current context is
# per-thread state; this mirrors it so that ensure_current() is cheap).
_CURRENT = threading.local()

_EGL_DRAW, _EGL_READ = 0x3059, 0x305A


class _EGL:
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


_EGL_APIS: dict[str, _EGL | None] = {}
# Native handles (EGLContext) of the live EGL contexts shadelab made: any other
# current EGL context is a foreign one.
_OWN_EGL: set[int] = set()
# Native handles of shadelab contexts since released.  EGL defers destroying a
# context that is still current, so after Renderer.release() the released one
# may stay current on the thread: it is not a foreign context to restore.
_RELEASED_EGL: set[int] = set()
# The libEGL of the newest EGL context shadelab made: the per-frame foreign-context
# check asks it without reading the environment (os.environ costs ~4 us a call here).
_EGL_MADE: list[_EGL] = []


def _egl_api() -> _EGL | None:
    """The libEGL that glcontext uses (``SHADELAB_EGL_LIBRARY`` or the system one), None if it cannot load."""
    path = _egl_library()[0]
    if path not in _EGL_APIS:
        try:
            _EGL_APIS[path] = _EGL(ctypes.CDLL(path))
        except (OSError, AttributeError):
            _EGL_APIS[path] = None
    return _EGL_APIS[path]


def _foreign_egl() -> tuple[int, int, int, int] | None:
    """``(display, draw, read, context)`` of the thread's current EGL context when shadelab did not make it."""
    egl = _EGL_MADE[0] if _EGL_MADE else _egl_api()
    if egl is None:
        return None
    current = egl.get_current_context()
    if not current or current in _OWN_EGL or current in _RELEASED_EGL:
        return None
    return (egl.get_current_display(), egl.get_current_surface(_EGL_DRAW),
            egl.get_current_surface(_EGL_READ), current)


def _restore_egl(saved: tuple[int, int, int, int] | None) -> None:
    """Make the foreign EGL context that :func:`_foreign_egl` saw current again (no-op for None)."""
    if saved is None:
        return
    egl = _EGL_MADE[0] if _EGL_MADE else _egl_api()
    if egl is None:
        return
    display, draw, read, context = saved
    # Unbind first: after an OSMesa context took over Mesa's dispatch, EGL still
    # records the foreign context as current and would skip a plain rebind.
    egl.make_current(display, None, None, None)
    egl.make_current(display, draw, read, context)
    _CURRENT.context = None  # shadelab's context is no longer current on this thread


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
        saved = _foreign_egl()
        if saved is None:
            return method(*args, **kwargs)
        binds = getattr(_CURRENT, "binds", 0)
        try:
            return method(*args, **kwargs)
        finally:
            if getattr(_CURRENT, "binds", 0) != binds:  # shadelab made a context current meanwhile
                _restore_egl(saved)

    return wrapper


class Context:
    """A headless OpenGL context: a moderngl context plus how it was made.

    Usually made by :func:`create_context`.  Use it as a context manager or
    call :meth:`release` when done.

    Parameters
    ----------
    ctx : moderngl.Context
        The context to wrap; it must be current.  Its ``gc_mode`` is set to
        ``"context_gc"``.
    backend : str
        ``"egl"`` or ``"osmesa"``.

    Notes
    -----
    Object lifetime (``gc_mode``).  moderngl 5.13 offers three modes for GL
    objects (buffers, textures, programs, ...) that are dropped without
    ``release()``: ``None`` leaks them until the context dies; ``"auto"``
    deletes them in ``__del__``; ``"context_gc"`` queues them on
    ``ctx.objects`` until ``ctx.gc()``.  ``"auto"`` is unsafe with more than
    one context: moderngl issues the delete in whatever context is current,
    so a buffer dropped after its context was released (or while another
    context is current) deletes the other context's object that has the same
    GL name (reproduced with moderngl 5.13 on Mesa 22.3).  So shadelab uses
    ``"context_gc"``: :meth:`gc` (for the renderer to call once per frame)
    makes this context current and deletes the queued objects; :meth:`release`
    drops the queue, because destroying the context frees its objects anyway
    (shadelab never shares objects between contexts).
    """

    def __init__(self, ctx: moderngl.Context, backend: str) -> None:
        if backend not in ("egl", "osmesa"):
            raise InvalidArgumentError(
                f"backend must be 'egl' or 'osmesa' for a created context, got {backend!r}"
            )
        ctx.gc_mode = "context_gc"
        self._info = ContextInfo.from_moderngl(ctx, backend)
        self._ctx: moderngl.Context | None = ctx
        self._backend = backend
        # moderngl never frees a native context that is dropped unreleased
        # (about 2.4 MiB each with llvmpipe): its C context object is never
        # deallocated.  The Python moderngl.Context is, so tie the native
        # context's life to it: released when the last reference to the
        # moderngl context goes (whether or not this wrapper is still around;
        # moderngl itself keeps the newest one until its next create_context),
        # or by release().  The callback holds only ctx.mglo, never ctx.
        # What is actually current (eglGetCurrentContext and the OSMesa
        # libraries' OSMesaGetCurrentContext), read while this context is:
        # ensure_current() rebinds when it differs (someone else's context took over).
        self._egl = _egl_api()
        self._native = 0
        if backend == "egl" and self._egl is not None:
            self._native = int(self._egl.get_current_context() or 0)
            if self._native:
                _OWN_EGL.add(self._native)
                _RELEASED_EGL.discard(self._native)  # a handle may be reused
                _EGL_MADE[:] = [self._egl]
        self._bound_state = self._current_state()
        _CURRENT.binds = getattr(_CURRENT, "binds", 0) + 1
        self._finalizer = weakref.finalize(ctx, _release_native, ctx.mglo, self._native)
        self._finalizer.atexit = False  # process exit frees it; no GL at shutdown
        _CURRENT.context = weakref.ref(self)  # a new context is current on this thread

    @property
    def ctx(self) -> moderngl.Context:
        """The wrapped :class:`moderngl.Context`.

        Raises
        ------
        ShadelabError
            The context was released.
        """
        if self._ctx is None:
            raise ShadelabError(
                f"context already released: this {self._backend} context "
                f"({self._info.renderer}) cannot be used after release(); "
                "create a new one with shadelab.create_context()"
            )
        return self._ctx

    @property
    def backend(self) -> str:
        """``"egl"`` or ``"osmesa"``: the backend that actually made the context."""
        return self._backend

    @property
    def info(self) -> ContextInfo:
        """What the implementation reports (read once at creation; still valid after release)."""
        return self._info

    @property
    def released(self) -> bool:
        """Whether :meth:`release` was called."""
        return self._ctx is None

    def make_current(self) -> None:
        """Make this context the current one on the calling thread.

        Needed when several contexts are alive: moderngl sends GL calls to
        whichever context is current.

        Raises
        ------
        ShadelabError
            The context was released.
        """
        ctx = self.ctx
        if self._backend == "egl":
            # eglMakeCurrent of the context EGL already records as current is a
            # no-op (glvnd + Mesa 22.3), even when an OSMesa context has taken
            # over Mesa's GL dispatch since; unbinding first forces a real bind.
            ctx.__exit__(None, None, None)  # type: ignore[no-untyped-call]
        ctx.__enter__()  # type: ignore[no-untyped-call]
        _CURRENT.context = weakref.ref(self)
        _CURRENT.binds = getattr(_CURRENT, "binds", 0) + 1
        self._bound_state = self._current_state()

    def _current_state(self) -> Any:
        # The thread's current EGL context and current OSMesa context of each
        # libOSMesa shadelab loaded: a few ctypes calls, no GL.
        egl = self._egl
        state = egl.get_current_context() if egl is not None else None
        if _osmesa.GET_CURRENT:
            return (state, *[get() for get in _osmesa.GET_CURRENT.values()])
        return state

    def ensure_current(self) -> None:
        """Make this context current unless it already is on this thread.

        Cheap enough to call per frame (docs/BENCHMARKS.md): renderers call it
        before every draw, upload, readback and release, so that several
        contexts (say an EGL and an OSMesa one) can be used in turn, and so
        that a context made current behind shadelab's back (raw moderngl,
        another library; also unbound by its ``with`` block) is noticed:
        besides shadelab's own record it compares what the driver reports as
        current (``eglGetCurrentContext``, ``OSMesaGetCurrentContext``) with
        what it reported when this context was made current.
        """
        ref = getattr(_CURRENT, "context", None)
        if ref is None or ref() is not self or self._current_state() != self._bound_state:
            self.make_current()

    def gc(self) -> int:
        """Delete the GL objects that were dropped without ``release()``.

        Makes this context current first when there is anything to delete,
        so the deletes reach the right context.

        Returns
        -------
        int
            How many objects were deleted.

        Raises
        ------
        ShadelabError
            The context was released.
        """
        ctx = self.ctx
        queue = ctx.objects
        if not queue:
            return 0
        # moderngl 5.13 also queues objects that were release()d before being
        # dropped (as InvalidObject, which has no release()): skip those.
        live = [obj for obj in queue if hasattr(obj, "release")]
        queue.clear()
        if not live:
            return 0
        queue.extend(live)
        self.make_current()
        return int(ctx.gc())

    def release(self) -> None:
        """Destroy the context.  Safe to call more than once.

        GL objects still queued for :meth:`gc` are dropped, not deleted one
        by one: destroying the context frees them.  Objects created from
        this context must not be used (or ``release()``-d) afterwards.
        """
        ctx, self._ctx = self._ctx, None
        if ctx is None:
            return
        ctx.objects.clear()
        ref = getattr(_CURRENT, "context", None)
        if ref is not None and ref() is self:
            _CURRENT.context = None
        self._finalizer.detach()
        _OWN_EGL.discard(self._native)
        if self._native:
            _RELEASED_EGL.add(self._native)
        ctx.release()

    def __enter__(self) -> Context:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()

    def __repr__(self) -> str:
        kind = "software" if self._info.is_software else "hardware"
        state = ", released" if self._ctx is None else ""
        return (
            f"<shadelab.Context backend={self._backend!r} "
            f"renderer={self._info.renderer!r} ({kind}){state}>"
        )


def _release_native(mglo: Any, native: int = 0) -> None:
    # moderngl.Context.release() minus the Python-side bookkeeping: the
    # MGLContext releases the glcontext / OSMesa loader exactly once.
    _OWN_EGL.discard(native)
    if native:
        _RELEASED_EGL.add(native)
    try:
        mglo.release()
    except Exception:  # finalizers must not raise
        pass


class _NoSuchDevice(ContextUnavailable):
    """An EGL device index at or beyond the number of devices."""

    def __init__(self, message: str, count: int) -> None:
        super().__init__(message)
        self.count = count


def _load_error(path: str) -> str | None:
    # glcontext only says "<lib> not loaded"; ask the dynamic loader why.
    try:
        ctypes.CDLL(path)
    except OSError as exc:
        return str(exc)
    return None


def _egl_library() -> tuple[str, str]:
    env = os.environ.get(EGL_LIBRARY_ENV)
    if env:
        return env, f" (from {EGL_LIBRARY_ENV})"
    return _system_egl(), ""


@functools.lru_cache(maxsize=None)
def _system_egl() -> str:
    return ctypes.util.find_library("EGL") or "libEGL.so.1"  # find_library runs ldconfig: once


def _egl_context(device_index: int | None, gl_version: int) -> Context:
    libegl, origin = _egl_library()
    shown = 0 if device_index is None else device_index
    tried = (
        f"EGL backend: moderngl.create_context(standalone=True, backend='egl', "
        f"device_index={shown}) with libEGL {libegl!r}{origin}"
    )
    settings: dict[str, Any] = {"backend": "egl", "libegl": libegl}
    if device_index is not None:
        settings["device_index"] = device_index
    try:
        ctx = moderngl.create_context(require=gl_version, standalone=True, **settings)
    except Exception as exc:  # glcontext and moderngl raise bare Exception
        text = str(exc) or type(exc).__name__
        no_device = _NO_SUCH_DEVICE.search(text)
        if no_device:
            count = int(no_device.group(2))
            valid = f"valid indices are 0..{count - 1}" if count else "there are none"
            raise _NoSuchDevice(
                f"{tried} failed: EGL device index {shown} does not exist, "
                f"{count} EGL device(s) found ({valid}; glcontext said: {text}). "
                f"Fix: pass device_index=None or an index below {count}.",
                count,
            ) from exc
        not_loaded = re.fullmatch(r"(.+) not loaded", text)
        if not_loaded:
            why = _load_error(not_loaded.group(1))
            if why:
                text = f"{text} ({why})"
        raise ContextUnavailable(f"{tried} failed: {text}. Fix: {_EGL_FIX}.") from exc
    return Context(ctx, "egl")


def _osmesa_context(gl_version: int) -> Context:
    env = os.environ.get(OSMESA_LIBRARY_ENV)
    library = env or _osmesa.default_library()
    origin = f" (from {OSMESA_LIBRARY_ENV})" if env else ""
    tried = f"OSMesa backend: shadelab's ctypes loader with libOSMesa {library!r}{origin}"
    try:
        loader = _osmesa.OSMesaLoader(library, gl_version=gl_version)
    except _osmesa.OSMesaError as exc:
        if exc.loaded:
            fix = (
                f"ask for a lower gl_version than {gl_version} or use a newer Mesa "
                "(Mesa 22.3's llvmpipe gives 4.5 core), or use backend='egl'"
            )
        else:
            fix = _OSMESA_FIX
        raise ContextUnavailable(f"{tried} failed: {exc}. Fix: {fix}.") from exc
    try:
        settings: dict[str, Any] = {"context": loader}  # skips glcontext altogether
        ctx = moderngl.create_context(require=gl_version, standalone=True, **settings)
        return Context(ctx, "osmesa")
    except Exception as exc:
        loader.release()
        raise ContextUnavailable(
            f"{tried} failed: moderngl.create_context(context=loader) raised: {exc}. "
            f"Fix: {_OSMESA_FIX}."
        ) from exc


def _software_error(backend: str, renderers: list[str], extra: str = "") -> ContextUnavailable:
    found = "; ".join(renderers)
    return ContextUnavailable(
        f"require_gpu=True but the {backend} backend found only a software renderer "
        f"({found}){extra}. Fix: {_GPU_FIX}."
    )


def _egl_gpu_context(device_index: int | None, gl_version: int) -> Context:
    # require_gpu=True on EGL: the given device, or the first hardware one.
    if device_index is not None:
        context = _egl_context(device_index, gl_version)
        if context.info.is_software:
            context.release()
            raise _software_error(
                "egl", [f"device {device_index}: {context.info.renderer!r}"]
            )
        return context
    renderers: list[str] = []
    failures: list[str] = []
    for index in range(_MAX_EGL_DEVICES):
        try:
            context = _egl_context(index, gl_version)
        except _NoSuchDevice:
            break
        except ContextUnavailable as exc:
            if index == 0:
                raise
            failures.append(f"device {index}: {exc}")
            continue
        if not context.info.is_software:
            return context
        renderers.append(f"device {index}: {context.info.renderer!r}")
        context.release()
    extra = f"; devices that failed: {' | '.join(failures)}" if failures else ""
    raise _software_error("egl", renderers, f" on every EGL device{extra}")


def _check_int(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InvalidArgumentError(
            f"{name} must be an int, got {value!r} of type {type(value).__name__}"
        )
    return int(value)


def create_context(
    backend: str = "auto",
    device_index: int | None = None,
    require_gpu: bool = False,
    gl_version: int = 330,
) -> Context:
    """Create a headless OpenGL core-profile context.

    Parameters
    ----------
    backend : {"auto", "egl", "osmesa"}
        How to create it.  ``"auto"`` tries EGL, then OSMesa -- but only
        EGL when ``device_index`` is given or ``require_gpu`` is True.
    device_index : int or None
        EGL device to use (``>= 0``); None is device 0, or with
        ``require_gpu`` the first hardware device.  EGL only.
    require_gpu : bool
        Refuse software renderers (llvmpipe, softpipe, swrast, ...): raise
        instead of returning one.
    gl_version : int
        Minimum core-profile OpenGL version as ``major * 100 + minor * 10``,
        one of 330, 400, 410, 420, 430, 440, 450, 460.

    Returns
    -------
    Context
        Current on the calling thread; ``context.info.renderer`` says what
        renders.

    Raises
    ------
    InvalidArgumentError
        An argument is not one of the accepted values.
    ContextUnavailable
        No context could be made, or only a software one when
        ``require_gpu`` is True.  The message names the backend and library
        tried, the underlying error and the fix; for ``"auto"`` it lists
        every backend's failure.

    Notes
    -----
    The environment variables ``SHADELAB_EGL_LIBRARY`` and ``SHADELAB_OSMESA_LIBRARY``
    give the path of the libEGL / libOSMesa to load instead of the system one.
    """
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise InvalidArgumentError(
            f"backend must be one of {', '.join(repr(b) for b in BACKENDS)}, got {backend!r}"
        )
    if device_index is not None:
        device_index = _check_int("device_index", device_index)
        if device_index < 0:
            raise InvalidArgumentError(
                f"device_index must be an int >= 0 or None, got {device_index}"
            )
        if backend == "osmesa":
            raise InvalidArgumentError(
                "device_index applies to the 'egl' backend only (OSMesa has no devices), "
                f"got device_index={device_index} with backend='osmesa'"
            )
    if not isinstance(require_gpu, bool):
        raise InvalidArgumentError(
            f"require_gpu must be True or False, got {require_gpu!r}"
        )
    gl_version = _check_int("gl_version", gl_version)
    if gl_version not in GL_VERSIONS:
        raise InvalidArgumentError(
            f"gl_version must be one of {', '.join(map(str, GL_VERSIONS))} "
            f"(major * 100 + minor * 10, core profile), got {gl_version}"
        )

    if backend == "egl":
        if require_gpu:
            return _egl_gpu_context(device_index, gl_version)
        return _egl_context(device_index, gl_version)

    if backend == "osmesa":
        context = _osmesa_context(gl_version)
        if require_gpu and context.info.is_software:
            renderer = context.info.renderer
            context.release()
            raise _software_error("osmesa", [repr(renderer)], " (OSMesa always renders on the CPU)")
        return context

    # backend == "auto"
    try:
        if require_gpu:
            return _egl_gpu_context(device_index, gl_version)
        return _egl_context(device_index, gl_version)
    except ContextUnavailable as egl_exc:
        if require_gpu or device_index is not None:
            reason = "require_gpu=True" if require_gpu else f"device_index={device_index} was given"
            raise ContextUnavailable(
                f"backend='auto': {egl_exc} OSMesa was not tried because {reason} "
                "and OSMesa has neither devices nor a GPU."
            ) from egl_exc
        egl_error = egl_exc
    try:
        return _osmesa_context(gl_version)
    except ContextUnavailable as osmesa_exc:
        raise ContextUnavailable(
            "backend='auto' could not create an OpenGL context with either backend:\n"
            f"  1. {egl_error}\n"
            f"  2. {osmesa_exc}"
        ) from osmesa_exc
