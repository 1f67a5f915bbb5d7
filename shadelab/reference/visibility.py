"""The exact shadow: float64 rays from shaded points to a light against every caster.

A light's visibility at a point P is 1 when nothing lies between P and the light, else 0:

* a directional light: the ray ``P + t * (-direction)``, ``t`` in (eps, inf);
* a point or spot light at S: the segment ``P + t * (S - P)``, distances in (eps, |S - P| - eps).

Casters are triangles (a linear BVH over them, traversed breadth-first with NumPy pair
arrays, then Moller-Trumbore in float64 on the candidate pairs) and the exact analytic
surfaces of :mod:`.analytic` (their own ``intersect``, in object space).  The BVH only
prunes: a ray's answer is that of the brute-force test against every triangle (the slab
test is padded so that it never drops a hit).

The self-intersection rule (what "truth" means at contact and at grazing light)
------------------------------------------------------------------------------
No origin offset and no normal offset: a ray starts at P itself, and a hit counts when it
lies **farther than** ``eps = EPS_REL * scale`` from P along the ray (and, for a point or
spot light, farther than eps before the light), where ``scale`` is the largest absolute
coordinate of the casters, the points and the light position.  Rounding puts P within
~1e-16 * scale of its own surface, so its own triangle (and coplanar neighbours, met only
at t ~ 0) never shadows it, down to light angles of ~1e-6 rad from the surface; a
genuine occluder closer than eps (1e-9 of the scene) is ignored.  Barycentric bounds are
inclusive with a 1e-12 tolerance, so a ray through a shared edge or vertex hits (no leak
between two triangles).  A triangle whose area is below ``AREA_REL * scale**2`` (a
zero-area caster) is dropped: it casts no shadow, as it covers no texel of a shadow map.
The casters' geometry is the truth, faceted meshes included: a point on a tessellated
sphere whose interpolated normal still faces the light while its face does not is
shadowed by the sphere's far side (the terminator of the mesh, not of the exact sphere).

Cost: measured by ``tests/test_visibility.py``'s sizes and by ``shadelab bench``; see
docs/BENCHMARKS.md ("Exact shadows").
"""

from __future__ import annotations

import math
from typing import Any, Iterable, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidArgumentError

__all__ = ["EPS_REL", "AREA_REL", "Occluders", "light_visibility", "segments_occluded", "triangles_of"]

_F: TypeAlias = NDArray[np.float64]
_I: TypeAlias = NDArray[np.int64]

#: A hit closer to the ray's origin than ``EPS_REL * scale`` is the point's own surface.
EPS_REL = 1e-9
#: A triangle with area below ``AREA_REL * scale**2`` casts nothing (zero-area caster).
AREA_REL = 1e-24
#: Barycentric tolerance: a ray through a shared edge hits one of its triangles.
_BARY_TOL = 1e-12
_LEAF = 8        # triangles per BVH leaf
_FAN = 8         # children per inner node
_CHUNK = 8192    # rays per traversal chunk (bounds the pair arrays' memory)


