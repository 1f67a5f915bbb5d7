"""A ctypes OSMesa loader that moderngl accepts as its GL context.

glcontext ships no OSMesa backend, so this module provides the small object
moderngl needs.  moderngl 5.13's ``create_context(context=loader)`` skips
glcontext entirely and uses the loader through four attributes, looked up with
``getattr`` on the instance:

``load_opengl_function(name) -> int``
    Called once per GL entry point (about 670 times) while the context is
    created; must return the function's address, 0 when unknown.  (``load``
    is the deprecated spelling older moderngl versions call; both exist here.)
``__enter__()`` / ``__exit__(*exc)``
    Called by ``moderngl.Context.__enter__`` / ``__exit__``: make current and
    unbind.  moderngl never calls ``__enter__`` during creation, so the
    loader must already be current when it is handed over.
``release()``
    Called by ``moderngl.Context.release()``; destroys the native context.

The OSMesa context renders into a client-owned pixel buffer.  shadelab renders
into its own framebuffer objects, so that default framebuffer is a tiny
16x16 RGBA buffer that only has to outlive the context.

Mesa's gallium OSMesa (``libOSMesa.so.8``, Debian package ``libosmesa6``)
always renders in software (llvmpipe or softpipe).  Every GL function,
including the GL 1.x ones, comes from ``OSMesaGetProcAddress``; no libGL is
needed.
"""

from __future__ import annotations

import ctypes
from typing import Any

__all__ = ["OSMesaError", "OSMesaLoader", "default_library"]

# Values from Mesa's include/GL/osmesa.h (Mesa 22.3) and GL/gl.h.
OSMESA_FORMAT = 0x22
OSMESA_RGBA = 0x1908  # == GL_RGBA
OSMESA_DEPTH_BITS = 0x30
OSMESA_STENCIL_BITS = 0x31
OSMESA_PROFILE = 0x33
OSMESA_CORE_PROFILE = 0x34
OSMESA_CONTEXT_MAJOR_VERSION = 0x36
OSMESA_CONTEXT_MINOR_VERSION = 0x37
GL_UNSIGNED_BYTE = 0x1401

#: Soname tried when ``ctypes.util.find_library("OSMesa")`` finds nothing.
DEFAULT_SONAME = "libOSMesa.so.8"

# ``OSMesaGetCurrentContext`` of every libOSMesa a loader has opened in this
# process (library path -> function), for shadelab.gl.context to see which
# OSMesa context is actually current.
GET_CURRENT: dict[str, Any] = {}


class OSMesaError(RuntimeError):
    """OSMesa could not be loaded or could not create a context.

    Attributes
    ----------
    library : str
        The library path or soname that was tried.
    loaded : bool
        False when the library itself could not be opened (or lacks the
        OSMesa entry points); True when it loaded but creating or binding
        the context failed.
    """

    def __init__(self, message: str, *, library: str, loaded: bool) -> None:
        super().__init__(message)
        self.library = library
        self.loaded = loaded


def default_library() -> str:
    """Return the OSMesa library to load when none is given.

    Returns
    -------
    str
        What ``ctypes.util.find_library("OSMesa")`` finds (normally
        ``"libOSMesa.so.8"``), else :data:`DEFAULT_SONAME`.
    """
    from ctypes.util import find_library  # subprocess and more: only when OSMesa is asked for

    return find_library("OSMesa") or DEFAULT_SONAME


