"""The output buffers on GL: extra attachments of a target, drawn in the colour pass, resolved and read.

:class:`OutputBuffers` adds one integer attachment per extra output (:mod:`shadelab.outputs`) to a
:class:`~shadelab.gl.target.RenderTarget`'s colour and depth, in a framebuffer of its own (the
target's own framebuffer is untouched, so frames without outputs draw exactly as before):

===============  ===========  ===========================================================
output           attachment   cleared to
===============  ===========  ===========================================================
``normal``       RGBA32I      0 (``floatBitsToInt`` of the normal: read back as float32)
``object_id``    R32I         -1
``triangle_id``  R32I         -1
===============  ===========  ===========================================================

Integer attachments are never blended and never averaged.  With MSAA they are multisample textures,
resolved by ``shaders/output_resolve.*``, which copies sample 0 of each into a single-sample
texture (``texelFetch``): an explicit choice where ``glBlitFramebuffer`` would pick an
implementation-dependent sample.  The buffers of one output set are made on first use and kept
in the target (``RenderTarget.extras``) until it is released.
"""

from __future__ import annotations

import ctypes
from typing import Any, cast

import moderngl
import numpy as np
from numpy.typing import NDArray

from ..outputs import output_defines
from .glsl import ProgramKey

__all__ = ["OutputBuffers", "output_buffers", "resolve_key", "set_draw_ids", "read_outputs"]

_GL_COLOR = 0x1800
_COMPONENTS = {"normal": 4, "object_id": 1, "triangle_id": 1}
_CLEAR = {"normal": 0, "object_id": -1, "triangle_id": -1}


class OutputBuffers:
    """The extra attachments of one target for one set of extra outputs, and their framebuffers.

    Parameters
    ----------
    ctx : moderngl.Context
        The target's context (current).
    target : RenderTarget
        The target whose colour and depth attachments the framebuffer shares.
    extra : tuple of str
        The extra outputs, in :data:`shadelab.outputs.EXTRA_OUTPUTS` order.
    """

    def __init__(self, ctx: moderngl.Context, target: Any, extra: tuple[str, ...]) -> None:
        self.extra = extra
        self.samples = target.samples
        size = target.size
        base = target.fbo
        self._objects: list[Any] = []
        try:
            self.textures = [self._keep(ctx.texture(size, _COMPONENTS[n], samples=self.samples, dtype="i4"))
                             for n in extra]
            self.fbo = self._keep(target.framebuffer_with_depth([base.color_attachments[0], *self.textures]))
            if self.samples:
                self.resolved = [self._keep(ctx.texture(size, _COMPONENTS[n], dtype="i4")) for n in extra]
                self.resolve_fbo = self._keep(ctx.framebuffer(self.resolved))
            else:
                self.resolved = self.textures
        except Exception:
            self.release()
            raise
        load = ctx.mglo._context.load_opengl_function
        self._clear_buffer = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.c_int, ctypes.POINTER(ctypes.c_int))(
            int(load("glClearBufferiv")))
        self._vao: moderngl.VertexArray | None = None

    def _keep(self, obj: Any) -> Any:
        if obj is not None:
            self._objects.append(obj)
        return obj

    @property
    def framebuffer_glos(self) -> tuple[int, ...]:
        """The GL names of this object's framebuffers (the target unbinds them before they go)."""
        return tuple(o.glo for o in self._objects if isinstance(o, moderngl.Framebuffer))

    def clear(self) -> None:
        """Clear each extra attachment of the bound :attr:`fbo` (normal 0, ids -1) with ``glClearBufferiv``.

        ``glClear`` would write the float clear colour into the integer attachments (undefined).
        """
        for k, name in enumerate(self.extra, start=1):
            v = _CLEAR[name]
            self._clear_buffer(_GL_COLOR, k, (ctypes.c_int * 4)(v, v, v, v))

    def resolve(self, ctx: moderngl.Context, program: moderngl.Program) -> None:
        """Copy sample 0 of each multisample attachment into its single-sample texture (no-op without MSAA)."""
        if not self.samples:
            return
        for unit, (name, tex) in enumerate(zip(self.extra, self.textures, strict=True)):
            tex.use(location=unit)
            cast(moderngl.Uniform, program[f"{name}_samples"]).value = unit
        if self._vao is None:
            self._vao = self._keep(ctx.vertex_array(program, []))
        self.resolve_fbo.use()
        self._vao.render(moderngl.TRIANGLES, vertices=3)

    def read(self, w: int, h: int) -> dict[str, NDArray]:
        """The resolved buffers: normal (H, W, 3) float32, ids (H, W) int32; top-left origin."""
        out: dict[str, NDArray] = {}
        for name, tex in zip(self.extra, self.resolved, strict=True):
            raw = tex.read()
            if name == "normal":
                out[name] = np.frombuffer(raw, dtype=np.float32).reshape(h, w, 4)[..., :3].copy()
            else:
                out[name] = np.frombuffer(raw, dtype=np.int32).reshape(h, w).copy()
        return out

    def release(self) -> None:
        """Free the GL objects (framebuffers first); safe to call twice."""
        objs, self._objects = self._objects, []
        for obj in sorted(objs, key=lambda o: not isinstance(o, (moderngl.Framebuffer, moderngl.VertexArray))):
            obj.release()


