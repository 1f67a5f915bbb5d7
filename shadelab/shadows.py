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

import numbers
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ._validate import choice, finite_float, flag, show, vec3
from .errors import InvalidArgumentError, LimitExceededError
from .shadow_cube import CUBE_FACES, point_light_matrices

__all__ = ["SHADOW_FIELDS", "DIR_SHADOW_FIELDS", "SPOT_SHADOW_FIELDS", "POINT_SHADOW_FIELDS", "SHADOW_FILTERS",
           "MAX_SHADOW_MAPS", "MAX_SHADOW_MAP_SIZE", "POISSON_DISC", "shadow_field", "check_spot_shadow",
           "shadow_slots", "shadow_defines", "ShadowCaster", "ShadowMapPlan", "ShadowReceiver", "ShadowFrame",
           "plan_shadows", "directional_light_matrices", "spot_light_matrices"]

_F = NDArray[np.float64]

#: The filters a shadow-casting light takes.
SHADOW_FILTERS = ("hard", "pcf", "pcf_poisson")
#: Shadow maps one draw may read (texture units 1..4; unit 0 is the effect's texture).
MAX_SHADOW_MAPS = 4
#: The largest ``shadow_map_size`` a light takes (a frame also checks the context's GL_MAX_TEXTURE_SIZE).
MAX_SHADOW_MAP_SIZE = 1 << 15
#: The fields every shadow-casting light type has, with their defaults.
SHADOW_FIELDS: dict[str, Any] = {
    "cast_shadows": False,
    "shadow_map_size": 1024,
    "shadow_bias": 0.002,
    "shadow_slope_bias": 0.002,
    "normal_offset": 0.0,
    "shadow_filter": "hard",
    "shadow_pcf_size": 3,
}
DIR_SHADOW_FIELDS: dict[str, Any] = {**SHADOW_FIELDS, "shadow_bounds": None}
SPOT_SHADOW_FIELDS: dict[str, Any] = {**SHADOW_FIELDS, "shadow_range": None}
POINT_SHADOW_FIELDS: dict[str, Any] = {**SHADOW_FIELDS, "shadow_range": None}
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


def _size(name: str, value: Any) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise InvalidArgumentError(f"{name}: expected a positive int (texels), got {show(value)}")
    n = int(value)
    if not 1 <= n <= MAX_SHADOW_MAP_SIZE:
        raise InvalidArgumentError(f"{name}: expected a positive int up to {MAX_SHADOW_MAP_SIZE}, got {n}")
    return n


def _kernel(name: str, value: Any) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) \
            or not (1 <= int(value) <= 15 and int(value) % 2 == 1):
        raise InvalidArgumentError(f"{name}: expected an odd int in [1, 15] (texels), got {show(value)}")
    return int(value)


def _filter(name: str, value: Any) -> str:
    if isinstance(value, str) and value not in SHADOW_FILTERS:
        import difflib

        close = difflib.get_close_matches(value, SHADOW_FILTERS, n=1, cutoff=0.5)
        if close:
            raise InvalidArgumentError(f"{name}: unknown filter {value!r}; did you mean {close[0]!r}? "
                                       f"(expected one of {', '.join(map(repr, SHADOW_FILTERS))})")
    return choice(name, value, SHADOW_FILTERS)


def _bounds(name: str, value: Any) -> Any:
    if value is None:
        return None
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
        raise InvalidArgumentError(f"{name}: expected None or a world box ((x0, y0, z0), (x1, y1, z1)), "
                                   f"got {show(value)}")
    lo, hi = vec3(f"{name}[0]", value[0]), vec3(f"{name}[1]", value[1])
    if not all(a <= b for a, b in zip(lo, hi, strict=True)):
        raise InvalidArgumentError(f"{name}: expected lo <= hi on every axis, got {[list(lo), list(hi)]}")
    return (lo, hi)


def _range(name: str, value: Any) -> Any:
    if value is None:
        return None
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
        raise InvalidArgumentError(f"{name}: expected None or (near, far) with 0 < near < far, got {show(value)}")
    near, far = finite_float(f"{name}[0]", value[0]), finite_float(f"{name}[1]", value[1])
    if not 0.0 < near < far:
        raise InvalidArgumentError(f"{name}: expected (near, far) with 0 < near < far, got {[near, far]}")
    return (near, far)


