"""Rasterisation in float64 as GL (and llvmpipe) specify it.

Homogeneous clipping, triangle set-up with sub-pixel snapping, the fill rule, fragments and screen /
perspective-correct interpolation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, TypeAlias

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidArgumentError
from ..formats import pixel_format
from ..gl.target import check_size
from .drivers import LLVMPIPE

_F: TypeAlias = NDArray[np.float64]


#: Sub-pixel precision of llvmpipe's rasteriser (FIXED_ORDER): vertices snap to 1/256 pixel
#: (``LLVMPIPE.subpixel_bits``; the driver model is :mod:`shadelab.reference.drivers`).
SUBPIXEL_BITS = LLVMPIPE.subpixel_bits

# =============================================================================
# Mesh rendering
# =============================================================================

def check_common(size: Any, dtype: str) -> tuple[int, int]:
    """Check a reference render's ``size`` and ``dtype``; returns (width, height)."""
    """Check a reference render's ``size`` and ``dtype``; returns (width, height)."""
    """Check a reference render's ``size`` and ``dtype``; returns (width, height)."""
    if size is None:
        raise InvalidArgumentError("size: expected (width, height), got None")
    w, h = check_size(size)
    pixel_format(dtype)
    return w, h


def _clip_planes(reversed_z: bool = False, clip_xy: bool = True) -> _F:
    """Rows a with a . (x, y, z, w) >= 0 inside: near, far and the viewport's x/y edges.

    llvmpipe clips x and y at the viewport itself (no guard band) and snaps the
    vertices clipping makes, so a triangle running off-screen gets edges that
    differ slightly from the unclipped ones: clipping here the same way makes
    coverage agree at every sample (measured: 300 random off-screen triangles,
    0 differing pixels with and without 4x MSAA; with a wide guard band 8 and
    48).  (A w >= eps plane is added by :func:`_plane_values` / :func:`_clip_polygon`.)
    ``clip_xy=False`` (a driver with a guard band): near and far only.
    """
    near_far = ([[0.0, 0.0, -1.0, 1.0], [0.0, 0.0, 1.0, 0.0]] if reversed_z    # 0 <= z <= w (clip control 0..1)
                else [[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, -1.0, 1.0]])          # -w <= z <= w
    if not clip_xy:
        return np.array(near_far)
    return np.array([
        *near_far,
        [-1.0, 0.0, 0.0, 1.0],    # x <= w
        [1.0, 0.0, 0.0, 1.0],     # x >= -w
        [0.0, -1.0, 0.0, 1.0],    # y <= w
        [0.0, 1.0, 0.0, 1.0],     # y >= -w
    ])


_W_EPS = 1e-12


def _plane_values(planes: _F, clip: _F) -> _F:
    """(n, P) signed distances; an extra column for w >= eps."""
    v = clip @ planes.T
    return np.concatenate([v, (clip[:, 3] - _W_EPS)[:, None]], axis=1)


def _clip_polygon(clip3: _F, planes: _F) -> list[_F]:
    """Sutherland-Hodgman of one triangle; returns fan triangles as (3, 3) weight matrices over its vertices."""
    poly = [np.eye(3)[i] for i in range(3)]  # weights over the 3 original vertices
    for k in range(planes.shape[0] + 1):
        if not poly:
            break
        def f(wt: _F, k: int = k) -> float:
            c = wt @ clip3
            return float(c @ planes[k]) if k < planes.shape[0] else float(c[3] - _W_EPS)
        vals = [f(p) for p in poly]
        out: list[_F] = []
        n = len(poly)
        for i in range(n):
            a, b = poly[i], poly[(i + 1) % n]
            fa, fb = vals[i], vals[(i + 1) % n]
            if fa >= 0.0:
                out.append(a)
            if (fa >= 0.0) != (fb >= 0.0):
                t = fa / (fa - fb)
                out.append(a + t * (b - a))
        poly = out
    if len(poly) < 3:
        return []
    return [np.stack([poly[0], poly[i], poly[i + 1]]) for i in range(1, len(poly) - 1)]