def output_buffers(ctx: moderngl.Context, target: Any, extra: tuple[str, ...]) -> OutputBuffers:
    """The target's :class:`OutputBuffers` for ``extra``, made on first use and kept in ``target.extras``.

    Parameters
    ----------
    ctx : moderngl.Context
        The target's context (current).
    target : RenderTarget
        The target.
    extra : tuple of str
        The extra outputs.

    Returns
    -------
    OutputBuffers
        The buffers (released with the target).
    """
    key = ("outputs", extra)
    bufs = target.extras.get(key)
    if bufs is None:
        bufs = target.extras[key] = OutputBuffers(ctx, target, extra)
    return bufs


def resolve_key(extra: tuple[str, ...]) -> ProgramKey:
    """The program key of the MSAA resolve of ``extra`` (``shaders/output_resolve.*``).

    Each switch is the output's location in the resolve target (its location in the draw, less one).
    """
    return ProgramKey.make("output_resolve", {k: v - 1 for k, v in output_defines(extra).items()})


def set_draw_ids(program: Any, index: int, triangle_offset: int) -> None:
    """Write one draw's ``output_object_id`` and ``output_triangle_offset`` (where the program has them).

    Parameters
    ----------
    program : shadelab.gl.programs.Program
        The cache entry of the draw's program (its ``members`` and ``last`` bytes are used).
    index : int
        The draw's object id (``PlannedDraw.object_id``: a scene mesh's id, else its index in the list given).
    triangle_offset : int
        The triangles of the draws given before it.
    """
    members = program.members
    if members is None:
        prog = program.program
        members = program.members = {name: prog[name] for name in prog}
    last = program.last
    for name, value in (("output_object_id", index), ("output_triangle_offset", triangle_offset)):
        u = members.get(name)
        if u is None:
            continue
        data = np.int32(value).tobytes()
        if last.get(name) != data:
            u.write(data)
            last[name] = data
            program.uploads += 1


def read_outputs(bufs: OutputBuffers, plan: Any, size: tuple[int, int]) -> dict[str, NDArray]:
    """Read the extra outputs of a drawn plan (resolved already), triangle ids in the reference's numbering.

    A blended ``depth_sort="triangles"`` draw draws its triangles back to front, so its
    ``gl_PrimitiveID`` counts them in that order: mapped back through the draw's triangle order.

    Parameters
    ----------
    bufs : OutputBuffers
        The buffers the plan was drawn into.
    plan : shadelab.plan.FramePlan
        The plan.
    size : (int, int)
        The target's (width, height).

    Returns
    -------
    dict
        Output name -> array.
    """
    w, h = size
    out = bufs.read(w, h)
    tid = out.get("triangle_id")
    if tid is not None:
        offs = plan.triangle_offsets()
        for d in plan.given:
            if d.by_triangle:
                lo = offs[d.index]
                sel = (tid >= lo) & (tid < lo + d.mesh.n_triangles)
                if sel.any():
                    tid[sel] = lo + d.triangle_order()[tid[sel] - lo].astype(np.int32)
    return out
