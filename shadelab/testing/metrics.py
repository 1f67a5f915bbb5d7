"""The image metrics.

Max / mean abs, RMSE, PSNR, fraction over a threshold, the neighbourhood comparison, FLIP and SSIM
(the last two with the optional ``metrics`` extra).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .._validate import is_number, not_a_number
from ..errors import InvalidArgumentError
from .images import Loaded, absdiff, check_mask, masked_values, over_threshold, pair, to_float

__all__ = [
    "DEFAULT_METRICS",
    "DEFAULT_THRESHOLD",
    "METRICS",
    "NeighborhoodResult",
    "flip_mean",
    "fraction_over",
    "max_abs",
    "mean_abs",
    "neighborhood_compare",
    "psnr",
    "rmse",
    "ssim",
]

DEFAULT_THRESHOLD = 2.0 / 255.0

#: Metrics :func:`compare_images` and the command line report by default.
DEFAULT_METRICS = ("max_abs", "rmse", "psnr")

#: Every metric name :func:`compare_images` knows.  ``fraction`` is
#: :func:`fraction_over` at the threshold; ``neighborhood`` is the fraction of
#: pixels failing :func:`neighborhood_compare` at the threshold; ``flip`` and
#: ``ssim`` need the optional ``metrics`` extra.
METRICS = ("max_abs", "mean_abs", "rmse", "psnr", "fraction", "neighborhood", "flip", "ssim")

#: Metrics where a larger value means closer images (a tolerance is a minimum).
HIGHER_IS_BETTER = frozenset({"psnr", "ssim"})

_EXTRA_HINT = "install the optional 'metrics' extra: pip install 'shadelab[metrics]'"


# --------------------------------------------------------------------------- #
# Metrics
# --------------------------------------------------------------------------- #
def max_abs(a: object, b: object, mask: object = None) -> float:
    """Largest absolute difference over all (selected) pixels and channels.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    float
        The largest difference, 0..1 scale.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
    """
    ra, rb = pair(a, b)
    m = check_mask(mask, ra[0].shape[:2])
    return float(np.max(masked_values(absdiff(ra, rb), m)))


def mean_abs(a: object, b: object, mask: object = None) -> float:
    """Mean absolute difference over all (selected) pixels and channels.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    float
        The mean difference, 0..1 scale.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
    """
    ra, rb = pair(a, b)
    m = check_mask(mask, ra[0].shape[:2])
    return float(np.mean(masked_values(absdiff(ra, rb), m)))


def mse_of(d: NDArray, m: NDArray | None) -> float:
    v = masked_values(d, m)
    return float(np.mean(v * v))


def rmse(a: object, b: object, mask: object = None) -> float:
    """Root of the mean squared difference over all (selected) pixels and channels.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    float
        The root mean squared difference, 0..1 scale.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
    """
    ra, rb = pair(a, b)
    m = check_mask(mask, ra[0].shape[:2])
    return math.sqrt(mse_of(absdiff(ra, rb), m))


def psnr_from_mse(mse: float) -> float:
    if mse == 0.0:
        return math.inf
    if math.isinf(mse):
        return -math.inf
    return 10.0 * math.log10(1.0 / mse)


def psnr(a: object, b: object, mask: object = None) -> float:
    """Peak signal-to-noise ratio in dB with peak 1.0: ``10 log10(1 / MSE)``.

    ``inf`` for identical images.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    float
        The PSNR in dB; ``inf`` for equal images, ``-inf`` for an infinite difference.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
    """
    ra, rb = pair(a, b)
    m = check_mask(mask, ra[0].shape[:2])
    return psnr_from_mse(mse_of(absdiff(ra, rb), m))


def check_threshold(threshold: object) -> float:
    """``threshold`` as a float >= 0; a clear error naming the argument otherwise."""
    if not is_number(threshold):
        raise not_a_number("threshold", "a number >= 0", threshold)
    t = float(threshold)  # type: ignore[arg-type]
    if not t >= 0.0:  # also refuses NaN
        raise InvalidArgumentError(f"threshold: expected a number >= 0; got {threshold!r}")
    return t


def fraction_over(a: object, b: object, threshold: float, mask: object = None) -> float:
    """Fraction of (selected) pixels whose largest channel difference is over `threshold`.

    Strictly greater than `threshold`, on the 0..1 scale.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    threshold : float
        The per-pixel threshold, >= 0, on the 0..1 scale.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    float
        The fraction, 0..1, of the (selected) pixels over the threshold.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
        Or when ``threshold`` is not a number >= 0.
    """
    t = check_threshold(threshold)
    ra, rb = pair(a, b)
    m = check_mask(mask, ra[0].shape[:2])
    over = over_threshold(absdiff(ra, rb).max(axis=2), t)
    return float(np.mean(over if m is None else over[m]))


@dataclass(frozen=True)
class NeighborhoodResult:
    """What :func:`neighborhood_compare` found.

    Attributes
    ----------
    passed : bool
        No (selected) pixel failed.
    failed_mask : ndarray of bool, (H, W)
        The pixels that failed (always False outside the mask).
    n_failed, n_pixels : int
        How many pixels failed, out of how many compared.
    threshold : float
        The per-pixel threshold used (0..1 scale).
    """

    passed: bool
    failed_mask: NDArray[np.bool_] = field(repr=False)
    n_failed: int
    n_pixels: int
    threshold: float

    @property
    def fraction_failed(self) -> float:
        """``n_failed / n_pixels``."""
        return self.n_failed / self.n_pixels

    def __bool__(self) -> bool:
        return self.passed


OFFSETS = tuple((dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1))


def _best_neighbour_diff(ra: Loaded, rb: Loaded) -> NDArray:
    """Per pixel of a: the smallest, over the 3x3 neighbourhood in b, of the largest channel difference."""
    a, sa = ra
    b, sb = rb
    h, w = a.shape[:2]
    # Edge padding repeats border pixels, which are already in the neighbourhood,
    # so it adds no candidate that is not really there.
    bp = np.pad(b, ((1, 1), (1, 1), (0, 0)), mode="edge")
    best = np.full((h, w), np.inf)
    for dy, dx in OFFSETS:
        view = bp[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        np.minimum(best, absdiff((a, sa), (view, sb)).max(axis=2), out=best)
    return best


def neighborhood_compare(a: object, b: object, threshold: float = DEFAULT_THRESHOLD,
                         mask: object = None) -> NeighborhoodResult:
    """Compare allowing one-pixel shifts of edges.

    A pixel of `a` passes when some pixel in the 3x3 neighbourhood of the same
    place in `b` is within `threshold` of it (largest channel difference), and
    the same holds from `b` to `a`; a pixel fails if either direction fails.
    Checking both ways means a feature present in only one image fails even
    when it is a single pixel wide, while an edge that moved by one pixel
    passes.  Pixels outside `mask` never fail.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    threshold : float, optional
        The per-pixel threshold, >= 0, on the 0..1 scale (default two 8-bit steps).
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    NeighborhoodResult
        Whether every pixel passed, which failed, and how many.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
        Or when ``threshold`` is not a number >= 0.
    """
    t = check_threshold(threshold)
    ra, rb = pair(a, b)
    return neighborhood_result(ra, rb, t, check_mask(mask, ra[0].shape[:2]))


def neighborhood_result(ra: Loaded, rb: Loaded, t: float, m: NDArray | None) -> NeighborhoodResult:
    """:func:`neighborhood_compare` of two loaded images (:func:`as_raw`) at threshold ``t`` over mask ``m``."""
    failed = over_threshold(_best_neighbour_diff(ra, rb), t) | over_threshold(_best_neighbour_diff(rb, ra), t)
    if m is not None:
        failed &= m
    n_pixels = int(m.sum()) if m is not None else failed.size
    n_failed = int(failed.sum())
    return NeighborhoodResult(n_failed == 0, failed, n_failed, n_pixels, t)


# --------------------------------------------------------------------------- #
# Optional perceptual metrics
# --------------------------------------------------------------------------- #
def _rgb_float32(raw: Loaded) -> NDArray[np.float32]:
    f = to_float(*raw)
    c = f.shape[2]
    if c in (1, 2):
        f = np.repeat(f[:, :, :1], 3, axis=2)
    else:
        f = f[:, :, :3]
    return np.ascontiguousarray(f, dtype=np.float32)


def flip_mean(a: object, b: object, mask: object = None, *, srgb: bool = True, hdr: bool = False) -> float:
    """Mean NVIDIA FLIP error (0 = identical) of `b` against reference `a`.

    Colour channels only (alpha is ignored; grey is repeated to RGB).  LDR
    values are clipped to 0..1 and, with ``srgb=True`` (default), taken as
    sRGB-encoded as a viewer would show them; ``srgb=False`` treats them as
    linear.  ``hdr=True`` uses HDR-FLIP (linear, non-negative values).
    Needs the ``flip-evaluator`` package (the ``metrics`` extra).

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.
    srgb : bool, optional
        Whether LDR values are sRGB-encoded (default) or linear.
    hdr : bool, optional
        Use HDR-FLIP instead of LDR-FLIP.

    Returns
    -------
    float
        The mean FLIP error over the (selected) pixels.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
        Or when an image holds a non-finite value.
    ImportError
        Without the ``flip-evaluator`` package.
    """
    ra, rb = pair(a, b)
    return flip_loaded(ra, rb, check_mask(mask, ra[0].shape[:2]), srgb=srgb, hdr=hdr)


def flip_loaded(ra: Loaded, rb: Loaded, m: NDArray | None, *, srgb: bool = True, hdr: bool = False) -> float:
    try:
        import flip_evaluator
    except ImportError as exc:
        raise ImportError(f"flip_mean needs the flip-evaluator package; {_EXTRA_HINT}") from exc
    ref, test = _rgb_float32(ra), _rgb_float32(rb)
    if not (np.isfinite(ref).all() and np.isfinite(test).all()):
        raise InvalidArgumentError("flip_mean: images must be finite")
    if hdr:
        ref, test = np.maximum(ref, 0.0), np.maximum(test, 0.0)
    else:
        ref, test = np.clip(ref, 0.0, 1.0), np.clip(test, 0.0, 1.0)
    err_map, mean, _ = flip_evaluator.evaluate(
        ref, test, "HDR" if hdr else "LDR", inputsRGB=bool(srgb), applyMagma=False, computeMeanError=True
    )
    if m is None:
        return float(mean)
    return float(np.mean(np.asarray(err_map)[..., 0][m]))


def ssim(a: object, b: object, mask: object = None) -> float:
    """Mean structural similarity (1 = identical) via scikit-image, data range 1.0, all channels.

    Uses a 7x7 window, smaller (odd, at least 3) for tiny images.  Needs scikit-image (the ``metrics`` extra).

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    float
        The mean SSIM over the (selected) pixels.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
    ImportError
        Without scikit-image.
    """
    ra, rb = pair(a, b)
    return ssim_loaded(ra, rb, check_mask(mask, ra[0].shape[:2]))


def ssim_loaded(ra: Loaded, rb: Loaded, m: NDArray | None) -> float:
    try:
        from skimage.metrics import structural_similarity
    except ImportError as exc:
        raise ImportError(f"ssim needs scikit-image; {_EXTRA_HINT}") from exc
    fa, fb = to_float(*ra), to_float(*rb)
    if not (np.isfinite(fa).all() and np.isfinite(fb).all()):
        raise InvalidArgumentError("ssim: images must be finite")
    side = min(fa.shape[:2])
    win = min(7, side if side % 2 else side - 1)
    if win < 3:
        raise InvalidArgumentError(f"ssim: images must be at least 3x3; got {fa.shape[:2]}")
    value, smap = structural_similarity(fa, fb, data_range=1.0, channel_axis=2, win_size=win, full=True)
    if m is None:
        return float(value)
    return float(np.mean(smap.mean(axis=2)[m]))
