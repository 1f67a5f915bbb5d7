"""The frame plan: everything about one frame, decided once and without GL.

:func:`plan_frame` turns the draws of a frame, its camera and its target into a
:class:`FramePlan`: every argument checked (each message written here once),
every effect prepared for the target with the frame's view and projection,
the draws in the order they are drawn, the clear colour encoded for the
target.  Two executors run a plan: :meth:`shadelab.Renderer.render` on GL and
:func:`shadelab.reference.render_reference` in float64 NumPy, so what a frame
is can differ between them only in how each one draws it.

Camera: ``camera`` gives every draw of the frame its view and, for the
target's aspect, its projection; the effects themselves are not changed (an
effect keeps its own ``view`` / ``projection`` for frames without a camera).

Draw order (docs/COLOR.md): the opaque draws (``blend="opaque"``) in the
order given, then the blended ones back to front by the view depth ``-z`` of
their mesh's bounding-box centre ``(min + max) / 2`` transformed by
``world @ view`` (float64; ties keep the given order).  A blended draw with
``depth_sort="triangles"`` draws its triangles back to front too, by the view
depth of their centroids (:func:`triangle_order`).

Scene lights (``lights``, :mod:`shadelab.frame_lights`): checked once per frame, they light
every draw whose effect has lighting on, after the effect's own lights; each one is placed in
view space and packed once per frame and view, however many draws it lights.

A scene's draws (:meth:`shadelab.Scene.draws`) are :class:`SceneDraw` pairs: each carries its
scene's lights and camera, which light and view the frame when the call gives none, and its
object id (``frame.object_id``): so ``render_reference(scene.draws(), size=scene.size)`` is the
frame ``scene.render()`` draws, not an unlit one.

This module imports no GL (a test imports it with moderngl blocked).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ._validate import MAX_COLOR, draw_pairs, plain_rgba
from .camera import Camera
from .effects import BasicEffect, Effect, PreparedDraw, TargetFormat
from .errors import InvalidArgumentError
from .frame_lights import FrameLights, frame_lights
from .gl.glsl import ProgramKey
from .mesh import Mesh
from .outputs import check_outputs, output_defines
from .shadows import ShadowFrame, plan_shadows

__all__ = ["Executor", "GL", "REFERENCE", "SceneDraw", "PlannedDraw", "FramePlan", "plan_frame", "pair_draws",
           "camera_matrices", "encode_clear", "draw_order", "triangle_order", "blend_depth", "fold_origin"]

_F = NDArray[np.float64]
_IDENTITY4 = np.eye(4)


@dataclass(frozen=True)
class Executor:
    """What an executor of plans accepts (its name and effect types appear in the messages)."""

    name: str                  # "Renderer" or "render_reference"
    effect_types: type         # the effects it can draw
    effect_expected: str       # "draws[i] effect: <this>, got <type>"
    effect_hint: str           # for a missing effect: "effect: expected <this>, got None"
    single: type               # what a lone first argument must be (a mesh, or anything: checked per draw)


#: The GL renderer draws every :class:`~shadelab.effects.Effect`.
GL = Executor("Renderer", Effect, "expected a shadelab Effect", "an Effect (e.g. shadelab.BasicEffect())", Mesh)
#: The float64 reference implements :class:`~shadelab.BasicEffect`.
REFERENCE = Executor("render_reference", BasicEffect, "the reference implements BasicEffect", "a BasicEffect",
                     object)


class SceneDraw(tuple):
    """One ``(mesh, effect)`` pair of :meth:`shadelab.Scene.draws`, carrying what its scene adds to a frame.

    A 2-tuple, unpacked and passed like any pair, with three attributes: ``object_id`` (the
    scene mesh's ``id``, else its index in ``scene.meshes``: what ``frame.object_id`` records for
    it), ``lights`` (the scene's lights) and ``camera`` (the scene's camera).  A frame whose call
    gives no ``lights`` (``camera``) is lit (viewed) by those its scene draws carry
    (:func:`plan_frame`); ``lights=[]`` draws them without.  Slicing or extending the list keeps
    them, since each pair carries its own.

    Parameters
    ----------
    mesh : Mesh
        The mesh.
    effect : Effect
        Its effect.
    object_id : int
        What the ``object_id`` output records for the draw (0 .. 2**31 - 1).
    lights : sequence of Light, optional
        The scene's lights.
    camera : Camera, optional
        The scene's camera.
    """

    object_id: int
    lights: tuple[Any, ...]
    camera: Camera | None

    def __new__(cls, mesh: Any, effect: Any, object_id: int = 0, lights: Sequence[Any] = (),
                camera: Camera | None = None) -> "SceneDraw":
        """The pair ``(mesh, effect)``, with what it carries as attributes."""
        self = super().__new__(cls, (mesh, effect))
        self.object_id, self.lights, self.camera = int(object_id), tuple(lights), camera
        return self

    def __getnewargs__(self) -> tuple[Any, ...]:  # type: ignore[override]
        return (self[0], self[1], self.object_id, self.lights, self.camera)   # pickling (render_many's workers)


def scene_frame(draws: Sequence[Any], camera: Camera | None, lights: Any) -> tuple[Camera | None, Any]:
    """The frame's camera and lights: the call's, else those its :class:`SceneDraw` pairs carry.

    Draws of scenes with other lights (cameras) in one frame need the call to say which: the
    lights (camera) are compared by identity, as :meth:`Scene.draws` hands out the scene's own.
    """
    carried = [(i, d) for i, d in enumerate(draws) if isinstance(d, SceneDraw)]
    if not carried or (camera is not None and lights is not None):
        return camera, lights
    i0, first = carried[0]
    for i, d in carried[1:]:
        if lights is None and (len(d.lights) != len(first.lights)
                               or any(a is not b for a, b in zip(d.lights, first.lights, strict=True))):
            raise InvalidArgumentError(
                f"lights: draws[{i0}] and draws[{i}] come from scenes with other lights (Scene.draws()); "
                "pass the frame's lights= (lights=[]: none)")
        if camera is None and d.camera is not first.camera:
            raise InvalidArgumentError(
                f"camera: draws[{i0}] and draws[{i}] come from scenes with other cameras (Scene.draws()); "
                "pass the frame's camera=")
    return (first.camera if camera is None else camera), (list(first.lights) if lights is None else lights)


@dataclass(frozen=True, eq=False)
class PlannedDraw:
    """One draw of a plan: the mesh and effect as given, and the effect prepared for this frame."""

    index: int                 # its place in the draws as given
    mesh: Mesh
    effect: Effect
    prepared: PreparedDraw     # uniforms, variant, attributes, float64 world_view / lights (BasicEffect)
    view: _F | None            # float64 4x4 (row-vector): the camera's, or the effect's own
    projection: _F | None
    object_id: int = -1        # what the object_id output records: a SceneDraw's, else the index (plan_frame)

    @property
    def blend(self) -> str:
        """The draw's blend mode: ``"opaque"``, ``"alpha"`` or ``"premultiplied"``."""
        return getattr(self.prepared, "blend", "opaque")

    @property
    def world_view(self) -> _F | None:
        """float64 ``world @ view`` (None for effects that do not report it)."""
        return self.prepared.world_view

    @property
    def by_triangle(self) -> bool:
        """Whether this is a blended ``depth_sort="triangles"`` draw of more than one triangle.

        Its triangles are then drawn in :func:`triangle_order`.
        """
        return (self.blend != "opaque" and getattr(self.prepared, "depth_sort", "object") == "triangles"
                and self.mesh.n_triangles > 1)

    def triangle_order(self) -> NDArray[np.int64]:
        """The order this draw's triangles are drawn in, back to front (:func:`triangle_order`)."""
        return triangle_order(self.mesh, self.world_view)


