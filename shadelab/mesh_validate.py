"""The checks a :class:`~shadelab.mesh.Mesh` runs on its arrays, and the float64 origin rule.

Every function raises :class:`~shadelab.errors.InvalidMeshError` (or
:class:`~shadelab.errors.InvalidArgumentError`) with a message naming the argument, what was
expected and what was given, and returns read-only C-contiguous arrays.  Split out of
``shadelab/mesh.py`` (issue 11); :mod:`shadelab.mesh` re-exports the public constants.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import MAX_COLOR, bytes_to_unit, integer_typed, is_number, not_a_number
from .errors import InvalidArgumentError, InvalidMeshError

__all__ = [
    "DEGENERATE_RTOL", "RECENTER_RATIO", "PrecisionWarning", "MAX_VERTICES", "MAX_TEXCOORD", "F32_MAX",
    "as_numeric_array", "first_row", "to_float32", "readonly", "check_rows", "validate_positions",
    "needs_origin", "place_positions", "validate_vectors", "check_max", "validate_colors",
    "validate_texcoords", "validate_indices", "check_rtol", "normalize_rows", "validate_mesh",
    "trusted_float32", "trusted_uint32",
]

#: Relative degeneracy threshold: a face with ``|(p1-p0) x (p2-p0)| <=
#: DEGENERATE_RTOL * L_max**2`` (its height below 1e-6 of its longest edge)
#: is degenerate.  Positions are float32 (relative precision 2**-24 ~ 6e-8),
#: so rounding the vertices of a face that thin can already tilt its normal
#: by degrees: its normal carries no information and is not used.
DEGENERATE_RTOL: float = 1e-6

#: A mesh whose bounding-box centre is more than ``RECENTER_RATIO`` times its
#: extent (the largest side of the box) from ``(0, 0, 0)`` is stored relative to
#: a float64 :attr:`Mesh.origin`: as float32 absolute coordinates it would keep
#: fewer than 24 - log2(1024) = 14 bits across its own size.
RECENTER_RATIO: float = 1024.0


class PrecisionWarning(UserWarning):
    """A mesh built with ``recenter=False`` whose float32 positions lose precision."""


F32_MAX = float(np.finfo(np.float32).max)
MAX_VERTICES = 2**32  # indices are uint32


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------

def as_numeric_array(name: str, value: ArrayLike) -> NDArray[Any]:
    """``np.asarray`` that turns conversion failures into :class:`InvalidMeshError`."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged lists, odd objects
        raise InvalidMeshError(f"{name}: could not convert to an array ({exc})") from None
    if arr.dtype.kind not in "iuf":  # an empty array too: a complex one would warn when cast
        kind = {"b": "booleans", "c": "complex numbers"}.get(arr.dtype.kind, str(arr.dtype))
        raise InvalidMeshError(f"{name}: expected real numbers, got {kind} (dtype {arr.dtype})")
    return arr


def first_row(mask: NDArray[np.bool_]) -> int:
    """The first row of *mask* (one row per vertex or triangle) holding a True value."""
    return int(np.flatnonzero(mask.reshape(len(mask), -1).any(axis=1))[0])


def to_float32(name: str, arr: NDArray[Any]) -> NDArray[np.float32]:
    """Cast to a fresh C-contiguous read-only float32 array, rejecting NaN/Inf.

    The finiteness check happens on the original values (``non-finite``) and
    again after the cast, so a finite float64 beyond the float32 range is
    reported instead of turning into ``inf``.
    """
    if arr.dtype.kind == "f":
        bad = ~np.isfinite(arr)
        if bad.any():
            raise InvalidMeshError(
                f"{name}: {int(bad.sum())} non-finite values (first at row {first_row(bad)})"
            )
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.array(arr, dtype=np.float32, order="C", copy=True)
    if out.size:
        bad = ~np.isfinite(out)
        if bad.any():
            raise InvalidMeshError(
                f"{name}: {int(bad.sum())} values exceed the float32 range "
                f"(|v| > {F32_MAX:.7g}) (first at row {first_row(bad)})"
            )
    out.flags.writeable = False
    return out


