"""Render targets and readback.

One readback contract: :meth:`RenderTarget.read_rgba` returns ``(H, W, 4)``
with a top-left origin (row 0 is the top of the image), ``uint8`` for an
RGBA8 (``"u1"``) target and ``float32`` for ``"f2"`` / ``"f4"`` targets, in
the colour space the shader wrote: linear, or sRGB-encoded for a target
created with ``srgb=True`` (``docs/COLOR.md``).  Multisampled targets are
resolved on read: the colour alone for a colour readback, the depth too for
:meth:`RenderTarget.read_depth`.
"""

from __future__ import annotations

import weakref
from typing import Any, NamedTuple

import moderngl
import numpy as np
from numpy.typing import NDArray

from .._validate import show
from ..errors import InvalidArgumentError, LimitExceededError, ShadelabError
from ..formats import DTYPES, pixel_format

__all__ = ["RenderTarget", "DTYPES", "DEPTH_DTYPES", "check_size", "check_samples", "supported_samples"]

DEPTH_DTYPES = ("u3", "f4")


def check_size(size: Any, limits: dict[str, Any] | None = None, name: str = "size") -> tuple[int, int]:
    """Validate a ``(width, height)`` pair, optionally against GL limits."""
    try:
        w, h = size
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name}: expected (width, height), got {size!r}") from None
    for label, v in (("width", w), ("height", h)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
            raise InvalidArgumentError(f"{name}: expected integer {label}, got {show(v)}")
        if v <= 0:
            raise InvalidArgumentError(f"{name}: expected {label} >= 1, got {v}")
    w, h = int(w), int(h)
    if limits:
        lim = limits.get("max_renderbuffer_size")
        if lim and (w > lim or h > lim):
            raise LimitExceededError(f"{name}: {w}x{h} exceeds GL_MAX_RENDERBUFFER_SIZE={lim}")
        vp = limits.get("max_viewport_dims")
        if vp and (w > vp[0] or h > vp[1]):
            raise LimitExceededError(f"{name}: {w}x{h} exceeds GL_MAX_VIEWPORT_DIMS={vp[0]}x{vp[1]}")
        tex = limits.get("max_texture_size")
        if tex and (w > tex or h > tex):
            raise LimitExceededError(f"{name}: {w}x{h} exceeds GL_MAX_TEXTURE_SIZE={tex}")
    return w, h


def supported_samples(max_samples: int | None = None) -> tuple[int, ...]:
    """The MSAA sample counts a target accepts.

    0 (none; 1 means the same) and the powers of two up to ``max_samples`` (a context's
    ``GL_MAX_SAMPLES``; 2, 4, 8, 16 when unknown).

    A GL implementation may round a count up to one it stores (llvmpipe stores 4 for 2).
    """
    top = 16 if max_samples is None else int(max_samples)
    return (0,) + tuple(2 ** k for k in range(1, 8) if 2 ** k <= top)


def check_samples(samples: Any, max_samples: int | None = None, name: str = "samples") -> int:
    """Validate an MSAA sample count (before any GL object is made); returns it as an int.

    Raises :class:`InvalidArgumentError` (not an integer >= 0, or not 0, 1 or a power of two) or
    :class:`LimitExceededError` (above ``max_samples``), naming ``name`` and the supported counts.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 0:
        raise InvalidArgumentError(f"{name}: expected an integer >= 0, got {samples!r}")
    samples = int(samples)
    if samples <= 1:
        return samples
    counts = supported_samples(max_samples)
    where = " (up to the context's GL_MAX_SAMPLES)" if max_samples is None else f" (GL_MAX_SAMPLES={max_samples} here)"
    supported = f"supported: {', '.join(map(str, counts))}{where}"
    if samples & (samples - 1):
        raise InvalidArgumentError(f"{name}: expected 0 (no MSAA) or a power of two, got {samples}; {supported}")
    if max_samples is not None and samples > max_samples:
        raise LimitExceededError(f"{name}: {samples} exceeds GL_MAX_SAMPLES={max_samples}; "
                                 f"supported: {', '.join(map(str, counts))}")
    return samples


class _RawDepth(NamedTuple):
    """A depth buffer made by raw GL (``shadelab.gl.rawgl``), GL_DEPTH_COMPONENT32F: a texture or a renderbuffer."""

    renderbuffer: bool
    glo: int


def _delete_depth(gl: Any, raw: list[_RawDepth]) -> None:
    for dep in raw:
        if dep.renderbuffer:
            gl.delete_renderbuffer(dep.glo)
        else:
            gl.delete_texture(dep.glo)


class _DroppedDepth:
    """The raw depth names of a target dropped without ``release()``, queued on its moderngl context.

    moderngl queues its own dropped objects there (``gc_mode="context_gc"``) and ``Context.gc`` releases
    them with the context current; this releases the names moderngl does not know about the same way.
    """

    def __init__(self, gl: Any, raw: list[_RawDepth]) -> None:
        self.gl, self.raw = gl, raw

    def release(self) -> None:
        raw, self.raw = self.raw, []
        _delete_depth(self.gl, raw)


def _queue_dropped(ctx: Any, gl: Any, raw: list[_RawDepth]) -> None:
    if getattr(ctx, "gc_mode", None) == "context_gc":
        ctx.objects.append(_DroppedDepth(gl, raw))


def _framebuffer(ctx: Any, gl: Any, colors: list[Any], depth: Any) -> moderngl.Framebuffer:
    """A moderngl framebuffer of ``colors`` and ``depth`` (None, a moderngl depth object or a :class:`_RawDepth`).

    moderngl refuses a depth attachment it did not make as one, so a raw one is attached by raw GL
    (checked complete) and the framebuffer's depth mask turned on, as moderngl does for its own.
    """
    if not isinstance(depth, _RawDepth):
        return ctx.framebuffer(colors, depth)
    fbo = ctx.framebuffer(colors)
    try:
        if depth.renderbuffer:
            gl.attach_depth_renderbuffer(fbo.glo, depth.glo)
        else:
            gl.attach_depth_texture(fbo.glo, depth.glo)
    except BaseException:
        fbo.release()
        raise
    fbo.depth_mask = True
    return fbo


def _limits_of(context: Any) -> dict[str, Any]:
    info = getattr(context, "info", None)
    if info is None or not hasattr(info, "max_samples"):
        return {}
    return {
        "max_renderbuffer_size": info.max_renderbuffer_size,
        "max_viewport_dims": tuple(info.max_viewport_dims),
        "max_texture_size": info.max_texture_size,
        "max_samples": info.max_samples,
    }


class RenderTarget:
    """An offscreen framebuffer: colour (RGBA8, RGBA16F or RGBA32F) plus depth.

    Parameters
    ----------
    context : shadelab.Context
        The context that owns the GL objects.
    size : (int, int)
        Width and height in pixels, checked against the context's limits.
    samples : int
        0 for none (1 is the same), else an MSAA sample count: a power of two
        <= GL_MAX_SAMPLES (:func:`supported_samples`; resolved on read).
    dtype : {"u1", "f2", "f4"}
        Colour format; float targets keep values outside [0, 1].
    depth : bool
        Attach a depth buffer.
    depth_dtype : {"u3", "f4"}
        ``"u3"``: 24-bit fixed point (moderngl's default); ``"f4"``:
        GL_DEPTH_COMPONENT32F, for reversed-Z (``Renderer(reversed_z=True)``): on GL 4.3+
        allocated once by raw GL (``shadelab.gl.rawgl``: a texture, or with MSAA a renderbuffer,
        attached to moderngl's framebuffers and deleted on release); on older GLs moderngl's
        DEPTH_COMPONENT24 buffer re-specified as 32F (:attr:`single_allocation`).
    srgb : bool
        An sRGB output target: effects that draw into it encode their final
        linear colour with the exact sRGB curve after clamping to [0, 1] (the
        ``SRGB_OUTPUT`` define) and the renderer encodes the clear colour the
        same way.  The storage is the same plain RGBA8 / float format (no
        ``GL_SRGB8_ALPHA8``, no ``GL_FRAMEBUFFER_SRGB``), so readback returns
        the encoded values and blending happens on encoded values.  Alpha is
        never encoded.
    """

    def __init__(self, context: Any, size: tuple[int, int], samples: int = 0, dtype: str = "u1", depth: bool = True,
                 depth_dtype: str = "u3", srgb: bool = False) -> None:
        limits = _limits_of(context)
        if not isinstance(srgb, (bool, np.bool_)):
            raise InvalidArgumentError(f"srgb: expected True or False, got {srgb!r}")
        self.srgb = bool(srgb)
        self.size = check_size(size, limits)
        fmt = pixel_format(dtype)
        samples = check_samples(samples, limits.get("max_samples"))
        if samples == 1:
            samples = 0
        if depth_dtype not in DEPTH_DTYPES:
            raise InvalidArgumentError(
                f"depth_dtype: expected one of {', '.join(map(repr, DEPTH_DTYPES))}, got {depth_dtype!r}")
        self.samples = int(samples)
        self.dtype = fmt.name
        self.format = fmt
        self.depth_dtype = depth_dtype
        self.has_depth = bool(depth)
        self._context = context
        if hasattr(context, "ensure_current"):
            context.ensure_current()
        ctx = context.ctx
        gl_dtype = fmt.gl_dtype
        self._objects: list[Any] = []
        self._raw_depth: list[_RawDepth] = []     # depth buffers made here by raw GL: deleted on release
        self._gl: Any = None                      # the raw GL functions (a float depth buffer only)
        self._depth: Any = None                   # the drawn depth buffer (framebuffer_with_depth)
        self._dropped: Any = None                 # queues the raw names if the target is dropped unreleased
        if depth and depth_dtype == "f4":
            from .rawgl import gl_functions

            self._gl = gl_functions(ctx)
        #: Whether a float depth buffer is allocated once, as GL_DEPTH_COMPONENT32F (GL 4.3+, the shadow
        #: maps' rule), not made by moderngl as DEPTH_COMPONENT24 and re-specified (two full allocations).
        self.single_allocation = self._gl is not None and ctx.version_code >= 430
        gl = self._gl

        def keep(obj: Any) -> Any:
            self._objects.append(obj)  # released (in reverse) if a later step fails
            return obj

        def new_depth(samples: int) -> Any:
            """The depth buffer: a moderngl object, or a :class:`_RawDepth` allocated once as 32F."""
            if self.single_allocation:
                raw = (_RawDepth(True, gl.new_depth32f_renderbuffer(self.size, samples)) if samples
                       else _RawDepth(False, gl.new_depth32f_texture(self.size)))
                self._raw_depth.append(raw)
                return raw
            if samples:
                dep = keep(ctx.depth_renderbuffer(self.size, samples=samples))
                if gl is not None:
                    gl.make_depth32f_renderbuffer(dep.glo, self.size, samples)
                return dep
            dep = keep(ctx.depth_texture(self.size))
            if gl is not None:
                gl.make_depth32f_texture(dep.glo, self.size)
            return dep

        try:
            if self.samples:
                color = keep(ctx.renderbuffer(self.size, 4, samples=self.samples, dtype=gl_dtype))
                self._depth = new_depth(self.samples) if depth else None
                self.fbo = keep(_framebuffer(ctx, gl, [color], self._depth))
                rcolor = keep(ctx.texture(self.size, 4, dtype=gl_dtype))
                rdep = new_depth(0) if depth else None
                self.resolve_fbo = keep(_framebuffer(ctx, gl, [rcolor], rdep))
                # the same colour texture alone: a colour readback resolves only the colour (a
                # multisampled depth resolve is a second full-target pass, ~1/3 of the resolve on llvmpipe)
                self._resolve_color_fbo = keep(ctx.framebuffer([rcolor])) if depth else self.resolve_fbo
            else:
                color = keep(ctx.texture(self.size, 4, dtype=gl_dtype))
                self._depth = new_depth(0) if depth else None
                self.fbo = keep(_framebuffer(ctx, gl, [color], self._depth))
                self.resolve_fbo = self._resolve_color_fbo = self.fbo
        except Exception:
            for obj in reversed(self._objects):
                obj.release()
            self._objects.clear()
            self._delete_raw_depth()
            raise
        # a target dropped without release(): its raw names go with moderngl's objects (Context.gc)
        self._dropped = weakref.finalize(self, _queue_dropped, ctx, gl, self._raw_depth) if self._raw_depth else None
        if self._dropped is not None:
            self._dropped.atexit = False
        # framebuffers first, then their attachments
        self._objects.sort(key=lambda o: not isinstance(o, moderngl.Framebuffer))
        self.color_texture = self.resolve_fbo.color_attachments[0]
        self._out_dtype = fmt.readback
        #: GL objects made for this target on demand and released with it (each has ``release()``):
        #: the output buffers of :mod:`shadelab.gl.outputs`, by output set
        self.extras: dict[Any, Any] = {}
        self._released = False

    @property
    def width(self) -> int:
        """Width in pixels."""
        return self.size[0]

    @property
    def height(self) -> int:
        """Height in pixels."""
        return self.size[1]

    @property
    def out_dtype(self) -> np.dtype:
        """The dtype :meth:`read_rgba` returns: uint8 (u1) or float32 (f2/f4)."""
        return self._out_dtype

    def use(self) -> None:
        """Make the context current and bind this target's framebuffer for drawing.

        Raises
        ------
        ShadelabError
            When the target was released.
        """
        self._alive()
        if hasattr(self._context, "ensure_current"):
            self._context.ensure_current()
        self.fbo.use()

    def clear(self, color: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0), depth: float = 1.0) -> None:
        """Clear the colour (and depth) buffers.

        Parameters
        ----------
        color : (float, float, float, float), optional
            The RGBA written, as the target stores it (no encoding here).
        depth : float, optional
            The depth written.

        Raises
        ------
        ShadelabError
            When the target was released.
        """
        self._alive()
        self.fbo.clear(*color, depth=depth)

    def _alive(self) -> None:
        if self._released:
            raise ShadelabError("RenderTarget already released")

    def resolve(self, depth: bool = True) -> None:
        """Resolve MSAA samples into the single-sample buffers of :attr:`resolve_fbo` (no-op without MSAA).

        Parameters
        ----------
        depth : bool, optional
            Resolve the depth buffer too (False: the colour only, which is what a colour readback
            needs; the resolved depth then keeps what it held).

        Raises
        ------
        ShadelabError
            When the target was released.
        """
        self._alive()
        if self.samples:
            self._context.ctx.copy_framebuffer(self.resolve_fbo if depth else self._resolve_color_fbo, self.fbo)

    def check_out(self, out: object) -> None:
        """Raise :class:`InvalidArgumentError` unless ``out`` can receive this target's pixels.

        Parameters
        ----------
        out : object
            The array to check.

        Raises
        ------
        InvalidArgumentError
            When ``out`` is not a writeable C-contiguous (H, W, 4) array of :attr:`out_dtype`.
        """
        w, h = self.size
        if not isinstance(out, np.ndarray) or out.shape != (h, w, 4) or out.dtype != self._out_dtype:
            got = f"{out.shape} {out.dtype}" if isinstance(out, np.ndarray) else type(out).__name__
            raise InvalidArgumentError(f"out: expected a ({h}, {w}, 4) {self._out_dtype} array, got {got}")
        if not out.flags.c_contiguous or not out.flags.writeable:
            raise InvalidArgumentError("out: expected a writeable C-contiguous array")

    def read_into(self, out: NDArray) -> NDArray:
        """Read the colour buffer into ``out`` ((H, W, 4), this target's out_dtype, C-contiguous).

        Returns ``out``.  shadelab's shaders store the image top row first, so
        this is one straight copy from GL into ``out``: no flip, no allocation.

        Parameters
        ----------
        out : numpy.ndarray
            (H, W, 4) of :attr:`out_dtype`, C-contiguous and writeable.

        Returns
        -------
        numpy.ndarray
            ``out``.

        Raises
        ------
        InvalidArgumentError
            When ``out`` cannot receive the pixels (:meth:`check_out`).
        """
        self.check_out(out)
        self.resolve(depth=False)
        gl_dtype = self.format.readback_gl_dtype
        # framebuffer row 0 is the image's top row (chunks/framebuffer.glsl): one straight copy
        self.resolve_fbo.read_into(out, components=4, dtype=gl_dtype)
        return out

    def read_rgba(self) -> NDArray:
        """A new ``(H, W, 4)`` array, top-left origin; uint8 (u1) or float32 (f2/f4).

        Returns
        -------
        numpy.ndarray
            The image, (H, W, 4).
        """
        w, h = self.size
        out = np.empty((h, w, 4), dtype=self._out_dtype)  # made here to fit: read_into's checks not needed
        self.resolve(depth=False)
        self.resolve_fbo.read_into(out, components=4, dtype=self.format.readback_gl_dtype)
        return out

    def read_depth(self) -> NDArray[np.float32]:
        """Window-space depth ``(H, W)`` float32 in [0, 1], top-left origin.

        Returns
        -------
        numpy.ndarray
            The depth, (H, W) float32.

        Raises
        ------
        ShadelabError
            When the target has no depth buffer or was released.
        """
        self._alive()
        if not self.has_depth:
            raise ShadelabError("read_depth: this RenderTarget was created with depth=False")
        self.resolve()
        w, h = self.size
        raw = self.resolve_fbo.read(components=1, attachment=-1, dtype="f4")
        return np.frombuffer(raw, dtype=np.float32).reshape(h, w).copy()

    def to_image(self):
        """The colour buffer as a Pillow RGBA image (float targets clamped to [0, 1] and quantised).

        Returns
        -------
        PIL.Image.Image
            The image.
        """
        from ..frame import to_pil

        return to_pil(self.read_rgba())

    def save(self, path: str) -> None:
        """Write the colour buffer to ``path`` (format from the extension; see :func:`shadelab.frame.save_image`).

        Parameters
        ----------
        path : str
            The file to write; its extension chooses the format.

        Raises
        ------
        InvalidArgumentError
            When the extension names no format Pillow writes.
        """
        from ..frame import save_image

        save_image(self.read_rgba(), path)

    def release(self) -> None:
        """Free the GL objects; safe to call twice."""
        if self._released:
            return
        self._released = True
        if getattr(self._context, "released", False):
            return  # the context is gone and took its objects with it
        if hasattr(self._context, "ensure_current"):
            self._context.ensure_current()
        ctx = self._context.ctx
        glos = {self.fbo.glo, self.resolve_fbo.glo, self._resolve_color_fbo.glo}
        for extra in self.extras.values():
            glos.update(getattr(extra, "framebuffer_glos", ()))
        if ctx.fbo is not None and ctx.fbo.glo in glos:
            # moderngl: releasing the bound framebuffer leaves a dangling binding
            # (the next framebuffer creation then raises GL_INVALID_OPERATION).
            ctx.detect_framebuffer(0).use()
        extras = list(self.extras.values())
        self.extras.clear()
        for extra in extras:
            extra.release()
        for obj in self._objects:
            obj.release()
        self._objects.clear()
        self._delete_raw_depth()

    def _delete_raw_depth(self) -> None:
        raw, self._raw_depth = self._raw_depth, []
        if self._dropped is not None:
            self._dropped.detach()
        _delete_depth(self._gl, raw)

    def framebuffer_with_depth(self, color_attachments: list[Any]) -> moderngl.Framebuffer:
        """A new framebuffer of ``color_attachments`` and this target's depth buffer (the one drawn into).

        For extra attachments drawn in the same pass (:mod:`shadelab.gl.outputs`).  The caller
        releases it, before the target is released.

        Parameters
        ----------
        color_attachments : list of moderngl.Texture or moderngl.Renderbuffer
            The colour attachments, of this target's size and sample count.

        Returns
        -------
        moderngl.Framebuffer
            The framebuffer, depth writes on; without a depth buffer when the target has none.

        Raises
        ------
        ShadelabError
            When the target was released, or GL refuses the framebuffer.
        """
        self._alive()
        return _framebuffer(self._context.ctx, self._gl, list(color_attachments), self._depth)

    def __enter__(self) -> "RenderTarget":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()

    def __repr__(self) -> str:
        w, h = self.size
        srgb = ", srgb=True" if self.srgb else ""
        return (f"RenderTarget({w}x{h}, dtype={self.dtype!r}, samples={self.samples},"
                f" depth_dtype={self.depth_dtype!r}{srgb})")
