"""Many frames of one scene, the readback of one overlapped with the drawing of the next.

:meth:`shadelab.Renderer.render_stream` is the loop ``for job in jobs:
yield renderer.render(**job)`` with the same frames, in the same order, but
with up to ``in_flight`` frames in flight: frame ``i`` is drawn into a
target of a small ring and submitted, and its pixels are read only after
frames ``i + 1 .. i + in_flight - 1`` have been submitted too.  Each frame
is drawn by ``render()``'s own steps (``Renderer.plan``, ``_execute``,
``_frame`` with ``read=False``), so it is the frame ``render()`` draws.
The ring holds ``in_flight`` targets of the renderer's target format (size, samples, dtype, sRGB,
depth format), created on first use and released when the stream ends,
fails or is closed (``close()``, ``break`` out of a ``for`` loop and the
generator being collected all close it).

Two ways to read back (``readback=``):

``"deferred"`` (the default on software renderers)
    ``glFlush`` and a fence (``glFenceSync``) after each frame; the pixels of
    frame ``i - in_flight + 1`` are read with ``glReadPixels`` straight into
    the frame's array, from its target bound to ``GL_READ_FRAMEBUFFER`` only.
    On Mesa's llvmpipe the flush hands the frame to the rasteriser threads
    and returns, so the next frame's Python work and vertex processing run
    while it rasterises.  llvmpipe answers any CPU read of a texture that a
    queued *or finished but not yet recycled* scene references (or that is
    bound as the draw framebuffer, as moderngl's ``Framebuffer.read`` binds
    it) by flushing and waiting for *every* frame queued so far, which
    drains the pipeline; a finished scene is recycled only when a later
    frame begins and takes it.  So with ``in_flight >= 3``, frame ``i`` is
    begun only after ``glClientWaitSync`` on the fence of the frame read
    after it (``i - in_flight + 1``): that frame is then finished, the scene
    frame ``i`` begins with is that frame's, and its read is a plain copy
    while frame ``i - 1`` rasterises (measured in docs/BENCHMARKS.md).  The
    read waits for whatever is still unfinished either way, so the pixels
    are right whatever the timing.
``"pbo"`` (the default on hardware renderers)
    Right after frame ``i`` is drawn, ``glReadPixels`` into a pixel-pack
    buffer of the ring; the buffer is mapped (``Buffer.read_into``) when
    frame ``i`` is yielded, ``in_flight - 1`` frames later.  On a GPU the
    copy into the buffer is queued behind the draw and the CPU does not wait;
    on llvmpipe ``glReadPixels`` into a buffer copies at once on the calling
    thread (Mesa's state tracker takes its CPU path there), so this mode
    waits for each frame like the synchronous loop and adds a copy.

Jobs are drawn when they are pulled from ``jobs``, which is up to
``in_flight - 1`` frames before the previous ones are yielded: vary a frame
through its job (a camera, a dict of ``render()`` arguments), not by changing
a shared effect in the loop body after a frame comes back.
"""

from __future__ import annotations

import difflib
import threading
from collections import deque
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validate import show
from ..camera import Camera
from ..errors import InvalidArgumentError, ShadelabError
from ..frame import Frame
from ..frame_lights import frame_lights
from ..outputs import check_outputs
from ..plan import GL, check_pairs, encode_clear, pair_draws
from .context import keeps_foreign_context
from .target import RenderTarget

if TYPE_CHECKING:  # pragma: no cover
    from .renderer import Renderer

__all__ = ["render_stream", "JOB_KEYS", "READBACK_MODES"]

#: The keys a job dict may have: the per-frame arguments of :meth:`Renderer.render`.
JOB_KEYS = ("mesh", "effect", "camera", "clear_color", "with_depth", "lights", "outputs")
READBACK_MODES = ("auto", "deferred", "pbo")

_GL_READ_FRAMEBUFFER = 0x8CA8
_GL_COLOR_ATTACHMENT0 = 0x8CE0
_GL_NONE = 0
_GL_PACK_ALIGNMENT = 0x0D05
_GL_CLAMP_READ_COLOR = 0x891C
_GL_FIXED_ONLY = 0x891D
_GL_RGBA = 0x1908
_GL_UNSIGNED_BYTE = 0x1401
_GL_FLOAT = 0x1406
_GL_DEPTH_COMPONENT = 0x1902
_GL_SYNC_GPU_COMMANDS_COMPLETE = 0x9117
_FENCE_WAIT_NS = 3_600 * 10**9       # glClientWaitSync's timeout (the frame is flushed: it ends)