@dataclass(frozen=True, eq=False)
class FramePlan:
    """A frame, ready to be drawn by an executor (no GL objects in it)."""

    draws: tuple[PlannedDraw, ...]      # in drawing order: opaque as given, then blended back to front
    given: tuple[PlannedDraw, ...]      # the same draws in the order given (draw ids, triangle ids)
    clear_color: tuple[float, float, float, float]  # encoded for the target (sRGB on an sRGB target)
    target: TargetFormat
    size: tuple[int, int]
    reversed_z: bool
    outputs: tuple[str, ...] = ("rgba",)  # what the frame reads back (shadelab.outputs.OUTPUT_NAMES order)
    shadows: ShadowFrame | None = None  # the shadow maps (shadelab/shadows.py); None: no shadow-casting light

    @property
    def extra_outputs(self) -> tuple[str, ...]:
        """The outputs drawn into extra attachments (normal, object_id, triangle_id), in that order."""
        return tuple(n for n in self.outputs if n not in ("rgba", "depth"))

    def triangle_offsets(self) -> list[int]:
        """Each given draw's first triangle id: the triangles of the draws given before it."""
        offs, total = [], 0
        for d in self.given:
            offs.append(total)
            total += d.mesh.n_triangles
        return offs

    @property
    def opaque(self) -> tuple[PlannedDraw, ...]:
        """The opaque draws, in drawing order."""
        return tuple(d for d in self.draws if d.blend == "opaque")

    @property
    def blended(self) -> tuple[PlannedDraw, ...]:
        """The blended draws, in drawing order (back to front)."""
        return tuple(d for d in self.draws if d.blend != "opaque")


