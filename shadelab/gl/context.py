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

import dataclasses
import numbers
import os
import re
import weakref
from types import TracebackType
from typing import Any

import moderngl

from ..errors import ContextUnavailable, InvalidArgumentError, ShadelabError
from . import llvmpipe as _llvmpipe
from . import osmesa as _osmesa
from .current import CURRENT, EGL_MADE, OWN_EGL, RELEASED_EGL, egl_api
from .current import EGL_LIBRARY_ENV as EGL_LIBRARY_ENV  # defined here before the split
from .current import keeps_foreign_context as keeps_foreign_context  # where renderer and stream import it
from .llvmpipe import raster_threads

__all__ = ["create_context", "Context", "ContextInfo"]

BACKENDS = ("auto", "egl", "osmesa")
GL_VERSIONS = (330, 400, 410, 420, 430, 440, 450, 460)
OSMESA_LIBRARY_ENV = "SHADELAB_OSMESA_LIBRARY"

# Lower-case substrings of GL_RENDERER that mark a CPU rasteriser.
_SOFTWARE_MARKERS = ("llvmpipe", "softpipe", "swrast", "software rasterizer", "swiftshader")
_OSMESA_FIX = (
    "install OSMesa (Debian/Ubuntu: apt-get install libosmesa6), "
    f"or point {OSMESA_LIBRARY_ENV} at a working libOSMesa.so.8, or use backend='egl'"
)


#: ``[GL_RENDERER]`` of the newest context made in this process (empty before the first):
#: :func:`shadelab.reference.drivers.as_driver`'s default.  A list, so that the reference reads
#: it through ``sys.modules`` without importing GL code (and the CLI's start-up without the reference).
RENDERERS_SEEN: list[str] = []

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
    raster_threads : int or None
        llvmpipe's rasteriser threads running in the process when the context was made
        (``LP_NUM_THREADS``, :func:`shadelab.set_raster_threads`; 0: on the flushing thread);
        None for other renderers or where it cannot be read.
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
    raster_threads: int | None = None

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
        RENDERERS_SEEN[:] = [renderer]  # the reference's default driver model reads it (no import of it here)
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
            raster_threads=raster_threads() if "llvmpipe" in renderer.lower() else None,
        )

    def as_dict(self) -> dict[str, Any]:
        """Return the fields as a plain ``dict``.

        Returns
        -------
        dict
            Field name -> value.
        """
        return dataclasses.asdict(self)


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
        self._egl = egl_api()
        self._native = 0
        if backend == "egl" and self._egl is not None:
            self._native = int(self._egl.get_current_context() or 0)
            if self._native:
                OWN_EGL.add(self._native)
                RELEASED_EGL.discard(self._native)  # a handle may be reused
                EGL_MADE[:] = [self._egl]
        self._bound_state = self._current_state()
        CURRENT.binds = getattr(CURRENT, "binds", 0) + 1
        self._finalizer = weakref.finalize(ctx, _release_native, ctx.mglo, self._native)
        self._finalizer.atexit = False  # process exit frees it; no GL at shutdown
        CURRENT.context = weakref.ref(self)  # a new context is current on this thread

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
        CURRENT.context = weakref.ref(self)
        CURRENT.binds = getattr(CURRENT, "binds", 0) + 1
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
        ref = getattr(CURRENT, "context", None)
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
        ref = getattr(CURRENT, "context", None)
        if ref is not None and ref() is self:
            CURRENT.context = None
        self._finalizer.detach()
        OWN_EGL.discard(self._native)
        if self._native:
            RELEASED_EGL.add(self._native)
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
    OWN_EGL.discard(native)
    if native:
        RELEASED_EGL.add(native)
    try:
        mglo.release()
    except Exception:  # finalizers must not raise
        pass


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
    device_index, gl_version = _check_arguments(backend, device_index, require_gpu, gl_version)
    with _llvmpipe.applied():  # LP_NUM_THREADS as set_raster_threads asked, only while the context is made
        return _create(backend, device_index, require_gpu, gl_version)


def _create(backend: str, device_index: int | None, require_gpu: bool, gl_version: int) -> Context:
    """:func:`create_context` once its arguments are checked."""
    # egl imports Context from here: imported when the first context is made, not at import time
    from .egl import egl_context, egl_gpu_context, software_error

    if backend == "egl":
        if require_gpu:
            return egl_gpu_context(device_index, gl_version)
        return egl_context(device_index, gl_version)
    if backend == "osmesa":
        context = _osmesa_context(gl_version)
        if require_gpu and context.info.is_software:
            renderer = context.info.renderer
            context.release()
            raise software_error("osmesa", [repr(renderer)], " (OSMesa always renders on the CPU)")
        return context
    return _auto_context(device_index, require_gpu, gl_version)


def _check_arguments(backend: str, device_index: int | None, require_gpu: bool,
                     gl_version: int) -> tuple[int | None, int]:
    """Every argument of :func:`create_context` checked (before any GL call): ``(device_index, gl_version)``."""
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
    return device_index, gl_version


def _auto_context(device_index: int | None, require_gpu: bool, gl_version: int) -> Context:
    """``backend="auto"``: EGL, then OSMesa unless *device_index* or *require_gpu* asks for EGL only."""
    from .egl import egl_context, egl_gpu_context

    try:
        if require_gpu:
            return egl_gpu_context(device_index, gl_version)
        return egl_context(device_index, gl_version)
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