@dataclass
class _Slot:
    """One target of the ring and, in "pbo" mode, its pixel-pack buffers."""

    target: RenderTarget
    color_pbo: Any = None
    depth_pbo: Any = None

    @keeps_foreign_context  # (docs/HARD_CASES.md: other GL code in the same thread)
    def release(self, context: Any) -> None:
        if not context.released:
            context.ensure_current()
            for b in (self.color_pbo, self.depth_pbo):
                if b is not None:
                    b.release()
        self.color_pbo = self.depth_pbo = None
        self.target.release()


@dataclass
class _Pending:
    index: int
    slot: _Slot
    frame: Frame            # what render(read=False) returned: everything but the pixels
    with_depth: bool
    projection: Any         # the first draw's projection in its plan (for linear depth)
    fence: Any = None       # "deferred": the GL sync object placed after the frame's flush
    colour: bool = True     # "rgba" among the frame's outputs (else its rgba is empty, as render()'s)


def _job_error(index: int, exc: BaseException) -> ShadelabError:
    """``exc`` (an error render() raised for job ``index``) with the job index in front."""
    msg = f"jobs[{index}]: {exc}"
    if isinstance(exc, ShadelabError):
        try:
            new = type(exc)(msg)
        except Exception:  # pragma: no cover - every shadelab error takes one message
            new = ShadelabError(msg)
    else:
        new = ShadelabError(f"jobs[{index}]: {type(exc).__name__}: {exc}")
    new.__cause__ = exc
    return new


def _check_flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidArgumentError(f"{name}: expected True or False, got {value!r}")
    return bool(value)