def readonly(arr: NDArray[Any]) -> NDArray[Any]:
    """A C-contiguous, read-only version of *arr* (a view where it already is contiguous)."""
    arr = np.ascontiguousarray(arr)
    arr.flags.writeable = False
    return arr


def check_rows(name: str, arr: NDArray[Any], n_vertices: int) -> None:
    """Raise :class:`InvalidMeshError` unless *arr* has one row per vertex."""
    if arr.shape[0] != n_vertices:
        raise InvalidMeshError(
            f"{name}: expected {n_vertices} rows to match positions, got {arr.shape[0]}"
        )


def validate_positions(value: ArrayLike) -> NDArray[Any]:
    """Positions as an (N, 3) real array (not yet float32; see :func:`place_positions`)."""
    arr = as_numeric_array("positions", value)
    if arr.size == 0 and arr.ndim == 1:
        arr = arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidMeshError(f"positions: expected shape (N, 3), got {arr.shape}")
    if arr.shape[0] > MAX_VERTICES:
        raise InvalidMeshError(
            f"positions: at most {MAX_VERTICES} vertices fit uint32 indices, got {arr.shape[0]}"
        )
    return arr


def needs_origin(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> bool:
    """The rule of :data:`RECENTER_RATIO`: the centre far from 0 relative to the extent."""
    centre = (lo + hi) * 0.5
    return bool(np.max(np.abs(centre)) > RECENTER_RATIO * float(np.max(hi - lo)))


def place_positions(
    arr: NDArray[Any], recenter: bool | None
) -> tuple[NDArray[np.float64] | None, NDArray[np.float32]]:
    """Split validated positions into a float64 origin (or None) and float32 offsets.

    The origin is the bounding-box centre rounded to a multiple of the power of two at
    or above the extent, so positions written out as ``origin + offsets`` (float64, exact)
    and read back give the same origin and the same offsets.
    """
    if recenter is not None and not isinstance(recenter, (bool, np.bool_)):
        raise InvalidArgumentError(f"recenter: expected True, False or None, got {recenter!r}")
    if arr.shape[0] == 0:
        return None, to_float32("positions", arr)
    if arr.dtype.kind == "f":
        bad = ~np.isfinite(arr)
        if bad.any():
            raise InvalidMeshError(
                f"positions: {int(bad.sum())} non-finite values (first at row {first_row(bad)})"
            )
    lo, hi = arr.min(axis=0).astype(np.float64), arr.max(axis=0).astype(np.float64)   # no float64 copy yet
    far = needs_origin(lo, hi)
    if recenter is False:
        if far:
            warnings.warn(
                "positions: the mesh's centre is more than RECENTER_RATIO times its extent from the "
                "origin, so float32 positions lose precision; pass recenter=None (the default) or "
                "True to store them relative to a float64 origin", PrecisionWarning, stacklevel=4)
        return None, to_float32("positions", arr)
    if not (far or recenter):
        return None, to_float32("positions", arr)
    centre = (lo + hi) * 0.5
    extent = float(np.max(hi - lo))
    if extent > 0.0:
        step = 2.0 ** math.ceil(math.log2(extent))
        origin = np.round(centre / step) * step
    else:
        origin = centre
    if not np.any(origin):
        return None, to_float32("positions", arr)
    origin = readonly(origin.astype(np.float64))
    return origin, to_float32("positions", np.asarray(arr, dtype=np.float64) - origin)


def validate_vectors(name: str, value: ArrayLike, n_vertices: int, width: int) -> NDArray[np.float32]:
    """A per-vertex (N, *width*) attribute as read-only float32."""
    arr = as_numeric_array(name, value)
    if arr.size == 0 and arr.ndim == 1:
        arr = arr.reshape(0, width)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InvalidMeshError(f"{name}: expected shape (N, {width}), got {arr.shape}")
    check_rows(name, arr, n_vertices)
    return to_float32(name, arr)


#: The largest texture coordinate magnitude: beyond 2**24 a float32 coordinate has no fractional
#: part left (a repeating texture cannot be sampled), and the GPU's texture-LOD derivatives of
#: far larger ones overflow to NaN.
MAX_TEXCOORD = float(2 ** 24)


def check_max(name: str, out: NDArray[np.float32], limit: float, what: str) -> None:
    """Raise :class:`InvalidMeshError` when a value of *out* exceeds *limit* in magnitude."""
    if out.size:
        m = float(np.max(np.abs(out)))
        if m > limit:
            first = first_row(np.abs(out) > limit)
            raise InvalidMeshError(f"{name}: expected {what} with |v| <= {limit:g}, got {m:g} (first at row {first})")


def validate_colors(value: ArrayLike, n_vertices: int) -> NDArray[np.float32]:
    """Vertex colours ((N, 3), (N, 4) or one colour; bytes scaled by 1/255) as (N, 4) float32."""
    arr = as_numeric_array("colors", value)
    integer = integer_typed(value)
    if arr.ndim == 1 and arr.shape[0] in (3, 4):  # one colour for every vertex
        arr = np.broadcast_to(arr, (n_vertices, arr.shape[0]))
    elif arr.size == 0 and arr.ndim == 1:
        arr = arr.reshape(0, 4)
    if arr.ndim != 2 or arr.shape[1] not in (3, 4):
        raise InvalidMeshError(f"colors: expected shape (N, 3) or (N, 4), got {arr.shape}")
    check_rows("colors", arr, n_vertices)
    if integer and arr.dtype.kind in "iu":  # byte colours (images, trimesh, XNA Color) -> 0..1
        arr = bytes_to_unit("colors", arr)
    out = to_float32("colors", arr)
    check_max("colors", out, MAX_COLOR, "colour components")
    if out.shape[1] == 3:
        out = np.concatenate([out, np.ones((out.shape[0], 1), np.float32)], axis=1)
        out.flags.writeable = False
    return out


def validate_texcoords(value: ArrayLike, n_vertices: int) -> NDArray[np.float32]:
    """Texture coordinates (N, 2) as float32, each within :data:`MAX_TEXCOORD`."""
    out = validate_vectors("texcoords", value, n_vertices, 2)
    check_max("texcoords", out, MAX_TEXCOORD, "texture coordinates")
    return out


def validate_indices(value: ArrayLike, n_vertices: int) -> NDArray[np.uint32]:
    """Triangle indices ((M, 3) or (3M,), any integer dtype) range-checked, as (M, 3) uint32."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:
        raise InvalidMeshError(f"indices: could not convert to an array ({exc})") from None
    if arr.size == 0:
        if arr.ndim == 1 or (arr.ndim == 2 and arr.shape[1] == 3):
            return readonly(np.zeros((0, 3), np.uint32))
    if arr.size and arr.dtype.kind not in "iu":
        raise InvalidMeshError(f"indices: expected integers, got {arr.dtype}")
    if arr.ndim == 1:
        if arr.shape[0] % 3:
            raise InvalidMeshError(
                f"indices: flat index count {arr.shape[0]} is not a multiple of 3"
            )
        arr = arr.reshape(-1, 3)
    elif arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidMeshError(f"indices: expected shape (M, 3) or (3M,), got {arr.shape}")

    # Range checks BEFORE the uint32 cast (which would wrap -1 to 4294967295).
    if arr.dtype == np.uint64:
        over = arr >= np.uint64(n_vertices)
        neg = np.zeros(arr.shape, bool)
    else:
        wide = arr.astype(np.int64, copy=False)
        neg = wide < 0
        over = wide >= n_vertices
    if neg.any():
        first = int(np.flatnonzero(neg)[0])
        tri, value_ = divmod(first, 3)[0], int(arr.flat[first])
        more = int(neg.sum())
        suffix = f" ({more} negative indices in all)" if more > 1 else ""
        raise InvalidMeshError(f"indices: negative value {value_} at triangle {tri}{suffix}")
    if over.any():
        first = int(np.flatnonzero(over)[0])
        tri, value_ = divmod(first, 3)[0], int(arr.flat[first])
        more = int(over.sum())
        suffix = f" ({more} out-of-range indices in all)" if more > 1 else ""
        raise InvalidMeshError(
            f"indices: value {value_} out of range [0, {n_vertices}) at triangle {tri}{suffix}"
        )
    out = np.array(arr, dtype=np.uint32, order="C", copy=True)
    out.flags.writeable = False
    return out


def check_rtol(rtol: float) -> float:
    """The degeneracy threshold *rtol* as a float, checked finite and >= 0."""
    if not is_number(rtol):
        raise not_a_number("rtol", "a finite number >= 0", rtol)
    r = float(rtol)  # type: ignore[arg-type]
    if not (math.isfinite(r) and r >= 0.0):
        raise InvalidArgumentError(f"rtol: expected a finite number >= 0, got {r}")
    return r


def normalize_rows(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit rows; rows of length zero stay zero."""
    length = np.linalg.norm(v, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(length > 0.0, v / np.where(length > 0.0, length, 1.0), 0.0)
    return out


def validate_mesh(
    positions: ArrayLike,
    indices: ArrayLike | None,
    normals: ArrayLike | None,
    colors: ArrayLike | None,
    texcoords: ArrayLike | None,
    name: str | None,
    recenter: bool | None,
) -> tuple[NDArray[np.float32], NDArray[np.uint32], NDArray[np.float32] | None, NDArray[np.float32] | None,
           NDArray[np.float32] | None, NDArray[np.float64] | None]:
    """Every argument of the :class:`~shadelab.mesh.Mesh` constructor checked and stored as it keeps them.

    Parameters
    ----------
    positions, indices, normals, colors, texcoords, name, recenter
        As the constructor's.

    Returns
    -------
    tuple
        ``(positions, indices, normals, colors, texcoords, origin)``: read-only float32 / uint32
        arrays (None for an absent attribute) and the float64 origin or None.

    Raises
    ------
    InvalidMeshError
        For an array that does not validate.
    InvalidArgumentError
        For a *name* that is not a str, or a bad *recenter*.
    """
    origin, pos = place_positions(validate_positions(positions), recenter)
    n = pos.shape[0]
    if indices is None:
        if n % 3:
            raise InvalidMeshError(
                "positions: with indices=None the positions are a triangle list, "
                f"so their count must be a multiple of 3, got {n}"
            )
        idx = readonly(np.arange(n, dtype=np.uint32).reshape(-1, 3))
    else:
        idx = validate_indices(indices, n)
    nrm = None if normals is None else validate_vectors("normals", normals, n, 3)
    col = None if colors is None else validate_colors(colors, n)
    tex = None if texcoords is None else validate_texcoords(texcoords, n)
    if name is not None and not isinstance(name, str):
        raise InvalidArgumentError(f"name: expected a str or None, got {type(name).__name__}")
    return pos, idx, nrm, col, tex, origin


def trusted_float32(a: NDArray[Any] | None) -> NDArray[np.float32] | None:
    """*a* as a read-only C-contiguous float32 array, shared when it is one already (None stays None)."""
    if a is None:
        return None
    if a.dtype != np.float32 or not a.flags.c_contiguous or a.flags.writeable:
        a = np.array(a, dtype=np.float32, order="C")
        a.flags.writeable = False
    return a


def trusted_uint32(idx: NDArray[Any]) -> NDArray[np.uint32]:
    """*idx* as a read-only C-contiguous uint32 array, shared when it is one already."""
    if idx.dtype != np.uint32 or not idx.flags.c_contiguous or idx.flags.writeable:
        idx = np.array(idx, dtype=np.uint32, order="C")
        idx.flags.writeable = False
    return idx
