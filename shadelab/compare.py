"""Compare two images and say, with numbers, how far apart they are.

Everything here works on plain arrays and needs NumPy only (Pillow to read
and write PNG files); it never touches OpenGL.  The optional perceptual
metrics :func:`flip_mean` and :func:`ssim` import their packages when called.

Images
------
Every function takes anything :func:`load_image` accepts: a path to a PNG
(or any format Pillow reads) or a ``.npy`` file, a NumPy array, a Pillow
image, or an object with an ``.rgba`` array (a shadelab :class:`~shadelab.Frame`).
Values are compared on a ``0..1`` scale: uint8 is divided by 255, uint16 by
65535, floats are taken as they are.  Both images must have the same
``(H, W, C)`` shape.  Two integer images of the same kind are differenced in
integers first, so a one-LSB difference is exactly ``1/255`` and compares
equal to a threshold of ``1/255``; thresholds and tolerances also allow a
relative slack of 1e-9 so that ``k/255`` worked out from floats counts the
same (a zero threshold stays exact).

A ``mask`` is a boolean ``(H, W)`` array; metrics then count only the pixels
where it is True (a mask selecting nothing is an error, not a silent pass).
Per-pixel tests (``fraction_over``, ``neighborhood_compare``) take the largest
difference over the channels of a pixel.

NaN counts as equal to NaN and as infinitely far from any number.

Command line
------------
``python -m shadelab.compare A B [--out diff.png] [--metric NAME ...]
[--tolerance X] [--threshold X]`` (also ``shadelab compare``); see :func:`main`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from ._validate import is_number, not_a_number
from .errors import InvalidArgumentError

__all__ = [
    "DEFAULT_AMPLIFY",
    "DEFAULT_METRICS",
    "DEFAULT_THRESHOLD",
    "METRICS",
    "CompareResult",
    "NeighborhoodResult",
    "background_mask",
    "check_images",
    "compare_images",
    "diff_image",
    "edge_mask",
    "flip_mean",
    "fraction_over",
    "interior_mask",
    "load_image",
    "main",
    "max_abs",
    "mean_abs",
    "neighborhood_compare",
    "psnr",
    "rmse",
    "save_png",
    "ssim",
]

#: Per-pixel threshold used when none is given: two 8-bit steps.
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
# Loading
# --------------------------------------------------------------------------- #
def _describe(x: object) -> str:
    if isinstance(x, np.ndarray):
        return f"array of shape {x.shape} and dtype {x.dtype}"
    return type(x).__name__


def _read_file(path: Path, argname: str) -> NDArray:
    if not path.is_file():
        raise InvalidArgumentError(f"{argname}: no such file: {str(path)!r}")
    if path.suffix.lower() == ".npy":
        try:
            return np.load(path, allow_pickle=False)
        except Exception as exc:  # noqa: BLE001 - any unreadable file is bad input
            raise InvalidArgumentError(f"{argname}: cannot read {str(path)!r} as .npy: {exc}") from None
    try:
        from PIL import Image, UnidentifiedImageError
    except ImportError as exc:  # pragma: no cover - Pillow is a core dependency
        raise ImportError("reading image files needs Pillow: pip install pillow") from exc
    try:
        with Image.open(path) as im:
            im.load()
            return _pil_to_array(im)
    except (UnidentifiedImageError, OSError, SyntaxError) as exc:
        raise InvalidArgumentError(f"{argname}: cannot read {str(path)!r} as an image: {exc}") from None


def _pil_to_array(im: Any) -> NDArray:
    mode = im.mode
    if mode in ("L", "LA", "RGB", "RGBA", "F"):
        return np.asarray(im)
    if mode in ("I;16", "I;16L", "I;16B", "I;16N"):
        return np.asarray(im).astype(np.uint16)
    if mode == "I":
        arr = np.asarray(im)
        if arr.size and (arr.min() < 0 or arr.max() > 65535):
            raise InvalidArgumentError(f"image: 32-bit integer image with values outside 0..65535 (mode {mode!r})")
        return arr.astype(np.uint16)
    if mode == "1":
        return np.asarray(im.convert("L"))
    if mode in ("P", "PA"):
        has_alpha = mode == "PA" or "transparency" in im.info
        return np.asarray(im.convert("RGBA" if has_alpha else "RGB"))
    # CMYK, YCbCr, LAB, HSV, La, RGBa, RGBX ...: Pillow's own conversion.
    return np.asarray(im.convert("RGBA" if "A" in mode or "a" in mode else "RGB"))


def _is_pil(x: object) -> bool:
    mod = type(x).__module__ or ""
    return mod.startswith("PIL.") and hasattr(x, "mode") and hasattr(x, "getbands")


class _Loaded(tuple):
    """An image already through :func:`_as_raw`: ``(array, scale)``."""

    __slots__ = ()


def _as_raw(x: object, argname: str = "image") -> _Loaded:
    """``(array, scale)``: array (H, W, C) in its own dtype, and how to get to 0..1.

    The scale is 255/65535/1 for integer and bool images (divide to get 0..1), None for float images.
    """
    if isinstance(x, _Loaded):
        return x
    if isinstance(x, (str, Path)):
        arr = _read_file(Path(x), argname)
    elif _is_pil(x):
        arr = _pil_to_array(x)
    elif hasattr(x, "rgba") and not isinstance(x, np.ndarray):
        arr = np.asarray(x.rgba)
    elif isinstance(x, np.ndarray):
        arr = x
    else:
        raise InvalidArgumentError(
            f"{argname}: expected a path, a NumPy array, a Pillow image or a Frame; got {_describe(x)}"
        )
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[2] not in (1, 2, 3, 4):
        raise InvalidArgumentError(
            f"{argname}: expected an image of shape (H, W) or (H, W, C) with C in 1..4; got shape {arr.shape}"
        )
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise InvalidArgumentError(f"{argname}: empty image of shape {arr.shape}")
    if not arr.dtype.isnative:  # e.g. a big-endian uint16 or float .npy: the same values, native order
        arr = arr.astype(arr.dtype.newbyteorder("="))
    kind = arr.dtype.kind
    if arr.dtype == np.uint8:
        return _Loaded((arr, 255.0))
    if arr.dtype == np.uint16:
        return _Loaded((arr, 65535.0))
    if kind == "b":
        return _Loaded((arr.astype(np.uint8), 1.0))
    if kind == "f":
        return _Loaded((arr, None))
    raise InvalidArgumentError(
        f"{argname}: unsupported dtype {arr.dtype} (expected uint8, uint16, bool or float)"
    )


def _to_float(raw: NDArray, scale: float | None) -> NDArray[np.float64]:
    if scale is None:
        return raw.astype(np.float64, copy=True)
    return raw.astype(np.float64) / scale


def load_image(path_or_array: object) -> NDArray[np.float64]:
    """An image as a float64 ``(H, W, C)`` array on the ``0..1`` scale.

    Parameters
    ----------
    path_or_array : str, Path, ndarray, PIL.Image.Image or Frame
        A PNG (any Pillow format) or ``.npy`` file; a uint8 (divided by 255),
        uint16 (by 65535), bool or float (taken as is) array of shape
        ``(H, W)`` or ``(H, W, C)``; a Pillow image; or an object with an
        ``.rgba`` array such as a :class:`~shadelab.Frame`.

    Returns
    -------
    numpy.ndarray
        A new float64 ``(H, W, C)`` array (``C`` = 1 for a 2-D input).

    Raises
    ------
    InvalidArgumentError
        Missing or unreadable file, wrong shape, empty image or unsupported dtype.
    """
    raw, scale = _as_raw(path_or_array, "load_image")
    return _to_float(raw, scale)


def _pair(a: object, b: object) -> tuple[_Loaded, _Loaded]:
    ra = _as_raw(a, "a")
    rb = _as_raw(b, "b")
    if ra[0].shape != rb[0].shape:
        raise InvalidArgumentError(
            f"images differ in shape: a is {ra[0].shape} (H, W, C), b is {rb[0].shape}"
        )
    return ra, rb


def _absdiff(ra: tuple[NDArray, float | None], rb: tuple[NDArray, float | None]) -> NDArray[np.float64]:
    """|a - b| on the 0..1 scale, float64, same shape as the inputs."""
    (a, sa), (b, sb) = ra, rb
    if sa is not None and sa == sb:
        # Integers first: k LSB come out as exactly k / scale.
        return np.abs(a.astype(np.int32) - b.astype(np.int32)) / sa
    fa, fb = _to_float(a, sa), _to_float(b, sb)
    with np.errstate(invalid="ignore"):
        d = np.abs(fa - fb)
    nan_a, nan_b = np.isnan(fa), np.isnan(fb)
    d[(fa == fb) | (nan_a & nan_b)] = 0.0  # inf == inf and NaN "==" NaN
    d[np.isnan(d)] = np.inf  # exactly one side NaN
    return d


#: Thresholds and tolerances are compared with this relative slack, so that a
#: difference of k/255 worked out from floats (``a/255 - b/255``) still counts
#: as k/255; zero stays exact.
_REL_SLACK = 1e-9


def _over(d: NDArray, t: float) -> NDArray[np.bool_]:
    """``d > t`` allowing for rounding in how `d` was computed."""
    return d > t * (1.0 + _REL_SLACK)


def _check_mask(mask: object, hw: tuple[int, int], argname: str = "mask") -> NDArray[np.bool_] | None:
    if mask is None:
        return None
    m = np.asarray(mask)
    if m.dtype != np.bool_:
        raise InvalidArgumentError(
            f"{argname}: expected a boolean array of shape {hw}; got dtype {m.dtype} (use mask.astype(bool))"
        )
    if m.ndim == 3 and m.shape[2] == 1:
        m = m[:, :, 0]
    if m.shape != hw:
        raise InvalidArgumentError(f"{argname}: expected shape {hw} (the images' H, W); got {m.shape}")
    if not m.any():
        raise InvalidArgumentError(f"{argname}: selects no pixels, so nothing would be compared")
    return m


def _masked_values(d: NDArray, mask: NDArray | None) -> NDArray:
    """All channel values of the selected pixels, flattened."""
    return d.ravel() if mask is None else d[mask].ravel()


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
    ra, rb = _pair(a, b)
    m = _check_mask(mask, ra[0].shape[:2])
    return float(np.max(_masked_values(_absdiff(ra, rb), m)))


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
    ra, rb = _pair(a, b)
    m = _check_mask(mask, ra[0].shape[:2])
    return float(np.mean(_masked_values(_absdiff(ra, rb), m)))


def _mse(d: NDArray, m: NDArray | None) -> float:
    v = _masked_values(d, m)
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
    ra, rb = _pair(a, b)
    m = _check_mask(mask, ra[0].shape[:2])
    return math.sqrt(_mse(_absdiff(ra, rb), m))


def _psnr_from_mse(mse: float) -> float:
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
    ra, rb = _pair(a, b)
    m = _check_mask(mask, ra[0].shape[:2])
    return _psnr_from_mse(_mse(_absdiff(ra, rb), m))


def _check_threshold(threshold: object) -> float:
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
    t = _check_threshold(threshold)
    ra, rb = _pair(a, b)
    m = _check_mask(mask, ra[0].shape[:2])
    over = _over(_absdiff(ra, rb).max(axis=2), t)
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


_OFFSETS = tuple((dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1))


def _best_neighbour_diff(ra: _Loaded, rb: _Loaded) -> NDArray:
    """Per pixel of a: the smallest, over the 3x3 neighbourhood in b, of the largest channel difference."""
    a, sa = ra
    b, sb = rb
    h, w = a.shape[:2]
    # Edge padding repeats border pixels, which are already in the neighbourhood,
    # so it adds no candidate that is not really there.
    bp = np.pad(b, ((1, 1), (1, 1), (0, 0)), mode="edge")
    best = np.full((h, w), np.inf)
    for dy, dx in _OFFSETS:
        view = bp[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        np.minimum(best, _absdiff((a, sa), (view, sb)).max(axis=2), out=best)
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
    t = _check_threshold(threshold)
    ra, rb = _pair(a, b)
    return _neighborhood(ra, rb, t, _check_mask(mask, ra[0].shape[:2]))


def _neighborhood(ra: _Loaded, rb: _Loaded, t: float, m: NDArray | None) -> NeighborhoodResult:
    failed = _over(_best_neighbour_diff(ra, rb), t) | _over(_best_neighbour_diff(rb, ra), t)
    if m is not None:
        failed &= m
    n_pixels = int(m.sum()) if m is not None else failed.size
    n_failed = int(failed.sum())
    return NeighborhoodResult(n_failed == 0, failed, n_failed, n_pixels, t)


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
    raw, scale = _as_raw(img, "img")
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
        tol = _check_threshold(tolerance)
        with np.errstate(invalid="ignore"):
            return np.all(np.abs(_to_float(px, scale) - clear) <= tol * (1.0 + _REL_SLACK), axis=2)
    if scale is None:
        return np.all(px == clear.astype(raw.dtype), axis=2)
    target = np.floor(np.clip(clear, 0.0, 1.0) * scale + 0.5)
    return np.all(px == target, axis=2)


def _as_label_image(x: object, argname: str) -> NDArray:
    if _is_pil(x) or isinstance(x, (str, Path)) or (hasattr(x, "rgba") and not isinstance(x, np.ndarray)):
        return _as_raw(x, argname)[0]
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
    for dy, dx in _OFFSETS:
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
    ra, rb = _pair(a, b)
    d = _absdiff(ra, rb).max(axis=2)
    t = np.clip(d * amp, 0.0, 1.0)
    t = np.where(d > 0.0, np.maximum(t, _MIN_VISIBLE), 0.0)
    rgb = np.stack([np.clip(3.0 * t - k, 0.0, 1.0) for k in (0.0, 1.0, 2.0)], axis=2)
    return np.floor(rgb * 255.0 + 0.5).astype(np.uint8)


# --------------------------------------------------------------------------- #
# Optional perceptual metrics
# --------------------------------------------------------------------------- #
def _rgb_float32(raw: _Loaded) -> NDArray[np.float32]:
    f = _to_float(*raw)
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
    ra, rb = _pair(a, b)
    return _flip(ra, rb, _check_mask(mask, ra[0].shape[:2]), srgb=srgb, hdr=hdr)


def _flip(ra: _Loaded, rb: _Loaded, m: NDArray | None, *, srgb: bool = True, hdr: bool = False) -> float:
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
    ra, rb = _pair(a, b)
    return _ssim(ra, rb, _check_mask(mask, ra[0].shape[:2]))


def _ssim(ra: _Loaded, rb: _Loaded, m: NDArray | None) -> float:
    try:
        from skimage.metrics import structural_similarity
    except ImportError as exc:
        raise ImportError(f"ssim needs scikit-image; {_EXTRA_HINT}") from exc
    fa, fb = _to_float(*ra), _to_float(*rb)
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


# --------------------------------------------------------------------------- #
# All together
# --------------------------------------------------------------------------- #
def _check_metric_names(metrics: object) -> tuple[str, ...]:
    if isinstance(metrics, str):
        metrics = (metrics,)
    try:
        names: tuple[str, ...] = tuple(metrics)  # type: ignore[arg-type]
    except TypeError:
        raise InvalidArgumentError(f"metrics: expected a sequence of names from {METRICS}; got {metrics!r}") from None
    if not names:
        raise InvalidArgumentError("metrics: name at least one metric")
    for n in names:
        if n not in METRICS:
            raise InvalidArgumentError(f"metrics: unknown metric {n!r}; choose from {', '.join(METRICS)}")
    return names


def compare_images(a: object, b: object, *, metrics: Sequence[str] = DEFAULT_METRICS,
                   threshold: float = DEFAULT_THRESHOLD, mask: object = None) -> dict[str, float]:
    """The named metrics of two images: ``{"max_abs": ..., "rmse": ..., ...}``.

    `threshold` (0..1 scale) is the per-pixel threshold of ``fraction`` and
    ``neighborhood``.  Names are those in :data:`METRICS`.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    metrics : sequence of str, optional
        Names from :data:`METRICS`, in the order wanted.
    threshold : float, optional
        The per-pixel threshold of ``fraction`` and ``neighborhood``, >= 0, 0..1 scale.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    dict of str to float
        ``name -> value`` in the order of ``metrics``.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
        Or when a metric name is unknown or ``threshold`` is not a number >= 0.
    ImportError
        When ``flip`` or ``ssim`` is asked for without the ``metrics`` extra.
    """
    names = _check_metric_names(metrics)
    t = _check_threshold(threshold)
    ra, rb = _pair(a, b)
    m = _check_mask(mask, ra[0].shape[:2])
    return _compare(ra, rb, names, t, m)


def _compare(ra: _Loaded, rb: _Loaded, names: tuple[str, ...], t: float, m: NDArray | None) -> dict[str, float]:
    d = _absdiff(ra, rb)
    out: dict[str, float] = {}
    for n in names:
        if n == "max_abs":
            out[n] = float(np.max(_masked_values(d, m)))
        elif n == "mean_abs":
            out[n] = float(np.mean(_masked_values(d, m)))
        elif n == "rmse":
            out[n] = math.sqrt(_mse(d, m))
        elif n == "psnr":
            out[n] = _psnr_from_mse(_mse(d, m))
        elif n == "fraction":
            over = _over(d.max(axis=2), t)
            out[n] = float(np.mean(over if m is None else over[m]))
        elif n == "neighborhood":
            out[n] = _neighborhood(ra, rb, t, m).fraction_failed
        elif n == "flip":
            out[n] = _flip(ra, rb, m)
        elif n == "ssim":
            out[n] = _ssim(ra, rb, m)
    return out


def _default_tolerance(metric: str) -> float:
    return {"psnr": math.inf, "ssim": 1.0}.get(metric, 0.0)


def _within(metric: str, value: float, tolerance: float) -> bool:
    if math.isnan(value):
        return False
    slack = abs(tolerance) * _REL_SLACK if math.isfinite(tolerance) else 0.0
    return value >= tolerance - slack if metric in HIGHER_IS_BETTER else value <= tolerance + slack


@dataclass(frozen=True)
class CompareResult:
    """Metrics of two images judged against a tolerance (see :func:`check_images`).

    Attributes
    ----------
    metrics : dict
        ``name -> value`` in the order asked for.
    primary : str
        The metric the tolerance applies to (the first one asked for).
    tolerance : float
        Largest allowed value of `primary` (smallest, for ``psnr`` / ``ssim``).
    threshold : float
        Per-pixel threshold used by ``fraction`` / ``neighborhood``.
    passed : bool
        `primary` is within `tolerance`.
    shape : tuple
        ``(H, W, C)`` of the images.
    """

    metrics: dict[str, float]
    primary: str
    tolerance: float
    threshold: float
    passed: bool
    shape: tuple[int, int, int]

    def lines(self) -> list[str]:
        """``"name value"`` per metric, as the command line prints them.

        Returns
        -------
        list of str
            One line per metric, in order.
        """
        return [f"{k} {_fmt(v)}" for k, v in self.metrics.items()]

    def verdict(self) -> str:
        """The primary metric against the tolerance, one line.

        Returns
        -------
        str
            ``"PASS: ..."`` or ``"FAIL: ..."``.
        """
        v = self.metrics[self.primary]
        if self.passed:
            return f"PASS: {self.primary} {_fmt(v)} within tolerance {_fmt(self.tolerance)}"
        rel = "<" if self.primary in HIGHER_IS_BETTER else ">"
        return f"FAIL: {self.primary} {_fmt(v)} {rel} tolerance {_fmt(self.tolerance)}"

    def __str__(self) -> str:
        return "\n".join([*self.lines(), self.verdict()])

    def __bool__(self) -> bool:
        return self.passed


def _fmt(v: float) -> str:
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.10g}"


def check_images(a: object, b: object, *, metrics: Sequence[str] = DEFAULT_METRICS,
                 tolerance: float | None = None, threshold: float = DEFAULT_THRESHOLD,
                 mask: object = None) -> CompareResult:
    """:func:`compare_images` plus a verdict on the first metric.

    The tolerance is the largest allowed value of the first metric (for
    ``psnr`` and ``ssim``, the smallest).  Without one, the images must be
    equal: 0 for the error metrics, ``inf`` for psnr, 1 for ssim.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    metrics : sequence of str, optional
        Names from :data:`METRICS`, in the order wanted; the first is judged.
    tolerance : float, optional
        The largest allowed value of the first metric (the smallest for ``psnr`` and ``ssim``).
    threshold : float, optional
        The per-pixel threshold of ``fraction`` and ``neighborhood``, >= 0, 0..1 scale.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    CompareResult
        The metrics and the verdict (true when passed).

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
        Or when a metric name is unknown, ``threshold`` is not a number >= 0 or ``tolerance`` not a number.
    ImportError
        When ``flip`` or ``ssim`` is asked for without the ``metrics`` extra.
    """
    names = _check_metric_names(metrics)
    t = _check_threshold(threshold)
    ra, rb = _pair(a, b)
    values = _compare(ra, rb, names, t, _check_mask(mask, ra[0].shape[:2]))
    primary = names[0]
    if tolerance is None:
        tol = _default_tolerance(primary)
    else:
        if not is_number(tolerance):
            raise not_a_number("tolerance", "a number", tolerance)
        tol = float(tolerance)  # type: ignore[arg-type]
        if math.isnan(tol):
            raise InvalidArgumentError("tolerance: expected a number; got NaN")
    shape = cast("tuple[int, int, int]", tuple(int(s) for s in ra[0].shape))  # (H, W, C): _as_raw made it 3-D
    return CompareResult(values, primary, tol, t, _within(primary, values[primary], tol), shape)


def save_png(rgb: NDArray, path: str | Path) -> Path:
    """Write a uint8 (H, W[, C]) array as PNG, creating parent folders.

    Parameters
    ----------
    rgb : numpy.ndarray
        ``(H, W)``, ``(H, W, 3)`` or ``(H, W, 4)`` uint8.
    path : str or Path
        The file to write.

    Returns
    -------
    Path
        ``path``.
    """
    from PIL import Image

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.ascontiguousarray(rgb)).save(p, format="PNG")
    return p


# --------------------------------------------------------------------------- #
# Command line
# --------------------------------------------------------------------------- #
class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(message)


def _number(text: str) -> float:
    """A float, or a fraction such as ``2/255``."""
    try:
        if "/" in text:
            num, den = text.split("/", 1)
            return float(num) / float(den)
        return float(text)
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"expected a number such as 0.01 or 2/255; got {text!r}") from None


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="shadelab compare",
        description="Compare two images (PNG or .npy). Prints one metric per line; exits 0 when "
        "the first metric is within --tolerance, 1 when it is not, 2 on bad input.",
    )
    p.add_argument("a", help="reference image (PNG or .npy)")
    p.add_argument("b", help="image to check (PNG or .npy)")
    p.add_argument("--out", metavar="DIFF.png", help="write a false-colour difference image here")
    p.add_argument("--metric", action="append", choices=METRICS, metavar="NAME",
                   help=f"metric to print, repeatable; one of {', '.join(METRICS)} "
                   f"(default: {' '.join(DEFAULT_METRICS)}); --tolerance applies to the first")
    p.add_argument("--tolerance", type=_number, metavar="X",
                   help="largest allowed value of the first metric (smallest for psnr/ssim); "
                   "default: the images must be equal")
    p.add_argument("--threshold", type=_number, default=DEFAULT_THRESHOLD, metavar="X",
                   help="per-pixel threshold for fraction and neighborhood, 0..1 scale "
                   "(default 2/255)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``shadelab compare A B``: exit status 0 within tolerance, 1 over it, 2 on bad input.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``shadelab compare`` (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 within tolerance, 1 over it, 2 on bad input.
    """
    prog = "shadelab compare"
    try:
        args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    except _UsageError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    try:
        a, b = _as_raw(args.a, "A"), _as_raw(args.b, "B")
        result = check_images(a, b, metrics=tuple(args.metric or DEFAULT_METRICS),
                              tolerance=args.tolerance, threshold=args.threshold)
        if args.out:
            try:
                save_png(diff_image(a, b), args.out)
            except OSError as exc:
                raise InvalidArgumentError(f"--out: cannot write {args.out!r}: {exc.strerror or exc}") from None
    except (InvalidArgumentError, ImportError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    for line in result.lines():
        print(line)
    if not result.passed:
        print(result.verdict(), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover - exercised through a subprocess in the tests
    sys.exit(main())