class _Jobs:
    """Turns each job into the keyword arguments of one render() call, or says what is wrong with it."""

    def __init__(self, renderer: "Renderer", defaults: dict[str, Any]) -> None:
        self.renderer = renderer
        self.defaults = defaults

    def normalise(self, index: int, job: Any) -> dict[str, Any]:
        where = f"jobs[{index}]"
        if isinstance(job, Camera):
            kw = dict(self.defaults, camera=job)
        elif isinstance(job, Mapping):
            unknown = [k for k in job if k not in JOB_KEYS]
            if unknown:
                k = unknown[0]
                near = difflib.get_close_matches(str(k), JOB_KEYS, n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                raise InvalidArgumentError(
                    f"{where}: unknown key {k!r}{hint}; expected some of {', '.join(JOB_KEYS)}")
            kw = dict(self.defaults)
            kw.update(job)
        else:
            raise InvalidArgumentError(
                f"{where}: expected a shadelab.Camera or a dict of render() arguments "
                f"({', '.join(JOB_KEYS)}), got {type(job).__name__}")
        if kw["mesh"] is None:
            raise InvalidArgumentError(
                f"{where}: no mesh: pass mesh (and effect) to render_stream() or give the job a 'mesh' key")
        cam = kw["camera"]
        if cam is not None and not isinstance(cam, Camera):
            raise InvalidArgumentError(f"{where} camera: expected a shadelab.Camera, got {type(cam).__name__}")
        try:
            kw["with_depth"] = _check_flag("with_depth", kw["with_depth"])
            kw["outputs"] = check_outputs(kw["outputs"], kw["with_depth"])   # as render(): depth joins them
            kw["with_depth"] = "depth" in kw["outputs"]
            check_pairs(pair_draws(kw["mesh"], kw["effect"], GL), GL)   # the rest: plan_frame, when drawn
            frame_lights(kw["lights"])      # checked here; each frame's plan packs them for its own views
        except ShadelabError as exc:
            raise _job_error(index, exc) from None
        return kw


def render_stream(renderer: "Renderer", jobs: Iterable[Any], mesh: Any = None, effect: Any = None, *,
                  camera: Camera | None = None, clear_color: Any = (0.0, 0.0, 0.0, 0.0),
                  with_depth: bool = False, in_flight: int = 3, readback: str = "auto",
                  lights: Any = None, outputs: Any = None) -> Iterator[Frame]:
    """See :meth:`shadelab.Renderer.render_stream`.

    Arguments are checked here, at the call; the frames come from the generator this returns.
    """
    renderer._alive()
    if isinstance(in_flight, (bool, np.bool_)) or not isinstance(in_flight, (int, np.integer)) or in_flight < 1:
        raise InvalidArgumentError(f"in_flight: expected an integer >= 1, got {in_flight!r}")
    if not isinstance(readback, str) or readback not in READBACK_MODES:   # (an array's `in` is ambiguous)
        raise InvalidArgumentError(
            f"readback: expected one of {', '.join(map(repr, READBACK_MODES))}, got {show(readback)}")
    if isinstance(jobs, (str, bytes, Mapping, Camera)) or not isinstance(jobs, Iterable):
        hint = " (a single job? pass [job])" if isinstance(jobs, (Mapping, Camera)) else ""
        raise InvalidArgumentError(
            f"jobs: expected an iterable of jobs (cameras or dicts of render() arguments), "
            f"got {type(jobs).__name__}{hint}")
    if camera is not None and not isinstance(camera, Camera):
        raise InvalidArgumentError(f"camera: expected a shadelab.Camera, got {type(camera).__name__}")
    defaults = {"mesh": mesh, "effect": effect, "camera": camera, "clear_color": clear_color,
                "with_depth": _check_flag("with_depth", with_depth), "lights": lights, "outputs": outputs}
    frame_lights(lights)        # a bad default fails here, not at the first frame
    check_outputs(outputs)      # a bad default list of outputs fails here too
    encode_clear(clear_color)   # a bad default colour fails here, not at the first frame
    normaliser = _Jobs(renderer, defaults)
    if isinstance(jobs, Sequence):
        # a list is checked whole before anything is drawn (a generator job by job, as it is pulled)
        checked: Iterable[dict[str, Any]] = [normaliser.normalise(i, j) for i, j in enumerate(jobs)]
    else:
        checked = (normaliser.normalise(i, j) for i, j in enumerate(jobs))
    mode = readback
    if mode == "auto":
        mode = "deferred" if renderer.context.info.is_software else "pbo"
    return _stream(renderer, checked, int(in_flight), mode)


def _queue_readback(ctx: Any, slot: _Slot, size: tuple[int, int], itemsize: int, read_gl_dtype: str,
                    with_depth: bool) -> None:
    """Step of :func:`_stream` in "pbo" mode: queue the frame's readback into the slot's pixel-pack buffers.

    Queued behind the draw on a GPU; read back (mapped) when the frame is yielded.
    """
    w, h = size
    tgt = slot.target
    if slot.color_pbo is None:
        slot.color_pbo = ctx.buffer(reserve=w * h * 4 * itemsize)
    tgt.resolve_fbo.read_into(slot.color_pbo, components=4, dtype=read_gl_dtype)
    if with_depth:
        if slot.depth_pbo is None:
            slot.depth_pbo = ctx.buffer(reserve=w * h * 4)
        tgt.resolve_fbo.read_into(slot.depth_pbo, components=1, attachment=-1, dtype="f4")


def _read_pixels(gl: Any, ctx: Any, tgt: RenderTarget, out: np.ndarray, depth: bool, size: tuple[int, int],
                 read_gl_type: int) -> None:
    """Step of :func:`_stream` in "deferred" mode: read the resolved target's colour (or depth) into *out*."""
    w, h = size
    # bind the target for reading only: binding it as the draw framebuffer (as moderngl's
    # Framebuffer.read_into does) makes llvmpipe flush and wait for every queued frame
    gl.glBindFramebuffer(_GL_READ_FRAMEBUFFER, tgt.resolve_fbo.glo)
    try:
        gl.glReadBuffer(_GL_NONE if depth else _GL_COLOR_ATTACHMENT0)
        gl.glPixelStorei(_GL_PACK_ALIGNMENT, 1)
        if depth:
            gl.glReadPixels(0, 0, w, h, _GL_DEPTH_COMPONENT, _GL_FLOAT, out.ctypes.data)
        else:
            gl.glClampColor(_GL_CLAMP_READ_COLOR, _GL_FIXED_ONLY)   # as moderngl's read(clamp=False)
            gl.glReadPixels(0, 0, w, h, _GL_RGBA, read_gl_type, out.ctypes.data)
    finally:
        bound = ctx.fbo
        gl.glBindFramebuffer(_GL_READ_FRAMEBUFFER, bound.glo if bound is not None else 0)


def _stream(renderer: "Renderer", jobs: Iterable[dict[str, Any]], ring_size: int, mode: str) -> Iterator[Frame]:
    from .rawgl import gl_functions

    context = renderer.context
    ctx = renderer.ctx
    proto = renderer.target
    size, samples, dtype, srgb, depth_dtype = (proto.size, proto.samples, proto.dtype, proto.srgb,
                                               proto.depth_dtype)
    w, h = size
    out_dtype = proto.out_dtype
    read_gl_dtype = proto.format.readback_gl_dtype           # "f1" (bytes) or "f4" (floats), as read_into
    read_gl_type = {"f1": _GL_UNSIGNED_BYTE, "f4": _GL_FLOAT}[read_gl_dtype]
    gl = gl_functions(ctx)
    ring: list[_Slot] = []
    pending: deque[_Pending] = deque()
    failure: BaseException | None = None
    # with 2 targets, waiting for frame i - 1 before frame i would serialise the frames: no fences
    fences = mode == "deferred" and ring_size >= 3

    def slot_for(i: int) -> _Slot:
        k = i % ring_size
        if k == len(ring):
            ring.append(_Slot(RenderTarget(context, size, samples=samples, dtype=dtype,
                                           depth_dtype=depth_dtype, srgb=srgb)))
        return ring[k]

    def wait_for(p: _Pending) -> None:
        # the frame read after the next one is submitted: finished before that one is begun (module doc)
        if p.fence is not None:
            gl.glClientWaitSync(p.fence, 0, _FENCE_WAIT_NS)
            gl.glDeleteSync(p.fence)
            p.fence = None

    @keeps_foreign_context  # the user's code runs between frames: leave its context current
    def submit(i: int, kw: dict[str, Any]) -> None:
        renderer._alive()       # released, or resumed on another thread: before any GL call
        if fences and len(pending) == ring_size - 1:
            context.ensure_current()
            wait_for(pending[0])
        slot = slot_for(i)
        tgt = slot.target
        # render(target=tgt, read=False), by its own steps: the plan (every check, no GL), the draws,
        # and the frame without its pixels; the plan keeps the projection linear depth needs
        plan = renderer.plan(kw["mesh"], kw["effect"], camera=kw["camera"], clear_color=kw["clear_color"],
                             target=tgt, lights=kw["lights"], outputs=kw["outputs"])
        renderer._execute(plan, tgt)
        frame = renderer._frame(plan, tgt, False, False, None)   # extra outputs (normal, ids): read now
        proj = plan.given[0].projection if plan.given else None
        tgt.resolve(depth=kw["with_depth"])  # the colour alone unless depth is read
        if mode == "pbo":
            _queue_readback(ctx, slot, size, out_dtype.itemsize, read_gl_dtype, kw["with_depth"])
        gl.glFlush()
        fence = gl.glFenceSync(_GL_SYNC_GPU_COMMANDS_COMPLETE, 0) if fences else None
        pending.append(_Pending(i, slot, frame, kw["with_depth"], proj, fence, "rgba" in kw["outputs"]))

    @keeps_foreign_context
    def collect(p: _Pending) -> Frame:
        from ..frame import linear_depth

        renderer._alive()
        context.ensure_current()
        wait_for(p)             # (a no-op but for the last frames)
        slot = p.slot
        rgba = np.empty((h, w, 4) if p.colour else (0, 0, 4), dtype=out_dtype)
        depth = lin = None
        if p.with_depth:
            depth = np.empty((h, w), dtype=np.float32)
        if mode == "pbo":
            if p.colour:
                slot.color_pbo.read_into(rgba)
            if depth is not None:
                slot.depth_pbo.read_into(depth)
        else:
            if p.colour:
                _read_pixels(gl, ctx, slot.target, rgba, False, size, read_gl_type)
            if depth is not None:
                _read_pixels(gl, ctx, slot.target, depth, True, size, read_gl_type)
        if depth is not None:
            lin = linear_depth(depth, p.projection, renderer.reversed_z)
        return replace(p.frame, rgba=rgba, _depth=depth, _linear_depth=lin)

    @keeps_foreign_context
    def drop_fences() -> None:
        if not context.released and any(p.fence is not None for p in pending):
            context.ensure_current()
            for p in pending:
                if p.fence is not None:
                    gl.glDeleteSync(p.fence)
                    p.fence = None

    try:
        it = iter(jobs)
        i = 0
        while True:
            try:
                kw = next(it)
            except StopIteration:
                break
            except Exception as exc:   # a bad job (checked as it is pulled) or the caller's generator failing
                failure = exc
                break
            try:
                submit(i, kw)
            except Exception as exc:
                failure = _job_error(i, exc)
                break
            i += 1
            if len(pending) == ring_size:
                yield collect(pending.popleft())
        while pending:   # frames drawn before a failure still come out, in order
            yield collect(pending.popleft())
        if failure is not None:
            raise failure
    finally:
        if threading.get_ident() == renderer._thread:
            drop_fences()
            for s in ring:
                s.release(context)
        # else (closed on another thread): the GL context is not current here; the dropped objects
        # are queued by moderngl (gc_mode="context_gc") and freed by the renderer's next frame
        pending.clear()     # (on another thread, undeleted sync objects go with the context)
        ring.clear()