class OSMesaLoader:
    """An OSMesa context that moderngl can use as ``context=``.

    Creating the loader creates a core-profile OSMesa context and makes it
    current on the calling thread; pass it straight to
    ``moderngl.create_context(standalone=True, context=loader)``.

    Parameters
    ----------
    library : str or None
        Path or soname of libOSMesa; None uses :func:`default_library`.
    gl_version : int
        Minimum core-profile GL version as ``major * 100 + minor * 10``
        (330 means 3.3).  Mesa returns the highest version it supports at
        or above this (4.5 with llvmpipe in Mesa 22.3).
    width, height : int
        Size in pixels of the default framebuffer's client buffer.

    Raises
    ------
    OSMesaError
        The library cannot be loaded, lacks the OSMesa entry points, or
        refuses to create or bind the context.
    """

    def __init__(
        self,
        library: str | None = None,
        gl_version: int = 330,
        width: int = 16,
        height: int = 16,
    ) -> None:
        self.library: str = library or default_library()
        self.width = int(width)
        self.height = int(height)
        self._ctx: int | None = None
        try:
            lib = ctypes.CDLL(self.library)
        except OSError as exc:
            raise OSMesaError(
                f"cannot load {self.library!r}: {exc}", library=self.library, loaded=False
            ) from exc
        try:
            create = lib.OSMesaCreateContextAttribs
            destroy = lib.OSMesaDestroyContext
            make_current = lib.OSMesaMakeCurrent
            get_current = lib.OSMesaGetCurrentContext
            get_proc = lib.OSMesaGetProcAddress
        except AttributeError as exc:
            raise OSMesaError(
                f"{self.library!r} is not a usable OSMesa library "
                f"(Mesa >= 11.2 needed): {exc}",
                library=self.library,
                loaded=False,
            ) from exc
        create.restype = ctypes.c_void_p
        create.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        destroy.restype = None
        destroy.argtypes = [ctypes.c_void_p]
        make_current.restype = ctypes.c_ubyte
        make_current.argtypes = [
            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint, ctypes.c_int, ctypes.c_int,
        ]
        get_current.restype = ctypes.c_void_p
        get_current.argtypes = []
        get_proc.restype = ctypes.c_void_p
        get_proc.argtypes = [ctypes.c_char_p]
        self._lib = lib
        self._destroy = destroy
        self._make_current = make_current
        self._get_current = get_current
        self._get_proc = get_proc
        GET_CURRENT.setdefault(self.library, get_current)

        major, minor = gl_version // 100, gl_version // 10 % 10
        attribs = [
            OSMESA_FORMAT, OSMESA_RGBA,
            # The default framebuffer is never drawn to: no depth/stencil.
            OSMESA_DEPTH_BITS, 0,
            OSMESA_STENCIL_BITS, 0,
            OSMESA_PROFILE, OSMESA_CORE_PROFILE,
            OSMESA_CONTEXT_MAJOR_VERSION, major,
            OSMESA_CONTEXT_MINOR_VERSION, minor,
            0,
        ]
        ctx = create((ctypes.c_int * len(attribs))(*attribs), None)
        if not ctx:
            raise OSMesaError(
                f"OSMesaCreateContextAttribs returned NULL for an OpenGL {major}.{minor} "
                "core profile (this Mesa cannot provide that version)",
                library=self.library,
                loaded=True,
            )
        self._ctx = ctx
        # Must stay alive as long as the context: OSMesa renders into it.
        self._buffer: ctypes.Array[ctypes.c_ubyte] | None = (
            ctypes.c_ubyte * (self.width * self.height * 4)
        )()
        if not self._bind():
            self.release()
            raise OSMesaError(
                f"OSMesaMakeCurrent failed for a {self.width}x{self.height} RGBA buffer",
                library=self.library,
                loaded=True,
            )

    def _bind(self) -> bool:
        return bool(
            self._make_current(
                self._ctx, self._buffer, GL_UNSIGNED_BYTE, self.width, self.height
            )
        )

    @property
    def released(self) -> bool:
        """Whether :meth:`release` has destroyed the context."""
        return self._ctx is None

    def is_current(self) -> bool:
        """Return whether this context is OSMesa's current one on this thread.

        OSMesa keeps its own per-thread record, so this stays True after an
        EGL context was made current in between.
        """
        return self._ctx is not None and self._get_current() == self._ctx

    def load_opengl_function(self, name: str) -> int:
        """Return the address of the GL function ``name`` (0 if unknown).

        Parameters
        ----------
        name : str
            A GL entry point such as ``"glDrawArrays"``.

        Returns
        -------
        int
            The address from ``OSMesaGetProcAddress``.  Mesa's dispatch
            hands out a stub for any ``gl*`` name, so this is non-zero even
            for functions the driver does not implement.
        """
        return self._get_proc(name.encode("ascii")) or 0

    # moderngl < 5.9 and glcontext's own backends also answer to ``load``.
    load = load_opengl_function

    def __enter__(self) -> None:
        """Make the context current on this thread (no-op once released)."""
        if self._ctx is not None and not self._bind():
            raise OSMesaError(
                "OSMesaMakeCurrent failed", library=self.library, loaded=True
            )

    def __exit__(self, *exc_info: Any) -> None:
        """Unbind the context if it is the current one on this thread."""
        if self.is_current():
            self._make_current(None, None, 0, 0, 0)

    def release(self) -> None:
        """Destroy the context; safe to call more than once.

        Mesa unbinds the context first when it is current and otherwise
        leaves the current context alone.
        """
        ctx, self._ctx = self._ctx, None
        if ctx:
            self._destroy(ctx)
        self._buffer = None

    def __del__(self) -> None:
        try:
            self.release()
        except Exception:  # interpreter shutdown: ctypes may be gone
            pass

    def __repr__(self) -> str:
        state = "released" if self._ctx is None else f"{self.width}x{self.height}"
        return f"<OSMesaLoader {self.library!r} {state}>"