@dataclass
class Tris:
    """Rasterisable triangles: window positions and their map back to source triangles."""

    src: NDArray[np.int64]          # global source triangle id
    weights: _F                     # (T, 3, 3): clipped vertex k = weights[k] @ source vertices
    xy: _F                          # (T, 3, 2) window coordinates, y up, unsnapped
    z: _F                           # (T, 3) window depth
    w: _F                           # (T, 3) clip w


def setup_triangles(clip: _F, tri: NDArray[np.int64], src: NDArray[np.int64], W: int, H: int,
                     reversed_z: bool = False, clip_xy: bool = True) -> Tris:
    """Clip in homogeneous space and map to the viewport.

    ``z`` is the depth the test compares, smaller nearer: z_ndc / 2 + 1/2, or with reversed-Z
    (window depth = z_ndc, test GREATER) 1 - z_ndc.
    """
    planes = _clip_planes(reversed_z, clip_xy)
    vals = _plane_values(planes, clip)                      # (V, P+1)
    tv = vals[tri]                                          # (T, 3, P+1)
    inside = np.all(tv >= 0.0, axis=(1, 2))
    out_all = np.any(np.all(tv < 0.0, axis=1), axis=1)
    partial = ~inside & ~out_all
    eye = np.broadcast_to(np.eye(3), (int(inside.sum()), 3, 3))
    weights = [eye]
    srcs = [src[inside]]
    corner = [tri[inside]]
    for t_i in np.flatnonzero(partial):
        pieces = _clip_polygon(clip[tri[t_i]], planes)
        for pw in pieces:
            weights.append(pw[None])
            srcs.append(src[t_i:t_i + 1])
            corner.append(tri[t_i:t_i + 1])
    wts = np.concatenate(weights) if weights else np.zeros((0, 3, 3))
    cidx = np.concatenate(corner) if corner else np.zeros((0, 3), np.int64)
    c = np.einsum("tkj,tjc->tkc", wts, clip[cidx])          # (T, 3, 4)
    wc = c[..., 3]
    ndc = c[..., :3] / wc[..., None]
    # framebuffer rows run from the image top (shaders/chunks/framebuffer.glsl negates clip y)
    xy = np.stack([(ndc[..., 0] + 1.0) * (W / 2.0), (1.0 - ndc[..., 1]) * (H / 2.0)], axis=-1)
    z = 1.0 - ndc[..., 2] if reversed_z else ndc[..., 2] * 0.5 + 0.5
    return Tris(np.concatenate(srcs) if srcs else np.zeros(0, np.int64), wts, xy, z, wc)


def _edge_owner(dx: _F, dy: _F) -> NDArray[np.bool_]:
    """Tie rule for a pixel centre exactly on an edge of a counter-clockwise (y-up) triangle.

    The edge owns it when it is a left edge (going down, dy < 0) or a bottom
    edge (horizontal, going right): llvmpipe's rule in GL window coordinates,
    i.e. the top-left rule of the top-left-origin image.
    """
    return (dy < 0.0) | ((dy == 0.0) & (dx > 0.0))


@dataclass
class _Edges:
    """A batch of window triangles set up for the fill rule: snapped vertices, edges and their owners."""

    X: _F                   # (T, 3, 2) snapped vertices, in sub-pixel units
    unit: float             # sub-pixel units per pixel
    area: _F                # (T,) signed area (x2) of the snapped triangle, sub-pixel units
    sgn: _F
    ex: list                # edge k: v_k -> v_{k+1}
    ey: list
    owner: list             # the tie rule of each edge on the counter-clockwise orientation
    vx: list
    vy: list
    a_u: _F                 # (T,) signed area (x2) of the unsnapped triangle, pixels


