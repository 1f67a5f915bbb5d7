"""The renderer: one context, its program cache, its mesh buffers and targets.

Per frame the renderer does only what changed: a program is compiled once per
(effect, defines) key; a mesh's attributes are uploaded once, and only those
the variant reads are bound; uniforms are written only when their bytes
differ from what that program last received; the target and its readback
buffer are reused while size, samples and dtype stay the same; a texture is
uploaded once per context (held weakly, like a mesh) and only bound per draw;
culling, front face, blending and depth writes are set only where a draw needs
other than what its frame has set so far (no GL state is trusted across frames:
each starts from ``enable_only(DEPTH_TEST)`` and leaves culling and blending off,
depth writes on and a clockwise front face).

A frame is planned first (:mod:`shadelab.plan`: validation, the camera, the
prepared effects, the draw order, the encoded clear colour) and the plan is
then executed here on GL; the float64 reference executes the same plan.
Blended draws are depth-tested with depth writes off (docs/COLOR.md).
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Iterator
from typing import Any, Sequence, cast

import moderngl
import numpy as np

from .._validate import StrictAttributes, flag
from ..camera import Camera
from ..effects import Effect, PreparedDraw, TargetFormat
from ..errors import ShadelabError
from ..frame import Frame, linear_depth
from ..lights import Light
from ..mesh import Mesh
from ..outputs import check_outputs
from ..plan import GL, FramePlan, PlannedDraw, pair_draws, plan_frame
from ..shadow_cache import ShadowPlanCache
from ..texture import Texture
from .context import Context, create_context, keeps_foreign_context
from .outputs import OutputBuffers, output_buffers, read_outputs, resolve_key, set_draw_ids
from .programs import Program, ProgramCache
from .raster import FrameRaster
from .rawgl import gl_functions
from .shadowmap import ShadowMaps
from .target import RenderTarget, check_size
from .uploads import GpuMesh, MeshRecord, WeakGLCache, upload_texture

__all__ = ["Renderer", "ProgramCache"]

class Renderer(StrictAttributes):
    """Renders meshes with effects into an offscreen target and reads the pixels back.

    Parameters
    ----------
    size : (int, int)
        Width, height of the default target.
    backend : {"auto", "egl", "osmesa"}
        Passed to :func:`shadelab.create_context` (ignored with ``context``).
    samples : int
        MSAA samples of the default target (0 = none), a power of two up to
        GL_MAX_SAMPLES; another count raises, naming the supported ones.
    dtype : {"u1", "f2", "f4"}
        Colour format of the default target.
    hdr : bool
        On float targets, keep per-vertex lit colours above 1 (no clamp before
        interpolation).  RGBA8 targets always saturate.
    srgb : bool
        The default target is an sRGB output target (``RenderTarget(srgb=True)``):
        the final colour is clamped and encoded with the exact sRGB curve in
        the shader; the clear colour is encoded too (``docs/COLOR.md``).
    context : shadelab.Context, optional
        Share an existing context (the renderer then does not release it).
    reversed_z : bool
        Reversed-Z depth: a GL_DEPTH_COMPONENT32F default target, depth cleared
        to 0, depth test ``>``, and ``glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE)``
        during this renderer's draws (restored after).  Use with
        ``Camera(reversed_z=True)``.
    device_index : int, optional
        The EGL device to open (passed to :func:`shadelab.create_context`; ignored with ``context``).
    require_gpu : bool
        Refuse a software renderer (llvmpipe) (passed to :func:`shadelab.create_context`).
    device_index : int, optional
        The EGL device to open (passed to :func:`shadelab.create_context`; ignored with ``context``).
    require_gpu : bool
        Refuse a software renderer (llvmpipe) (passed to :func:`shadelab.create_context`).

    Raises
    ------
    InvalidArgumentError
        When ``size``, ``samples``, ``dtype`` or a flag is not valid (before any GL object is made).
    ContextUnavailable
        When no GL context can be created for ``backend``.

    Examples
    --------
    >>> import shadelab
    >>> with shadelab.Renderer(size=(64, 64)) as r:               # doctest: +SKIP
    ...     frame = r.render(shadelab.color_cube(), effect, camera=shadelab.Camera(eye=(3, 3, 5)))
    """

    # the public attributes; StrictAttributes refuses any other public name (a misspelling)
    context: Context
    ctx: moderngl.Context
    programs: ProgramCache
    target: RenderTarget
    reversed_z: bool
    hdr: bool
    texture_uploads: int

    @keeps_foreign_context  # a foreign EGL context current on entry is current on exit
    def __init__(self, size: tuple[int, int] = (512, 512), *, backend: str = "auto", samples: int = 0,
                 dtype: str = "u1", hdr: bool = False, context: Context | None = None,
                 device_index: int | None = None, require_gpu: bool = False, reversed_z: bool = False,
                 srgb: bool = False) -> None:
        check_size(size)
        self._thread = threading.get_ident()
        self.reversed_z = flag("reversed_z", reversed_z)
        self._owns_context = context is None
        self.context = context if context is not None else create_context(
            backend=backend, device_index=device_index, require_gpu=require_gpu)
        self.ctx: moderngl.Context = self.context.ctx
        self.programs = ProgramCache(self.ctx)
        self._meshes: WeakGLCache[Mesh, MeshRecord] = WeakGLCache(self._release_later)
        self._textures: WeakGLCache[Texture, moderngl.Texture] = WeakGLCache(self._release_later)
        self.texture_uploads = 0  # textures uploaded so far (for tests and the benchmark)
        self.hdr = flag("hdr", hdr)
        try:
            self.target = RenderTarget(self.context, size, samples=samples, dtype=dtype,
                                       depth_dtype="f4" if self.reversed_z else "u3", srgb=srgb)
            if self.reversed_z:
                self._gl = gl_functions(self.ctx).require("glClipControl", "glGetIntegerv")
        except Exception:
            self.release()
            raise
        self.ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION
        info = self.context.info
        self._uniform_limits = (info.max_vertex_uniform_components, info.max_fragment_uniform_components)
        self._format_of: tuple[RenderTarget, bool, TargetFormat] | None = None  # the default target's
        self._shadow_maps: ShadowMaps | None = None  # made by the first frame with shadows
        self._shadow_plans: ShadowPlanCache | None = ShadowPlanCache()   # recent frames' shadow matrices
        self._released = False

    # -- info ------------------------------------------------------------------
    @property
    def info(self):
        """The context's :class:`~shadelab.ContextInfo` (renderer string, limits, backend)."""
        return self.context.info

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the default target."""
        return self.target.size

    @keeps_foreign_context
    def resize(self, size: tuple[int, int], samples: int | None = None, dtype: str | None = None,
               srgb: bool | None = None) -> None:
        """Replace the default target (only if something changed); None keeps a setting.

        Parameters
        ----------
        size : (int, int)
            The new (width, height).
        samples : int, optional
            The new MSAA sample count.
        dtype : {"u1", "f2", "f4"}, optional
            The new colour format.
        srgb : bool, optional
            Whether the new target is an sRGB output target.

        Raises
        ------
        InvalidArgumentError
            When a setting is not valid (the old target is kept).
        """
        samples = self.target.samples if samples is None else samples
        dtype = self.target.dtype if dtype is None else dtype
        srgb = self.target.srgb if srgb is None else flag("srgb", srgb)
        size = check_size(size)     # a bad size is an InvalidArgumentError naming size (tuple(5): a TypeError)
        if (tuple(size) == self.target.size and samples == self.target.samples and dtype == self.target.dtype
                and srgb == self.target.srgb):
            return
        new = RenderTarget(self.context, cast("tuple[int, int]", tuple(size)), samples=samples, dtype=dtype,
                           depth_dtype="f4" if self.reversed_z else "u3", srgb=srgb)
        self.target.release()
        self.target = new

    # -- meshes and textures ---------------------------------------------------
    def _gpu_mesh(self, mesh: Mesh, flat: bool) -> GpuMesh:
        rec = self._meshes.get(mesh, lambda m: MeshRecord(GpuMesh(self.ctx, m)))
        if flat and rec.flat is None:
            rec.flat = GpuMesh(self.ctx, mesh.flat(), owned=True)
        return cast(GpuMesh, rec.flat) if flat else rec.smooth

    @property
    def n_cached_meshes(self) -> int:
        """How many meshes have GL buffers on this renderer (for tests and memory checks)."""
        return len(self._meshes)

    @property
    def shadow_map_passes(self) -> int:
        """How many shadow maps this renderer has drawn (one whose casters and light matrices are unchanged is kept)."""
        return 0 if self._shadow_maps is None else self._shadow_maps.passes

    def _gpu_texture(self, texture: Texture) -> moderngl.Texture:
        def upload(t: Texture) -> moderngl.Texture:
            gl = upload_texture(self.ctx, t)
            self.texture_uploads += 1
            return gl

        return self._textures.get(texture, upload)

    @property
    def n_cached_textures(self) -> int:
        """How many textures are uploaded on this renderer."""
        return len(self._textures)

    @keeps_foreign_context
    def forget(self, mesh: Mesh | Texture) -> None:
        """Release the GL objects of ``mesh`` (or a texture) now (they are also freed when it is garbage-collected).

        Parameters
        ----------
        mesh : Mesh or Texture
            The mesh or texture whose GL objects go (nothing happens when it has none).
        """
        (self._textures if isinstance(mesh, Texture) else self._meshes).drop(id(mesh))

    # -- drawing -------------------------------------------------------------------
    @keeps_foreign_context
    def render(self, mesh: Mesh | Sequence[tuple[Mesh, Effect]], effect: Effect | None = None, *,
               camera: Camera | None = None, clear_color: Any = (0.0, 0.0, 0.0, 0.0),
               target: RenderTarget | None = None, with_depth: bool = False, read: bool = True,
               out: np.ndarray | None = None, lights: Sequence[Light] | None = None,
               outputs: Sequence[str] | None = None) -> Frame:
        """Draw ``mesh`` with ``effect`` (or a list of (mesh, effect) pairs, depth-tested) and read back.

        ``camera``, when given, is the view and projection (for the target's
        aspect) of every draw of this frame; the effects are not changed (without
        a camera each effect's own ``view`` / ``projection`` are used).  All
        arguments are validated and every effect prepared before the first GL
        call (:func:`shadelab.plan.plan_frame`).  Returns a :class:`Frame`
        (``read=False`` skips the readback and returns a frame with empty rgba).

        Opaque draws go first, in the order given; blended draws
        (``effect.blend != "opaque"``) follow, back to front by the view depth
        of their mesh's bounding-box centre, with depth writes off.
        ``clear_color`` is linear (encoded on an sRGB target).  ``out``, an
        ``(H, W, 4)`` array of the target's readback dtype, receives the pixels
        (no allocation per frame; ``frame.rgba`` is then ``out``).

        ``outputs`` names the buffers to read back (:mod:`shadelab.outputs`): ``"rgba"``,
        ``"depth"`` (as ``with_depth=True``), ``"normal"`` (``frame.normal``, view-space unit
        shading normal, float32), ``"object_id"`` (``frame.object_id``, the draw's index in the
        list given) and ``"triangle_id"`` (``frame.triangle_id``, numbered over all draws in the
        order given), ids int32 and -1 where empty.  The extra ones are drawn in the same pass,
        into integer attachments of the target (docs/SCENES.md, "Output buffers": blended draws
        and MSAA); a frame without them draws exactly as before.

        Parameters
        ----------
        mesh : Mesh or sequence of (Mesh, Effect)
            One mesh (with ``effect``), or a list of (mesh, effect) pairs (``effect=None``).
        effect : Effect, optional
            The effect of a single mesh.
        camera : Camera, optional
            The view and projection of every draw of this frame; None: each effect's own.
        clear_color : colour, optional
            Linear RGBA (anything :meth:`Color.from_any` accepts).
        target : RenderTarget, optional
            Where to draw; None: the renderer's default target.
        with_depth : bool, optional
            Also read the depth buffer (``Frame.depth``, ``Frame.linear_depth``).
        read : bool, optional
            Read the colour back (False: ``rgba`` is empty, for timing or chained draws).
        out : numpy.ndarray, optional
            An (H, W, 4) array of the target's readback dtype that receives the pixels.
        lights : sequence of Light, optional
            Scene lights: they light every draw whose effect has lighting on, after the effect's
            own lights (at most MAX_LIGHTS_PER_TYPE of a type per draw, both together), each
            packed once per frame (docs/LIGHTING.md, "Scene lights").
        outputs : sequence of str, optional
            Names from ``("rgba", "depth", "normal", "object_id", "triangle_id")``; None: ``("rgba",)``
            (and ``"depth"`` with ``with_depth``).  Without ``"rgba"`` the colour is not read back.

        Returns
        -------
        Frame
            The pixels (``out`` when given), depth and the other outputs when asked for, and what made them.

        Raises
        ------
        InvalidArgumentError
            When a mesh, effect, camera, colour, ``out`` or ``outputs`` is not valid (before any GL call).
        LimitExceededError
            When a variant exceeds the context's uniform limits.
        ShaderCompileError
            When a shader variant does not compile or link (the target is left untouched).
        """
        self._alive()
        tgt = target if target is not None else self.target
        names = check_outputs(outputs, bool(with_depth))
        plan = self.plan(mesh, effect, camera=camera, clear_color=clear_color, target=tgt, lights=lights,
                         outputs=names)
        if out is not None:
            tgt.check_out(out)
        self._execute(plan, tgt)
        return self._frame(plan, tgt, "depth" in names, read and "rgba" in names, out)

    def plan(self, mesh: Mesh | Sequence[tuple[Mesh, Effect]], effect: Effect | None = None, *,
             camera: Camera | None = None, clear_color: Any = (0.0, 0.0, 0.0, 0.0),
             target: RenderTarget | None = None, lights: Sequence[Light] | None = None,
             outputs: Sequence[str] | None = None) -> FramePlan:
        """The :class:`~shadelab.plan.FramePlan` :meth:`render` would draw (no GL call).

        Parameters
        ----------
        mesh : Mesh or sequence of (Mesh, Effect)
            One mesh (with ``effect``), or a list of (mesh, effect) pairs (``effect=None``).
        effect : Effect, optional
            The effect of a single mesh.
        camera : Camera, optional
            The view and projection of every draw of this frame; None: each effect's own.
        clear_color : colour, optional
            Linear RGBA (anything :meth:`Color.from_any` accepts).
        target : RenderTarget, optional
            Where to draw; None: the renderer's default target.
        lights : sequence of Light, optional
            Scene lights for every lit draw (as :meth:`render`'s).
        outputs : sequence of str, optional
            The buffers the frame reads back (as :meth:`render`'s).

        Returns
        -------
        FramePlan
            The ordered, prepared draws, the encoded clear colour and the frame's camera.

        Raises
        ------
        InvalidArgumentError
            When a mesh, effect, camera, colour or ``outputs`` is not valid.
        LimitExceededError
            When a variant exceeds the context's uniform limits.
        """
        tgt = target if target is not None else self.target
        known = self._format_of  # the default target's format, while it and hdr stay the same
        if known is not None and known[0] is tgt and known[1] == self.hdr:
            fmt = known[2]
        else:
            fmt = TargetFormat(tgt.dtype, self.hdr, bool(getattr(tgt, "srgb", False)))
            if tgt is self.target:
                self._format_of = (tgt, self.hdr, fmt)
        return plan_frame(pair_draws(mesh, effect, GL), camera, fmt, size=tgt.size, clear_color=clear_color,
                          reversed_z=self.reversed_z, glsl_version=330, uniform_limits=self._uniform_limits,
                          lights=lights, outputs=outputs, max_texture_size=self.context.info.max_texture_size,
                          shadow_cache=self._shadow_plans)

    def _execute(self, plan: FramePlan, tgt: RenderTarget) -> None:
        """Draw a plan into ``tgt``.

        Programs first (a compile error leaves the target untouched), then the clear and the draws
        in the plan's order.
        """
        context = self.context
        context.ensure_current()
        context.gc()  # free GL objects dropped since the last frame (gc_mode="context_gc")
        programs = self.programs
        entries = [programs.get(d.prepared.key) for d in plan.draws]
        shadows = plan.shadows
        if shadows is not None:  # the depth-only passes, before the colour pass (shadelab/gl/shadowmap.py)
            if self._shadow_maps is None:
                self._shadow_maps = ShadowMaps(self.ctx, programs)
            self._shadow_maps.render(shadows, lambda m: self._gpu_mesh(m, False))
        extra = plan.extra_outputs
        bufs = None
        if extra:
            if tgt.samples:
                programs.get(resolve_key(extra))  # compiled before the first draw, as the draws' programs
            bufs = output_buffers(self.ctx, tgt, extra)
        self._begin(tgt, plan.clear_color, bufs)
        raster = FrameRaster(self.ctx, tgt.fbo if bufs is None else bufs.fbo)  # each draw sets only what differs
        offsets = plan.triangle_offsets() if bufs is not None else None
        if self.reversed_z:
            clip_before = self._gl.clip_control()
            self.ctx.depth_func = ">"
            self._gl.set_clip_control(0x8CA1, 0x935F)  # GL_LOWER_LEFT, GL_ZERO_TO_ONE
        try:
            for d, entry in zip(plan.draws, entries, strict=True):
                if offsets is not None:
                    set_draw_ids(entry, d.object_id, offsets[d.index])
                if shadows is not None:
                    cast(ShadowMaps, self._shadow_maps).bind(shadows, d.index, entry)
                self._draw(tgt, d, entry, raster)
        finally:
            raster.restore()
            if self.reversed_z:
                self._gl.set_clip_control(*clip_before)
                self.ctx.depth_func = "<"

    def _begin(self, tgt: RenderTarget, clear_color: tuple[float, float, float, float],
               bufs: OutputBuffers | None = None) -> None:
        ctx = self.ctx
        tgt._alive()
        fbo = tgt.fbo
        fbo.use()  # (the context was made current by _execute)
        ctx.viewport = (0, 0, *tgt.size)
        ctx.enable_only(moderngl.DEPTH_TEST)
        # depth writes on before the clear: moderngl's clear applies the framebuffer's depth mask,
        # so one a user left off would keep the last frame's depth (and hide this frame's draws)
        fbo.depth_mask = True
        fbo.clear(*clear_color, depth=0.0 if self.reversed_z else 1.0)
        if bufs is not None:  # the output buffers' framebuffer: the same colour and depth, and the extras
            bufs.fbo.use()
            bufs.fbo.depth_mask = True
            bufs.clear()

    def _draw(self, tgt: RenderTarget, d: PlannedDraw, entry: Program, raster: FrameRaster) -> None:
        """One planned draw: its uniforms, raster state, textures and buffers (``raster``: what is set)."""
        p, m = d.prepared, d.mesh
        self._upload(entry, p)
        if m.n_triangles == 0:
            return
        raster.set(getattr(p, "cull", "none"), bool(getattr(p, "mirrored", False)), d.blend)
        for unit, tex in getattr(p, "textures", ()):
            self._gpu_texture(tex).use(location=unit)
        gm = self._gpu_mesh(m, p.flat)
        by_triangle = d.by_triangle
        if by_triangle:
            gm.write_sorted(m, d.world_view)
        gm.vao(entry, p.attributes, by_triangle).render()

    def _frame(self, plan: FramePlan, tgt: RenderTarget, with_depth: bool, read: bool,
               out: np.ndarray | None) -> Frame:
        """Read the target back into a :class:`Frame`."""
        w, h = tgt.size
        if not read:
            rgba = np.empty((0, 0, 4), dtype=tgt.out_dtype)
        elif out is not None:
            rgba = tgt.read_into(out)
        else:
            rgba = tgt.read_rgba()
        depth = lin = None
        if with_depth:
            depth = tgt.read_depth()
            lin = linear_depth(depth, plan.given[0].projection if plan.given else None, self.reversed_z)
        extra = {}
        if plan.extra_outputs:
            bufs = output_buffers(self.ctx, tgt, plan.extra_outputs)
            if tgt.samples:
                bufs.resolve(self.ctx, self.programs.get(resolve_key(plan.extra_outputs)).program)
            extra = read_outputs(bufs, plan, tgt.size)
        context, info = self.context, self.context.info
        draws = plan.draws
        keys = (draws[0].prepared.key,) if len(draws) == 1 else tuple(d.prepared.key for d in draws)
        return Frame(rgba, info.renderer, context.backend, (w, h), tgt.dtype, tgt.samples, keys,
                     info.mesa_version, depth, lin, extra)

    def render_stream(self, jobs: Iterable[Any], mesh: Mesh | Sequence[tuple[Mesh, Effect]] | None = None,
                      effect: Effect | None = None, *, camera: Camera | None = None,
                      clear_color: Any = (0.0, 0.0, 0.0, 0.0), with_depth: bool = False, in_flight: int = 3,
                      readback: str = "auto", lights: Sequence[Light] | None = None,
                      outputs: Sequence[str] | None = None) -> Iterator[Frame]:
        """Frames for many jobs, in order, each equal to what :meth:`render` gives for it.

        The readback of one frame is overlapped with the drawing of the next ones (:mod:`shadelab.gl.stream`).

        A job is a :class:`Camera` or a dict of :meth:`render` arguments (``mesh``, ``effect``, ``camera``,
        ``clear_color``, ``with_depth``, ``lights``, ``outputs``); those given here are the defaults a job
        overrides.  Up to ``in_flight`` frames are in flight, each in its own target of the renderer's format
        (created for the stream, released when it ends or is closed).  ``readback``: ``"deferred"`` (read with
        a plain ``glReadPixels`` ``in_flight - 1`` frames later, each frame begun once the frame read after it
        has finished (a fence), so that on llvmpipe the read does not wait for every queued frame; the default
        on software renderers), ``"pbo"`` (into pixel-pack buffers right after each draw; the default on GPUs)
        or ``"auto"``. A bad job raises an error naming ``jobs[i]`` (a list is checked whole before the first
        draw); frames drawn before it still come out first, and the renderer stays usable.

        Parameters
        ----------
        jobs : iterable of Camera or dict
            One job per frame.
        mesh : Mesh or sequence of (Mesh, Effect), optional
            The default mesh (or draws) of a job.
        effect : Effect, optional
            The default effect.
        camera : Camera, optional
            The default camera.
        clear_color : colour, optional
            The default clear colour.
        with_depth : bool, optional
            The default for reading depth.
        in_flight : int, optional
            How many frames may be drawn and not yet read, >= 1.
        readback : {"auto", "deferred", "pbo"}, optional
            How frames are read back.
        lights : sequence of Light, optional
            The default scene lights of a job (as :meth:`render`'s ``lights``).
        outputs : sequence of str, optional
            The default buffers of a job (as :meth:`render`'s; normal and ids read when drawn).

        Returns
        -------
        iterator of Frame
            The frames, in the order of ``jobs``.

        Raises
        ------
        InvalidArgumentError
            When a job or setting is not valid; the message names ``jobs[i]``.

        Examples
        --------
        >>> for frame in r.render_stream(cameras, sphere, effect):   # doctest: +SKIP
        ...     frame.save(...)
        """
        from .stream import render_stream

        return render_stream(self, jobs, mesh, effect, camera=camera, clear_color=clear_color,
                             with_depth=with_depth, in_flight=in_flight, readback=readback, lights=lights,
                             outputs=outputs)

    def _upload(self, entry: Program, p: PreparedDraw) -> None:
        if entry.last_state == p.state:
            return
        members = entry.members
        if members is None:  # `name in program` scans the members: look them up once
            prog = entry.program
            members = entry.members = {name: prog[name] for name in prog}
        last = entry.last
        for name, data in p.uniforms.items():
            if last.get(name) != data:
                u = members.get(name)
                if u is not None:
                    u.write(data)  # a moderngl.Uniform: p.uniforms names plain uniforms only
                    last[name] = data
                    entry.uploads += 1
        entry.last_state = p.state

    # -- lifetime ------------------------------------------------------------------
    def _alive(self) -> None:
        if getattr(self, "_released", True):
            raise ShadelabError("Renderer already released")
        if threading.get_ident() != self._thread:
            raise ShadelabError(
                f"Renderer was created on thread {self._thread} and used from thread {threading.get_ident()}: "
                "a GL context is current on one thread at a time, so create one Renderer per thread"
            )

    @keeps_foreign_context
    def _release_later(self, payload: Any) -> None:
        """Free one cache entry's GL objects (a dead mesh or texture, forget(), or release()).

        Nothing to do once the context is gone: it took its objects with it.
        """
        if not self.context.released:
            self.context.ensure_current()
            payload.release()

    @keeps_foreign_context
    def release(self) -> None:
        """Release targets, buffers, programs and (if owned) the context; safe to call twice."""
        if getattr(self, "_released", False):
            return
        self._released = True
        if hasattr(self, "context") and not self.context.released:
            self.context.ensure_current()
        for cache in (getattr(self, "_meshes", None), getattr(self, "_textures", None)):
            if cache is not None:
                cache.clear()
        if hasattr(self, "target"):
            self.target.release()
        if getattr(self, "_shadow_maps", None) is not None:
            self._shadow_maps.release()  # type: ignore[union-attr]
        if hasattr(self, "programs"):
            self.programs.release()
        if self._owns_context and hasattr(self, "context"):
            self.context.release()

    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()

    def __repr__(self) -> str:
        w, h = self.target.size
        return f"Renderer({w}x{h}, {self.context!r})"
