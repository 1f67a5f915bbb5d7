"""Texture sampling in float64, as ``basic_effect.frag``'s sampler and llvmpipe do it.

Texels, wrap modes, nearest / bilinear (with llvmpipe's 8-bit filter), the mip chain and the per-quad
level of detail.
"""

from __future__ import annotations

import weakref
from typing import TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..formats import pixel_format
from ..texture import Texture
from .drivers import LLVMPIPE

__all__ = ["TEXTURE_FILTER_BITS", "texture_texels", "sample_texture", "sample_texture_mipmapped", "mip_chain",
           "fast_log2", "unpremultiply"]

_F: TypeAlias = NDArray[np.float64]


#: Bilinear filtering of unorm8 (non-sRGB) textures in llvmpipe's fixed point: texel-space
#: coordinates rounded to 1/2**8 texel, each lerp ``x + (((y - x) w + 128) >> 8)`` on 8-bit
#: codes, the result an 8-bit code (measured bit-exact on llvmpipe; None: float64 weights).
TEXTURE_FILTER_BITS = LLVMPIPE.texture_filter_bits


# =============================================================================
# Textures (the sampler of basic_effect.frag, texture.py's upload)
# =============================================================================

def texture_texels(texture: Texture) -> _F:
    """The texels as the sampler reads them: (H, W, 4) float64 in GL row order (row 0 = v 0, the image's bottom).

    Bytes are ``b / 255``; with ``srgb=True`` the colour channels are decoded
    with the exact sRGB curve (alpha is linear), before any filtering, as a
    ``GL_SRGB8_ALPHA8`` texture is; float texels are used as given.

    Parameters
    ----------
    texture : Texture
        The texture.

    Returns
    -------
    numpy.ndarray
        (H, W, 4) float64, row 0 = v 0.
    """
    from ..colorspace import srgb_to_linear

    data = texture.upload_rows()
    if data.dtype == np.uint8:
        f = data.astype(np.float64) / 255.0
        if texture.srgb:
            f[..., :3] = srgb_to_linear(f[..., :3])
        return f
    return data.astype(np.float64)


def _wrap_index(i: NDArray[np.int64], n: int, mode: str) -> NDArray[np.int64]:
    """Integer texel index under GL_REPEAT / GL_CLAMP_TO_EDGE / GL_MIRRORED_REPEAT."""
    if mode == "repeat":
        return np.mod(i, n)
    if mode == "clamp":
        return np.clip(i, 0, n - 1)
    t, r = np.divmod(i, n)
    return np.where(t % 2 == 0, r, n - 1 - r)


def unpremultiply(texel: ArrayLike) -> _F:
    """Premultiplied texels (n, 4) made straight: rgb / a where a > 0, else rgb = 0 (basic_effect.frag).

    Parameters
    ----------
    texel : array_like
        Premultiplied texels, (n, 4).

    Returns
    -------
    numpy.ndarray
        A new (n, 4) float64 array of straight texels.
    """
    t = np.array(texel, dtype=np.float64)
    a = t[:, 3:4]
    with np.errstate(divide="ignore", invalid="ignore"):
        t[:, :3] = np.where(a > 0.0, t[:, :3] / np.where(a > 0.0, a, 1.0), 0.0)
    return t