# -----------------------------------------------------------------------------
# validation
# -----------------------------------------------------------------------------

def pair_draws(mesh: Any, effect: Any, executor: Executor = GL) -> list[tuple[Any, Any]]:
    """``(mesh, effect)`` or a list of (mesh, effect) pairs, as a list of pairs (pairing errors only)."""
    return draw_pairs(mesh, effect, single=executor.single, effect_hint=executor.effect_hint)


def check_pairs(pairs: Sequence[tuple[Any, Any]], executor: Executor) -> None:
    """Check every (mesh, effect) pair of ``pairs`` for ``executor``; the first bad one raises, naming it."""
    for i, (m, e) in enumerate(pairs):
        if not isinstance(m, Mesh):
            raise InvalidArgumentError(f"draws[{i}] mesh: expected a shadelab.Mesh, got {type(m).__name__}")
        if not isinstance(e, executor.effect_types):
            raise InvalidArgumentError(f"draws[{i}] effect: {executor.effect_expected}, got {type(e).__name__}")


def _check_attributes(i: int, mesh: Mesh, p: PreparedDraw) -> None:
    """The mesh has every attribute the variant reads (flat shading makes its own normals)."""
    for a in p.attributes:
        if a == "normal" and p.flat:
            continue
        if a == "normal" and not mesh.has_normals:
            raise InvalidArgumentError(
                f"draws[{i}] mesh: lighting needs vertex normals and {mesh!r} has none; "
                "use mesh.compute_vertex_normals() or shading='flat'")
        if a == "color" and not mesh.has_colors:
            raise InvalidArgumentError(
                f"draws[{i}] mesh: vertex_color_enabled needs vertex colours and {mesh!r} has none")
        if a == "texcoord" and not mesh.has_texcoords:
            raise InvalidArgumentError(
                f"draws[{i}] mesh: texture_enabled needs texture coordinates and {mesh!r} has none; "
                "use mesh.with_texcoords(uv) (the primitives generate them)")


def _check_target(i: int, effect: Effect, p: PreparedDraw, target: TargetFormat,
                  uniform_limits: tuple[int, int] | None, scene: FrameLights | None = None) -> None:
    if target.srgb and ("SRGB_OUTPUT", "1") not in p.key.defines:
        raise InvalidArgumentError(
            f"draws[{i}] effect: {type(effect).__name__} cannot encode sRGB output; draw it into a "
            "linear target (srgb=False) and convert with shadelab.colorspace")
    if uniform_limits is not None and hasattr(effect, "check_uniform_limits"):
        if scene is None:
            effect.check_uniform_limits(*uniform_limits)
        else:
            effect.check_uniform_limits(*uniform_limits, lights=scene)


