"""The sRGB transfer functions, exact and in float64, and a PNG converter.

shadelab computes in linear space and writes linear values unless a target is
created with ``srgb=True`` (``docs/COLOR.md``).  These are the functions that
contract is stated in: IEC 61966-2-1's piecewise curve, not a 2.2 gamma::

    linear_to_srgb(x) = 12.92 x                      x <= 0.0031308
                        1.055 x^(1/2.4) - 0.055      otherwise
    srgb_to_linear(y) = y / 12.92                    y <= 0.04045
                        ((y + 0.055) / 1.055)^2.4    otherwise

Neither clamps: they are the bare curves, defined for every real input
(below the knee the linear segment continues to negative values; the power
branch is only evaluated for inputs above the knee).  The shader's
``SRGB_OUTPUT`` encode clamps to [0, 1] first, as :func:`linear_to_srgb8` does.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidArgumentError

__all__ = ["srgb_to_linear", "linear_to_srgb", "linear_to_srgb8", "srgb8_to_linear", "convert_png",
           "SRGB_LINEAR_KNEE", "SRGB_ENCODED_KNEE"]

#: Linear value where the sRGB curve switches from the linear segment to the power law.
SRGB_LINEAR_KNEE = 0.0031308
#: The same point on the encoded side (``12.92 * 0.0031308`` rounds to 0.04045 in the standard).
SRGB_ENCODED_KNEE = 0.04045


def linear_to_srgb(x: ArrayLike) -> NDArray[np.float64]:
    """Encode linear values with the exact sRGB transfer function (float64, no clamping)."""
    a = np.asarray(x, dtype=np.float64)
    lo = a <= SRGB_LINEAR_KNEE
    hi = 1.055 * np.power(np.where(lo, 1.0, a), 1.0 / 2.4) - 0.055
    return np.where(lo, 12.92 * a, hi)


def srgb_to_linear(y: ArrayLike) -> NDArray[np.float64]:
    """Decode sRGB-encoded values to linear with the exact transfer function (float64, no clamping)."""
    a = np.asarray(y, dtype=np.float64)
    lo = a <= SRGB_ENCODED_KNEE
    hi = np.power((np.where(lo, 1.0, a) + 0.055) / 1.055, 2.4)
    return np.where(lo, a / 12.92, hi)


def linear_to_srgb8(x: ArrayLike) -> NDArray[np.uint8]:
    """What an sRGB RGBA8 target stores for linear ``x``: ``floor(encode(clamp(x, 0, 1)) * 255 + 0.5)``.

    NaN is taken as 0 (as :func:`shadelab.to_uint8` does).
    """
    a = np.nan_to_num(np.asarray(x, dtype=np.float64), nan=0.0)
    return np.floor(linear_to_srgb(np.clip(a, 0.0, 1.0)) * 255.0 + 0.5).astype(np.uint8)


def srgb8_to_linear(b: ArrayLike) -> NDArray[np.float64]:
    """Linear float64 values of sRGB-encoded bytes (``srgb_to_linear(b / 255)``)."""
    return srgb_to_linear(np.asarray(b, dtype=np.float64) / 255.0)


_PNG_MODES = {"L": 1, "LA": 2, "RGB": 3, "RGBA": 4}


def convert_png(src: str | os.PathLike[str] | Any, dst: str | os.PathLike[str],
                to: str = "linear") -> NDArray[np.uint8]:
    """Convert an 8-bit image between sRGB and linear encoding and save it as PNG.

    Parameters
    ----------
    src : path or Pillow image
        The image to convert (modes L, LA, RGB, RGBA; P and others are
        converted to RGBA first).
    dst : path
        Where to write the PNG.
    to : {"linear", "srgb"}
        ``"linear"``: the source holds sRGB-encoded bytes (an ordinary PNG, a
        photo, a texture painted on screen) and ``dst`` gets
        ``round(srgb_to_linear(b / 255) * 255)``; ``"srgb"``: the source holds
        linear bytes (a shadelab render into a linear target) and ``dst``
        gets ``round(linear_to_srgb(b / 255) * 255)``, ready to view.

    Colour channels are converted, alpha is copied unchanged (alpha is never
    encoded).  Rounding is ``floor(255 v + 0.5)``.  8-bit linear storage loses
    precision in the darks (sRGB codes 0..12 all map to linear 0 or 1), so
    ``srgb -> linear -> srgb`` is not lossless below about code 30; keep float
    data when that matters.  The output carries a ``gAMA`` chunk (1.0 for
    linear, sRGB's 1/2.2 for sRGB) so that viewers that honour it show the
    image as meant.

    Returns
    -------
    ndarray of uint8, shape (H, W, C)
        The converted pixels as written.
    """
    from PIL import Image, PngImagePlugin

    if to not in ("linear", "srgb"):
        raise InvalidArgumentError(f"to: expected 'linear' or 'srgb', got {to!r}")
    if isinstance(src, Image.Image):
        img = src
    else:
        try:
            img = Image.open(os.fspath(src))
            img.load()
        except (OSError, SyntaxError) as exc:  # missing, unreadable or not an image
            raise InvalidArgumentError(f"src: cannot read {os.fspath(src)!r} as an image: {exc}") from None
    img.load()
    if img.mode in ("I", "F") or img.mode.startswith("I;"):  # Pillow's convert would clip, not scale
        raise InvalidArgumentError(f"src: expected an 8-bit image, got mode {img.mode!r}")
    if img.mode not in _PNG_MODES:
        img = img.convert("RGBA")
    a = np.asarray(img, dtype=np.uint8)
    if a.ndim == 2:
        a = a[:, :, None]
    n_color = 1 if img.mode in ("L", "LA") else 3
    out = a.copy()
    v = a[..., :n_color].astype(np.float64) / 255.0
    conv = srgb_to_linear(v) if to == "linear" else linear_to_srgb(v)
    out[..., :n_color] = np.floor(np.clip(conv, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    info = PngImagePlugin.PngInfo()
    gamma = 100000 if to == "linear" else 45455
    info.add(b"gAMA", int(gamma).to_bytes(4, "big"))
    arr = out[..., 0] if out.shape[2] == 1 else out
    Image.fromarray(np.ascontiguousarray(arr)).save(os.fspath(dst), format="PNG", pnginfo=info)
    return out
