"""Raw OpenGL entry points that moderngl does not expose, via ctypes.

moderngl 5.13 has no clip-control setting and no float depth format.  The
function addresses come from the loader moderngl itself used for the context
(``ctx.mglo._context.load_opengl_function``: glcontext's EGL backend, or
shadelab's OSMesa loader), so they belong to the same driver and context.

Only what shadelab needs is here: ``glClipControl`` (GL 4.5 /
ARB_clip_control) and re-specifying a depth texture or renderbuffer as
``GL_DEPTH_COMPONENT32F`` for reversed-Z, texture wrap modes moderngl
cannot set (``GL_MIRRORED_REPEAT``), and for ``Renderer.render_stream``
``glFlush``, fences (``glFenceSync`` / ``glClientWaitSync`` / ``glDeleteSync``) and a
``glReadPixels`` from a framebuffer bound to ``GL_READ_FRAMEBUFFER`` only (moderngl's reads bind
``GL_FRAMEBUFFER``), and for the shadow maps a 2D texture made ``GL_DEPTH_COMPONENT32F`` by its one
``glTexImage2D`` (:meth:`GLFunctions.new_depth32f_texture`; moderngl's ``depth_texture`` would
allocate a ``GL_DEPTH_COMPONENT24`` image first, a second full allocation) and attached to a
framebuffer; the same texture for a reversed-Z render target's depth, and for a multisampled one a
renderbuffer made ``GL_DEPTH_COMPONENT32F`` by its one ``glRenderbufferStorageMultisample``
(:meth:`GLFunctions.new_depth32f_renderbuffer`).  Functions are looked up on first use; every call
restores the bindings it touched.
"""

from __future__ import annotations

import ctypes
from typing import Any

from ..errors import ShadelabError

__all__ = ["GLFunctions", "gl_functions", "GL_DEPTH_COMPONENT32F"]

GL_TEXTURE_2D = 0x0DE1
GL_TEXTURE_BINDING_2D = 0x8069
GL_TEXTURE_INTERNAL_FORMAT = 0x1003
GL_TEXTURE_MIN_FILTER = 0x2801
GL_TEXTURE_MAG_FILTER = 0x2800
GL_TEXTURE_COMPARE_MODE = 0x884C
GL_NEAREST = 0x2600
GL_NONE = 0
GL_DRAW_FRAMEBUFFER = 0x8CA9
GL_DRAW_FRAMEBUFFER_BINDING = 0x8CA6
GL_DEPTH_ATTACHMENT = 0x8D00
GL_FRAMEBUFFER_COMPLETE = 0x8CD5
GL_RENDERBUFFER = 0x8D41
GL_RENDERBUFFER_BINDING = 0x8CA7
GL_RENDERBUFFER_SAMPLES = 0x8CAB
GL_RENDERBUFFER_INTERNAL_FORMAT = 0x8D44
GL_DEPTH_COMPONENT = 0x1902
GL_DEPTH_COMPONENT32F = 0x8CAC
GL_FLOAT = 0x1406
GL_LOWER_LEFT = 0x8CA1
GL_NEGATIVE_ONE_TO_ONE = 0x935E
GL_ZERO_TO_ONE = 0x935F
GL_CLIP_ORIGIN = 0x935C
GL_CLIP_DEPTH_MODE = 0x935D
GL_NO_ERROR = 0

