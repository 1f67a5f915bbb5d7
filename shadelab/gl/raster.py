"""A frame's raster state: culling, front face, blending and depth writes, set only where they change.

:class:`FrameRaster` records what one frame has set so far.  A frame starts from
what the renderer's ``_begin`` sets (``enable_only(DEPTH_TEST)``: culling and
blending off; the target's framebuffer with depth writes on); each draw then
calls GL only for what it needs other than that (:meth:`FrameRaster.set`), and
the frame ends in the state every frame leaves (:meth:`FrameRaster.restore`):
culling and blending off, depth writes on, a clockwise front face.  Nothing is
kept between frames, so GL state a user's code sets on the context between
frames never reaches a frame (``tests/test_gl_state.py``).
"""

from __future__ import annotations

from typing import Any

import moderngl

from .uploads import BLEND_FUNCS

__all__ = ["FrameRaster"]


class FrameRaster:
    """What one frame has set of the raster state, on ``ctx`` drawing into framebuffer ``fbo``."""

    __slots__ = ("ctx", "fbo", "cull", "front", "blend", "depth_mask")

    def __init__(self, ctx: moderngl.Context, fbo: Any) -> None:
        self.ctx, self.fbo = ctx, fbo
        self.cull = "none"          # as enable_only(DEPTH_TEST) left it
        self.front: str | None = None  # not known until a draw sets it
        self.blend = "opaque"
        self.depth_mask = True      # set before the clear

    def set(self, cull: str, mirrored: bool, blend: str) -> None:
        """Set culling, front face, blending and depth writes for one draw, calling GL only for what differs."""
        ctx = self.ctx
        # A mirroring world*view turns counter-clockwise front faces clockwise on
        # screen: flip GL's front face so culling and gl_FrontFacing stay right.
        # The shaders negate clip y (chunks/framebuffer.glsl: row 0 = image top), which
        # also turns counter-clockwise faces clockwise in window space.
        front = "ccw" if mirrored else "cw"
        if self.front != front:
            ctx.front_face = front
            self.front = front
        if self.cull != cull:
            if cull == "none":
                ctx.disable(moderngl.CULL_FACE)
            else:
                if self.cull == "none":
                    ctx.enable(moderngl.CULL_FACE)
                ctx.cull_face = cull
            self.cull = cull
        if self.blend != blend:
            if blend == "opaque":
                ctx.disable(moderngl.BLEND)
            else:
                if self.blend == "opaque":
                    ctx.enable(moderngl.BLEND)
                # moderngl's stubs type both as 2-tuples; a lone equation and a separate
                # rgb/alpha 4-tuple are documented (and accepted) values
                ctx.blend_equation = moderngl.FUNC_ADD  # type: ignore[assignment]
                ctx.blend_func = BLEND_FUNCS[blend]  # type: ignore[assignment]
            self.blend = blend
        mask = blend == "opaque"
        if self.depth_mask is not mask:
            self.fbo.depth_mask = mask
            self.depth_mask = mask

    def restore(self) -> None:
        """Leave the state every frame leaves, calling GL only for what this frame changed.

        Culling and blending off, depth writes on and (once a draw set one) a clockwise front face.
        """
        ctx = self.ctx
        if self.cull != "none":
            ctx.disable(moderngl.CULL_FACE)
        if self.front == "ccw":
            ctx.front_face = "cw"
        if self.blend != "opaque":
            ctx.disable(moderngl.BLEND)
        if not self.depth_mask:
            self.fbo.depth_mask = True