# -----------------------------------------------------------------------------
# camera, clear colour, order
# -----------------------------------------------------------------------------

def camera_matrices(camera: Camera | None, size: tuple[int, int], reversed_z: bool | None = None,
                    executor: Executor = GL) -> tuple[_F | None, _F | None, bool]:
    """The frame's ``(view, projection, reversed_z)``.

    The camera's (projection for the aspect ``width / height``), or ``(None, None, reversed_z)``
    without a camera.  ``reversed_z`` None follows the camera; a bool must match it.
    """
    if camera is None:
        return None, None, bool(reversed_z)
    if not isinstance(camera, Camera):
        raise InvalidArgumentError(f"camera: expected a shadelab.Camera, got {type(camera).__name__}")
    if reversed_z is None:
        reversed_z = camera.reversed_z
    elif camera.reversed_z != reversed_z:
        raise InvalidArgumentError(
            f"camera: expected Camera(reversed_z={reversed_z}) to match {executor.name}(reversed_z={reversed_z}), "
            f"got reversed_z={camera.reversed_z}")
    w, h = size
    return camera.view, camera.projection_for(w / h), bool(reversed_z)


_last_clear: tuple[Any, tuple[float, float, float, float]] | None = None


def encode_clear(clear_color: Any, srgb: bool = False) -> tuple[float, float, float, float]:
    """The clear colour (any colour form, linear) as 4 floats encoded for the target.

    On an sRGB target rgb is clamped to [0, 1] and sRGB-encoded, alpha clamped (docs/COLOR.md).
    The last conversion of a tuple is remembered (it is per-frame work).
    """
    global _last_clear
    last = _last_clear
    key = (clear_color, bool(srgb)) if type(clear_color) is tuple else None
    if last is not None and key is not None and last[0] == key:
        return last[1]
    plain = plain_rgba(clear_color)  # floats as given: Color.from_any's result, without importing Color
    cc: tuple[float, ...]
    if plain is not None:
        cc = plain
    else:
        from .color import Color

        try:
            cc = tuple(float(c) for c in Color.from_any(clear_color, argname="clear_color"))
        except TypeError:
            raise InvalidArgumentError(f"clear_color: expected a colour, got {clear_color!r}") from None
    if not max(abs(c) for c in cc) <= MAX_COLOR:
        raise InvalidArgumentError(f"clear_color: expected components with |v| <= {MAX_COLOR:g}, got {list(cc)}")
    if srgb:
        from .colorspace import linear_to_srgb

        rgb = linear_to_srgb(np.clip(np.asarray(cc[:3], dtype=np.float64), 0.0, 1.0))
        cc = (float(rgb[0]), float(rgb[1]), float(rgb[2]), float(min(max(cc[3], 0.0), 1.0)))
    out = (cc[0], cc[1], cc[2], cc[3])
    if key is not None:
        _last_clear = (key, out)
    return out


def blend_depth(mesh: Mesh, world_view: Any) -> float:
    """The view depth ``-z`` a blended draw is sorted by: its bounding-box centre through ``world_view``."""
    if world_view is None or mesh.n_vertices == 0:
        return 0.0
    lo, hi = mesh.bounds   # float64, absolute; world_view has the mesh's origin folded in (fold_origin)
    centre = np.append((lo + hi) * 0.5 - mesh.origin, 1.0) @ np.asarray(world_view, dtype=np.float64)
    return float(-centre[2])


def draw_order(blends: Sequence[str], depths: Any) -> list[int]:
    """Indices in drawing order.

    The opaque ones (``blends[i] == "opaque"``) as given, then the blended ones farthest first by
    ``depths(i)`` (a callable, asked only when two or more blended draws need sorting), ties as given.
    """
    opaque = [i for i, b in enumerate(blends) if b == "opaque"]
    blended = [i for i, b in enumerate(blends) if b != "opaque"]
    if len(blended) > 1:
        blended = sorted(blended, key=depths, reverse=True)  # farthest first; sorted() is stable
    return opaque + blended


