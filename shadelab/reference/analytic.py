"""Analytic surfaces (sphere, ellipsoid, plane, box) ray-cast in float64 and lit per pixel.

They are lit with the very same :func:`~shadelab.reference.lighting.shade`: the exact surface the model
error is measured against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Sequence, TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..camera import Camera
from ..effects import BasicEffect, TargetFormat
from ..errors import InvalidArgumentError
from ..frame_lights import combine_groups, frame_lights
from ..plan import REFERENCE, camera_matrices, encode_clear
from .lighting import a3, effect_material, safe_normalize, shade
from .output import ReferenceFrame, output_clamp
from .raster import check_common
from .shading import fragment_tail
from .visibility import Occluders, light_visibility

__all__ = ["AnalyticSurface", "analytic_sphere", "analytic_ellipsoid", "analytic_plane", "analytic_box",
           "render_analytic"]

_F: TypeAlias = NDArray[np.float64]


def _normal_matrix(wv: _F) -> _F:
    """inv(world_view[:3, :3]).T, with effects.py's singularity check (a clear error, not NaN)."""
    a = wv[:3, :3]
    det = float(np.linalg.det(a))
    scale = float(np.max(np.abs(a))) ** 3
    if not math.isfinite(det) or scale == 0.0 or abs(det) <= 1e-12 * scale:
        raise InvalidArgumentError(
            "world: the world matrix is singular (det of world*view's 3x3 = "
            f"{det:.3g}), so normals cannot be transformed; lighting needs an invertible world matrix")
    return np.linalg.inv(a).T


# =============================================================================
# Analytic surfaces, ray-cast in float64
# =============================================================================

@dataclass(frozen=True)
class AnalyticSurface:
    """An exact surface in object space (placed by the effect's ``world`` like a mesh).

    kind "ellipsoid" (``center``, ``radii``), "plane" (``center`` = a point,
    ``normal``, optional rectangle ``half_extents`` along ``u_axis`` /
    ``v_axis``), "box" (``center``, ``half_extents``, axis-aligned).  Normals
    point outwards (plane: along ``normal``) and are never flipped towards the
    viewer, like the GPU path (no two-sided lighting).

    Attributes
    ----------
    kind : {"ellipsoid", "plane", "box"}
        The surface's kind.
    center : numpy.ndarray
        The centre (ellipsoid, box) or a point of the plane, (3,).
    radii : numpy.ndarray or None
        The ellipsoid's radii, (3,).
    normal : numpy.ndarray or None
        The plane's unit normal, (3,).
    half_extents : numpy.ndarray or None
        The box's half sizes (3,), or the plane rectangle's (2,) (None: an infinite plane).
    u_axis, v_axis : numpy.ndarray or None
        The plane's in-plane unit axes, (3,).
    """

    kind: str
    center: _F
    radii: _F | None = None
    normal: _F | None = None
    half_extents: _F | None = None
    u_axis: _F | None = None
    v_axis: _F | None = None

    def intersect(self, o: _F, d: _F, t_min: float = 0.0, t_max: float = 1.0) -> tuple[_F, _F]:
        """First hit of rays o + t d (object space) with t in [t_min, t_max].

        Parameters
        ----------
        o : numpy.ndarray
            Ray origins, (n, 3), object space.
        d : numpy.ndarray
            Ray directions, (n, 3) (not necessarily unit).
        t_min, t_max : float, optional
            The range of ``t`` a hit may have.

        Returns
        -------
        t : numpy.ndarray
            (n,) ray parameters of the hits, inf where none.
        normal : numpy.ndarray
            (n, 3) outward normals at the hits (not normalised).

        Raises
        ------
        InvalidArgumentError
            When ``kind`` is none of the three.
        """
        n = len(o)
        # each kind's fields are set (by the analytic_* constructors): the casts below only say so
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.kind == "ellipsoid":
                q = (o - self.center) / cast(_F, self.radii)
                e = d / cast(_F, self.radii)
                a = np.sum(e * e, axis=1)
                b = np.sum(q * e, axis=1)                    # half of the linear coefficient
                c = np.sum(q * q, axis=1) - 1.0
                disc = b * b - a * c
                ok = disc >= 0.0
                sq = np.sqrt(np.where(ok, disc, 0.0))
                # stable roots: t = (-b -+ sq) / a, computed as c / (-b +- sq) where that avoids cancellation
                qq = -(b + np.copysign(sq, b))
                r1 = qq / a
                r2 = c / qq
                t_lo = np.minimum(r1, r2)
                t_hi = np.maximum(r1, r2)
                t = np.where(ok & (t_lo >= t_min) & (t_lo <= t_max), t_lo,
                             np.where(ok & (t_hi >= t_min) & (t_hi <= t_max), t_hi, np.inf))
                hit = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
                nrm = (hit - self.center) / (cast(_F, self.radii) * cast(_F, self.radii))
                return t, nrm
            if self.kind == "plane":
                nn = cast(_F, self.normal)
                den = d @ nn
                t = ((self.center - o) @ nn) / den
                ok = np.isfinite(t) & (t >= t_min) & (t <= t_max)
                if self.half_extents is not None:
                    hit = o + np.where(ok, t, 0.0)[:, None] * d
                    rel = hit - self.center
                    ok &= (np.abs(rel @ cast(_F, self.u_axis)) <= self.half_extents[0])
                    ok &= (np.abs(rel @ cast(_F, self.v_axis)) <= self.half_extents[1])
                return np.where(ok, t, np.inf), np.broadcast_to(nn, (n, 3)).copy()
            if self.kind == "box":
                lo = self.center - cast(_F, self.half_extents)
                hi = self.center + cast(_F, self.half_extents)
                t1 = (lo - o) / d
                t2 = (hi - o) / d
                tn = np.minimum(t1, t2)
                tf = np.maximum(t1, t2)
                t_enter = np.max(tn, axis=1)
                t_exit = np.min(tf, axis=1)
                ax_in = np.argmax(tn, axis=1)
                ax_out = np.argmin(tf, axis=1)
                valid = t_enter <= t_exit
                use_in = valid & (t_enter >= t_min) & (t_enter <= t_max)
                use_out = valid & ~use_in & (t_exit >= t_min) & (t_exit <= t_max)
                t = np.where(use_in, t_enter, np.where(use_out, t_exit, np.inf))
                rows = np.arange(n)
                nrm = np.zeros((n, 3))
                sd = np.sign(d)
                nrm[rows, ax_in] = np.where(use_in, -sd[rows, ax_in], 0.0)
                nrm[rows[use_out], ax_out[use_out]] = sd[rows[use_out], ax_out[use_out]]
                return t, nrm
        raise InvalidArgumentError(f"AnalyticSurface.kind: unknown {self.kind!r}")


