"""Shadow maps, decided without GL: the lights' shadow settings, the variant's switches, the light matrices.

A :class:`~shadelab.DirectionalLight`, :class:`~shadelab.SpotLight` or :class:`~shadelab.PointLight`
with ``cast_shadows=True`` gets one depth map per frame (a point light's is a cube: six 90-degree
views in one ``6 n x n`` atlas, :mod:`shadelab.shadow_cube`).  Its settings (fields of the light,
validated by :func:`shadow_field`):

``shadow_map_size``
    The map's width and height in texels, a positive int (at most the context's
    GL_MAX_TEXTURE_SIZE, checked when a frame is planned).
``shadow_bias``
    A constant depth offset >= 0, in the light's window depth (0 near .. 1 far).
``shadow_slope_bias``
    >= 0, times ``tan(theta)`` (theta the angle between N and L, ``tan`` computed as
    ``sqrt(max(1 - c^2, 0)) / max(c, 0.01)`` with ``c = N.L``, so at most ~100).
``normal_offset``
    >= 0: the point looked up is ``P + normal_offset * N`` (view space; world units for a
    rigid camera).
``shadow_filter``
    ``"hard"`` (one texel), ``"pcf"`` (the mean of ``shadow_pcf_size`` x ``shadow_pcf_size``
    texels around it) or ``"pcf_poisson"`` (the mean of the 16 :data:`POISSON_DISC` taps scaled
    by ``shadow_pcf_size / 2`` texels, each the texel under it).
``shadow_pcf_size``
    The kernel: an odd int in [1, 15] (default 3).
``shadow_bounds`` (directional)
    None (fit to the frame, below) or a world box ``((x0, y0, z0), (x1, y1, z1))`` to fit instead.
``shadow_range`` (spot, point)
    None (fit) or ``(near, far)``, ``0 < near < far``: distances along the spot axis, or (point)
    along each cube face's axis (the L-infinity distance from the light).

The comparison rule (GPU and reference alike): the point's light clip position ``s``;
behind the light (``s.w <= 0``) or beyond the far plane (``z > 1``) it is lit; else its window
depth ``z = s.z / s.w / 2 + 1/2`` less the bias is compared with the stored depth of each tap's
texel ``(floor(u), floor(v))``, ``u = (x_ndc + 1) / 2 * n``, ``v = (1 - y_ndc) / 2 * n`` (the map is
drawn with the framebuffer's y negation, so row 0 is ``y_ndc = 1``): a tap is lit when
``z - bias <= stored`` or its texel lies outside the map; the visibility is the mean of the taps.
A cube: the face of the point's light-space position by :mod:`shadelab.shadow_cube`'s rule, its
``(u, v)`` and window depth on that face, and each tap's texel clamped into the face (no wrap).
The map is GL_DEPTH_COMPONENT32F, cleared to 1, drawn with every caster's triangles (no culling),
depth test LESS, before the colour pass.

The frustum.  A directional light looks along its direction from a rotation-only light view
(up: world +Y, or +Z when the direction is within ~8 degrees of Y); its orthographic box is the
light-aligned box around the 8 world corners of every caster's and receiver's bounding box (or
of ``shadow_bounds``), widened by 1% of its extent on each side (at least 1e-6 of its size).
A spot light looks along its axis from its position with a square perspective frustum of
field of view ``2 * cutoff`` (cutoff < 90 degrees); near and far fit the same corners' depths
along the axis (far x 1.01, near = the nearest corner in front x 0.99, at least far / 1e4), or
``shadow_range``.  A point light's cube: :func:`~shadelab.shadow_cube.point_light_matrices`.
Casters are the draws whose effect has ``casts_shadow`` (default True);
receivers the lit draws whose effect has ``receives_shadow`` (default True) and holds the light.
Two lights equal in every field (a scene file's per-mesh copies) share one map.

Shadows attenuate the diffuse and specular terms of their light only (docs/LIGHTING.md); a
per-vertex lit draw (Gouraud, flat) looks its shadows up at the vertices.  This module imports no GL.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidArgumentError, LimitExceededError
from .shadow_cube import CUBE_FACES, point_light_matrices
from .shadow_fit import directional_light_matrices, spot_light_matrices
from .shadow_settings import (
    DIR_SHADOW_FIELDS,
    MAX_SHADOW_MAP_SIZE,
    POINT_SHADOW_FIELDS,
    SHADOW_FIELDS,
    SHADOW_FILTERS,
    SPOT_SHADOW_FIELDS,
    check_spot_shadow,
    shadow_field,
)

__all__ = ["SHADOW_FIELDS", "DIR_SHADOW_FIELDS", "SPOT_SHADOW_FIELDS", "POINT_SHADOW_FIELDS", "SHADOW_FILTERS",
           "MAX_SHADOW_MAPS", "MAX_SHADOW_MAP_SIZE", "POISSON_DISC", "shadow_field", "check_spot_shadow",
           "shadow_slots", "shadow_defines", "ShadowCaster", "ShadowMapPlan", "ShadowReceiver", "ShadowFrame",
           "plan_shadows", "check_map_size", "depth_matrix_bytes", "map_plan", "receiver_plan", "world_corners",
           "world_bytes",
           "directional_light_matrices", "spot_light_matrices"]

_F = NDArray[np.float64]

#: Shadow maps one draw may read (texture units 1..4; unit 0 is the effect's texture).
MAX_SHADOW_MAPS = 4
#: The light types that cast, in shadow slot order (a draw's slots: directional, then spot, then point).
_SLOT_ORDER = ("directional", "spot", "point")
#: The 16 taps of ``"pcf_poisson"`` in the unit disc (texel offsets before scaling; best-candidate samples,
#: seed 15), written out the same in shaders/chunks/shadows.glsl.
POISSON_DISC = np.array([
    (0.3855, 0.6316), (-0.6458, -0.6017), (0.4290, -0.7609), (-0.7286, 0.3990), (0.7015, -0.0579),
    (-0.0893, -0.0056), (-0.1045, -0.9433), (-0.2777, 0.7018), (-0.8865, -0.0291), (0.7682, -0.4992),
    (0.2370, -0.3399), (0.9217, 0.3433), (-0.2263, -0.4855), (0.2985, 0.0482), (-0.6331, 0.7637),
    (-0.3756, 0.2764),
], dtype=np.float32).astype(np.float64)   # the float32 values the shader holds


# ----------------------------------------------------------------------------- the variant

def shadow_slots(groups: Sequence[tuple[Any, Sequence[Any]]]) -> list[tuple[str, int, Any]]:
    """The shadow-casting lights of a variant's light groups: ``(type_name, index in its type, light)``.

    In slot order: the directional lights first, then the spot lights, then the point lights (the
    shadow map slots 0, 1, ... of the draw).

    Parameters
    ----------
    groups : sequence of (type, list)
        ``BasicEffect._variant_groups()``: each registered type with the lights that take part.

    Returns
    -------
    list of (str, int, Light)
        One entry per shadow-casting light.

    Raises
    ------
    InvalidArgumentError
        A light with ``cast_shadows`` in a slot of another type (a SpotLight in point_lights).
    """
    out = []
    for cls, lst in groups:
        for i, light in enumerate(lst):
            if not getattr(light, "cast_shadows", False):
                continue
            if cls.type_name not in _SLOT_ORDER or type(light).type_name != cls.type_name:
                raise InvalidArgumentError(f"{cls.type_name} lights: {type(light).__name__}.cast_shadows is True, "
                                           f"but a light in this list shines as a {cls.type_name} light and its "
                                           f"{type(light).type_name} shadow map does not apply; put it in "
                                           f"{type(light).type_name}_lights (or use a {cls.__name__})")
            out.append((cls.type_name, i, light))
    out.sort(key=lambda e: _SLOT_ORDER.index(e[0]))   # stable: directional, spot, point, each in slot order
    return out


def shadow_defines(groups: Sequence[tuple[Any, Sequence[Any]]], receives: bool, lit: bool) -> dict[str, int]:
    """The shadow switches of a variant: empty without a shadow-casting light (the variant of old).

    ``NUM_SHADOW_MAPS`` (maps the draw reads; a point light's cube is one), ``DIR_SHADOW_MASK`` /
    ``SPOT_SHADOW_MASK`` (bit i: light i of the type is shadowed), ``DIR_SHADOW_SLOTS`` /
    ``SPOT_SHADOW_SLOTS`` (3 bits per light: its map slot), ``POINT_SHADOW_MASK`` / ``POINT_SHADOW_SLOTS``
    only when a point light casts (so a variant without one is that of before), and per slot k
    ``SHADOW_FILTER_k`` (the index in :data:`SHADOW_FILTERS`) and ``SHADOW_KERNEL_k``.

    Parameters
    ----------
    groups : sequence of (type, list)
        The variant's light groups.
    receives : bool
        The effect's ``receives_shadow``.
    lit : bool
        ``lighting_enabled``.

    Returns
    -------
    dict
        Define name -> value.

    Raises
    ------
    LimitExceededError
        More than :data:`MAX_SHADOW_MAPS` shadow-casting lights in one effect.
    """
    if not (lit and receives):
        return {}
    slots = shadow_slots(groups)
    if not slots:
        return {}
    if len(slots) > MAX_SHADOW_MAPS:
        raise LimitExceededError(f"cast_shadows: at most MAX_SHADOW_MAPS={MAX_SHADOW_MAPS} shadow-casting lights "
                                 f"per effect, got {len(slots)}")
    d = {"NUM_SHADOW_MAPS": len(slots), "DIR_SHADOW_MASK": 0, "DIR_SHADOW_SLOTS": 0, "SPOT_SHADOW_MASK": 0,
         "SPOT_SHADOW_SLOTS": 0}
    if any(kind == "point" for kind, _, _ in slots):
        d["POINT_SHADOW_MASK"] = d["POINT_SHADOW_SLOTS"] = 0
    for k, (kind, i, light) in enumerate(slots):
        tag = {"directional": "DIR", "spot": "SPOT", "point": "POINT"}[kind]
        d[f"{tag}_SHADOW_MASK"] |= 1 << i
        d[f"{tag}_SHADOW_SLOTS"] |= k << (3 * i)
        d[f"SHADOW_FILTER_{k}"] = SHADOW_FILTERS.index(light.shadow_filter)   # constants: only its taps run
        d[f"SHADOW_KERNEL_{k}"] = light.shadow_pcf_size
    return d


# ----------------------------------------------------------------------------- the frame's maps
# (the directional and spot fits: shadelab/shadow_fit.py; the point light's cube: shadelab/shadow_cube.py)

def _corners(lo: Any, hi: Any) -> _F:
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    g = np.array([[(i >> a) & 1 for a in range(3)] for i in range(8)], dtype=np.float64)
    return lo + g * (hi - lo)


@dataclass(frozen=True, eq=False)
class ShadowCaster:
    """A draw that casts into a map: its mesh and the float64 matrix from its positions to the light's clip space."""

    index: int              # the draw's place in the frame as given
    mesh: Any
    to_light_clip: _F       # translation(mesh.origin) @ world @ light_view @ light_projection (a cube: no projection)
    to_world: _F            # translation(mesh.origin) @ world (its float32 positions -> world space)
    face_clip: tuple[_F, ...] = ()   # a cube: per face, translation(origin) @ world @ view @ face @ projection
    clip_f32: bytes = b""   # what the depth pass uploads: depth_matrix_bytes(to_light_clip, face_clip)


@dataclass(frozen=True, eq=False)
class ShadowMapPlan:
    """One shadow map of a frame: its light, size, matrices, settings and casters.

    A ``"point"`` map is a cube (:mod:`shadelab.shadow_cube`): ``view`` is world -> light space
    (the translation by -position), ``faces`` the six face rotations and ``projection`` theirs;
    its texture is ``6 size x size`` texels.
    """

    kind: str               # "directional" | "spot" | "point" (a cube)
    light: Any              # the first of the equal lights that share it
    size: int
    view: _F                # world -> light view (row-vector); a cube: world -> light space
    projection: _F          # light view -> light clip; a cube: each face's eye space -> its clip space
    bias: float
    slope_bias: float
    normal_offset: float
    filter: str
    kernel: int
    casters: tuple[ShadowCaster, ...]
    faces: tuple[_F, ...] = ()      # a cube: CUBE_FACES (light space -> face eye space)

    @property
    def texels(self) -> tuple[int, int]:
        """The texture's (width, height): ``(6 size, size)`` for a cube, else ``(size, size)``."""
        return (6 * self.size if self.faces else self.size, self.size)


@dataclass(frozen=True, eq=False)
class ShadowReceiver:
    """A receiving draw: the map of each of its shadow slots and its per-frame uniforms."""

    maps: tuple[int, ...]           # slot k -> index into ShadowFrame.maps
    to_light_clip: tuple[_F, ...]   # slot k: the draw's view space -> the light's clip space (a cube: light space)
    lights: tuple[tuple[str, int], ...]   # slot k: (type name, index in the type's group)
    uniforms: dict[str, bytes]


@dataclass(frozen=True, eq=False)
class ShadowFrame:
    """A frame's shadow maps and receivers (:attr:`shadelab.plan.FramePlan.shadows`)."""

    maps: tuple[ShadowMapPlan, ...]
    receivers: dict[int, ShadowReceiver]


def _light_key(kind: str, light: Any) -> tuple:
    return (kind, tuple((k, v) for k, v in light.as_dict().items()))


def world_corners(draws: Sequence[Any]) -> _F:
    """The world-space corners of the bounding boxes of ``draws``' meshes (8 per non-empty mesh), (n, 3) float64."""
    pts = []
    for d in draws:
        m = d.mesh
        if m.n_vertices == 0:
            continue
        w = np.asarray(getattr(d.effect, "world", np.eye(4)), dtype=np.float64)
        c = _corners(*m.bounds)
        pts.append(np.concatenate([c, np.ones((8, 1))], axis=1) @ w)
    return np.concatenate(pts)[:, :3] if pts else np.zeros((1, 3))


def map_plan(kind: str, light: Any, points: _F, casters: Sequence[Any]) -> ShadowMapPlan:
    """The map of ``light`` (``kind``: its slot type) fitted to the world ``points``, drawn with ``casters``."""
    from .plan import fold_origin

    to_world = [fold_origin(d.mesh, np.asarray(getattr(d.effect, "world", np.eye(4)), dtype=np.float64))
                for d in casters]
    faces: tuple[_F, ...] = ()
    if kind == "directional":
        if light.shadow_bounds is not None:
            points = _corners(*light.shadow_bounds)
        view, proj = directional_light_matrices(light.direction, points)
    elif kind == "spot":
        view, proj = spot_light_matrices(light.position, light.direction, light.cutoff, points, light.shadow_range)
    else:
        boxes = [(c.min(axis=0), c.max(axis=0)) for c in (world_corners([d]) for d in casters if d.mesh.n_vertices)]
        view, proj, _, _ = point_light_matrices(light.position, points, boxes, light.shadow_range)
        faces = CUBE_FACES
    cs = []
    for d, w in zip(casters, to_world, strict=True):
        to_clip, face_clip = (w @ view, tuple(w @ view @ f @ proj for f in faces)) if faces else (w @ view @ proj, ())
        cs.append(ShadowCaster(d.index, d.mesh, to_clip, w, face_clip, depth_matrix_bytes(to_clip, face_clip)))
    return ShadowMapPlan(kind, light, light.shadow_map_size, view, proj, light.shadow_bias, light.shadow_slope_bias,
                         light.normal_offset, light.shadow_filter, light.shadow_pcf_size, tuple(cs), faces)


def depth_matrix_bytes(to_light_clip: _F, face_clip: Sequence[_F] = ()) -> bytes:
    """The float32 bytes of a caster's depth-pass matrices: each face's in order for a cube, else ``to_light_clip``."""
    return b"".join(np.ascontiguousarray(m, dtype=np.float32).tobytes() for m in (face_clip or (to_light_clip,)))


def _receiver_uniforms(maps: Sequence[ShadowMapPlan], to_clip: Sequence[_F]) -> dict[str, bytes]:
    mats = np.stack([np.asarray(m, dtype=np.float64) for m in to_clip]).astype(np.float32)
    params = np.array([(m.bias, m.slope_bias, m.normal_offset, m.size) for m in maps], dtype=np.float32)
    u = {"shadow_matrix": mats.tobytes(), "shadow_params": params.tobytes()}
    if any(m.faces for m in maps):   # cubes: each slot's face depth (A, B) = projection[2, 2], [3, 2]
        u["shadow_cube_depth"] = np.array([(m.projection[2, 2], m.projection[3, 2]) if m.faces else (0.0, 0.0)
                                           for m in maps], dtype=np.float32).tobytes()
    for k in range(len(maps)):
        u[f"shadow_map{k}"] = np.int32(1 + k).tobytes()
    return u


def receiver_plan(d: Any, maps: Sequence[ShadowMapPlan], idx: Sequence[int]) -> tuple[tuple[_F, ...], dict[str, bytes]]:
    """A receiving draw's matrices from its view space to each of its slots' maps and its shadow uniforms.

    Parameters
    ----------
    d : PlannedDraw
        The receiving draw (its ``view``).
    maps : sequence of ShadowMapPlan
        The frame's maps so far.
    idx : sequence of int
        The draw's slots' maps (indices into ``maps``).

    Returns
    -------
    tuple
        ``(to_light_clip per slot, uniforms)`` as :class:`ShadowReceiver` holds them.
    """
    inv_view = np.linalg.inv(np.asarray(d.view if d.view is not None else np.eye(4), dtype=np.float64))
    to_clip = tuple(inv_view @ maps[k].view if maps[k].faces else inv_view @ maps[k].view @ maps[k].projection
                    for k in idx)   # a cube: to light space (the face's projection is the lookup's)
    return to_clip, _receiver_uniforms([maps[k] for k in idx], to_clip)


_EYE4 = np.eye(4)


def world_bytes(d: Any) -> bytes:
    """The bytes of a planned draw's float64 world matrix (the identity for an effect without one)."""
    return np.asarray(getattr(d.effect, "world", _EYE4), dtype=np.float64).tobytes()


def plan_shadows(given: Sequence[Any], max_texture_size: int | None = None, scene: Any = None,
                 cache: Any = None) -> ShadowFrame | None:
    """The frame's shadow maps: None when no receiving draw has a shadow-casting light (nothing changes).

    Parameters
    ----------
    given : sequence of PlannedDraw
        The frame's draws in the order given (prepared: their defines say which receive).
    max_texture_size : int, optional
        The context's GL_MAX_TEXTURE_SIZE (None: the reference, no limit but :data:`MAX_SHADOW_MAP_SIZE`).
    scene : FrameLights, optional
        The frame's scene lights (:mod:`shadelab.frame_lights`): they cast like an effect's own.
    cache : ShadowPlanCache, optional
        Recent frames' matrices (:class:`shadelab.shadow_cache.ShadowPlanCache`), taken where this
        frame's inputs equal theirs (the same values).

    Returns
    -------
    ShadowFrame or None
        The maps and receivers.

    Raises
    ------
    InvalidArgumentError
        A shadow-casting light in an effect with lighting off; a map larger than the context allows.
    """
    for d in given:
        e = d.effect
        if hasattr(e, "light_groups") and not e.lighting_enabled:
            for name, light in _named_lights(e):
                if getattr(light, "cast_shadows", False) and light.enabled:
                    raise InvalidArgumentError(
                        f"draws[{d.index}] effect: {name}.cast_shadows is True but lighting_enabled is False "
                        "(shadows attenuate the lighting); enable lighting or set cast_shadows=False")
    receiving = [d for d in given if (d.prepared.defines or {}).get("NUM_SHADOW_MAPS")]
    if not receiving:
        return None
    casters = [d for d in given if getattr(d.effect, "casts_shadow", True)]
    if cache is not None:
        return cache.frame(given, receiving, casters, max_texture_size, scene)
    points = world_corners([d for d in given if d in casters or d in receiving])
    maps: list[ShadowMapPlan] = []
    keys: dict[tuple, int] = {}
    receivers: dict[int, ShadowReceiver] = {}
    for d in receiving:
        slots = shadow_slots(d.effect.light_groups(scene))   # dir / spot / point: every enabled light takes part
        idx = []
        for kind, _, light in slots:
            key = _light_key(kind, light)
            if key not in keys:
                check_map_size(kind, light, max_texture_size)
                keys[key] = len(maps)
                maps.append(map_plan(kind, light, points, casters))
            idx.append(keys[key])
        to_clip, uniforms = receiver_plan(d, maps, idx)
        receivers[d.index] = ShadowReceiver(tuple(idx), to_clip, tuple((kind, i) for kind, i, _ in slots), uniforms)
    return ShadowFrame(tuple(maps), receivers)


def check_map_size(kind: str, light: Any, max_texture_size: int | None) -> None:
    """Raise :class:`InvalidArgumentError` when ``light``'s map would not fit a texture of the context.

    Parameters
    ----------
    kind : str
        The light's slot type (``"point"``: a cube, six faces side by side).
    light : Light
        The shadow-casting light.
    max_texture_size : int or None
        The context's GL_MAX_TEXTURE_SIZE (None: no limit here).

    Raises
    ------
    InvalidArgumentError
        ``shadow_map_size`` (times 6 for a cube) over ``max_texture_size``.
    """
    cube = 6 if kind == "point" else 1     # a cube's six faces lie side by side in one texture
    if max_texture_size is not None and light.shadow_map_size * cube > max_texture_size:
        raise InvalidArgumentError(
            f"{type(light).__name__}.shadow_map_size: expected at most this context's "
            f"GL_MAX_TEXTURE_SIZE={max_texture_size}" + (" / 6 (a cube's six faces side by side)" if cube > 1 else "")
            + f", got {light.shadow_map_size}")


def _named_lights(e: Any) -> list[tuple[str, Any]]:
    out = [(f"directional_light{i}", light) for i, light in enumerate(e.directional_lights)]
    for kind in ("point_lights", "spot_lights", "lights"):
        out += [(f"{kind}[{i}]", light) for i, light in enumerate(getattr(e, kind))]
    return out