def _check_points(name: str, a: ArrayLike) -> _F:
    p = np.asarray(a, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidArgumentError(f"{name}: expected an (n, 3) array of points, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InvalidArgumentError(f"{name}: expected finite coordinates, got {int((~np.isfinite(p)).sum())} "
                                   "non-finite values")
    return p


def _morton(c: _F) -> _I:
    """30-bit Morton codes of points (n, 3) normalised to their bounds."""
    lo = c.min(axis=0)
    span = np.maximum(c.max(axis=0) - lo, 1e-300)
    q = np.clip(((c - lo) / span * 1023.0).astype(np.int64), 0, 1023)
    code = np.zeros(len(c), dtype=np.int64)
    for bit in range(10):
        for ax in range(3):
            code |= ((q[:, ax] >> bit) & 1) << (3 * bit + ax)
    return code


class _BVH:
    """A linear BVH: triangles sorted by Morton code, leaves of 8, inner nodes of 8 children."""

    def __init__(self, tris: _F, pad: float):
        # sorted by size class (octaves of the bounding-box diagonal), then by Morton code: a floor's
        # large triangles get leaves of their own instead of widening the leaves of a fine mesh
        diag = np.linalg.norm(tris.max(axis=1) - tris.min(axis=1), axis=1)
        octave = np.floor(np.log2(np.maximum(diag, 1e-300) / max(float(diag.max()), 1e-300)))
        size_class = np.clip(-octave, 0, 63).astype(np.int64)
        order = np.lexsort((_morton(tris.mean(axis=1)), size_class))
        tris = tris[order]
        n = len(tris)
        n_leaves = -(-n // _LEAF)
        idx = np.full(n_leaves * _LEAF, -1, dtype=np.int64)
        idx[:n] = np.arange(n)
        self.leaf_tris = idx.reshape(n_leaves, _LEAF)
        self.v0 = tris[:, 0]
        self.e1 = tris[:, 1] - tris[:, 0]
        self.e2 = tris[:, 2] - tris[:, 0]
        lo = np.full((n_leaves * _LEAF, 3), np.inf)
        hi = np.full((n_leaves * _LEAF, 3), -np.inf)
        lo[:n] = tris.min(axis=1)
        hi[:n] = tris.max(axis=1)
        lo = lo.reshape(n_leaves, _LEAF, 3).min(axis=1) - pad
        hi = hi.reshape(n_leaves, _LEAF, 3).max(axis=1) + pad
        # levels[0] is the root level; each level: (children index (m, FAN) into the next level, lo, hi)
        levels: list[tuple[_I, _F, _F]] = []
        while True:
            m = len(lo)
            k = -(-m // _FAN)
            child = np.full(k * _FAN, -1, dtype=np.int64)
            child[:m] = np.arange(m)
            plo = np.full((k * _FAN, 3), np.inf)
            phi = np.full((k * _FAN, 3), -np.inf)
            plo[:m], phi[:m] = lo, hi
            levels.append((child.reshape(k, _FAN), lo, hi))
            lo = plo.reshape(k, _FAN, 3).min(axis=1)
            hi = phi.reshape(k, _FAN, 3).max(axis=1)
            if k == 1:
                break
        self.levels = levels[::-1]
        self.root_lo, self.root_hi = lo[0], hi[0]

    def any_hit(self, o: _F, d: _F, t_lo: _F, t_hi: _F) -> NDArray[np.bool_]:
        """Whether each ray ``o + t d`` hits a triangle with t in (t_lo, t_hi)."""
        n = len(o)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = 1.0 / np.where(d == 0.0, 1e-300, d)
            ray = np.flatnonzero(self._slab(o, inv, t_lo, t_hi, np.arange(n), self.root_lo[None], self.root_hi[None]))
            node = np.zeros(len(ray), dtype=np.int64)
            for child, lo, hi in self.levels:
                c = child[node]                                    # (pairs, FAN)
                r = np.repeat(ray, _FAN)
                c = c.reshape(-1)
                keep = c >= 0
                r, c = r[keep], c[keep]
                ok = self._slab(o, inv, t_lo, t_hi, r, lo[c], hi[c])
                ray, node = r[ok], c[ok]
            tri = self.leaf_tris[node].reshape(-1)
            r = np.repeat(ray, _LEAF)
            keep = tri >= 0
            r, tri = r[keep], tri[keep]
            hit = self._moller_trumbore(o[r], d[r], tri, t_lo[r], t_hi[r])
        out = np.zeros(n, dtype=bool)
        out[r[hit]] = True
        return out

    @staticmethod
    def _slab(o: _F, inv: _F, t_lo: _F, t_hi: _F, r: _I, lo: _F, hi: _F) -> NDArray[np.bool_]:
        """The slab test of rays r against boxes (lo, hi), one axis at a time (no small-axis reductions)."""
        tn = t_lo[r]
        tf = t_hi[r]
        for ax in range(3):
            oa = o[r, ax]
            ia = inv[r, ax]
            a = (lo[:, ax] - oa) * ia
            b = (hi[:, ax] - oa) * ia
            tn = np.maximum(tn, np.minimum(a, b))
            tf = np.minimum(tf, np.maximum(a, b))
        return tn <= tf

    def _moller_trumbore(self, o: _F, d: _F, tri: _I, t_lo: _F, t_hi: _F) -> NDArray[np.bool_]:
        e1, e2 = self.e1[tri], self.e2[tri]
        p = _cross(d, e2)
        det = _dot(e1, p)
        ok = det != 0.0
        inv_det = 1.0 / np.where(ok, det, 1.0)
        sv = o - self.v0[tri]
        u = _dot(sv, p) * inv_det
        q = _cross(sv, e1)
        v = _dot(d, q) * inv_det
        t = _dot(e2, q) * inv_det
        return (ok & (u >= -_BARY_TOL) & (v >= -_BARY_TOL) & (u + v <= 1.0 + _BARY_TOL)
                & (t > t_lo) & (t < t_hi))


def _cross(a: _F, b: _F) -> _F:
    """Row-wise cross products (np.cross's checks cost more than the arithmetic here)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _dot(a: _F, b: _F) -> _F:
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


class Occluders:
    """The shadow casters of a frame, in one space (the reference shades in view space).

    Parameters
    ----------
    triangles : array_like, optional
        Caster triangles, (T, 3, 3) float64 in the shading space (None or empty: none).
    surfaces : sequence of (AnalyticSurface, array_like), optional
        Exact casters with their (4, 4) row-vector matrix from object space to the shading
        space (``world @ view`` for :func:`~shadelab.reference.render_analytic`).

    Raises
    ------
    InvalidArgumentError
        When ``triangles`` is not (T, 3, 3) finite numbers, or a surface or matrix is not valid.
    """

    def __init__(self, triangles: ArrayLike | None = None,
                 surfaces: Iterable[tuple[Any, ArrayLike]] = ()):
        tris = np.zeros((0, 3, 3)) if triangles is None else np.asarray(triangles, dtype=np.float64)
        if tris.size == 0:
            tris = np.zeros((0, 3, 3))
        if tris.ndim != 3 or tris.shape[1:] != (3, 3):
            raise InvalidArgumentError(f"triangles: expected a (T, 3, 3) array, got shape {tris.shape}")
        if not np.all(np.isfinite(tris)):
            raise InvalidArgumentError("triangles: expected finite coordinates, got non-finite values")
        surfs: list[tuple[Any, _F, _F]] = []
        for i, pair in enumerate(surfaces):
            s, m = pair
            if not callable(getattr(s, "intersect", None)) or not hasattr(s, "center"):
                raise InvalidArgumentError(f"surfaces[{i}]: expected an AnalyticSurface, got {type(s).__name__}")
            mat = np.asarray(m, dtype=np.float64)
            if mat.shape != (4, 4) or not np.all(np.isfinite(mat)):
                raise InvalidArgumentError(f"surfaces[{i}] matrix: expected a finite (4, 4) array, got {mat.shape}")
            if abs(float(np.linalg.det(mat[:3, :3]))) <= 1e-300:
                raise InvalidArgumentError(f"surfaces[{i}] matrix: expected an invertible matrix, got a singular one")
            surfs.append((s, mat, np.asarray(np.linalg.inv(mat), dtype=np.float64)))
        self.surfaces: tuple[tuple[Any, _F, _F], ...] = tuple(surfs)
        scale = float(np.max(np.abs(tris))) if len(tris) else 0.0
        for s, mat, _ in surfs:
            scale = max(scale, float(np.max(np.abs(_surface_reach(s) @ mat[:3, :3] + mat[3, :3]))))
        self.scale = scale
        area2 = np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
        self.triangles: _F = tris[area2 > 2.0 * AREA_REL * max(scale, 1e-300) ** 2]
        self._bvh = _BVH(self.triangles, 1e-12 * max(scale, 1e-300)) if len(self.triangles) else None

    @property
    def n_triangles(self) -> int:
        """The triangles kept (zero-area ones dropped)."""
        return int(len(self.triangles))

    def occluded(self, origins: ArrayLike, directions: ArrayLike, t_lo: ArrayLike,
                 t_hi: ArrayLike) -> NDArray[np.bool_]:
        """Whether each ray ``o + t d`` meets a caster with ``t_lo < t < t_hi``.

        Parameters
        ----------
        origins, directions : array_like
            (n, 3) ray origins and directions in the shading space (directions need not be unit).
        t_lo, t_hi : array_like
            (n,) or scalar bounds of the ray parameter (``t_hi`` may be inf).

        Returns
        -------
        numpy.ndarray
            (n,) bool.
        """
        o = np.asarray(origins, dtype=np.float64)
        d = np.asarray(directions, dtype=np.float64)
        n = len(o)
        lo = np.broadcast_to(np.asarray(t_lo, dtype=np.float64), (n,)).copy()
        hi = np.broadcast_to(np.asarray(t_hi, dtype=np.float64), (n,)).copy()
        out = np.zeros(n, dtype=bool)
        for s, _, inv in self.surfaces:
            oo = o @ inv[:3, :3] + inv[3, :3]
            dd = d @ inv[:3, :3]
            t, _n = s.intersect(oo, dd, lo, hi)
            out |= np.isfinite(t) & (t > lo) & (t < hi)
        if self._bvh is not None:
            for a in range(0, n, _CHUNK):
                b = min(n, a + _CHUNK)
                todo = np.flatnonzero(~out[a:b]) + a
                if len(todo):
                    out[todo] = self._bvh.any_hit(o[todo], d[todo], lo[todo], hi[todo])
        return out


def _surface_reach(s: Any) -> _F:
    """Points bounding an analytic surface's extent in object space (an infinite plane: its point)."""
    if s.kind == "ellipsoid" and s.radii is not None:
        return s.center + np.array([[1, 1, 1], [-1, -1, -1]]) * s.radii
    if s.kind == "box" and s.half_extents is not None:
        return s.center + np.array([[1, 1, 1], [-1, -1, -1]]) * s.half_extents
    if s.kind == "plane" and s.half_extents is not None and s.u_axis is not None and s.v_axis is not None:
        hu, hv = s.half_extents
        return s.center + np.array([[hu, hv], [-hu, -hv], [hu, -hv], [-hu, hv]]) @ np.stack([s.u_axis, s.v_axis])
    return s.center[None]


def _light_geometry(light: Any) -> tuple[str, _F]:
    pos = getattr(light, "position", None)
    if pos is not None:
        p = np.asarray(pos, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidArgumentError(f"light.position: expected 3 finite numbers, got {pos!r}")
        return "point", p
    dr = getattr(light, "direction", None)
    if dr is None:
        raise InvalidArgumentError(f"light: expected a record with a direction (directional) or a position "
                                   f"(point, spot), got {type(light).__name__}")
    d = np.asarray(dr, dtype=np.float64).reshape(-1)
    nrm = float(np.linalg.norm(d)) if d.shape == (3,) and np.all(np.isfinite(d)) else 0.0
    if nrm == 0.0:
        raise InvalidArgumentError(f"light.direction: expected a finite non-zero 3-vector, got {dr!r}")
    return "directional", d / nrm


def _toward(P: _F, occ: Occluders, S: _F) -> NDArray[np.bool_]:
    """Whether the open segment from each P to S ((3,) or (n, 3)) is blocked, by the eps rule."""
    scale = max(occ.scale, float(np.max(np.abs(P))), float(np.max(np.abs(S))))
    eps = EPS_REL * max(scale, 1e-300)
    d = S - P
    dist = np.linalg.norm(d, axis=1)
    live = dist > 2.0 * eps            # a point at the light sees it
    hit = np.zeros(len(P), dtype=bool)
    if live.any():
        dl = dist[live]
        hit[live] = occ.occluded(P[live], d[live], eps / dl, 1.0 - eps / dl)
    return hit


def light_visibility(points: ArrayLike, occluders: Occluders, light: Any) -> _F:
    """The exact visibility of one light at each point: 1.0 lit, 0.0 in shadow.

    Parameters
    ----------
    points : array_like
        (n, 3) shaded points, in the occluders' space.
    occluders : Occluders
        The casters.
    light : object
        The light in the same space: a record with ``position`` (a point or spot light,
        e.g. :class:`~shadelab.reference.ViewPointLight`) or with only ``direction``
        (a directional light: the way the light travels).

    Returns
    -------
    numpy.ndarray
        (n,) float64, 0.0 or 1.0.

    Raises
    ------
    InvalidArgumentError
        When ``points``, ``occluders`` or ``light`` is not as above.
    """
    P = _check_points("points", points)
    if not isinstance(occluders, Occluders):
        raise InvalidArgumentError(f"occluders: expected an Occluders, got {type(occluders).__name__}")
    kind, g = _light_geometry(light)
    if len(P) == 0:
        return np.ones(0)
    if kind == "point":
        hit = _toward(P, occluders, g)
    else:
        scale = max(occluders.scale, float(np.max(np.abs(P))))
        hit = occluders.occluded(P, np.broadcast_to(-g, P.shape), EPS_REL * max(scale, 1e-300), math.inf)
    return np.where(hit, 0.0, 1.0)


def segments_occluded(occluders: Occluders, starts: ArrayLike, ends: ArrayLike) -> NDArray[np.bool_]:
    """Whether a caster crosses each open segment start -> end (by the same eps rule as a point light).

    Parameters
    ----------
    occluders : Occluders
        The casters.
    starts, ends : array_like
        (n, 3) segment end points.

    Returns
    -------
    numpy.ndarray
        (n,) bool.

    Raises
    ------
    InvalidArgumentError
        When ``starts`` or ``ends`` is not (n, 3) finite numbers, or their shapes differ.
    """
    a = _check_points("starts", starts)
    b = _check_points("ends", ends)
    if a.shape != b.shape:
        raise InvalidArgumentError(f"ends: expected the shape of starts {a.shape}, got {b.shape}")
    return _toward(a, occluders, b) if len(a) else np.zeros(0, dtype=bool)


def triangles_of(positions: ArrayLike, indices: ArrayLike, matrix: ArrayLike | None = None) -> _F:
    """Triangles (T, 3, 3) float64 from a mesh's positions and indices, optionally placed by a matrix.

    Parameters
    ----------
    positions : array_like
        (V, 3) vertex positions.
    indices : array_like
        (T, 3) (or flat) vertex indices.
    matrix : array_like, optional
        A (4, 4) row-vector matrix applied to the positions (``world @ view``).

    Returns
    -------
    numpy.ndarray
        (T, 3, 3) float64.
    """
    p = np.asarray(positions, dtype=np.float64)
    if matrix is not None:
        m = np.asarray(matrix, dtype=np.float64)
        p = p @ m[:3, :3] + m[3, :3]
    return p[np.asarray(indices, dtype=np.int64).reshape(-1, 3)]