def shadow_field(cls: str, name: str, value: Any) -> Any:
    """Validate the shadow field ``name`` of a light of class ``cls``; errors name ``cls.name``.

    Parameters
    ----------
    cls : str
        The light class's name (for the message).
    name : str
        A key of :data:`DIR_SHADOW_FIELDS` or :data:`SPOT_SHADOW_FIELDS`.
    value : object
        The value given.

    Returns
    -------
    object
        The validated value.

    Raises
    ------
    InvalidArgumentError
        When the value is not valid for the field.
    """
    arg = f"{cls}.{name}"
    if name == "cast_shadows":
        return flag(arg, value)
    if name == "shadow_map_size":
        return _size(arg, value)
    if name in ("shadow_bias", "shadow_slope_bias", "normal_offset"):
        return finite_float(arg, value, lo=0.0)
    if name == "shadow_filter":
        return _filter(arg, value)
    if name == "shadow_pcf_size":
        return _kernel(arg, value)
    if name == "shadow_bounds":
        return _bounds(arg, value)
    return _range(arg, value)


def check_spot_shadow(light: Any) -> None:
    """A shadow-casting spot light needs a cone narrower than 90 degrees (its map is one perspective view).

    Parameters
    ----------
    light : SpotLight
        The light.

    Raises
    ------
    InvalidArgumentError
        When ``cast_shadows`` is True and ``cutoff`` >= 90.
    """
    if light.cast_shadows and light.cutoff is not None and light.cutoff >= 90.0:
        raise InvalidArgumentError(f"SpotLight.cast_shadows: a shadow-casting spot light needs cutoff < 90 "
                                   f"degrees (one perspective shadow map), got cutoff={light.cutoff:g}")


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


# ----------------------------------------------------------------------------- light matrices

def _corners(lo: Any, hi: Any) -> _F:
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    g = np.array([[(i >> a) & 1 for a in range(3)] for i in range(8)], dtype=np.float64)
    return lo + g * (hi - lo)


def _basis(forward: _F) -> _F:
    """A rotation-only row-vector view matrix looking along the unit ``forward``."""
    up = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
    z = -forward
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    return m


def _unit(v: Any) -> _F:
    a = np.asarray(v, dtype=np.float64)
    a = a / np.max(np.abs(a))
    return a / np.linalg.norm(a)


def directional_light_matrices(direction: Any, points: _F) -> tuple[_F, _F]:
    """``(light_view, light_projection)`` of a directional light fitted to world ``points`` (n, 3).

    Parameters
    ----------
    direction : array_like
        The way the light travels (world).
    points : numpy.ndarray
        The world points to hold (bounding-box corners), (n, 3).

    Returns
    -------
    tuple of numpy.ndarray
        The float64 4x4 row-vector view and orthographic projection.
    """
    from .camera import orthographic

    view = _basis(_unit(direction))
    q = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ view
    lo, hi = q[:, :3].min(axis=0), q[:, :3].max(axis=0)
    ext = hi - lo
    pad = np.maximum(0.01 * ext, 1e-6 * max(float(np.max(np.abs(q[:, :3]))), 1e-30))
    lo, hi = lo - pad, hi + pad
    return view, orthographic(lo[0], hi[0], lo[1], hi[1], -hi[2], -lo[2])


def spot_light_matrices(position: Any, direction: Any, cutoff: float, points: _F,
                        given: tuple[float, float] | None) -> tuple[_F, _F]:
    """``(light_view, light_projection)`` of a spot light: field of view ``2 cutoff``, near / far fitted or given.

    Parameters
    ----------
    position, direction : array_like
        The light's world position and axis.
    cutoff : float
        The cone's half-angle in degrees (< 90).
    points : numpy.ndarray
        The world points to hold, (n, 3).
    given : (near, far) or None
        The light's ``shadow_range``.

    Returns
    -------
    tuple of numpy.ndarray
        The float64 4x4 row-vector view and perspective projection.
    """
    from .camera import perspective

    view = _basis(_unit(direction))
    view[3, :3] = -np.asarray(position, dtype=np.float64) @ view[:3, :3]
    if given is not None:
        near, far = given
    else:
        depth = -(np.concatenate([points, np.ones((len(points), 1))], axis=1) @ view)[:, 2]
        far = max(float(depth.max()) * 1.01, 1e-6) if len(depth) else 1.0
        front = depth[depth > 0.0]
        near = max(float(front.min()) * 0.99 if len(front) else 0.0, far * 1e-4)
        near = min(near, far * 0.5)
    return view, perspective(2.0 * float(cutoff), 1.0, near, far)


# ----------------------------------------------------------------------------- the frame's maps