_u = ctypes.c_uint
_i = ctypes.c_int
_SIGS: dict[str, tuple[Any, tuple[Any, ...]]] = {  # name -> (restype, argtypes)
    "glClipControl": (None, (_u, _u)),
    "glGetIntegerv": (None, (_u, ctypes.POINTER(_i))),
    "glBindTexture": (None, (_u, _u)),
    "glTexImage2D": (None, (_u, _i, _i, _i, _i, _i, _u, _u, ctypes.c_void_p)),
    "glBindRenderbuffer": (None, (_u, _u)),
    "glRenderbufferStorageMultisample": (None, (_u, _i, _u, _i, _i)),
    "glGetError": (_u, ()),
    "glTexParameteri": (None, (_u, _u, _i)),
    # shadow maps (shadelab/gl/shadowmap.py): a depth texture allocated once, attached to a framebuffer
    "glGenTextures": (None, (_i, ctypes.POINTER(_u))),
    "glDeleteTextures": (None, (_i, ctypes.POINTER(_u))),
    "glGetTexLevelParameteriv": (None, (_u, _i, _u, ctypes.POINTER(_i))),
    "glFramebufferTexture2D": (None, (_u, _u, _u, _u, _i)),
    "glCheckFramebufferStatus": (_u, (_u,)),
    # reversed-Z targets (shadelab/gl/target.py): a multisampled depth renderbuffer allocated once
    "glGenRenderbuffers": (None, (_i, ctypes.POINTER(_u))),
    "glDeleteRenderbuffers": (None, (_i, ctypes.POINTER(_u))),
    "glGetRenderbufferParameteriv": (None, (_u, _u, ctypes.POINTER(_i))),
    "glFramebufferRenderbuffer": (None, (_u, _u, _u, _u)),
    # render_stream (shadelab/gl/stream.py): a flush and a read that binds only the READ framebuffer
    "glFlush": (None, ()),
    "glBindFramebuffer": (None, (_u, _u)),
    "glReadBuffer": (None, (_u,)),
    "glPixelStorei": (None, (_u, _i)),
    "glClampColor": (None, (_u, _u)),
    "glReadPixels": (None, (_i, _i, _i, _i, _u, _u, ctypes.c_void_p)),
    # render_stream's deferred readback: wait for one frame (a fence), not for every queued one
    "glFenceSync": (ctypes.c_void_p, (_u, _u)),
    "glClientWaitSync": (_u, (ctypes.c_void_p, _u, ctypes.c_uint64)),
    "glDeleteSync": (None, (ctypes.c_void_p,)),
}
GL_TEXTURE_WRAP_S = 0x2802
GL_TEXTURE_WRAP_T = 0x2803
GL_WRAP_MODES = {"repeat": 0x2901, "clamp": 0x812F, "mirror": 0x8370}  # REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT


