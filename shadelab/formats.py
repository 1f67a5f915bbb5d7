"""Target (and texel) formats: one descriptor per dtype, GL-free.

Everything that depends on *which* colour format a target has is decided here,
once: the moderngl dtype string, the NumPy readback dtype, the clamp the
target applies to what a shader writes, how a stored value is rounded (an
8-bit code; float16 rounded toward zero as llvmpipe stores blended half
floats), the shader ``#define`` switches and how an MSAA resolve averages
samples in the reference.  Adding a dtype is one :class:`PixelFormat` entry
in :data:`FORMATS`; no other module compares dtype names.

The public API keeps taking ``dtype="u1" | "f2" | "f4"`` strings; they are
looked up here with :func:`pixel_format` (the error names the argument).
Texture dtypes (``"u1"`` bytes, ``"f4"`` floats) use the same descriptors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidArgumentError

__all__ = ["PixelFormat", "FORMATS", "DTYPES", "U1", "F2", "F4", "HALF_MAX", "pixel_format", "to_half",
           "quantize_u8"]

_F = NDArray[np.float64]

#: The largest finite float16 (an "f2" target saturates there).
HALF_MAX = 65504.0


def to_half(x: ArrayLike) -> _F:
    """Values as a float16 target stores them: rounded toward zero to float16.

    That is how llvmpipe converts float32 to half (test_reference.py measures it).
    Finite values only (callers clamp to +-65504 first).

    Parameters
    ----------
    x : array_like
        Finite values within +-65504.

    Returns
    -------
    numpy.ndarray
        The stored values, as float64.
    """
    a = np.asarray(x, dtype=np.float64)
    h = a.astype(np.float16)                       # round to nearest even ...
    over = np.abs(h.astype(np.float64)) > np.abs(a)
    h = np.where(over, np.nextafter(h, np.float16(0)), h)   # ... then one step back toward zero
    return h.astype(np.float64)


def quantize_u8(a: ArrayLike) -> NDArray[np.uint8]:
    """Quantise to 8-bit codes: clamp to [0, 1], ``floor(x * 255 + 0.5)`` (NaN -> 0)."""
    f = np.nan_to_num(np.asarray(a, dtype=np.float64), nan=0.0)
    return np.floor(np.clip(f, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


@dataclass(frozen=True)
class PixelFormat:
    """One colour format: what a target (or texture) of this ``dtype`` is and does.

    Attributes
    ----------
    name : str
        The public dtype string (``"u1"``, ``"f2"``, ``"f4"``).
    gl_dtype : str
        moderngl's dtype string for the colour texture / renderbuffer.
    readback : numpy.dtype
        What :meth:`RenderTarget.read_rgba` returns.
    readback_gl_dtype : str
        moderngl's dtype string the pixels are read with (``readback``'s).
    clamp : (lo, hi) or None
        The range the target clamps written values to (NaN -> 0 for a normalised format).
    unorm8 : bool
        8-bit normalised codes (fixed-point blending, byte MSAA resolve, 8-bit filtering).
    half : bool
        Stored as float16, rounded toward zero (HALF_FLOAT_OUTPUT).
    """

    name: str
    gl_dtype: str
    readback: np.dtype
    readback_gl_dtype: str
    clamp: tuple[float, float] | None
    unorm8: bool = False
    half: bool = False
    description: str = ""

    @property
    def is_float(self) -> bool:
        """A float target (values may leave [0, 1]: HDR, NaN visible)."""
        return not self.unorm8

    def keeps_hdr(self, hdr: bool) -> bool:
        """Whether values above 1 survive to the target (a float target that asks for HDR)."""
        return self.is_float and bool(hdr)

    def shader_defines(self) -> dict[str, int]:
        """The ``#define`` switches this format sets in every shader variant."""
        return {"HALF_FLOAT_OUTPUT": int(self.half)}

    def clamp_output(self, rgba: ArrayLike) -> _F:
        """What the target stores before quantisation (float64)."""
        a = np.asarray(rgba, dtype=np.float64)
        if self.clamp is None:
            return a
        if self.unorm8:
            a = np.nan_to_num(a, nan=0.0)
        return np.clip(a, *self.clamp)

    def store(self, rgba: ArrayLike) -> _F:
        """What the target holds after a write, as float64.

        8-bit codes / 255, float16 rounded toward zero, or float32-as-is (no clamp: see :meth:`clamp_output`).
        """
        if self.unorm8:
            return quantize_u8(rgba).astype(np.float64) / 255.0
        if self.half:
            return to_half(rgba)
        return np.asarray(rgba, dtype=np.float64)

    def sample_value(self, stored: _F) -> _F:
        """A stored sample as the MSAA resolve sums it (bytes: exact integer codes)."""
        return np.rint(stored * 255.0) if self.unorm8 else stored

    def resolve(self, mean: _F) -> _F:
        """The resolve of the mean of :meth:`sample_value` s, as the target stores it (bytes: rounded)."""
        if self.unorm8:
            return np.floor(mean + 0.5) / 255.0
        return to_half(mean) if self.half else mean


U1 = PixelFormat("u1", "f1", np.dtype(np.uint8), "f1", (0.0, 1.0), unorm8=True, description="RGBA8 (unorm8)")
F2 = PixelFormat("f2", "f2", np.dtype(np.float32), "f4", (-HALF_MAX, HALF_MAX), half=True, description="RGBA16F")
F4 = PixelFormat("f4", "f4", np.dtype(np.float32), "f4", None, description="RGBA32F")

#: Every colour format by dtype name, in the order error messages list them.
FORMATS: dict[str, PixelFormat] = {f.name: f for f in (U1, F2, F4)}
#: The target dtype names.
DTYPES = tuple(FORMATS)


def pixel_format(dtype: Any, name: str = "dtype", allowed: tuple[str, ...] = DTYPES,
                 err: Callable[[str, str], Exception] | None = None) -> PixelFormat:
    """The :class:`PixelFormat` of ``dtype`` (a name or a PixelFormat).

    Raises
    ------
    InvalidArgumentError
        ``"<name>: expected one of 'u1', 'f2', 'f4', got ..."`` (``err(name, message)``
        builds another error type, e.g. a scene-file key path).
    """
    if isinstance(dtype, PixelFormat):
        dtype = dtype.name
    if isinstance(dtype, str) and dtype in allowed:
        return FORMATS[dtype]
    msg = f"expected one of {', '.join(map(repr, allowed))}, got {dtype!r}"
    if err is not None:
        raise err(name, msg)
    raise InvalidArgumentError(f"{name}: {msg}")