def _edges(tris: Tris, subpixel_bits: int | None) -> _Edges:
    if subpixel_bits is None:
        X = tris.xy
        unit = 1.0
    else:
        unit = float(1 << subpixel_bits)
        X = np.round(tris.xy * unit)               # snapped, in sub-pixel units (exact integers in float64)
    x0, y0 = X[:, 0, 0], X[:, 0, 1]
    x1, y1 = X[:, 1, 0], X[:, 1, 1]
    x2, y2 = X[:, 2, 0], X[:, 2, 1]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    sgn = np.sign(area)
    # screen-linear depth plane from the unsnapped vertices
    xs = tris.xy
    a_u = ((xs[:, 1, 0] - xs[:, 0, 0]) * (xs[:, 2, 1] - xs[:, 0, 1])
           - (xs[:, 2, 0] - xs[:, 0, 0]) * (xs[:, 1, 1] - xs[:, 0, 1]))
    # edges k: v_k -> v_{k+1}; owner on the counter-clockwise orientation
    ex = [x1 - x0, x2 - x1, x0 - x2]
    ey = [y1 - y0, y2 - y1, y0 - y2]
    owner = [_edge_owner(sgn * ex[k], sgn * ey[k]) for k in range(3)]
    return _Edges(X, unit, area, sgn, ex, ey, owner, [x0, x1, x2], [y0, y1, y2], a_u)


def _covered(E: _Edges, t: NDArray[np.int64], px: NDArray[np.int64], py: NDArray[np.int64],
             ox: float, oy: float) -> NDArray[np.bool_]:
    """The fill rule: whether sample ``(px, py) + (ox, oy)`` lies in triangle ``t`` (each pair)."""
    unit, sgn, ex, ey, owner, vx, vy = E.unit, E.sgn, E.ex, E.ey, E.owner, E.vx, E.vy
    cx = (px + ox) * unit
    cy = (py + oy) * unit
    ok = np.ones(len(t), dtype=bool)
    for k in range(3):
        e = sgn[t] * (ex[k][t] * (cy - vy[k][t]) - ey[k][t] * (cx - vx[k][t]))
        ok &= (e > 0.0) | ((e == 0.0) & owner[k][t])
    return ok


def _depth(E: _Edges, tris: Tris, t: NDArray[np.int64], px: Any, py: Any, ox: float, oy: float) -> _F:
    """The window depth of triangle ``t`` at sample ``(px, py) + (ox, oy)`` (screen-linear)."""
    return _screen_interp(tris.xy[t], tris.z[t], E.a_u[t], px + ox, py + oy, E.X[t] / E.unit,
                          E.area[t] / E.unit ** 2)