def sample_texture(texture: Texture, uv: ArrayLike, filter_bits: int | None = TEXTURE_FILTER_BITS) -> _F:
    """``texture(texture_sampler, uv)`` at points uv (n, 2): (n, 4) float64, level 0 only.

    nearest: texel (floor(u W), floor(v H)) after wrapping; linear: the four
    texels around s = u W - 1/2, t = v H - 1/2 weighted by their fractions
    (GL's bilinear filter at texel centres), each index wrapped.  A unorm8,
    non-sRGB texture without a mirrored-repeat axis, with ``filter_bits`` = b,
    filters as llvmpipe's 8-bit path does (measured bit-exact): s and t
    rounded to 1/2**b texel, integer lerps ``x + (((y - x) w + 2**(b-1)) >> b)``
    of the 8-bit codes (first along s, then t), the result an 8-bit code;
    ``filter_bits=None`` filters in float64 (sRGB and float textures always do,
    and so does llvmpipe for them and for GL_MIRRORED_REPEAT).
    Level 0 only: :func:`sample_texture_mipmapped` samples through the mipmaps.

    Parameters
    ----------
    texture : Texture
        The texture (its filter and wrap modes).
    uv : array_like
        Texture coordinates, (n, 2).
    filter_bits : int or None, optional
        The fixed-point bits of the unorm8 bilinear filter (llvmpipe's 8 by default); None filters in float64.

    Returns
    -------
    numpy.ndarray
        (n, 4) float64 texels (premultiplied ones as stored).
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    W, H = texture.size
    wu, wv = texture.wrap
    u, v = uv[:, 0], uv[:, 1]
    if texture.filter == "nearest":
        f = texture_texels(texture)
        i = _wrap_index(np.floor(u * W).astype(np.int64), W, wu)
        j = _wrap_index(np.floor(v * H).astype(np.int64), H, wv)
        return f[j, i]
    s_ = u * W - 0.5
    t_ = v * H - 0.5
    if filter_bits is not None and pixel_format(texture.dtype).unorm8 and not texture.srgb \
            and "mirror" not in (wu, wv):
        b = int(filter_bits)
        one = 1 << b
        S = np.round(s_ * one).astype(np.int64)
        T = np.round(t_ * one).astype(np.int64)
        i0, wi = S >> b, (S & (one - 1))[:, None]
        j0, wj = T >> b, (T & (one - 1))[:, None]
        codes = texture.upload_rows().astype(np.int64)
        I0, I1 = _wrap_index(i0, W, wu), _wrap_index(i0 + 1, W, wu)
        J0, J1 = _wrap_index(j0, H, wv), _wrap_index(j0 + 1, H, wv)
        half = one >> 1

        def lerp(x, y, w):
            return x + (((y - x) * w + half) >> b)

        lo = lerp(codes[J0, I0], codes[J0, I1], wi)
        hi = lerp(codes[J1, I0], codes[J1, I1], wi)
        return lerp(lo, hi, wj).astype(np.float64) / 255.0
    f = texture_texels(texture)
    i0 = np.floor(s_).astype(np.int64)
    j0 = np.floor(t_).astype(np.int64)
    a = (s_ - i0)[:, None]
    c = (t_ - j0)[:, None]
    I0, I1 = _wrap_index(i0, W, wu), _wrap_index(i0 + 1, W, wu)
    J0, J1 = _wrap_index(j0, H, wv), _wrap_index(j0 + 1, H, wv)
    return ((1.0 - c) * ((1.0 - a) * f[J0, I0] + a * f[J0, I1])
            + c * ((1.0 - a) * f[J1, I0] + a * f[J1, I1]))


_MIP_CHAINS: "weakref.WeakKeyDictionary[Texture, list[Texture]]" = weakref.WeakKeyDictionary()


def mip_chain(texture: Texture) -> list[Texture]:
    """The mipmap levels ``glGenerateMipmap`` builds, level 0 first, as textures (same sampler).

    Level ``L + 1`` (``max(w // 2, 1)`` x ``max(h // 2, 1)``) is level ``L`` sampled
    bilinearly with clamp-to-edge at the new level's texel centres -- the blit Mesa
    generates mipmaps with, so non-power-of-two sizes come out as it does them: unorm8
    in llvmpipe's 8-bit fixed point (bit-exact), float texels in float64 (stored
    float32), sRGB texels decoded, filtered and encoded again (exact curve; llvmpipe's
    approximate one differs by up to a code).  Cached per texture.

    Parameters
    ----------
    texture : Texture
        The level-0 texture.

    Returns
    -------
    list of Texture
        Every level down to 1x1, ``texture`` itself first.
    """
    levels = _MIP_CHAINS.get(texture)         # levels 1.. only: the key must not be kept alive
    if levels is not None:
        return [texture, *levels]
    from ..colorspace import linear_to_srgb

    chain = [texture]
    cur = texture
    while cur.width > 1 or cur.height > 1:
        w, h = max(cur.width // 2, 1), max(cur.height // 2, 1)
        U, V = np.meshgrid((np.arange(w) + 0.5) / w, 1.0 - (np.arange(h) + 0.5) / h)
        uv = np.c_[U.ravel(), V.ravel()]
        src = cur.with_sampler(filter="linear", wrap="clamp", mipmaps=False)   # the blit's sampler
        if pixel_format(cur.dtype).unorm8 and not cur.srgb:
            data = np.rint(sample_texture(src, uv, 8) * 255.0).astype(np.uint8)
        elif cur.srgb:
            lin = sample_texture(src, uv, None)
            enc = np.concatenate([linear_to_srgb(np.clip(lin[:, :3], 0.0, 1.0)), lin[:, 3:]], axis=1)
            data = np.floor(np.clip(enc, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        else:
            data = sample_texture(src, uv, None).astype(np.float32)
        cur = Texture(data.reshape(h, w, 4), filter=texture.filter, wrap=texture.wrap, srgb=texture.srgb)
        chain.append(cur)
    _MIP_CHAINS[texture] = chain[1:]
    return chain


def fast_log2(x: ArrayLike) -> _F:
    """Llvmpipe's log2 for the level of detail: exponent + (mantissa - 1).

    Exact at powers of two and linear between them (measured: matches llvmpipe's trilinear weights
    to float32 rounding).

    Parameters
    ----------
    x : array_like
        Positive values.

    Returns
    -------
    numpy.ndarray
        float64, the shape of ``x``.
    """
    m, e = np.frexp(np.asarray(x, dtype=np.float64))
    return (e - 1).astype(np.float64) + (2.0 * m - 1.0)


def sample_texture_mipmapped(texture: Texture, uv: ArrayLike, duv_dx: ArrayLike, duv_dy: ArrayLike,
                             filter_bits: int | None = TEXTURE_FILTER_BITS, *, fast_lod_log2: bool = True,
                             level_mix_bits: int | None = 8) -> _F:
    """``texture(texture_sampler, uv)`` through the mipmaps.

    Given the texcoord differences to the right and lower neighbours of the pixel's 2x2 quad
    (one level of detail per quad).

    rho^2 = max(|du/dx W, dv/dx H|^2, |du/dy W, dv/dy H|^2) (the Euclidean lengths GL
    describes); magnified (rho^2 <= 1) the magnification filter reads level 0.
    ``"nearest"`` (NEAREST_MIPMAP_NEAREST): level floor((floor(log2 rho^2) + 1) / 2), the
    level nearest to log2 rho.  ``"linear"`` (LINEAR_MIPMAP_LINEAR): lambda = fast_log2(rho^2) / 2
    (:func:`fast_log2`), levels floor(lambda) and the next, each bilinear, mixed by frac(lambda) --
    for unorm8 in 8 bits, ``x + (((y - x) w + 128) >> 8)`` with ``w = floor(256 frac)``, as
    llvmpipe does; both levels clamp to the last one.  Measured bit-exact against llvmpipe
    for float texels and within one code for bytes (float32 derivatives at knife edges).
    ``fast_lod_log2=False`` takes the exact log2; ``level_mix_bits`` = b mixes bytes in b bits
    (None: float64) -- a :class:`~shadelab.reference.drivers.DriverModel`'s choices, llvmpipe's by default.

    Parameters
    ----------
    texture : Texture
        The texture (its filter, wrap modes and size).
    uv : array_like
        Texture coordinates, (n, 2).
    duv_dx, duv_dy : array_like
        Their differences to the quad's right and lower neighbours, (n, 2).
    filter_bits : int or None, optional
        The unorm8 bilinear filter's fixed-point bits (None: float64).
    fast_lod_log2 : bool, optional
        llvmpipe's piecewise-linear log2 (:func:`fast_log2`) rather than the exact one.
    level_mix_bits : int or None, optional
        The bits the two levels' bytes are mixed in (None: float64).

    Returns
    -------
    numpy.ndarray
        (n, 4) float64 texels.
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    size = np.array(texture.size, dtype=np.float64)
    dx = np.asarray(duv_dx, dtype=np.float64).reshape(-1, 2) * size
    dy = np.asarray(duv_dy, dtype=np.float64).reshape(-1, 2) * size
    rho2 = np.maximum(np.einsum("nc,nc->n", dx, dx), np.einsum("nc,nc->n", dy, dy))
    rho2 = np.where(np.isfinite(rho2), rho2, 0.0)            # llvmpipe zeroes a non-finite rho
    chain = mip_chain(texture)
    last = len(chain) - 1
    n = len(uv)
    out = np.zeros((n, 4))
    mag = rho2 <= 1.0
    if mag.any():
        out[mag] = sample_texture(texture, uv[mag], filter_bits)
    mini = ~mag
    if not mini.any():
        return out
    bytes8 = filter_bits is not None and level_mix_bits is not None and pixel_format(texture.dtype).unorm8 \
        and not texture.srgb and "mirror" not in texture.wrap
    um = uv[mini]

    def at_levels(level: NDArray[np.int64]) -> _F:
        """Each point sampled at its own level (bilinear or nearest within the level)."""
        res = np.zeros((len(um), 4))
        for L in np.unique(level):
            sel = level == L
            res[sel] = sample_texture(chain[int(L)], um[sel], filter_bits)
        return res

    if texture.filter == "nearest":
        e = np.frexp(rho2[mini])[1] - 1                       # floor(log2 rho^2)
        out[mini] = at_levels(np.minimum((e + 1) // 2, last))
        return out
    lod = 0.5 * (fast_log2(rho2[mini]) if fast_lod_log2 else np.log2(rho2[mini]))
    l0 = np.floor(lod).astype(np.int64)
    frac = lod - l0
    l1 = np.minimum(l0 + 1, last)
    frac = np.where(l0 >= last, 0.0, frac)
    a, b = at_levels(np.minimum(l0, last)), at_levels(l1)
    if bytes8:
        A = np.rint(a * 255.0).astype(np.int64)
        Bc = np.rint(b * 255.0).astype(np.int64)
        mb = int(cast(int, level_mix_bits))
        w8 = np.floor(frac * float(1 << mb)).astype(np.int64)[:, None]
        out[mini] = (A + (((Bc - A) * w8 + ((1 << mb) >> 1)) >> mb)).astype(np.float64) / 255.0
    else:
        out[mini] = a + (b - a) * frac[:, None]
    return out


