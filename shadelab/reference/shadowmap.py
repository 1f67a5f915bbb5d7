"""The reference's shadows: the per-light visibility hook and its model of the GPU's shadow maps.

The hook.  :class:`~shadelab.lights.LightingState` carries, aligned with its light records, a
``visibility`` tuple: None, or a function ``vis(P, N, L) -> (n,)`` in [0, 1] of view-space points,
their unit normals and light vectors, which multiplies that light's diffuse and specular terms
(never its ambient, never the emissive or global ambient: :func:`~shadelab.reference.add_light`).
:func:`render_reference` fills it from a *visibility model*, chosen by ``shadows=``:

``"map"`` (the default)
    this module's model of the GPU's algorithm (:mod:`shadelab.shadows`): each map rasterised from
    the plan's casters with the reference's own rasteriser (same resolution, same light matrices,
    llvmpipe's snapping, depth test LESS, float32 storage), then the same lookup, bias, filter
    taps and comparison rule as ``shaders/chunks/shadows.glsl``;
``"none"``
    no shadows (the plan's maps ignored);
any name given to :func:`register_visibility_model`
    e.g. ``"exact"``: the float64 ray-cast shadow (``shadelab/reference/visibility.py``).

A model is a factory ``factory(plan, driver) -> slot_visibility`` with
``slot_visibility(draw_index, slot) -> vis``: the visibility of shadow slot ``slot`` of the
receiving draw ``draw_index`` (``plan.shadows.receivers[draw_index]``: its map, its light as
``(type name, index)`` and the matrix from the draw's view space to the light's clip space).

Knife edges.  Where the GPU's float32 lookup may legitimately land on the other side of a
comparison, :func:`shadow_knife_edges` flags the pixel: some tap's depth comparison within
:data:`DEPTH_KNIFE` of equality, or its texel coordinate within :data:`TEXEL_KNIFE` texels of a
texel boundary where the neighbouring texel answers differently (the model re-evaluated with the
inputs nudged by those margins gives another visibility), or (a point light's cube) within that
margin of a face edge where the neighbouring face answers differently (:mod:`.shadowcube`).
A per-pixel-lit receiver is checked pixel by pixel; a per-vertex-lit one (Gouraud, flat) at its
lookups (its vertices, or each triangle's first vertex): a knife-edge lookup flags every pixel of
the triangles it colours.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Callable, TypeAlias, cast

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidArgumentError
from ..plan import FramePlan
from ..shadows import ShadowMapPlan
from .drivers import DriverModel
from .raster import Tris, rasterize_at
from .shadowcube import CubeVisibility, LookupVisibility, caster_triangles, cube_knife, rasterize_faces, tap_offsets

__all__ = ["VISIBILITY_MODELS", "register_visibility_model", "ReferenceShadowMap", "MapVisibility",
           "rasterize_shadow_map", "map_visibility", "shadow_lighting", "shadow_knife_edges", "check_shadows",
           "DEPTH_KNIFE", "TEXEL_KNIFE", "FULL_MAP_LIMIT",
           "VertexLookups"]

_F: TypeAlias = NDArray[np.float64]

#: A depth comparison closer than this (window depth) to equality is a knife edge.
DEPTH_KNIFE = 2e-5
#: A tap's texel coordinate closer than this (texels) to a texel boundary is a knife edge.
TEXEL_KNIFE = 2e-3

#: Visibility models by name (``render_reference(shadows=name)``); "none" is built in.
VISIBILITY_MODELS: dict[str, Callable[[FramePlan, DriverModel], Callable[[int, int], Any]]] = {}


def register_visibility_model(name: str, factory: Callable[[FramePlan, DriverModel], Any]) -> None:
    """Add a visibility model under ``name`` (``render_reference(shadows=name)``).

    Parameters
    ----------
    name : str
        Its name.
    factory : callable
        ``factory(plan, driver) -> slot_visibility``; ``slot_visibility(draw_index, slot)`` returns
        ``vis(P, N, L) -> (n,)`` for shadow slot ``slot`` of that receiving draw.
    """
    VISIBILITY_MODELS[name] = factory


#: The largest map (texels per side) the reference rasterises whole; a larger one (up to the context's
#: GL_MAX_TEXTURE_SIZE, 16384 on llvmpipe: 2 GiB of float64) is rasterised only at the texels looked up.
FULL_MAP_LIMIT = 4096


@dataclass(frozen=True, eq=False)
class ReferenceShadowMap:
    """One map as the reference draws it: the plan's map and its stored depths.

    Parameters
    ----------
    plan : ShadowMapPlan
        The map of the frame plan.
    depth : numpy.ndarray or None
        (size, size) float64 of the float32 stored depths, row 0 first (y_ndc = 1); 1 where nothing is
        drawn (a point light's cube: (size, 6 size), its faces side by side).  None for a map
        rasterised texel by texel (larger than :data:`FULL_MAP_LIMIT`, or asked).
    triangle_id : numpy.ndarray or None
        The caster triangle drawn at each texel (-1: none), for inspection; the shape of ``depth``
        (None as ``depth``).
    tris : Tris, optional
        The casters' window triangles, for a map rasterised texel by texel.
    subpixel_bits : int, optional
        Their snapping (the driver's).
    """

    plan: ShadowMapPlan
    depth: _F | None                # a cube: (size, 6 size), face f in columns f size ..
    triangle_id: NDArray[np.int64] | None
    tris: Tris | None = None
    subpixel_bits: int | None = None
    _known: dict = field(default_factory=dict, init=False, repr=False)   # texel -> stored depth (texel by texel)

    def stored(self, index: NDArray[np.int64]) -> _F:
        """The stored depths of texels ``index`` (flat: row * size + column), as :attr:`depth` holds them.

        A map without ``depth`` rasterises each texel the first time it is asked for
        (:func:`~shadelab.reference.raster.rasterize_at`: the same fill rule and depth).

        Parameters
        ----------
        index : numpy.ndarray
            (k,) int texel indices in [0, size * size).

        Returns
        -------
        numpy.ndarray
            (k,) float64.
        """
        index = np.asarray(index, dtype=np.int64)
        if self.depth is not None:
            return self.depth.reshape(-1)[index]
        known = self._known
        want, inverse = np.unique(index, return_inverse=True)
        new = np.array([i for i in want.tolist() if i not in known], dtype=np.int64)
        if len(new):
            n = self.plan.size
            best_t, best_z = rasterize_at(cast(Tris, self.tris), new % n, new // n, self.subpixel_bits)
            z = np.where(best_t >= 0, best_z, 1.0).astype(np.float32).astype(np.float64)
            known.update(zip(new.tolist(), z.tolist(), strict=True))
        return np.array([known[i] for i in want.tolist()], dtype=np.float64)[inverse.reshape(-1)]


def rasterize_shadow_map(m: ShadowMapPlan, driver: DriverModel, whole: bool | None = None) -> ReferenceShadowMap:
    """Draw one map with the reference's rasteriser (no culling, depth test LESS, float32 storage).

    Parameters
    ----------
    m : ShadowMapPlan
        The map.
    driver : DriverModel
        The GL implementation modelled (subpixel snapping, x/y clipping).
    whole : bool, optional
        Rasterise every texel now (True) or each texel when it is first looked up (False); None:
        whole up to :data:`FULL_MAP_LIMIT` texels per side.  Both give the same stored depths.

    Returns
    -------
    ReferenceShadowMap
        The map.
    """
    if m.faces:   # a cube: six faces side by side (shadowcube.py)
        depth, ids = rasterize_faces(m, driver, [[c.face_clip[f] for c in m.casters] for f in range(len(m.faces))])
        return ReferenceShadowMap(m, depth, ids)
    if (m.size <= FULL_MAP_LIMIT) if whole is None else whole:
        depth, ids = rasterize_faces(m, driver, [[c.to_light_clip for c in m.casters]])
        return ReferenceShadowMap(m, depth, ids)
    t = caster_triangles(m, driver, [c.to_light_clip for c in m.casters])
    return ReferenceShadowMap(m, None, None, t, driver.subpixel_bits)


def map_visibility(sm: ReferenceShadowMap, to_light_clip: _F, P: Any, N: Any, L: Any,
                   nudge: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> _F:
    """``shadow_visibility`` of shaders/chunks/shadows.glsl in float64: (n,) in [0, 1].

    Parameters
    ----------
    sm : ReferenceShadowMap
        The map.
    to_light_clip : numpy.ndarray
        (4, 4) row-vector: the receiver's view space -> the light's clip space.
    P, N, L : array_like
        (n, 3) view-space points, unit normals, unit light vectors.
    nudge : (du, dv, dz), optional
        Added to the texel coordinates and to the biased depth (knife-edge probes).

    Returns
    -------
    numpy.ndarray
        (n,) float64.
    """
    m = sm.plan
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64)
    L = np.broadcast_to(np.asarray(L, dtype=np.float64), P.shape)
    n = m.size
    q = P + m.normal_offset * N
    s = np.concatenate([q, np.ones((len(q), 1))], axis=1) @ to_light_clip
    w = s[:, 3]
    ok = w > 0.0
    ws = np.where(ok, w, 1.0)
    ndc = s[:, :3] / ws[:, None]
    z = ndc[:, 2] * 0.5 + 0.5
    ok &= ~(z > 1.0)
    c = np.sum(N * L, axis=1)
    slope = np.sqrt(np.maximum(1.0 - c * c, 0.0)) / np.maximum(c, 0.01)
    zb = z - (m.bias + m.slope_bias * slope) + nudge[2]
    uv = np.stack([(ndc[:, 0] * 0.5 + 0.5) * n + nudge[0], (0.5 - ndc[:, 1] * 0.5) * n + nudge[1]], axis=1)
    offsets, before = tap_offsets(m.filter, m.kernel)
    acc = np.zeros(len(P))
    base = np.floor(uv)
    for off in offsets:
        t = np.floor(uv + off) if before else base + off
        ti = np.where(np.isfinite(t), t, -1.0)
        inside = (ti[:, 0] >= 0) & (ti[:, 1] >= 0) & (ti[:, 0] < n) & (ti[:, 1] < n)
        idx = np.where(inside, ti[:, 1] * n + ti[:, 0], 0).astype(np.int64)
        acc += np.where(~inside | (zb <= sm.stored(idx)), 1.0, 0.0)
    vis = acc / len(offsets)
    return np.where(ok, vis, 1.0)


def _map_model(plan: FramePlan, driver: DriverModel) -> Callable[[int, int], Any]:
    """The ``"map"`` visibility model: the GPU's shadow maps, rasterised and looked up in float64."""
    frame = plan.shadows
    maps = [rasterize_shadow_map(m, driver) for m in frame.maps] if frame is not None else []

    def slot_visibility(index: int, slot: int) -> Any:
        rec = frame.receivers[index]   # type: ignore[union-attr]
        sm = maps[rec.maps[slot]]
        return (CubeVisibility if sm.plan.faces else MapVisibility)(sm, rec.to_light_clip[slot])

    return slot_visibility


class MapVisibility(LookupVisibility):
    """The ``"map"`` model's hook for one light of one draw: ``vis(P, N, L)`` (:func:`map_visibility`).

    Parameters
    ----------
    shadow_map : ReferenceShadowMap
        The light's map.
    to_light_clip : numpy.ndarray
        (4, 4): the draw's view space -> the light's clip space.
    """

    _lookup = staticmethod(map_visibility)


register_visibility_model("map", _map_model)


def _record_kinds(lights: tuple) -> list[tuple[str, int]]:
    """``(type name, index within the type)`` of each view-space light record, in order."""
    from ..lights import ViewDirectionalLight, ViewPointLight, ViewSpotLight

    names = {ViewDirectionalLight: "directional", ViewPointLight: "point", ViewSpotLight: "spot"}
    seen: dict[str, int] = {}
    out = []
    for r in lights:
        k = names.get(type(r), type(r).__name__)
        out.append((k, seen.get(k, 0)))
        seen[k] = seen.get(k, 0) + 1
    return out


def shadow_lighting(plan: FramePlan, driver: DriverModel, shadows: Any) -> dict[int, Any]:
    """Each receiving draw's LightingState with its visibility hooks filled by the model ``shadows``.

    Parameters
    ----------
    plan : FramePlan
        The frame (its ``shadows``).
    driver : DriverModel
        The GL implementation modelled.
    shadows : str
        A key of :data:`VISIBILITY_MODELS` or ``"none"``.

    Returns
    -------
    dict
        Draw index -> LightingState (draws not listed keep their own).

    Raises
    ------
    InvalidArgumentError
        An unknown model name.
    """
    check_shadows(shadows)
    if shadows == "none" or plan.shadows is None:
        return {}
    slot_visibility = VISIBILITY_MODELS[shadows](plan, driver)
    out = {}
    for pd in plan.given:
        rec = plan.shadows.receivers.get(pd.index)
        state = pd.prepared.lighting
        if rec is None or state is None:
            continue
        slot_of = {light: k for k, light in enumerate(rec.lights)}
        vis = tuple(slot_visibility(pd.index, slot_of[kind]) if kind in slot_of else None
                    for kind in _record_kinds(state.lights))
        out[pd.index] = replace(state, visibility=vis)
    return out


def check_shadows(shadows: Any) -> None:
    """Refuse a ``shadows`` argument that names no visibility model (before any work).

    Parameters
    ----------
    shadows : object
        ``render_reference``'s ``shadows``.

    Raises
    ------
    InvalidArgumentError
        When it is not ``"none"`` or a key of :data:`VISIBILITY_MODELS`.
    """
    if not (isinstance(shadows, str) and (shadows == "none" or shadows in VISIBILITY_MODELS)):
        raise _unknown(shadows)


def _unknown(shadows: Any) -> InvalidArgumentError:
    names = ", ".join(map(repr, sorted([*VISIBILITY_MODELS, "none"])))
    return InvalidArgumentError(f"shadows: expected one of {names}, got {shadows!r}")


@dataclass(frozen=True, eq=False)
class VertexLookups:
    """Where a per-vertex-lit draw looks its shadows up, and which triangles each lookup colours.

    Parameters
    ----------
    points, normals : numpy.ndarray
        (k, 3) view-space points and unit normals of the lookups (Gouraud: the vertices; flat: each
        triangle's first vertex with its face normal; two-sided: each again with the normal negated).
    triangles : numpy.ndarray
        (T, j) int: the lookups the colour of each of the draw's triangles depends on.
    first_id : int
        The frame's triangle id of the draw's triangle 0 (``ReferenceFrame.triangle_id``).
    """

    points: _F
    normals: _F
    triangles: NDArray[np.int64]
    first_id: int


def _knife_lookups(state: Any, P: _F, N: _F) -> NDArray[np.bool_]:
    """(n,) lookups at (P, N) where some map of ``state`` answers otherwise when nudged (the probes)."""
    out = np.zeros(len(P), dtype=bool)
    probes = [(du, dv, 0.0) for du in (-TEXEL_KNIFE, TEXEL_KNIFE) for dv in (-TEXEL_KNIFE, TEXEL_KNIFE)]
    probes += [(0.0, 0.0, -DEPTH_KNIFE), (0.0, 0.0, DEPTH_KNIFE)]
    for rec, fn in zip(state.lights, state.visibility, strict=True):
        if not isinstance(fn, LookupVisibility):
            continue
        if hasattr(rec, "position"):
            from .lighting import light_vector

            L = light_vector(rec.position, P, N)[0]
        else:
            L = np.broadcast_to(-rec.direction, P.shape)
        v0 = fn(P, N, L)
        for nudge in probes:
            out |= fn.probe(P, N, L, nudge) != v0
        if isinstance(fn, CubeVisibility):   # float32 may pick the neighbouring face near a tie
            out |= cube_knife(fn.shadow_map, fn.to_light_clip, P, N, L, TEXEL_KNIFE)
    return out


def shadow_knife_edges(position: _F, normals: _F, draw_id: NDArray[np.int64], lightings: dict[int, Any],
                       per_pixel: dict[int, bool], triangle_id: NDArray[np.int64] | None = None,
                       vertex_lookups: dict[int, VertexLookups] | None = None) -> NDArray[np.bool_]:
    """Pixels whose shadow lookup is at a knife edge (the map model nudged gives another visibility).

    A per-pixel-lit draw looks up at each pixel: the pixel is a knife edge when its own lookup is.
    A per-vertex-lit draw (Gouraud, flat) looks up at its vertices and interpolates (or, flat,
    spreads) the lit colour: every pixel of a triangle is a knife edge when a lookup its colour
    depends on is one (``vertex_lookups``).

    Parameters
    ----------
    position, normals : numpy.ndarray
        (npx, 3) view-space points and normals of the visible fragments.
    draw_id : numpy.ndarray
        (npx,) the draw seen at each pixel (-1: none).
    lightings : dict
        Draw index -> its LightingState with the ``"map"`` model's hooks (:func:`shadow_lighting`).
    per_pixel : dict
        Draw index -> whether it is lit per pixel (those are checked pixel by pixel).
    triangle_id : numpy.ndarray, optional
        (npx,) the frame's triangle id seen at each pixel (-1: none); needed with ``vertex_lookups``.
    vertex_lookups : dict, optional
        Draw index -> the :class:`VertexLookups` of a per-vertex-lit draw (None: those are not checked).

    Returns
    -------
    numpy.ndarray
        (npx,) bool.
    """
    out = np.zeros(len(draw_id), dtype=bool)
    vertex_lookups = vertex_lookups or {}
    for index, state in lightings.items():
        sel = np.flatnonzero(draw_id == index)
        if not len(sel):
            continue
        if per_pixel.get(index):
            out[sel] |= _knife_lookups(state, position[sel], normals[sel])
            continue
        vl = vertex_lookups.get(index)
        if vl is None or triangle_id is None or not len(vl.points):
            continue
        bad = np.any(_knife_lookups(state, vl.points, vl.normals)[vl.triangles], axis=1)
        local = triangle_id[sel] - vl.first_id
        ok = (local >= 0) & (local < len(bad))
        out[sel[ok]] |= bad[local[ok]]
    return out
