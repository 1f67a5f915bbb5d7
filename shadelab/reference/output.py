"""The reference's output side.

Blending, draw order, the target's clamp and storage, :class:`ReferenceFrame`, the interior mask and the
texel knife edges.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence, TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..effects import BasicEffect
from ..errors import InvalidArgumentError
from ..formats import pixel_format, quantize_u8
from ..mesh import Mesh
from ..plan import blend_depth, fold_origin
from ..plan import draw_order as _plan_order
from ..plan import triangle_order as _triangle_order
from .drivers import DriverModel

__all__ = ["ReferenceFrame", "to_uint8", "output_clamp", "interior_mask", "draw_order", "blend_over",
           "texel_knife_edges", "triangle_order"]

_F: TypeAlias = NDArray[np.float64]


# =============================================================================
# Blending and draw order (shadelab.plan orders, gl/raster.py's FrameRaster.set blends)
# =============================================================================

def blend_over(dst: ArrayLike, src: ArrayLike, mode: str, dtype: str = "f4") -> _F:
    """One blended fragment onto the target: the "over" operator of docs/COLOR.md section 4.

    ``src`` is the shader output (already premultiplied for ``"premultiplied"``),
    ``dst`` what the target holds.  rgb: ``a c + (1 - a) d`` (``"alpha"``:
    SRC_ALPHA, ONE_MINUS_SRC_ALPHA) or ``c + (1 - a) d`` (``"premultiplied"``:
    ONE, ONE_MINUS_SRC_ALPHA); alpha: ``a + (1 - a) d_a`` in both.  A u1
    target clamps the source to [0, 1] first (fixed-point blending) and
    stores the result as an 8-bit code (returned as code / 255), as the GPU
    does after every blend: source and destination as 8-bit codes, each
    product ``x y / 255`` rounded, a saturating sum (llvmpipe's unorm8 blend);
    f2 saturates at +-65504 and stores the result as float16 rounded toward zero
    (:func:`to_half`; the destination should hold such values); f4 is as is.

    Parameters
    ----------
    dst : array_like
        What the target holds, (..., 4).
    src : array_like
        The shader's output, (..., 4).
    mode : {"alpha", "premultiplied"}
        The blend mode.
    dtype : {"u1", "f2", "f4"}, optional
        The target's format.

    Returns
    -------
    numpy.ndarray
        What the target holds after the blend, (..., 4) float64.

    Raises
    ------
    InvalidArgumentError
        When ``mode`` is neither blend mode, or ``dtype`` no target format.
    """
    fmt = pixel_format(dtype)
    dst = np.asarray(dst, dtype=np.float64)
    src = fmt.clamp_output(np.asarray(src, dtype=np.float64))
    if mode not in ("alpha", "premultiplied"):
        raise InvalidArgumentError(f"mode: expected 'alpha' or 'premultiplied', got {mode!r}")
    if fmt.unorm8:
        # in the target's format, as llvmpipe blends unorm8: source and destination as 8-bit
        # codes, every product x y / 255 rounded, a saturating sum (measured: alpha bit-exact,
        # rgb within 1 code)
        cs = to_uint8(src).astype(np.int64)
        cd = to_uint8(dst).astype(np.int64)
        a8 = cs[..., 3:4]

        def mul(x: NDArray[np.int64], y: NDArray[np.int64]) -> NDArray[np.int64]:
            t = x * y + 128
            return (t + (t >> 8)) >> 8                             # round(x y / 255), exactly

        c = mul(cs[..., :3], a8) if mode == "alpha" else cs[..., :3]
        out8 = np.concatenate([c + mul(cd[..., :3], 255 - a8), a8 + mul(cd[..., 3:4], 255 - a8)], axis=-1)
        return np.minimum(out8, 255).astype(np.float64) / 255.0
    a = src[..., 3:4]
    if mode == "alpha":
        rgb = a * src[..., :3] + (1.0 - a) * dst[..., :3]
    else:
        rgb = src[..., :3] + (1.0 - a) * dst[..., :3]
    return fmt.store(fmt.clamp_output(np.concatenate([rgb, a + (1.0 - a) * dst[..., 3:4]], axis=-1)))


def triangle_order(mesh: Mesh, effect: BasicEffect) -> NDArray[np.int64]:
    """The order a ``depth_sort="triangles"`` blended draw draws its triangles in.

    Farthest first by the view depth ``-z`` of the centroid ``(p0 + p1 + p2) / 3`` transformed by
    ``world @ view`` (float64), ties in index order (:func:`shadelab.plan.triangle_order`
    with the effect's own view).

    Parameters
    ----------
    mesh : Mesh
        The mesh.
    effect : BasicEffect
        Its effect (``world`` and ``view``).

    Returns
    -------
    numpy.ndarray
        The triangle indices, int64, in drawing order.
    """
    return _triangle_order(mesh, fold_origin(mesh, np.asarray(effect.world, dtype=np.float64)
                                             @ np.asarray(effect.view, dtype=np.float64)))


def draw_order(pairs: Sequence[tuple[Mesh, BasicEffect]]) -> list[int]:
    """Indices of ``pairs`` in the order the renderer draws them (the effects' own views).

    Opaque draws in the order given, then the blended ones sorted back to
    front (farthest first) by the view depth ``-z`` of their mesh's
    bounding-box centre ``(min + max) / 2`` transformed by ``world @ view``
    (float64), ties in the order given (:mod:`shadelab.plan`, which orders every frame).

    Parameters
    ----------
    pairs : sequence of (Mesh, BasicEffect)
        The draws, as given to :func:`render_reference`.

    Returns
    -------
    list of int
        Indices into ``pairs``, in drawing order.
    """
    def depth(i: int) -> float:
        m, e = pairs[i]
        world_view = np.asarray(e.world, dtype=np.float64) @ np.asarray(e.view, dtype=np.float64)
        return blend_depth(m, fold_origin(m, world_view))

    return _plan_order([e.blend for _, e in pairs], depth)


# =============================================================================
# Output
# =============================================================================

def output_clamp(rgba: ArrayLike, dtype: str) -> _F:
    """What the target stores (before quantisation): [0, 1] for u1, +-65504 for f2, as is for f4.

    See :meth:`shadelab.formats.PixelFormat.clamp_output`.

    Parameters
    ----------
    rgba : array_like
        Colours.
    dtype : {"u1", "f2", "f4"}
        The target's format.

    Returns
    -------
    numpy.ndarray
        float64, the shape of ``rgba``.

    Raises
    ------
    InvalidArgumentError
        When ``dtype`` is no target format.
    """
    return pixel_format(dtype).clamp_output(rgba)


def to_uint8(rgba: Any) -> NDArray[np.uint8]:
    """Quantise to RGBA8: clamp to [0, 1], ``floor(x * 255 + 0.5)`` (NaN -> 0).  Accepts a ReferenceFrame.

    Parameters
    ----------
    rgba : array_like or ReferenceFrame
        Colours (uint8 passes through).

    Returns
    -------
    numpy.ndarray
        uint8, the shape of ``rgba``.
    """
    if isinstance(rgba, ReferenceFrame):
        rgba = rgba.rgba
    a = np.asarray(rgba)
    if a.dtype == np.uint8:
        return a
    return quantize_u8(a)


@dataclass
class ReferenceFrame:
    """The result of :func:`render_reference` / :func:`render_analytic` (all arrays top-left origin).

    Attributes
    ----------
    rgba : (H, W, 4) float64
        Colour as the target would store it (clamped per ``dtype``, not quantised;
        see :meth:`to_uint8`); the clear colour where nothing was drawn.
    depth : (H, W) float64
        Window depth ``z_ndc / 2 + 1/2`` of the visible surface, 1.0 where empty.
    coverage : (H, W) bool
        Pixel centre covered.
    triangle_id : (H, W) int64
        Visible triangle (numbered over all draws in order; for analytic
        scenes the surface index), -1 where empty.
    draw_id : (H, W) int64
        Index of the (mesh, effect) / (surface, effect) pair, -1 where empty.
    object_id : (H, W) int64
        What the renderer's ``object_id`` output records (:attr:`object_id`, from ``draw_id``
        and ``object_ids``): a scene mesh's ``id``, else the draw's index; -1 where empty.
    normals : (H, W, 3) float64
        View-space unit shading normal (phong: interpolated and renormalised;
        gouraud: the same, for information; flat: the face normal; analytic: exact).
    position : (H, W, 3) float64
        View-space position of the visible point (NaN where empty).
    linear_depth : (H, W) float64
        View depth ``-P.z`` (the fog distance), ``inf`` where empty.
    barycentrics : (H, W, 3) float64 or None
        Perspective-correct barycentrics w.r.t. the visible triangle's vertices.
    coverage_fraction : (H, W) float64 or None
        Analytic scenes with ``supersample > 1``: fraction of sub-samples hit; meshes with
        ``samples=4``: fraction of the four samples covered.
    layers : (H, W, K) int64 or None
        Scenes with blended draws: the global triangle ids of every fragment
        written to the pixel, in the order they were (the opaque winner, then
        each blended fragment that passed the depth test), -1 padded.  With
        blending, ``coverage`` / ``triangle_id`` / ``draw_id`` / ``normals`` /
        ``position`` describe the LAST fragment written, while ``depth`` is the
        depth buffer (blended draws do not write it: 1.0 where only they drew).
        With ``samples=4`` every per-pixel field (depth, coverage, ids, normals,
        position, ...) is that of sample 0 (:func:`render_reference`), as the
        renderer's output buffers are; ``layers`` stays the pixel centre's.
    driver : DriverModel or None
        The driver model :func:`render_reference` used (None: :func:`render_analytic`).
    shadow_knife : (H, W) bool or None
        Frames with shadow maps (``shadows="map"``): the pixels whose shadow lookup is at a
        knife edge (:func:`~shadelab.reference.shadowmap.shadow_knife_edges`); None otherwise.
    alpha_knife : numpy.ndarray or None
        (H, W) bool: pixels where a fragment's alpha was within
        :data:`~shadelab.alpha_test.ALPHA_KNIFE` of its draw's ``alpha_cutoff`` (the GPU may
        keep or discard it); None when no draw has an alpha test.
    dtype : str
        The target format the colours were stored as ("u1", "f2" or "f4").
    object_ids : tuple of int or None
        Each draw's object id, in the order given (None: the draw's index).
    """

    rgba: _F
    depth: _F
    coverage: NDArray[np.bool_]
    triangle_id: NDArray[np.int64]
    draw_id: NDArray[np.int64]
    normals: _F
    position: _F
    linear_depth: _F
    dtype: str = "f4"
    barycentrics: _F | None = None
    coverage_fraction: _F | None = None
    layers: NDArray[np.int64] | None = None
    driver: DriverModel | None = None
    shadow_knife: NDArray[np.bool_] | None = None
    alpha_knife: NDArray[np.bool_] | None = None
    object_ids: tuple[int, ...] | None = None

    @property
    def object_id(self) -> NDArray[np.int64]:
        """(H, W) int64: the object id of the draw at each pixel (``object_ids[draw_id]``), -1 where empty."""
        if self.object_ids is None:
            return self.draw_id
        ids = np.asarray((*self.object_ids, -1), dtype=np.int64)   # draw_id -1 picks the last: empty
        return ids[self.draw_id]

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        h, w = self.depth.shape
        return (w, h)

    def to_uint8(self) -> NDArray[np.uint8]:
        """The RGBA8 image the GPU would store (``floor(x * 255 + 0.5)``).

        Returns
        -------
        numpy.ndarray
            (H, W, 4) uint8.
        """
        return to_uint8(self.rgba)

    def fragment_ids(self) -> NDArray[np.int64]:
        """(H, W) ids equal exactly where pixels saw the same fragments.

        ``triangle_id`` without blending, else one id per distinct sequence of blended triangles
        (``layers``); -1: none.  :func:`interior_mask` of it selects pixels whose whole neighbourhood did.

        Returns
        -------
        numpy.ndarray
            (H, W) int64.
        """
        if self.layers is None:
            return self.triangle_id
        h, w, k = self.layers.shape
        flat = self.layers.reshape(-1, k)
        _, inv = np.unique(flat, axis=0, return_inverse=True)
        ids = inv.reshape(h, w).astype(np.int64)
        return np.where(np.all(flat < 0, axis=1).reshape(h, w), -1, ids)


#: Knife-edge margins of :func:`texel_knife_edges`: nearest sampling within this many texels of a
#: texel boundary, unorm8 bilinear within this many 1/256 texel of a weight's rounding boundary.
NEAREST_KNIFE_TEXELS = 1e-3
FIXED_KNIFE_STEPS = 0.05


def texel_knife_edges(frame: "ReferenceFrame", pairs: Sequence[tuple[Mesh, BasicEffect]],
                      bilinear: bool = True) -> NDArray[np.bool_]:
    """(H, W) pixels whose visible textured surface samples at a knife edge.

    There float32 texture coordinates on the GPU may legitimately pick the other texel (nearest: within
    :data:`NEAREST_KNIFE_TEXELS` of a texel boundary) or the other 8-bit weight (unorm8 bilinear:
    within :data:`FIXED_KNIFE_STEPS` of a rounding boundary of ``s * 256``; with mipmaps at every
    level, the margin halving per level; ``bilinear=False`` leaves these out: such a flip moves the
    result by at most one code).  ``pairs``: the draws as given to :func:`render_reference`.
    Only the visible (last written) fragment is looked at.

    Parameters
    ----------
    frame : ReferenceFrame
        The reference frame of ``pairs``.
    pairs : sequence of (Mesh, BasicEffect)
        The draws, as given to :func:`render_reference`.
    bilinear : bool, optional
        Also the unorm8 bilinear weights' rounding boundaries.

    Returns
    -------
    numpy.ndarray
        (H, W) bool.
    """
    out = np.zeros(frame.triangle_id.shape, dtype=bool)
    if frame.barycentrics is None:  # an analytic frame: no textures
        return out
    bary = frame.barycentrics
    offs = np.cumsum([0] + [m.n_triangles for m, _ in pairs])
    for d, (mesh, e) in enumerate(pairs):
        tex = getattr(e, "texture", None)
        if tex is None or not getattr(e, "texture_enabled", False) or mesh.texcoords is None:
            continue
        sel = frame.draw_id == d
        if not sel.any():
            continue
        local = frame.triangle_id[sel] - offs[d]
        idx = mesh.indices.astype(np.int64)[local]
        uv = np.einsum("nk,nkc->nc", bary[sel], mesh.texcoords.astype(np.float64)[idx])
        size = np.array(tex.size, dtype=np.float64)
        levels = int(np.log2(max(tex.size))) + 1 if tex.mipmaps else 1
        knife = np.zeros(len(uv), dtype=bool)
        for level in range(levels):
            x = uv * np.maximum(size // 2 ** level, 1.0)
            if tex.filter == "nearest":
                f = x - np.floor(x)
                knife |= np.any(np.minimum(f, 1.0 - f) < NEAREST_KNIFE_TEXELS / 2 ** level, axis=1)
            elif bilinear and pixel_format(tex.dtype).unorm8 and not tex.srgb:
                y = (x - 0.5) * 256.0
                f = y - np.floor(y)
                knife |= np.any(np.abs(f - 0.5) < FIXED_KNIFE_STEPS / 2 ** level, axis=1)
        out[sel] = knife
    return out


def interior_mask(triangle_id: NDArray[np.integer], depth: NDArray | None = None,
                  depth_jump: float | None = None) -> NDArray[np.bool_]:
    """Pixels whose whole 3x3 neighbourhood is covered by one triangle id (away from edges and silhouettes).

    With ``depth`` and ``depth_jump`` also drops pixels whose 3x3 neighbourhood
    spans more than ``depth_jump`` of window depth (depth discontinuities,
    e.g. in analytic scenes where the id is constant).  Border pixels are never interior.

    Parameters
    ----------
    triangle_id : numpy.ndarray
        (H, W) ids, -1 where empty (e.g. :meth:`ReferenceFrame.fragment_ids`).
    depth : numpy.ndarray, optional
        (H, W) window depth.
    depth_jump : float, optional
        The largest depth range a neighbourhood may span (with ``depth``).

    Returns
    -------
    numpy.ndarray
        (H, W) bool.
    """
    t = np.asarray(triangle_id)
    h, w = t.shape
    ok = np.zeros((h, w), dtype=bool)
    if h < 3 or w < 3:
        return ok
    c = t[1:-1, 1:-1]
    inner = c >= 0
    lo = hi = None
    if depth is not None and depth_jump is not None:
        d = np.asarray(depth, dtype=np.float64)
        lo = d[1:-1, 1:-1].copy()
        hi = lo.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nb = t[1 + dy:h - 1 + dy, 1 + dx:w - 1 + dx]
            inner &= nb == c
            if lo is not None:
                dn = d[1 + dy:h - 1 + dy, 1 + dx:w - 1 + dx]
                lo = np.minimum(lo, dn)
                hi = np.maximum(cast(_F, hi), dn)  # hi is set together with lo
    if lo is not None:
        inner &= (hi - lo) <= depth_jump
    ok[1:-1, 1:-1] = inner
    return ok