@dataclass(frozen=True, eq=False)
class ShadowCaster:
    """A draw that casts into a map: its mesh and the float64 matrix from its positions to the light's clip space."""

    index: int              # the draw's place in the frame as given
    mesh: Any
    to_light_clip: _F       # translation(mesh.origin) @ world @ light_view @ light_projection (a cube: no projection)
    to_world: _F            # translation(mesh.origin) @ world (its float32 positions -> world space)
    face_clip: tuple[_F, ...] = ()   # a cube: per face, translation(origin) @ world @ view @ face @ projection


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


def _world_corners(draws: Sequence[Any]) -> _F:
    pts = []
    for d in draws:
        m = d.mesh
        if m.n_vertices == 0:
            continue
        w = np.asarray(getattr(d.effect, "world", np.eye(4)), dtype=np.float64)
        c = _corners(*m.bounds)
        pts.append(np.concatenate([c, np.ones((8, 1))], axis=1) @ w)
    return np.concatenate(pts)[:, :3] if pts else np.zeros((1, 3))


def _map_plan(kind: str, light: Any, points: _F, casters: Sequence[Any]) -> ShadowMapPlan:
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
        boxes = [(c.min(axis=0), c.max(axis=0)) for c in (_world_corners([d]) for d in casters if d.mesh.n_vertices)]
        view, proj, _, _ = point_light_matrices(light.position, points, boxes, light.shadow_range)
        faces = CUBE_FACES
    if faces:
        cs = tuple(ShadowCaster(d.index, d.mesh, w @ view, w, tuple(w @ view @ f @ proj for f in faces))
                   for d, w in zip(casters, to_world, strict=True))
    else:
        cs = tuple(ShadowCaster(d.index, d.mesh, w @ view @ proj, w) for d, w in zip(casters, to_world, strict=True))
    return ShadowMapPlan(kind, light, light.shadow_map_size, view, proj, light.shadow_bias, light.shadow_slope_bias,
                         light.normal_offset, light.shadow_filter, light.shadow_pcf_size, cs, faces)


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


def plan_shadows(given: Sequence[Any], max_texture_size: int | None = None, scene: Any = None) -> ShadowFrame | None:
    """The frame's shadow maps: None when no receiving draw has a shadow-casting light (nothing changes).

    Parameters
    ----------
    given : sequence of PlannedDraw
        The frame's draws in the order given (prepared: their defines say which receive).
    max_texture_size : int, optional
        The context's GL_MAX_TEXTURE_SIZE (None: the reference, no limit but :data:`MAX_SHADOW_MAP_SIZE`).
    scene : FrameLights, optional
        The frame's scene lights (:mod:`shadelab.frame_lights`): they cast like an effect's own.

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
    points = _world_corners([d for d in given if d in casters or d in receiving])
    maps: list[ShadowMapPlan] = []
    keys: dict[tuple, int] = {}
    receivers: dict[int, ShadowReceiver] = {}
    for d in receiving:
        slots = shadow_slots(d.effect.light_groups(scene))   # dir / spot / point: every enabled light takes part
        idx = []
        for kind, _, light in slots:
            key = _light_key(kind, light)
            if key not in keys:
                cube = 6 if kind == "point" else 1     # a cube's six faces lie side by side in one texture
                if max_texture_size is not None and light.shadow_map_size * cube > max_texture_size:
                    raise InvalidArgumentError(
                        f"{type(light).__name__}.shadow_map_size: expected at most this context's "
                        f"GL_MAX_TEXTURE_SIZE={max_texture_size}" + (" / 6 (a cube's six faces side by side)"
                                                                     if cube > 1 else "")
                        + f", got {light.shadow_map_size}")
                keys[key] = len(maps)
                maps.append(_map_plan(kind, light, points, casters))
            idx.append(keys[key])
        inv_view = np.linalg.inv(np.asarray(d.view if d.view is not None else np.eye(4), dtype=np.float64))
        to_clip = tuple(inv_view @ maps[k].view if maps[k].faces else inv_view @ maps[k].view @ maps[k].projection
                        for k in idx)   # a cube: to light space (the face's projection is the lookup's)
        receivers[d.index] = ShadowReceiver(tuple(idx), to_clip, tuple((kind, i) for kind, i, _ in slots),
                                            _receiver_uniforms([maps[k] for k in idx], to_clip))
    return ShadowFrame(tuple(maps), receivers)


def _named_lights(e: Any) -> list[tuple[str, Any]]:
    out = [(f"directional_light{i}", light) for i, light in enumerate(e.directional_lights)]
    for kind in ("point_lights", "spot_lights", "lights"):
        out += [(f"{kind}[{i}]", light) for i, light in enumerate(getattr(e, kind))]
    return out
