"""The reference's model of a point light's shadow cube (``shaders/chunks/shadows_cube.glsl`` in float64).

The cube (:mod:`shadelab.shadow_cube`) is six faces side by side in one ``6 n x n`` depth map:
each face rasterised by the reference's own rasteriser from the plan's per-face caster matrices
(no culling, depth test LESS, llvmpipe's snapping, float32 storage), then looked up as the GLSL
does: the face of ``q = [P + normal_offset N, 1] @ to_light`` by the major-axis rule (ties X, Y,
Z; ``q_a >= 0`` the ``+`` face), ``(u, v) = ((sc / ma + 1) / 2, (1 - tc / ma) / 2) n``, the face's
window depth ``((B - A ma) / ma) / 2 + 1/2`` less the bias, each tap's texel clamped into the face.
A point at the light (``ma = 0``) or beyond the far plane (window depth > 1) is lit.

Knife edges (:func:`cube_knife`): besides the texel and depth nudges of the 2D maps, a point whose
second-largest light-space axis is within ``TEXEL_KNIFE`` texels of the face edge (``|q_b| >= ma
(1 - 2 TEXEL_KNIFE / n)``) is re-evaluated on that other face; another answer makes it a knife edge
(float32 may pick the other face there).

The 2D maps (:mod:`.shadowmap`) share this module's filter taps (:func:`tap_offsets`), rasteriser
(:func:`caster_triangles`, :func:`rasterize_faces`) and hook (:class:`LookupVisibility`, the base of
both ``MapVisibility`` and :class:`CubeVisibility`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, ClassVar, TypeAlias

import numpy as np
from numpy.typing import NDArray

from ..shadow_cube import cube_face, face_coordinates
from ..shadows import POISSON_DISC, ShadowMapPlan
from .drivers import DriverModel
from .raster import Tris, rasterize, setup_triangles

__all__ = ["tap_offsets", "caster_triangles", "rasterize_faces", "cube_visibility", "cube_knife", "LookupVisibility",
           "CubeVisibility"]

_F: TypeAlias = NDArray[np.float64]


def tap_offsets(filter_: str, kernel: int) -> tuple[_F, bool]:
    """The taps of a filter in texels, and whether they are added before the floor (Poisson) or after (grid).

    Parameters
    ----------
    filter_ : str
        ``"hard"``, ``"pcf"`` or ``"pcf_poisson"``.
    kernel : int
        ``shadow_pcf_size``.

    Returns
    -------
    offsets : numpy.ndarray
        (taps, 2) texel offsets, in the shader's loop order.
    before : bool
        True: each tap reads ``floor(uv + offset)``; False: ``floor(uv) + offset``.
    """
    if filter_ == "hard":
        return np.zeros((1, 2)), False
    if filter_ == "pcf":
        r = kernel // 2
        g = np.arange(-r, r + 1, dtype=np.float64)
        gy, gx = np.meshgrid(g, g, indexing="ij")   # dy outer, dx inner, as the shader's loops
        return np.stack([gx.ravel(), gy.ravel()], axis=1), False
    return POISSON_DISC * (0.5 * kernel), True


def caster_triangles(m: ShadowMapPlan, driver: DriverModel, view: list[_F]) -> Tris:
    """The casters of a map set up as window triangles of one view, at ``m.size`` (no culling).

    Parameters
    ----------
    m : ShadowMapPlan
        The map (its size and casters).
    driver : DriverModel
        The GL implementation modelled (x/y clipping).
    view : list of numpy.ndarray
        Per caster: the matrix from its positions to the view's clip space.

    Returns
    -------
    Tris
        Every caster's triangles, numbered in caster order (``src``).
    """
    n = m.size
    clips, tris, vb = [], [], 0
    for c, mat in zip(m.casters, view, strict=True):
        pos = c.mesh.positions.astype(np.float64)
        clips.append(np.concatenate([pos, np.ones((len(pos), 1))], axis=1) @ mat)
        tris.append(c.mesh.indices.astype(np.int64) + vb)
        vb += len(pos)
    clip = np.concatenate(clips) if clips else np.zeros((0, 4))
    tri = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
    return setup_triangles(clip, tri, np.arange(len(tri), dtype=np.int64), n, n, False, driver.clip_xy_at_viewport)


def rasterize_faces(m: ShadowMapPlan, driver: DriverModel, mats: list[list[_F]]) -> tuple[_F, NDArray[np.int64]]:
    """Rasterise each view of a map (one, or a cube's six) at ``m.size`` and put them side by side.

    Parameters
    ----------
    m : ShadowMapPlan
        The map (its size and casters).
    driver : DriverModel
        The GL implementation modelled.
    mats : list of list of numpy.ndarray
        Per view, per caster: the matrix from its positions to that view's clip space.

    Returns
    -------
    depth : numpy.ndarray
        (size, views x size) float64 of the float32 stored depths; 1 where nothing is drawn.
    triangle_id : numpy.ndarray
        (size, views x size) the caster triangle drawn at each texel (-1: none).
    """
    n = m.size
    depths, ids = [], []
    for view in mats:
        t = caster_triangles(m, driver, view)
        best_t, best_z = rasterize(t, n, n, driver.subpixel_bits)
        i = np.where(best_t >= 0, t.src[np.maximum(best_t, 0)] if len(t.src) else -1, -1)
        depths.append(np.where(best_t >= 0, best_z, 1.0).astype(np.float32).astype(np.float64).reshape(n, n))
        ids.append(i.reshape(n, n))
    return np.concatenate(depths, axis=1), np.concatenate(ids, axis=1)


def _face_of(m: ShadowMapPlan, to_light: _F, P: Any, N: Any, face: Any = None) -> tuple[_F, _F, _F, Any, tuple]:
    """P and N as float64, ``q`` (light space, normal offset applied), its face and ``(sc, tc, ma)`` there."""
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64)
    q = P + m.normal_offset * N
    q = (np.concatenate([q, np.ones((len(q), 1))], axis=1) @ to_light)[:, :3]
    f = cube_face(q) if face is None else np.asarray(face, dtype=np.int64)
    return P, N, q, f, face_coordinates(q, f)


def cube_visibility(shadow_map: Any, to_light: _F, P: Any, N: Any, L: Any,
                    nudge: tuple[float, float, float] = (0.0, 0.0, 0.0), face: Any = None) -> _F:
    """``shadow_cube_visibility`` of shaders/chunks/shadows_cube.glsl in float64: (n,) in [0, 1].

    Parameters
    ----------
    shadow_map : ReferenceShadowMap
        The cube (``depth`` (size, 6 size)).
    to_light : numpy.ndarray
        (4, 4) row-vector: the receiver's view space -> light space.
    P, N, L : array_like
        (n, 3) view-space points, unit normals, unit light vectors.
    nudge : (du, dv, dz), optional
        Added to the texel coordinates and to the biased depth (knife-edge probes).
    face : array_like, optional
        (n,) faces to use instead of the face rule's (knife-edge probes).

    Returns
    -------
    numpy.ndarray
        (n,) float64.
    """
    m = shadow_map.plan
    P, N, _, f, (sc, tc, ma) = _face_of(m, to_light, P, N, face)
    L = np.broadcast_to(np.asarray(L, dtype=np.float64), P.shape)
    n = m.size
    ok = ma > 0.0
    mas = np.where(ok, ma, 1.0)
    a, b = m.projection[2, 2], m.projection[3, 2]
    z = ((b - a * mas) / mas) * 0.5 + 0.5
    ok &= ~(z > 1.0)
    c = np.sum(N * L, axis=1)
    slope = np.sqrt(np.maximum(1.0 - c * c, 0.0)) / np.maximum(c, 0.01)
    zb = z - (m.bias + m.slope_bias * slope) + nudge[2]
    uv = np.stack([(sc / mas * 0.5 + 0.5) * n + nudge[0], (0.5 - tc / mas * 0.5) * n + nudge[1]], axis=1)
    offsets, before = tap_offsets(m.filter, m.kernel)
    flat = shadow_map.depth.reshape(-1)
    base = np.floor(uv)
    acc = np.zeros(len(P))
    for off in offsets:
        t = np.floor(uv + off) if before else base + off
        t = np.clip(np.where(np.isfinite(t), t, 0.0), 0, n - 1).astype(np.int64)   # clamped into the face
        acc += np.where(zb <= flat[t[:, 1] * (6 * n) + f * n + t[:, 0]], 1.0, 0.0)
    return np.where(ok, acc / len(offsets), 1.0)


def cube_knife(shadow_map: Any, to_light: _F, P: Any, N: Any, L: Any, margin: float) -> NDArray[np.bool_]:
    """Points whose cube lookup is at a face-edge knife edge: another face near a tie answers otherwise.

    Parameters
    ----------
    shadow_map : ReferenceShadowMap
        The cube.
    to_light : numpy.ndarray
        (4, 4): the receiver's view space -> light space.
    P, N, L : array_like
        (n, 3) view-space points, unit normals, unit light vectors.
    margin : float
        Texels from the face edge (``TEXEL_KNIFE``).

    Returns
    -------
    numpy.ndarray
        (n,) bool.
    """
    m = shadow_map.plan
    P, N, q, f, (_, _, ma) = _face_of(m, to_light, P, N)
    v0 = cube_visibility(shadow_map, to_light, P, N, L)
    out = np.zeros(len(P), dtype=bool)
    near_tie = np.abs(q) >= (ma * (1.0 - 2.0 * margin / m.size))[:, None]
    for axis in range(3):
        probe = near_tie[:, axis] & (f // 2 != axis) & (ma > 0.0)
        if probe.any():
            other = 2 * axis + (q[:, axis] < 0.0).astype(np.int64)
            out |= probe & (cube_visibility(shadow_map, to_light, P, N, L, face=np.where(probe, other, f)) != v0)
    return out


@dataclass(frozen=True, eq=False)
class LookupVisibility:
    """The ``"map"`` model's hook for one light of one draw: ``vis(P, N, L)``, its map looked up.

    The base of :class:`CubeVisibility` (:func:`cube_visibility`) and of
    :class:`~shadelab.reference.shadowmap.MapVisibility` (:func:`~shadelab.reference.shadowmap.map_visibility`):
    a subclass names its lookup ``_lookup(shadow_map, to_light_clip, P, N, L, nudge=(0, 0, 0))``.

    Parameters
    ----------
    shadow_map : ReferenceShadowMap
        The light's map (a cube for a point light).
    to_light_clip : numpy.ndarray
        (4, 4): the draw's view space -> the light's clip space (a cube: its light space).
    """

    shadow_map: Any
    to_light_clip: _F

    #: ``(shadow_map, to_light_clip, P, N, L, nudge=(0, 0, 0)) -> (n,)``: the subclass's lookup
    _lookup: ClassVar[Callable[..., _F]]

    def __call__(self, P: Any, N: Any, L: Any) -> _F:
        """The visibility at view-space points ``P`` with normals ``N`` and light vectors ``L``: (n,).

        Parameters
        ----------
        P, N, L : array_like
            (n, 3) each.

        Returns
        -------
        numpy.ndarray
            (n,) float64 in [0, 1].
        """
        return self._lookup(self.shadow_map, self.to_light_clip, P, N, L)

    def probe(self, P: Any, N: Any, L: Any, nudge: tuple[float, float, float]) -> _F:
        """The visibility with the lookup nudged (knife-edge probes).

        Parameters
        ----------
        P, N, L : array_like
            (n, 3) each.
        nudge : (du, dv, dz)
            Added to the texel coordinates and the biased depth.

        Returns
        -------
        numpy.ndarray
            (n,) float64.
        """
        return self._lookup(self.shadow_map, self.to_light_clip, P, N, L, nudge)


class CubeVisibility(LookupVisibility):
    """The ``"map"`` model's hook for one point light of one draw: ``vis(P, N, L)`` (:func:`cube_visibility`).

    Parameters
    ----------
    shadow_map : ReferenceShadowMap
        The light's cube.
    to_light_clip : numpy.ndarray
        (4, 4): the draw's view space -> light space.
    """

    _lookup = staticmethod(cube_visibility)
