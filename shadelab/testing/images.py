"""Loading images for comparison.

Paths (PNG, anything Pillow reads, ``.npy``), arrays, Pillow images and frames, each as its own
array and the scale to 0..1; the absolute difference and mask checks the metrics share.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidArgumentError

__all__ = ["load_image"]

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


def is_pil(x: object) -> bool:
    """Whether ``x`` is a PIL image (without importing PIL)."""
    mod = type(x).__module__ or ""
    return mod.startswith("PIL.") and hasattr(x, "mode") and hasattr(x, "getbands")


class Loaded(tuple):
    """An image already through :func:`as_raw`: ``(array, scale)``."""

    __slots__ = ()


def as_raw(x: object, argname: str = "image") -> Loaded:
    """``(array, scale)``: array (H, W, C) in its own dtype, and how to get to 0..1.

    The scale is 255/65535/1 for integer and bool images (divide to get 0..1), None for float images.
    """
    if isinstance(x, Loaded):
        return x
    if isinstance(x, (str, Path)):
        arr = _read_file(Path(x), argname)
    elif is_pil(x):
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
        return Loaded((arr, 255.0))
    if arr.dtype == np.uint16:
        return Loaded((arr, 65535.0))
    if kind == "b":
        return Loaded((arr.astype(np.uint8), 1.0))
    if kind == "f":
        return Loaded((arr, None))
    raise InvalidArgumentError(
        f"{argname}: unsupported dtype {arr.dtype} (expected uint8, uint16, bool or float)"
    )


def to_float(raw: NDArray, scale: float | None) -> NDArray[np.float64]:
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
    raw, scale = as_raw(path_or_array, "load_image")
    return to_float(raw, scale)


def pair(a: object, b: object) -> tuple[Loaded, Loaded]:
    ra = as_raw(a, "a")
    rb = as_raw(b, "b")
    if ra[0].shape != rb[0].shape:
        raise InvalidArgumentError(
            f"images differ in shape: a is {ra[0].shape} (H, W, C), b is {rb[0].shape}"
        )
    return ra, rb


def absdiff(ra: tuple[NDArray, float | None], rb: tuple[NDArray, float | None]) -> NDArray[np.float64]:
    """|a - b| on the 0..1 scale, float64, same shape as the inputs."""
    (a, sa), (b, sb) = ra, rb
    if sa is not None and sa == sb:
        # Integers first: k LSB come out as exactly k / scale.
        return np.abs(a.astype(np.int32) - b.astype(np.int32)) / sa
    fa, fb = to_float(a, sa), to_float(b, sb)
    with np.errstate(invalid="ignore"):
        d = np.abs(fa - fb)
    nan_a, nan_b = np.isnan(fa), np.isnan(fb)
    d[(fa == fb) | (nan_a & nan_b)] = 0.0  # inf == inf and NaN "==" NaN
    d[np.isnan(d)] = np.inf  # exactly one side NaN
    return d


#: Thresholds and tolerances are compared with this relative slack, so that a
#: difference of k/255 worked out from floats (``a/255 - b/255``) still counts
#: as k/255; zero stays exact.
REL_SLACK = 1e-9


def over_threshold(d: NDArray, t: float) -> NDArray[np.bool_]:
    """``d > t`` allowing for rounding in how `d` was computed."""
    return d > t * (1.0 + REL_SLACK)


def check_mask(mask: object, hw: tuple[int, int], argname: str = "mask") -> NDArray[np.bool_] | None:
    """``mask`` as a boolean (H, W) array for images of size ``hw`` (None stays None); a clear error otherwise."""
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


def masked_values(d: NDArray, mask: NDArray | None) -> NDArray:
    """All channel values of the selected pixels, flattened."""
    return d.ravel() if mask is None else d[mask].ravel()
