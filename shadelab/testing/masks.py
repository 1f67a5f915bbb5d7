"""Masks and pictures of a difference.

The background, the edges and the interior of what was drawn, and the amplified difference image.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidArgumentError
from .images import REL_SLACK, absdiff, as_raw, is_pil, pair, to_float
from .metrics import OFFSETS, check_threshold

__all__ = ["DEFAULT_AMPLIFY", "background_mask", "diff_image", "edge_mask", "interior_mask"]

# --------------------------------------------------------------------------- #
# Masks
# --------------------------------------------------------------------------- #
def background_mask(img: object, clear_color: object, *, tolerance: float | None = None) -> NDArray[np.bool_]:
    """Pixels that still hold the clear colour.

    Parameters
    ----------
    img : image
        Anything :func:`load_image` accepts.
    clear_color : sequence of float or Color
        Linear ``0..1`` values, one per channel; for a 4-channel image three
        values compare RGB only.
    tolerance : float, optional
        Largest allowed channel difference (0..1 scale).  By default a pixel
        must equal the clear colour as the target stores it: quantised like
        :func:`shadelab.frame.to_uint8` for integer images, cast to the
        image's float type for float images.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` bool, True where the pixel holds the clear colour.

    Raises
    ------
    InvalidArgumentError
        When the image cannot be read, ``clear_color`` is not one number per channel (or 3 for RGBA), or
        ``tolerance`` is not a number >= 0.
    """
    raw, scale = as_raw(img, "img")
    try:
        clear = np.asarray(clear_color, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"clear_color: expected a sequence of numbers; got {clear_color!r}") from None
    c = raw.shape[2]
    n = clear.size
    if not (n == c or (c == 4 and n == 3)):
        raise InvalidArgumentError(
            f"clear_color: expected {c} values for an image with {c} channels"
            f"{' (or 3 to compare RGB only)' if c == 4 else ''}; got {n}"
        )
    px = raw[:, :, :n]
    if tolerance is not None:
        tol = check_threshold(tolerance)
        with np.errstate(invalid="ignore"):
            return np.all(np.abs(to_float(px, scale) - clear) <= tol * (1.0 + REL_SLACK), axis=2)
    if scale is None:
        return np.all(px == clear.astype(raw.dtype), axis=2)
    target = np.floor(np.clip(clear, 0.0, 1.0) * scale + 0.5)
    return np.all(px == target, axis=2)


def _as_label_image(x: object, argname: str) -> NDArray:
    if is_pil(x) or isinstance(x, (str, Path)) or (hasattr(x, "rgba") and not isinstance(x, np.ndarray)):
        return as_raw(x, argname)[0]
    arr = np.asarray(x)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise InvalidArgumentError(f"{argname}: expected a non-empty (H, W) or (H, W, C) array; got shape {arr.shape}")
    _no_nan(arr, argname)
    return arr


def _no_nan(arr: NDArray, argname: str) -> None:
    """A label or coverage image with NaN has no answer (NaN differs from itself): refuse it."""
    if arr.dtype.kind in "fc" and np.isnan(arr).any():
        raise InvalidArgumentError(
            f"{argname}: expected labels or coverage without NaN; got {int(np.isnan(arr).sum())} NaN value(s)")


def edge_mask(coverage_or_id_image: object) -> NDArray[np.bool_]:
    """Pixels whose 3x3 neighbourhood is not uniform.

    Takes a coverage mask or object-id image ``(H, W)`` of any dtype, or an
    image ``(H, W, C)`` (a neighbour differs if any channel differs).  The
    image border is not an edge by itself.

    Parameters
    ----------
    coverage_or_id_image : array_like, image
        ``(H, W)`` coverage or object ids of any dtype, or an ``(H, W, C)`` image (or anything
        :func:`load_image` reads); no NaN.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` bool, True where a neighbour differs.

    Raises
    ------
    InvalidArgumentError
        When the input is empty, not 2-D or 3-D, or holds NaN.
    """
    arr = _as_label_image(coverage_or_id_image, "coverage_or_id_image")
    h, w = arr.shape[:2]
    p = np.pad(arr, ((1, 1), (1, 1), (0, 0)), mode="edge")
    edge = np.zeros((h, w), dtype=bool)
    for dy, dx in OFFSETS:
        if dy == 0 and dx == 0:
            continue
        edge |= np.any(p[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] != arr, axis=2)
    return edge


def interior_mask(coverage: object) -> NDArray[np.bool_]:
    """Covered pixels that are not on an edge: ``covered & ~edge_mask(covered)``.

    `coverage` is ``(H, W)`` (or ``(H, W, 1)``); non-zero means covered.

    Parameters
    ----------
    coverage : array_like
        ``(H, W)`` or ``(H, W, 1)``; non-zero means covered; no NaN.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` bool.

    Raises
    ------
    InvalidArgumentError
        When ``coverage`` is empty, of another shape, or holds NaN.
    """
    arr = np.asarray(coverage)
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if arr.ndim != 2 or arr.size == 0:
        raise InvalidArgumentError(f"coverage: expected a non-empty (H, W) array; got shape {arr.shape}")
    _no_nan(arr, "coverage")
    covered = arr != 0
    return covered & ~edge_mask(covered)


# --------------------------------------------------------------------------- #
# Diff image
# --------------------------------------------------------------------------- #
#: A difference of one 8-bit step lands 1/8 of the way up the colour ramp.
DEFAULT_AMPLIFY = 32.0
_MIN_VISIBLE = 1.0 / 8.0


def diff_image(a: object, b: object, amplify: float = DEFAULT_AMPLIFY) -> NDArray[np.uint8]:
    """False-colour picture of ``|a - b|``: uint8 RGB ``(H, W, 3)``.

    Per pixel the largest channel difference ``d`` is mapped to
    ``t = min(1, d * amplify)`` on a ramp black -> red -> yellow -> white.
    Equal pixels are black; any non-zero difference is at least 1/8 up the
    ramp so it is never invisible; with the default ``amplify=32`` one 8-bit
    step is a clear dark red and 8 steps or more are white.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    amplify : float, optional
        The ramp's gain: a difference of ``1 / amplify`` is white.  Finite and > 0.

    Returns
    -------
    numpy.ndarray
        The ``(H, W, 3)`` uint8 picture.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``amplify`` is not a finite number > 0.
    """
    try:
        amp = float(amplify)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"amplify: expected a positive number; got {amplify!r}") from None
    if not (amp > 0.0 and math.isfinite(amp)):
        raise InvalidArgumentError(f"amplify: expected a positive finite number; got {amplify!r}")
    ra, rb = pair(a, b)
    d = absdiff(ra, rb).max(axis=2)
    t = np.clip(d * amp, 0.0, 1.0)
    t = np.where(d > 0.0, np.maximum(t, _MIN_VISIBLE), 0.0)
    rgb = np.stack([np.clip(3.0 * t - k, 0.0, 1.0) for k in (0.0, 1.0, 2.0)], axis=2)
    return np.floor(rgb * 255.0 + 0.5).astype(np.uint8)