def _vec(name: str, v: Any, positive: bool = False, nonzero: bool = False) -> _F:
    a = np.asarray(v, dtype=np.float64)
    if a.shape == ():
        a = np.full(3, float(a))
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InvalidArgumentError(f"{name}: expected 3 finite numbers, got {v!r}")
    if positive and not np.all(a > 0):
        raise InvalidArgumentError(f"{name}: expected all > 0, got {a.tolist()}")
    if nonzero and not np.any(a != 0):
        raise InvalidArgumentError(f"{name}: expected a non-zero vector, got {a.tolist()}")
    return a


def analytic_sphere(center: ArrayLike = (0.0, 0.0, 0.0), radius: float = 1.0) -> AnalyticSurface:
    """The exact sphere |x - center| = radius (the limit of :func:`shadelab.uv_sphere`).

    Parameters
    ----------
    center : array_like, optional
        The centre, 3 finite numbers.
    radius : float, optional
        The radius, finite and > 0.

    Returns
    -------
    AnalyticSurface
        An ellipsoid of equal radii.

    Raises
    ------
    InvalidArgumentError
        When ``center`` or ``radius`` is not as above.
    """
    r = float(radius)
    if not (math.isfinite(r) and r > 0):
        raise InvalidArgumentError(f"radius: expected a finite number > 0, got {radius!r}")
    return AnalyticSurface("ellipsoid", _vec("center", center), radii=np.full(3, r))


def analytic_ellipsoid(center: ArrayLike, radii: ArrayLike) -> AnalyticSurface:
    """The axis-aligned ellipsoid sum(((x - c) / r)^2) = 1 with exact normals (x - c) / r^2.

    Equivalent to a unit sphere under the world scale ``diag(radii)``; either
    way the normals are exact (the GPU path uses the inverse transpose).

    Parameters
    ----------
    center : array_like
        The centre, 3 finite numbers.
    radii : array_like
        The radii along X, Y, Z, finite and > 0 (one number: all three).

    Returns
    -------
    AnalyticSurface
        The ellipsoid.

    Raises
    ------
    InvalidArgumentError
        When ``center`` or ``radii`` is not as above.
    """
    return AnalyticSurface("ellipsoid", _vec("center", center), radii=_vec("radii", radii, positive=True))