def fold_origin(mesh: Mesh, world_view: Any) -> _F:
    """``translation(mesh.origin) @ world_view`` in float64.

    The matrix that takes the mesh's float32 positions (relative to its origin, :attr:`Mesh.origin`)
    to view space.
    """
    wv = np.array(_IDENTITY4 if world_view is None else world_view, dtype=np.float64)
    if mesh.recentered:
        wv[3, :3] = mesh.origin @ wv[:3, :3] + wv[3, :3]
    return wv


def triangle_order(mesh: Mesh, world_view: Any) -> NDArray[np.int64]:
    """A mesh's triangles back to front: by the view depth of their centroids, farthest first.

    In float64; ties in index order.  The flat copy keeps the triangle order, so one order fits both.
    """
    wv = np.asarray(_IDENTITY4 if world_view is None else world_view, dtype=np.float64)
    z = mesh.positions.astype(np.float64) @ wv[:3, 2] + wv[3, 2]   # each vertex's view z
    zc = z[mesh.indices].sum(axis=1)                                # 3 x the centroid's view z
    return np.argsort(zc, kind="stable")                            # most negative (farthest) first


# -----------------------------------------------------------------------------
# the plan
# -----------------------------------------------------------------------------

@functools.lru_cache(maxsize=512)
def output_key(key: ProgramKey, extra: tuple[str, ...]) -> ProgramKey:
    """``key`` with the switches of the extra outputs (:func:`shadelab.outputs.output_defines`) added."""
    return ProgramKey.make(key.effect, {**dict(key.defines), **output_defines(extra)}, key.glsl_version)


def _prepare(i: int, effect: Effect, target: TargetFormat, view: _F | None, projection: _F | None,
             glsl_version: int, scene: FrameLights | None) -> PreparedDraw:
    """``effect.prepare`` for draw ``i``, with the frame's scene lights where it has some."""
    if scene is None:
        return effect.prepare(target, glsl_version, view=view, projection=projection)
    if not effect.takes_scene_lights:
        raise InvalidArgumentError(
            f"draws[{i}] effect: {type(effect).__name__} takes no scene lights and this frame has "
            f"{len(scene.lights)} (lights=); light it with a BasicEffect, or draw it in a frame without lights")
    try:
        return effect.prepare(target, glsl_version, view=view, projection=projection,  # type: ignore[call-arg]
                              lights=scene)
    except InvalidArgumentError as exc:
        if str(exc).startswith("lights: "):   # the effect's and the frame's lights together (frame_lights)
            raise type(exc)(f"draws[{i}] {exc}") from None
        raise


def _plan_draw(i: int, mesh: Mesh, effect: Effect, target: TargetFormat, view: _F | None, projection: _F | None,
               glsl_version: int, uniform_limits: tuple[int, int] | None,
               scene: FrameLights | None = None, extra: tuple[str, ...] = (), object_id: int = -1) -> PlannedDraw:
    p = _prepare(i, effect, target, view, projection, glsl_version, scene)
    if mesh.recentered:  # far from 0: the float64 origin goes into world*view, not into float32 positions
        p = effect.fold_origin(p, mesh.origin)
    if extra:
        if not getattr(effect, "draws_outputs", False):
            raise InvalidArgumentError(
                f"draws[{i}] effect: {type(effect).__name__} draws no output buffers ({', '.join(extra)}); "
                "use a shadelab.BasicEffect, or render without outputs=")
        p = replace(p, key=output_key(p.key, extra))
    _check_attributes(i, mesh, p)
    _check_target(i, effect, p, target, uniform_limits, scene)
    return PlannedDraw(i, mesh, effect, p, getattr(effect, "view", None) if view is None else view,
                       getattr(effect, "projection", None) if projection is None else projection,
                       i if object_id < 0 else object_id)