class GLFunctions:
    """The few raw GL functions of one moderngl context."""

    def __init__(self, ctx: Any) -> None:
        try:
            self._load = ctx.mglo._context.load_opengl_function
        except AttributeError as exc:
            raise ShadelabError(
                "this moderngl build does not expose its GL loader "
                f"(ctx.mglo._context.load_opengl_function): {exc}"
            ) from None
        self._fns: dict[str, Any] = {}

    def _fn(self, name: str) -> Any:
        fn = self._fns.get(name)
        if fn is None:
            res, args = _SIGS[name]
            addr = int(self._load(name) or 0)
            if not addr:
                raise ShadelabError(f"the driver has no {name} (glClipControl needs GL 4.5 or ARB_clip_control)")
            fn = self._fns[name] = ctypes.CFUNCTYPE(res, *args)(addr)
        return fn

    def __getattr__(self, name: str) -> Any:
        if name in _SIGS:
            return self._fn(name)
        raise AttributeError(name)

    def require(self, *names: str) -> "GLFunctions":
        """Look the functions up now (so that a missing one fails early)."""
        for n in names:
            self._fn(n)
        return self

    def set_texture_wrap(self, glo: int, wrap_s: str, wrap_t: str) -> None:
        """GL_TEXTURE_WRAP_S/T of 2D texture ``glo`` ("repeat", "clamp", "mirror")."""
        prev = self.get_int(GL_TEXTURE_BINDING_2D)
        self._fn("glBindTexture")(GL_TEXTURE_2D, glo)
        self._fn("glTexParameteri")(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_WRAP_MODES[wrap_s])
        self._fn("glTexParameteri")(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_WRAP_MODES[wrap_t])
        self._fn("glBindTexture")(GL_TEXTURE_2D, prev)

    def get_int(self, pname: int) -> int:
        """The integer GL state ``pname`` (glGetIntegerv)."""
        v = _i(0)
        self._fn("glGetIntegerv")(pname, ctypes.byref(v))
        return v.value

    def clip_control(self) -> tuple[int, int]:
        """The current (GL_CLIP_ORIGIN, GL_CLIP_DEPTH_MODE)."""
        return self.get_int(GL_CLIP_ORIGIN), self.get_int(GL_CLIP_DEPTH_MODE)

    def set_clip_control(self, origin: int, depth_mode: int) -> None:
        """Set glClipControl(origin, depth_mode)."""
        self._fn("glClipControl")(origin, depth_mode)

    def make_depth32f_texture(self, glo: int, size: tuple[int, int]) -> None:
        """Re-specify the (mutable) 2D depth texture ``glo`` as GL_DEPTH_COMPONENT32F."""
        prev = self.get_int(GL_TEXTURE_BINDING_2D)
        self._fn("glBindTexture")(GL_TEXTURE_2D, glo)
        self._fn("glTexImage2D")(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, size[0], size[1], 0,
                                  GL_DEPTH_COMPONENT, GL_FLOAT, None)
        self._fn("glBindTexture")(GL_TEXTURE_2D, prev)
        self._check("glTexImage2D(GL_DEPTH_COMPONENT32F)")

    def new_depth32f_texture(self, size: tuple[int, int]) -> int:
        """A new 2D texture of ``size`` texels, GL_DEPTH_COMPONENT32F, allocated by one glTexImage2D.

        Filters NEAREST (complete without mipmaps; ``texelFetch`` reads it) and compare mode off.
        The caller owns the name (:meth:`delete_texture`).  On a GL error the name is deleted and
        :class:`~shadelab.errors.ShadelabError` raised.
        """
        name = _u(0)
        self._fn("glGenTextures")(1, ctypes.byref(name))
        prev = self.get_int(GL_TEXTURE_BINDING_2D)
        bind, param = self._fn("glBindTexture"), self._fn("glTexParameteri")
        bind(GL_TEXTURE_2D, name.value)
        param(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST)
        param(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST)
        param(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_NONE)
        self._fn("glTexImage2D")(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, size[0], size[1], 0,
                                  GL_DEPTH_COMPONENT, GL_FLOAT, None)
        bind(GL_TEXTURE_2D, prev)
        try:
            self._check("glTexImage2D(GL_DEPTH_COMPONENT32F)")
        except ShadelabError:
            self.delete_texture(name.value)
            raise
        return name.value

    def delete_texture(self, glo: int) -> None:
        """GlDeleteTextures of the one texture ``glo`` (made by :meth:`new_depth32f_texture`)."""
        self._fn("glDeleteTextures")(1, ctypes.byref(_u(glo)))

    def texture_internal_format(self, glo: int) -> int:
        """GL_TEXTURE_INTERNAL_FORMAT of level 0 of the 2D texture ``glo`` (glGetTexLevelParameteriv)."""
        prev = self.get_int(GL_TEXTURE_BINDING_2D)
        self._fn("glBindTexture")(GL_TEXTURE_2D, glo)
        v = _i(0)
        self._fn("glGetTexLevelParameteriv")(GL_TEXTURE_2D, 0, GL_TEXTURE_INTERNAL_FORMAT, ctypes.byref(v))
        self._fn("glBindTexture")(GL_TEXTURE_2D, prev)
        return v.value

    def attach_depth_texture(self, fbo: int, glo: int) -> None:
        """Attach 2D texture ``glo`` as framebuffer ``fbo``'s depth attachment; raise unless it is then complete."""
        self._attach_depth(fbo, glo, renderbuffer=False)

    def attach_depth_renderbuffer(self, fbo: int, glo: int) -> None:
        """Attach renderbuffer ``glo`` as framebuffer ``fbo``'s depth attachment; raise unless it is then complete."""
        self._attach_depth(fbo, glo, renderbuffer=True)

    def _attach_depth(self, fbo: int, glo: int, renderbuffer: bool) -> None:
        prev = self.get_int(GL_DRAW_FRAMEBUFFER_BINDING)
        self._fn("glBindFramebuffer")(GL_DRAW_FRAMEBUFFER, fbo)
        if renderbuffer:
            self._fn("glFramebufferRenderbuffer")(GL_DRAW_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, glo)
        else:
            self._fn("glFramebufferTexture2D")(GL_DRAW_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, glo, 0)
        status = self._fn("glCheckFramebufferStatus")(GL_DRAW_FRAMEBUFFER)
        self._fn("glBindFramebuffer")(GL_DRAW_FRAMEBUFFER, prev)
        self._check(f"glFramebuffer{'Renderbuffer' if renderbuffer else 'Texture2D'}(GL_DEPTH_ATTACHMENT)")
        if status != GL_FRAMEBUFFER_COMPLETE:
            what = "renderbuffer" if renderbuffer else "texture"
            raise ShadelabError(f"a framebuffer with a GL_DEPTH_COMPONENT32F depth {what} is incomplete "
                                f"(status 0x{status:04X})")

    def new_depth32f_renderbuffer(self, size: tuple[int, int], samples: int) -> int:
        """A new renderbuffer of ``size`` pixels and ``samples`` samples, GL_DEPTH_COMPONENT32F, allocated once.

        One ``glRenderbufferStorageMultisample`` (moderngl's ``depth_renderbuffer`` would allocate a
        GL_DEPTH_COMPONENT24 image first).  The caller owns the name (:meth:`delete_renderbuffer`).
        On a GL error the name is deleted and :class:`~shadelab.errors.ShadelabError` raised.
        """
        name = _u(0)
        self._fn("glGenRenderbuffers")(1, ctypes.byref(name))
        prev = self.get_int(GL_RENDERBUFFER_BINDING)
        self._fn("glBindRenderbuffer")(GL_RENDERBUFFER, name.value)
        self._fn("glRenderbufferStorageMultisample")(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT32F, size[0], size[1])
        self._fn("glBindRenderbuffer")(GL_RENDERBUFFER, prev)
        try:
            self._check("glRenderbufferStorageMultisample(GL_DEPTH_COMPONENT32F)")
        except ShadelabError:
            self.delete_renderbuffer(name.value)
            raise
        return name.value

    def delete_renderbuffer(self, glo: int) -> None:
        """GlDeleteRenderbuffers of the one renderbuffer ``glo`` (made by :meth:`new_depth32f_renderbuffer`)."""
        self._fn("glDeleteRenderbuffers")(1, ctypes.byref(_u(glo)))

    def renderbuffer_format(self, glo: int) -> tuple[int, int]:
        """(GL_RENDERBUFFER_INTERNAL_FORMAT, GL_RENDERBUFFER_SAMPLES) of renderbuffer ``glo``."""
        prev = self.get_int(GL_RENDERBUFFER_BINDING)
        self._fn("glBindRenderbuffer")(GL_RENDERBUFFER, glo)
        fmt, samples = _i(0), _i(0)
        query = self._fn("glGetRenderbufferParameteriv")
        query(GL_RENDERBUFFER, GL_RENDERBUFFER_INTERNAL_FORMAT, ctypes.byref(fmt))
        query(GL_RENDERBUFFER, GL_RENDERBUFFER_SAMPLES, ctypes.byref(samples))
        self._fn("glBindRenderbuffer")(GL_RENDERBUFFER, prev)
        return fmt.value, samples.value

    def make_depth32f_renderbuffer(self, glo: int, size: tuple[int, int], samples: int) -> None:
        """Re-specify the renderbuffer ``glo`` as GL_DEPTH_COMPONENT32F with ``samples`` samples."""
        prev = self.get_int(GL_RENDERBUFFER_BINDING)
        self._fn("glBindRenderbuffer")(GL_RENDERBUFFER, glo)
        self._fn("glRenderbufferStorageMultisample")(GL_RENDERBUFFER, samples, GL_DEPTH_COMPONENT32F, size[0], size[1])
        self._fn("glBindRenderbuffer")(GL_RENDERBUFFER, prev)
        self._check("glRenderbufferStorageMultisample(GL_DEPTH_COMPONENT32F)")

    def _check(self, what: str) -> None:
        err = self._fn("glGetError")()
        if err != GL_NO_ERROR:
            raise ShadelabError(f"{what} failed with GL error 0x{err:04X}")


def gl_functions(ctx: Any) -> GLFunctions:
    """The :class:`GLFunctions` of a moderngl context (kept on ``ctx.extra``-free storage of the caller)."""
    return GLFunctions(ctx)