def analytic_plane(point: ArrayLike = (0.0, 0.0, 0.0), normal: ArrayLike = (0.0, 0.0, 1.0),
                   half_extents: tuple[float, float] | None = None) -> AnalyticSurface:
    """The plane through ``point`` with unit ``normal``; optionally the rectangle |u.r| <= hu, |v.r| <= hv.

    Axes: u = normalize(up x n) with up = +Y (or -Z when n is parallel to Y),
    v = n x u; for n = +Z that is u = +X, v = +Y, so
    ``analytic_plane((0, 0, 0), (0, 0, 1), (1, 1))`` is the exact
    :func:`shadelab.plane` of size 2.

    Parameters
    ----------
    point : array_like, optional
        A point of the plane, 3 finite numbers.
    normal : array_like, optional
        The normal, finite and non-zero (normalised here).
    half_extents : (float, float), optional
        The rectangle's half sizes along u and v, finite and > 0; None: the infinite plane.

    Returns
    -------
    AnalyticSurface
        The plane.

    Raises
    ------
    InvalidArgumentError
        When an argument is not as above.
    """
    p = _vec("point", point)
    n = _vec("normal", normal, nonzero=True)
    n = n / np.linalg.norm(n)
    up = np.array([0.0, 1.0, 0.0])
    if np.linalg.norm(np.cross(up, n)) < 1e-9:
        up = np.array([0.0, 0.0, -1.0])
    u = np.cross(up, n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    he = None
    if half_extents is not None:
        he = np.asarray(half_extents, dtype=np.float64)
        if he.shape != (2,) or not np.all(np.isfinite(he)) or not np.all(he > 0):
            raise InvalidArgumentError(f"half_extents: expected 2 finite numbers > 0, got {half_extents!r}")
    return AnalyticSurface("plane", p, normal=n, half_extents=he, u_axis=u, v_axis=v)


def analytic_box(center: ArrayLike = (0.0, 0.0, 0.0), half_extents: ArrayLike = (1.0, 1.0, 1.0)) -> AnalyticSurface:
    """The axis-aligned box |x - c|_i <= h_i (the exact :func:`shadelab.cube` for h = 1 if it spans +-1).

    Parameters
    ----------
    center : array_like, optional
        The centre, 3 finite numbers.
    half_extents : array_like, optional
        The half sizes along X, Y, Z, finite and > 0 (one number: all three).

    Returns
    -------
    AnalyticSurface
        The box.

    Raises
    ------
    InvalidArgumentError
        When ``center`` or ``half_extents`` is not as above.
    """
    return AnalyticSurface("box", _vec("center", center),
                           half_extents=_vec("half_extents", half_extents, positive=True))


def _pixel_rays(proj: _F, W: int, H: int, sx: _F, sy: _F) -> tuple[_F, _F]:
    """View-space rays through window points (sx, sy) (y up): origin on the near plane, far - near as direction."""
    x = 2.0 * sx / W - 1.0
    y = 2.0 * sy / H - 1.0
    inv = np.linalg.inv(proj)
    one = np.ones_like(x)
    near = np.stack([x, y, -one, one], axis=1) @ inv
    far = np.stack([x, y, one, one], axis=1) @ inv
    near = near[:, :3] / near[:, 3:4]
    far = far[:, :3] / far[:, 3:4]
    return near, far - near


def _shadowed(state: Any, e: BasicEffect, pairs: list[tuple[AnalyticSurface, BasicEffect]], view: _F,
              shadows: str, scene: Any = None) -> Any:
    """``state`` with the exact visibility of each of ``e``'s shadow-casting lights (else ``state`` itself).

    The casters: every surface whose effect has ``casts_shadow`` (default True), placed by its
    ``world @ view``; the receiver: ``e`` unless its ``receives_shadow`` is False.  The lights: the
    effect's own, then the frame's scene lights, as the records of ``state`` are ordered.
    """
    if shadows == "none" or not getattr(e, "receives_shadow", True):
        return state
    lights = [light for _, lst in combine_groups(e.light_groups(), scene) for light in lst]
    if len(lights) != len(state.lights) or not any(getattr(x, "cast_shadows", False) for x in lights):
        return state
    occ = Occluders(surfaces=[(s, np.asarray(c.world, dtype=np.float64) @ view) for s, c in pairs
                              if getattr(c, "casts_shadow", True)])

    def vis(rec: Any) -> Any:
        return lambda P, N, L: light_visibility(P, occ, rec)

    return replace(state, visibility=tuple(vis(r) if getattr(x, "cast_shadows", False) else None
                                           for x, r in zip(lights, state.lights, strict=True)))


def _cast(pairs: list[tuple[AnalyticSurface, BasicEffect]], W: int, H: int, sx: _F, sy: _F,
          target: TargetFormat, clear: _F, dtype: str, view: _F | None = None,
          projection: _F | None = None, scene: Any = None, shadows: str = "exact") -> dict[str, _F]:
    """Ray-cast the surfaces at window points (sx, sy).

    ``view`` / ``projection``: the frame's camera (None: each effect's own); ``scene``: its scene lights;
    ``shadows``: ``"exact"`` (shadow-casting lights shadowed by the surfaces) or ``"none"``.
    """
    n = len(sx)
    best_z = np.full(n, np.inf)
    out = {"rgba": np.broadcast_to(clear, (n, 4)).copy(), "depth": np.ones(n), "id": np.full(n, -1, np.int64),
           "normal": np.zeros((n, 3)), "P": np.full((n, 3), np.nan)}
    for k, (surf, e) in enumerate(pairs):
        defs = e.defines(target, scene)
        e_view = np.asarray(e.view if view is None else view, dtype=np.float64)
        wv = np.asarray(e.world, dtype=np.float64) @ e_view
        proj = np.asarray(e.projection if projection is None else projection, dtype=np.float64)
        nmat = _normal_matrix(wv)       # also: a singular world cannot place an analytic surface
        o_v, d_v = _pixel_rays(proj, W, H, sx, sy)
        inv_wv = np.linalg.inv(wv)
        o_o = np.concatenate([o_v, np.ones((n, 1))], axis=1) @ inv_wv
        d_o = np.concatenate([d_v, np.zeros((n, 1))], axis=1) @ inv_wv
        t, n_obj = surf.intersect(o_o[:, :3] / o_o[:, 3:4], d_o[:, :3])
        hit = np.isfinite(t)
        P = o_v + np.where(hit, t, 0.0)[:, None] * d_v
        clip = np.concatenate([P, np.ones((n, 1))], axis=1) @ proj
        with np.errstate(divide="ignore", invalid="ignore"):
            z = clip[:, 2] / clip[:, 3] * 0.5 + 0.5
        win = hit & (z < best_z)
        if not win.any():
            continue
        best_z[win] = z[win]
        Pw = P[win]
        if defs["LIGHTING_ENABLED"]:
            N = safe_normalize(n_obj[win] @ nmat)
            m = effect_material(e)
            state = _shadowed(e.view_lighting(target, e_view, scene), e, pairs, e_view, shadows, scene)
            rgb = shade(Pw, N, m, state)
            c = np.concatenate([rgb, np.full((len(Pw), 1), m.alpha)], axis=1)
            if defs["TWO_SIDED"]:
                # a back face (its normal along the ray) is lit with -N and the back material
                back = np.einsum("nc,nc->n", N, d_v[win]) > 0.0
                if back.any():
                    mb = effect_material(e, back=True)
                    N[back] = -N[back]
                    c[back] = np.concatenate([shade(Pw[back], N[back], mb, state),
                                              np.full((int(back.sum()), 1), mb.alpha)], axis=1)
        else:
            N = safe_normalize(n_obj[win] @ nmat)
            mat = e.material
            base = np.append(a3(mat.diffuse_color) + a3(mat.emissive_color), float(mat.alpha))
            c = np.broadcast_to(base, (len(Pw), 4)).copy()
        c = fragment_tail(c, -Pw[:, 2:3], e, defs)
        out["rgba"][win] = output_clamp(c, dtype)
        out["depth"][win] = z[win]
        out["id"][win] = k
        out["normal"][win] = N
        out["P"][win] = Pw
    return out


def render_analytic(surface: AnalyticSurface | Sequence[tuple[AnalyticSurface, BasicEffect]],
                    effect: BasicEffect | None = None, size: tuple[int, int] | None = None, *,
                    camera: Camera | None = None, clear_color: Any = (0.0, 0.0, 0.0, 0.0),
                    dtype: str = "f4", hdr: bool = False, supersample: int = 1,
                    lights: Any = None, shadows: str = "exact") -> ReferenceFrame:
    """Ray-cast exact surfaces in float64 and light every hit per pixel with :func:`shade`.

    One ray per pixel centre (through the same projection, so ``depth`` is
    the window depth of the exact hit point); the effect's ``shading`` is
    ignored (the exact surface is lit per pixel with its exact normal).
    Rays span the near to far plane: a surface cut by the near plane shows
    its inside, as the clipped GPU mesh does.  ``supersample = s`` averages
    an s x s grid of rays per pixel for ``rgba`` (after the target's clamp,
    like an MSAA resolve) and fills ``coverage_fraction``; depth, normals and
    coverage stay those of the centre ray.  Analytic surfaces have no vertex
    colours (the material is used as is).  ``two_sided``: a hit whose exact
    normal points along the ray (a back face) is lit with the flipped normal
    and the back material, as the GPU does; culling, textures and blending are
    not modelled here (:func:`render_reference` has them, on meshes).  Shadows: a light with
    ``cast_shadows`` is shadowed exactly, by float64 rays from each hit to the light against
    every surface whose effect ``casts_shadow`` (:mod:`.visibility`; its diffuse and specular
    only); ``shadows="none"`` ignores them.

    Parameters
    ----------
    surface : AnalyticSurface or sequence of (AnalyticSurface, BasicEffect)
        One surface (with ``effect``) or a list of pairs (``effect=None``).
    effect : BasicEffect, optional
        The effect of a single surface: material, lights, ``world`` and two-sidedness.
    size : (int, int)
        (width, height) in pixels, required.
    camera : Camera, optional
        Sets view and projection; None: the effects' own.
    clear_color : colour, optional
        Where no surface is hit (linear, encoded like the renderer's).
    dtype : {"u1", "f2", "f4"}, optional
        The target format the colours are stored as.
    hdr : bool, optional
        Keep values above 1 on a float target.
    supersample : int, optional
        Rays per pixel along each axis for ``rgba``, >= 1.
    lights : sequence of Light, optional
        Scene lights for every lit surface, after each effect's own (as :meth:`Renderer.render`'s).
    shadows : {"exact", "none"}, optional
        Shadow-casting lights shadowed by the exact surfaces (default), or not at all.

    Returns
    -------
    ReferenceFrame
        The frame (``barycentrics`` and ``layers`` are None).

    Raises
    ------
    InvalidArgumentError
        When a surface, effect, ``size``, ``dtype`` or ``supersample`` is not valid.
    """
    W, H = check_common(size, dtype)
    if isinstance(surface, AnalyticSurface):
        if effect is None:
            raise InvalidArgumentError("effect: expected a BasicEffect, got None")
        pairs = [(surface, effect)]
    else:
        pairs = [tuple(p) for p in surface]  # type: ignore[misc]
    for i, (s, e) in enumerate(pairs):
        if not isinstance(s, AnalyticSurface):
            raise InvalidArgumentError(f"surfaces[{i}]: expected an AnalyticSurface, got {type(s).__name__}")
        if not isinstance(e, BasicEffect):
            raise InvalidArgumentError(f"surfaces[{i}] effect: expected a BasicEffect, got {type(e).__name__}")
    if shadows not in ("exact", "none"):
        raise InvalidArgumentError(f"shadows: expected 'exact' or 'none', got {shadows!r}")
    ss = int(supersample)
    if ss < 1:
        raise InvalidArgumentError(f"supersample: expected an integer >= 1, got {supersample!r}")
    view, proj, _ = camera_matrices(camera, (W, H), None, REFERENCE)
    scene = frame_lights(lights)
    clear = output_clamp(np.asarray(encode_clear(clear_color), dtype=np.float64), dtype)
    target = TargetFormat(dtype, bool(hdr))
    jy, jx = np.divmod(np.arange(W * H), W)
    c = _cast(pairs, W, H, jx + 0.5, jy + 0.5, target, clear, dtype, view, proj, scene, shadows)
    frac = None
    rgba = c["rgba"]
    if ss > 1:
        acc = np.zeros((W * H, 4))
        hits = np.zeros(W * H)
        for a in range(ss):
            for b in range(ss):
                s_ = _cast(pairs, W, H, jx + (b + 0.5) / ss, jy + (a + 0.5) / ss, target, clear, dtype, view, proj,
                           scene, shadows)
                acc += s_["rgba"]
                hits += s_["id"] >= 0
        rgba = acc / (ss * ss)
        frac = hits / (ss * ss)

    def img(a: NDArray, ch: int | None = None) -> NDArray:
        a = a.reshape(H, W) if ch is None else a.reshape(H, W, ch)
        return np.ascontiguousarray(a[::-1])

    ids = c["id"]
    lin = np.where(ids >= 0, -c["P"][:, 2], np.inf)
    return ReferenceFrame(img(rgba, 4), img(c["depth"]), img(ids >= 0), img(ids), img(ids.copy()),
                          img(c["normal"], 3), img(c["P"], 3), img(lin), dtype, None,
                          None if frac is None else img(frac))