def plan_frame(draws: Sequence[tuple[Mesh, Effect]], camera: Camera | None, target_format: TargetFormat, *,
               size: tuple[int, int], clear_color: Any = (0.0, 0.0, 0.0, 0.0), reversed_z: bool | None = None,
               glsl_version: int = 330, uniform_limits: tuple[int, int] | None = None,
               executor: Executor = GL, lights: Any = None, outputs: Any = None,
               max_texture_size: int | None = None, shadow_cache: Any = None) -> FramePlan:
    """Check and prepare one frame; no GL call, and nothing outside the plan is changed.

    Parameters
    ----------
    draws : list of (Mesh, Effect)
        The frame's draws (:func:`pair_draws` makes the list from a render call's arguments);
        :class:`SceneDraw` pairs carry their scene's camera, lights and object ids.
    camera : Camera or None
        The frame's view and projection for every draw (the effects are not changed);
        None: the camera the draws carry from their scene (:class:`SceneDraw`), else each
        effect's own ``view`` / ``projection``.
    target_format : TargetFormat
        What the draws are encoded for (dtype, hdr, srgb).
    size : (width, height)
        The target's size (the camera's aspect).
    clear_color : colour
        Linear; encoded for the target in the plan.
    reversed_z : bool or None
        The executor's depth mode; None follows the camera.  A camera must match it.
    uniform_limits : (vertex, fragment) components, optional
        The context's uniform limits (effects with many lights are checked against them).
    executor : Executor
        Who will run the plan (:data:`GL` or :data:`REFERENCE`): the effects it accepts.
    lights : sequence of Light, optional
        The frame's scene lights (:mod:`shadelab.frame_lights`): checked once here, and each one
        placed in view space and packed once per frame and view, however many draws it lights;
        every lit draw is lit by them after its effect's own lights.  None: those the draws carry
        from their scene (:class:`SceneDraw`), else none; empty: none.
    outputs : sequence of str, optional
        What the frame reads back (:func:`shadelab.outputs.check_outputs`; None: ``("rgba",)``).
        The extra outputs (normal, object_id, triangle_id) add their switches to every draw's
        program key; without them the keys are the effects' own.
    max_texture_size : int, optional
        The context's GL_MAX_TEXTURE_SIZE (shadow map sizes are checked against it).
    shadow_cache : ShadowPlanCache, optional
        Recent frames' shadow matrices (:class:`shadelab.shadow_cache.ShadowPlanCache`; a renderer keeps one),
        taken where this frame's inputs equal theirs: the same values, less per-frame Python.

    Returns
    -------
    FramePlan

    Raises
    ------
    InvalidArgumentError
        A draw that is not a (mesh, effect) of the kinds the executor draws, a mesh
        without an attribute the variant reads, an effect that cannot encode the
        target, a bad camera or clear colour, an effect's own invalid state, a bad entry of
        ``lights`` (``lights[j]: ...``), an effect that takes no scene lights in a frame with some,
        an unknown output, or an extra output asked of an effect that draws none.
    LimitExceededError
        More lights than the uniform limits allow, more than MAX_LIGHTS_PER_TYPE of a type in
        ``lights``, or in a draw's effect and ``lights`` together (``draws[i] lights: ...``).
    """
    names = ("rgba",) if outputs is None else check_outputs(outputs)
    extra = tuple(n for n in names if n not in ("rgba", "depth"))
    check_pairs(draws, executor)
    camera, lights = scene_frame(draws, camera, lights)
    view, projection, rz = camera_matrices(camera, size, reversed_z, executor)
    clear = encode_clear(clear_color, bool(getattr(target_format, "srgb", False)))
    scene = frame_lights(lights)
    given = tuple(_plan_draw(i, d[0], d[1], target_format, view, projection, glsl_version, uniform_limits, scene,
                             extra, d.object_id if isinstance(d, SceneDraw) else i)
                  for i, d in enumerate(draws))
    order = draw_order([d.blend for d in given], lambda i: blend_depth(given[i].mesh, given[i].world_view))
    shadows = plan_shadows(given, max_texture_size, scene, shadow_cache)
    return FramePlan(tuple(given[i] for i in order), given, clear, target_format,
                     (int(size[0]), int(size[1])), rz, names, shadows)