def fragments(tris: Tris, W: int, H: int, subpixel_bits: int | None, chunk_pixels: int = 1 << 21,
               offset: tuple[float, float] = (0.5, 0.5)):
    """Every covered (triangle, pixel) of ``tris``, in chunks of (t, pix, z) arrays in triangle order.

    ``pix`` is the flat framebuffer index (row * W + column), ``z`` the window depth; a pixel is
    covered where its sample point ``(column, row) + offset`` is (the centre by default).
    """
    ox, oy = offset
    T = len(tris.src)
    if T == 0:
        return
    E = _edges(tris, subpixel_bits)
    X, unit = E.X, E.unit
    # bounding box in pixel indices whose centres may be inside
    lo = X.min(axis=1) / unit
    hi = X.max(axis=1) / unit
    ix0 = np.clip(np.ceil(lo[:, 0] - ox), 0, W).astype(np.int64)
    ix1 = np.clip(np.floor(hi[:, 0] - ox), -1, W - 1).astype(np.int64)
    iy0 = np.clip(np.ceil(lo[:, 1] - oy), 0, H).astype(np.int64)
    iy1 = np.clip(np.floor(hi[:, 1] - oy), -1, H - 1).astype(np.int64)
    nx = np.maximum(ix1 - ix0 + 1, 0)
    ny = np.maximum(iy1 - iy0 + 1, 0)
    count = np.where(E.area != 0.0, nx * ny, 0)

    # work records (triangle, first row, rows), in triangle order; a bounding box larger than a
    # chunk is split into bands of rows so that no chunk holds more than ~chunk_pixels candidates
    order = np.flatnonzero(count > 0)
    rows_per = np.maximum(1, chunk_pixels // np.maximum(nx[order], 1))
    nbands = -(-ny[order] // rows_per)
    rec_t = np.repeat(order, nbands)
    band = np.arange(len(rec_t)) - np.repeat(np.cumsum(nbands) - nbands, nbands)
    rp = np.repeat(rows_per, nbands)
    rec_y0 = iy0[rec_t] + band * rp
    rec_ny = np.minimum(rp, iy1[rec_t] - rec_y0 + 1)
    rec_cnt = nx[rec_t] * rec_ny
    csum = np.cumsum(rec_cnt)
    start = 0
    while start < len(rec_t):
        base = csum[start - 1] if start else 0
        stop = int(np.searchsorted(csum, base + chunk_pixels, side="right"))
        stop = max(stop, start + 1)
        cnt = rec_cnt[start:stop]
        r_i = np.repeat(np.arange(start, stop), cnt)
        t = rec_t[r_i]
        offs = np.repeat(np.cumsum(cnt) - cnt, cnt)
        local = np.arange(len(t)) - offs
        px = ix0[t] + local % nx[t]
        py = rec_y0[r_i] + local // nx[t]
        ok = _covered(E, t, px, py, ox, oy)
        t, px, py = t[ok], px[ok], py[ok]
        if len(t):
            yield t, py * W + px, _depth(E, tris, t, px, py, ox, oy)
        start = stop


def rasterize(tris: Tris, W: int, H: int, subpixel_bits: int | None,
               chunk_pixels: int = 1 << 21, offset: tuple[float, float] = (0.5, 0.5),
               keep: Callable[[NDArray[np.int64], NDArray[np.int64]], NDArray[np.bool_]] | None = None,
               ) -> tuple[NDArray[np.int64], _F]:
    """Depth-tested coverage: per pixel (flat framebuffer index) the winning triangle (-1) and its depth.

    At the sample point ``offset`` within each pixel (the centre by default).  ``keep(t, pix)``
    (optional): False for the fragments the fragment stage discards (the alpha test), which
    neither cover nor write depth.
    """
    npx = W * H
    best_t = np.full(npx, -1, dtype=np.int64)
    best_z = np.full(npx, np.inf)
    for t, pix, z in fragments(tris, W, H, subpixel_bits, chunk_pixels, offset):
        if keep is not None:
            k = keep(t, pix)
            t, pix, z = t[k], pix[k], z[k]
        # nearest per pixel, ties to the earliest triangle (depth test LESS in draw order)
        srt = np.lexsort((t, z, pix))
        pix_s = pix[srt]
        first = np.ones(len(srt), dtype=bool)
        first[1:] = pix_s[1:] != pix_s[:-1]
        sel = srt[first]
        p_sel, z_sel, t_sel = pix[sel], z[sel], t[sel]
        win = z_sel < best_z[p_sel]
        best_z[p_sel[win]] = z_sel[win]
        best_t[p_sel[win]] = t_sel[win]
    return best_t, best_z


def rasterize_at(tris: Tris, px: NDArray[np.int64], py: NDArray[np.int64], subpixel_bits: int | None,
                 chunk_pairs: int = 1 << 22) -> tuple[NDArray[np.int64], _F]:
    """:func:`rasterize` at the given pixels only (sampled at their centres): the winning triangle (-1) and depth.

    The same fill rule, depth and tie rule (the nearest, ties to the earliest triangle) as
    :func:`rasterize` gives at those pixels, without a framebuffer: for a large target of which
    few pixels are wanted (a shadow map's looked-up texels).

    Parameters
    ----------
    tris : Tris
        The window triangles (:func:`setup_triangles`), in draw order.
    px, py : numpy.ndarray
        (k,) the pixels' columns and rows (inside the target).
    subpixel_bits : int or None
        The rasteriser's snapping (None: none).
    chunk_pairs : int, optional
        At most this many (triangle, pixel) candidates at once.

    Returns
    -------
    tuple of numpy.ndarray
        ``(best_t (k,), best_z (k,))``: -1 and inf where no triangle covers the pixel.
    """
    px = np.asarray(px, dtype=np.int64)
    py = np.asarray(py, dtype=np.int64)
    best_t = np.full(len(px), -1, dtype=np.int64)
    best_z = np.full(len(px), np.inf)
    T = len(tris.src)
    if T == 0 or not len(px):
        return best_t, best_z
    E = _edges(tris, subpixel_bits)
    lo = E.X.min(axis=1) / E.unit
    hi = E.X.max(axis=1) / E.unit
    cx, cy = px + 0.5, py + 0.5
    step = max(1, chunk_pairs // len(px))
    for t0 in range(0, T, step):
        ts = np.arange(t0, min(T, t0 + step))
        near = ((cx[None, :] >= lo[ts, 0, None]) & (cx[None, :] <= hi[ts, 0, None])
                & (cy[None, :] >= lo[ts, 1, None]) & (cy[None, :] <= hi[ts, 1, None])
                & (E.area[ts, None] != 0.0))
        ti, qi = np.nonzero(near)              # triangle-major: draw order within the chunk
        t = ts[ti]
        ok = _covered(E, t, px[qi], py[qi], 0.5, 0.5)
        t, qi = t[ok], qi[ok]
        if not len(t):
            continue
        z = _depth(E, tris, t, px[qi], py[qi], 0.5, 0.5)
        srt = np.lexsort((t, z, qi))
        q_s = qi[srt]
        first = np.ones(len(srt), dtype=bool)
        first[1:] = q_s[1:] != q_s[:-1]
        sel = srt[first]
        win = z[sel] < best_z[qi[sel]]
        best_z[qi[sel[win]]] = z[sel[win]]
        best_t[qi[sel[win]]] = t[sel[win]]
    return best_t, best_z


def window_area(tris: Tris, subpixel_bits: int | None) -> _F:
    """Signed area (x2) of each window triangle as the rasteriser sees it (snapped vertices)."""
    X = tris.xy if subpixel_bits is None else np.round(tris.xy * float(1 << subpixel_bits))
    return ((X[:, 1, 0] - X[:, 0, 0]) * (X[:, 2, 1] - X[:, 0, 1])
            - (X[:, 2, 0] - X[:, 0, 0]) * (X[:, 1, 1] - X[:, 0, 1]))


def subset(tris: Tris, keep: NDArray[np.bool_]) -> Tris:
    """The triangles of ``tris`` where ``keep`` is True."""
    """The triangles of ``tris`` where ``keep`` is True."""
    """The triangles of ``tris`` where ``keep`` is True."""
    return Tris(tris.src[keep], tris.weights[keep], tris.xy[keep], tris.z[keep], tris.w[keep])


def screen_bary(xs: _F, a_u: _F, px: NDArray[np.floating[Any]], py: NDArray[np.floating[Any]], xs_snap: _F,
                 a_snap: _F) -> _F:
    """Screen-space barycentrics (n, 3) at (px, py) from the unsnapped vertices (snapped if those are degenerate)."""
    use = np.where(np.abs(a_u) > 0.0, 1.0, 0.0)[:, None, None]
    v = xs * use + xs_snap * (1.0 - use)
    a = np.where(np.abs(a_u) > 0.0, a_u, a_snap)
    lam = np.empty((len(px), 3))
    for k in range(3):
        a0 = v[:, (k + 1) % 3]
        a1 = v[:, (k + 2) % 3]
        # edge opposite vertex k, oriented so that lambda_k = E / area
        lam[:, k] = ((a1[:, 0] - a0[:, 0]) * (py - a0[:, 1]) - (a1[:, 1] - a0[:, 1]) * (px - a0[:, 0])) / a
    return lam


def _screen_interp(xs: _F, vals: _F, a_u: _F, px: _F, py: _F, xs_snap: _F, a_snap: _F) -> _F:
    lam = screen_bary(xs, a_u, px, py, xs_snap, a_snap)
    return np.sum(lam * vals, axis=1)


