"""Triangle meshes as validated, immutable numpy arrays (no GL code here).

A :class:`Mesh` holds per-vertex attributes and a triangle index list.  It is
validated once, on construction, so that bad input fails with a message that
names the argument, the expected shape and what was given -- long before any
draw call (moderngl would draw out-of-range indices silently).  The renderer
uploads the arrays as they are:

=============  ===========  =========  =======================================
attribute      shape        dtype      GLSL
=============  ===========  =========  =======================================
``positions``  ``(N, 3)``   float32    ``in vec3 in_position``
``normals``    ``(N, 3)``   float32    ``in vec3 in_normal``   (optional)
``colors``     ``(N, 4)``   float32    ``in vec4 in_color``    (optional)
``texcoords``  ``(N, 2)``   float32    ``in vec2 in_texcoord`` (optional)
``indices``    ``(M, 3)``   uint32     index buffer
=============  ===========  =========  =======================================

Every stored array is C-contiguous and read-only, so a mesh is immutable and
may be cached (for example its GL buffers, keyed on the mesh object).  All
"modifying" methods return a new mesh that shares the unchanged arrays.

Conventions (``docs/CONVENTIONS.md``): right-handed, counter-clockwise front
faces, normals point outwards.  Matrices are 4x4 in the row-vector convention,
``p' = [x, y, z, 1] @ M``.

Geometry
--------
For a triangle ``p0 p1 p2`` the face normal is the cross product of its edges,
computed in float64 after subtracting ``p0`` (so that coordinates far from the
origin keep their accuracy)::

    c = (p1 - p0) x (p2 - p0),    |c| = 2 * area,    n_f = c / |c|

A face is *degenerate* when ``|c| <= rtol * L_max**2`` (``L_max`` its longest
edge, :data:`DEGENERATE_RTOL` by default) -- collinear or repeated vertices and
slivers whose height is below ``rtol`` times their longest edge.  Degenerate
faces get a zero normal and contribute nothing to vertex normals.
"""

from __future__ import annotations

import math
import os
import warnings
from typing import Any, Iterable, Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import MAX_COLOR, bytes_to_unit, integer_typed, is_number, not_a_number, number_array
from .errors import InvalidArgumentError, InvalidMeshError

__all__ = [
    "Mesh",
    "DEGENERATE_RTOL",
    "WEIGHTINGS",
    "ATTRIBUTES",
    "FALLBACK_NORMAL",
    "RECENTER_RATIO",
    "PrecisionWarning",
]

#: Relative degeneracy threshold: a face with ``|(p1-p0) x (p2-p0)| <=
#: DEGENERATE_RTOL * L_max**2`` (its height below 1e-6 of its longest edge)
#: is degenerate.  Positions are float32 (relative precision 2**-24 ~ 6e-8),
#: so rounding the vertices of a face that thin can already tilt its normal
#: by degrees: its normal carries no information and is not used.
DEGENERATE_RTOL: float = 1e-6

#: The vertex-normal weightings :meth:`Mesh.compute_vertex_normals` accepts.
WEIGHTINGS: tuple[str, ...] = ("mean", "area", "angle")

#: Names of the attributes a mesh may hold, in the order ``Mesh.attributes``
#: lists them.
ATTRIBUTES: tuple[str, ...] = ("position", "normal", "color", "texcoord")

#: The last-resort normal of :meth:`Mesh.compute_vertex_normals`.
FALLBACK_NORMAL: tuple[float, float, float] = (0.0, 0.0, 1.0)

#: A mesh whose bounding-box centre is more than ``RECENTER_RATIO`` times its
#: extent (the largest side of the box) from ``(0, 0, 0)`` is stored relative to
#: a float64 :attr:`Mesh.origin`: as float32 absolute coordinates it would keep
#: fewer than 24 - log2(1024) = 14 bits across its own size.
RECENTER_RATIO: float = 1024.0


class PrecisionWarning(UserWarning):
    """A mesh built with ``recenter=False`` whose float32 positions lose precision."""


_PLURALS = {"positions": "position", "normals": "normal", "colors": "color", "texcoords": "texcoord"}
_F32_MAX = float(np.finfo(np.float32).max)
_MAX_VERTICES = 2**32  # indices are uint32


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------

def _as_numeric_array(name: str, value: ArrayLike) -> NDArray[Any]:
    """``np.asarray`` that turns conversion failures into :class:`InvalidMeshError`."""
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged lists, odd objects
        raise InvalidMeshError(f"{name}: could not convert to an array ({exc})") from None
    if arr.dtype.kind not in "iuf":  # an empty array too: a complex one would warn when cast
        kind = {"b": "booleans", "c": "complex numbers"}.get(arr.dtype.kind, str(arr.dtype))
        raise InvalidMeshError(f"{name}: expected real numbers, got {kind} (dtype {arr.dtype})")
    return arr


def _first_row(mask: NDArray[np.bool_]) -> int:
    return int(np.flatnonzero(mask.reshape(len(mask), -1).any(axis=1))[0])


def _to_float32(name: str, arr: NDArray[Any]) -> NDArray[np.float32]:
    """Cast to a fresh C-contiguous read-only float32 array, rejecting NaN/Inf.

    The finiteness check happens on the original values (``non-finite``) and
    again after the cast, so a finite float64 beyond the float32 range is
    reported instead of turning into ``inf``.
    """
    if arr.dtype.kind == "f":
        bad = ~np.isfinite(arr)
        if bad.any():
            raise InvalidMeshError(
                f"{name}: {int(bad.sum())} non-finite values (first at row {_first_row(bad)})"
            )
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.array(arr, dtype=np.float32, order="C", copy=True)
    if out.size:
        bad = ~np.isfinite(out)
        if bad.any():
            raise InvalidMeshError(
                f"{name}: {int(bad.sum())} values exceed the float32 range "
                f"(|v| > {_F32_MAX:.7g}) (first at row {_first_row(bad)})"
            )
    out.flags.writeable = False
    return out


def _readonly(arr: NDArray[Any]) -> NDArray[Any]:
    arr = np.ascontiguousarray(arr)
    arr.flags.writeable = False
    return arr


def _check_rows(name: str, arr: NDArray[Any], n_vertices: int) -> None:
    if arr.shape[0] != n_vertices:
        raise InvalidMeshError(
            f"{name}: expected {n_vertices} rows to match positions, got {arr.shape[0]}"
        )


def _validate_positions(value: ArrayLike) -> NDArray[Any]:
    arr = _as_numeric_array("positions", value)
    if arr.size == 0 and arr.ndim == 1:
        arr = arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InvalidMeshError(f"positions: expected shape (N, 3), got {arr.shape}")
    if arr.shape[0] > _MAX_VERTICES:
        raise InvalidMeshError(
            f"positions: at most {_MAX_VERTICES} vertices fit uint32 indices, got {arr.shape[0]}"
        )
    return arr


def _needs_origin(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> bool:
    """The rule of :data:`RECENTER_RATIO`: the centre far from 0 relative to the extent."""
    centre = (lo + hi) * 0.5
    return bool(np.max(np.abs(centre)) > RECENTER_RATIO * float(np.max(hi - lo)))


def _place(arr: NDArray[Any], recenter: bool | None) -> tuple[NDArray[np.float64] | None, NDArray[np.float32]]:
    """Split validated positions into a float64 origin (or None) and float32 offsets.

    The origin is the bounding-box centre rounded to a multiple of the power of two at
    or above the extent, so positions written out as ``origin + offsets`` (float64, exact)
    and read back give the same origin and the same offsets.
    """
    if recenter is not None and not isinstance(recenter, (bool, np.bool_)):
        raise InvalidArgumentError(f"recenter: expected True, False or None, got {recenter!r}")
    if arr.shape[0] == 0:
        return None, _to_float32("positions", arr)
    if arr.dtype.kind == "f":
        bad = ~np.isfinite(arr)
        if bad.any():
            raise InvalidMeshError(
                f"positions: {int(bad.sum())} non-finite values (first at row {_first_row(bad)})"
            )
    lo, hi = arr.min(axis=0).astype(np.float64), arr.max(axis=0).astype(np.float64)   # no float64 copy yet
    far = _needs_origin(lo, hi)
    if recenter is False:
        if far:
            warnings.warn(
                "positions: the mesh's centre is more than RECENTER_RATIO times its extent from the "
                "origin, so float32 positions lose precision; pass recenter=None (the default) or "
                "True to store them relative to a float64 origin", PrecisionWarning, stacklevel=4)
        return None, _to_float32("positions", arr)
    if not (far or recenter):
        return None, _to_float32("positions", arr)
    centre = (lo + hi) * 0.5
    extent = float(np.max(hi - lo))
    if extent > 0.0:
        step = 2.0 ** math.ceil(math.log2(extent))
        origin = np.round(centre / step) * step
    else:
        origin = centre
    if not np.any(origin):
        return None, _to_float32("positions", arr)
    origin = _readonly(origin.astype(np.float64))
    return origin, _to_float32("positions", np.asarray(arr, dtype=np.float64) - origin)


def _validate_vectors(name: str, value: ArrayLike, n_vertices: int, width: int) -> NDArray[np.float32]:
    arr = _as_numeric_array(name, value)
    if arr.size == 0 and arr.ndim == 1:
        arr = arr.reshape(0, width)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InvalidMeshError(f"{name}: expected shape (N, {width}), got {arr.shape}")
    _check_rows(name, arr, n_vertices)
    return _to_float32(name, arr)


#: The largest texture coordinate magnitude: beyond 2**24 a float32 coordinate has no fractional
#: part left (a repeating texture cannot be sampled), and the GPU's texture-LOD derivatives of
#: far larger ones overflow to NaN.
MAX_TEXCOORD = float(2 ** 24)


def _check_max(name: str, out: NDArray[np.float32], limit: float, what: str) -> None:
    if out.size:
        m = float(np.max(np.abs(out)))
        if m > limit:
            first = _first_row(np.abs(out) > limit)
            raise InvalidMeshError(f"{name}: expected {what} with |v| <= {limit:g}, got {m:g} (first at row {first})")


def _validate_colors(value: ArrayLike, n_vertices: int) -> NDArray[np.float32]:
    arr = _as_numeric_array("colors", value)
    integer = integer_typed(value)
    if arr.ndim == 1 and arr.shape[0] in (3, 4):  # one colour for every vertex
        arr = np.broadcast_to(arr, (n_vertices, arr.shape[0]))
    elif arr.size == 0 and arr.ndim == 1:
        arr = arr.reshape(0, 4)
    if arr.ndim != 2 or arr.shape[1] not in (3, 4):
        raise InvalidMeshError(f"colors: expected shape (N, 3) or (N, 4), got {arr.shape}")
    _check_rows("colors", arr, n_vertices)
    if integer and arr.dtype.kind in "iu":  # byte colours (images, trimesh, XNA Color) -> 0..1
        arr = bytes_to_unit("colors", arr)
    out = _to_float32("colors", arr)
    _check_max("colors", out, MAX_COLOR, "colour components")
    if out.shape[1] == 3:
        out = np.concatenate([out, np.ones((out.shape[0], 1), np.float32)], axis=1)
        out.flags.writeable = False
    return out


def _validate_texcoords(value: ArrayLike, n_vertices: int) -> NDArray[np.float32]:
    out = _validate_vectors("texcoords", value, n_vertices, 2)
    _check_max("texcoords", out, MAX_TEXCOORD, "texture coordinates")
    return out


def _validate_indices(value: ArrayLike, n_vertices: int) -> NDArray[np.uint32]:
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:
        raise InvalidMeshError(f"indices: could not convert to an array ({exc})") from None
    if arr.size == 0:
        if arr.ndim == 1 or (arr.ndim == 2 and arr.shape[1] == 3):
            return _readonly(np.zeros((0, 3), np.uint32))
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


def _check_rtol(rtol: float) -> float:
    if not is_number(rtol):
        raise not_a_number("rtol", "a finite number >= 0", rtol)
    r = float(rtol)  # type: ignore[arg-type]
    if not (math.isfinite(r) and r >= 0.0):
        raise InvalidArgumentError(f"rtol: expected a finite number >= 0, got {r}")
    return r


def _normalize_rows(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit rows; rows of length zero stay zero."""
    length = np.linalg.norm(v, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(length > 0.0, v / np.where(length > 0.0, length, 1.0), 0.0)
    return out


def _attr_name(attr: str) -> str:
    if not isinstance(attr, str):
        raise InvalidArgumentError(f"attr: expected one of {ATTRIBUTES[1:]}, got {attr!r}")
    name = _PLURALS.get(attr, attr)
    if name not in ATTRIBUTES:
        raise InvalidArgumentError(f"attr: expected one of {ATTRIBUTES[1:]}, got {attr!r}")
    return name


# --------------------------------------------------------------------------
# Mesh
# --------------------------------------------------------------------------

class Mesh:
    """An immutable, validated triangle mesh.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Vertex positions.  Stored as C-contiguous float32.
    indices : array_like of int, shape (M, 3) or (3M,), optional
        Triangle vertex indices, counter-clockwise seen from the front.  Any
        integer dtype (and lists) is accepted; values are range-checked in
        int64 first, then stored as uint32.  ``None`` means *positions* is a
        triangle list: ``N`` must be a multiple of 3 and
        ``indices = arange(N).reshape(-1, 3)``.
    normals : array_like, shape (N, 3), optional
        Vertex normals, used as given (not renormalised; the shaders
        normalise).  Stored as float32.
    colors : array_like, shape (N, 3) or (N, 4), or a single (3,) / (4,) colour, optional
        Linear vertex colours.  RGB gets alpha 1 appended; a single colour is
        repeated for every vertex; a ``uint8`` array is scaled by 1/255 (byte
        colours, as XNA's ``Color``); any other dtype is taken as 0..1 floats
        (HDR above 1 allowed).  Stored as (N, 4) float32.
    texcoords : array_like, shape (N, 2), optional
        Texture coordinates ``(u, v)``, ``v`` up (OpenGL/OBJ convention:
        ``v = 0`` is the bottom row of the image).  Stored as float32.
    name : str, optional
        A label shown in ``repr``.
    recenter : bool or None, optional
        Coordinates far from the origin: with ``None`` (the default) a mesh whose
        bounding-box centre is more than :data:`RECENTER_RATIO` (1024) times its
        extent from ``(0, 0, 0)`` is stored as a float64 :attr:`origin` plus
        float32 :attr:`positions` relative to it, so that, say, a unit sphere at
        (5e6, 4e6, 0) keeps all of its vertices distinct (as float32 absolute
        coordinates 642 vertices collapse to 5 distinct x values).  ``True``
        always stores it so, ``False`` never (with a :class:`PrecisionWarning`
        where the rule would have).  The renderer folds the origin into
        ``world @ view`` in float64, and the reference uses the float64
        positions, so a scene 1e7 from the origin renders as it does at 0.

    Raises
    ------
    InvalidMeshError
        For a wrong shape, a row count that does not match ``positions``,
        NaN/Inf (or float32 overflow), non-integer, negative or out-of-range
        indices.  The message names the argument, what was expected and what
        was given.

    Notes
    -----
    The stored arrays are copies of the input (never views of it) and are
    read-only, so neither the caller nor the renderer can change a mesh after
    it was validated.  An empty mesh (0 vertices, 0 triangles) is allowed.
    """

    # __weakref__: renderers key GL buffers on the mesh and free them when it dies.
    __slots__ = ("_positions", "_normals", "_colors", "_texcoords", "_indices", "_name", "_origin", "__weakref__")

    def __init__(
        self,
        positions: ArrayLike,
        indices: ArrayLike | None = None,
        normals: ArrayLike | None = None,
        colors: ArrayLike | None = None,
        texcoords: ArrayLike | None = None,
        name: str | None = None,
        recenter: bool | None = None,
    ) -> None:
        origin, pos = _place(_validate_positions(positions), recenter)
        n = pos.shape[0]
        if indices is None:
            if n % 3:
                raise InvalidMeshError(
                    "positions: with indices=None the positions are a triangle list, "
                    f"so their count must be a multiple of 3, got {n}"
                )
            idx = _readonly(np.arange(n, dtype=np.uint32).reshape(-1, 3))
        else:
            idx = _validate_indices(indices, n)
        nrm = None if normals is None else _validate_vectors("normals", normals, n, 3)
        col = None if colors is None else _validate_colors(colors, n)
        tex = None if texcoords is None else _validate_texcoords(texcoords, n)
        if name is not None and not isinstance(name, str):
            raise InvalidArgumentError(f"name: expected a str or None, got {type(name).__name__}")
        self._set(pos, idx, nrm, col, tex, name, origin)

    def _set(
        self,
        positions: NDArray[np.float32],
        indices: NDArray[np.uint32],
        normals: NDArray[np.float32] | None,
        colors: NDArray[np.float32] | None,
        texcoords: NDArray[np.float32] | None,
        name: str | None,
        origin: NDArray[np.float64] | None = None,
    ) -> None:
        self._positions = positions
        self._origin = origin
        self._indices = indices
        self._normals = normals
        self._colors = colors
        self._texcoords = texcoords
        self._name = name

    @classmethod
    def _trusted(
        cls,
        positions: NDArray[Any],
        indices: NDArray[Any],
        normals: NDArray[Any] | None = None,
        colors: NDArray[Any] | None = None,
        texcoords: NDArray[Any] | None = None,
        name: str | None = None,
        origin: NDArray[np.float64] | None = None,
    ) -> "Mesh":
        """Build from arrays already known valid (shares read-only ones, no checks)."""

        def f32(a: NDArray[Any] | None) -> NDArray[np.float32] | None:
            if a is None:
                return None
            if a.dtype != np.float32 or not a.flags.c_contiguous or a.flags.writeable:
                a = np.array(a, dtype=np.float32, order="C")
                a.flags.writeable = False
            return a

        idx = indices
        if idx.dtype != np.uint32 or not idx.flags.c_contiguous or idx.flags.writeable:
            idx = np.array(idx, dtype=np.uint32, order="C")
            idx.flags.writeable = False
        mesh = cls.__new__(cls)
        mesh._set(f32(positions), idx, f32(normals), f32(colors), f32(texcoords), name, origin)  # type: ignore[arg-type]
        return mesh

    def _replace(self, **changes: Any) -> "Mesh":
        fields: dict[str, Any] = dict(
            positions=self._positions,
            indices=self._indices,
            normals=self._normals,
            colors=self._colors,
            texcoords=self._texcoords,
            name=self._name,
            origin=self._origin,
        )
        fields.update(changes)
        return Mesh._trusted(**fields)

    # ---------------------------------------------------------------- properties
    @property
    def positions(self) -> NDArray[np.float32]:
        """(N, 3) float32 vertex positions relative to :attr:`origin` (read-only).

        What the GPU receives.  For a mesh stored without an origin (the usual
        case) these are the positions themselves.
        """
        return self._positions

    @property
    def origin(self) -> NDArray[np.float64]:
        """The float64 point :attr:`positions` are relative to; ``(0, 0, 0)`` unless recentred."""
        return np.zeros(3) if self._origin is None else self._origin.copy()

    @property
    def recentered(self) -> bool:
        """Whether the mesh is stored relative to a non-zero float64 :attr:`origin`."""
        return self._origin is not None

    @property
    def absolute_positions(self) -> NDArray[np.float64]:
        """(N, 3) float64 positions, ``origin + positions``."""
        p = self._positions.astype(np.float64)
        return p if self._origin is None else p + self._origin

    @property
    def normals(self) -> NDArray[np.float32] | None:
        """(N, 3) float32 vertex normals (read-only), or ``None``."""
        return self._normals

    @property
    def colors(self) -> NDArray[np.float32] | None:
        """(N, 4) float32 linear RGBA vertex colours (read-only), or ``None``."""
        return self._colors

    @property
    def texcoords(self) -> NDArray[np.float32] | None:
        """(N, 2) float32 texture coordinates (read-only), or ``None``."""
        return self._texcoords

    @property
    def indices(self) -> NDArray[np.uint32]:
        """(M, 3) uint32 triangle indices (read-only), CCW front faces."""
        return self._indices

    @property
    def name(self) -> str | None:
        """The mesh's label, or ``None``."""
        return self._name

    @property
    def n_vertices(self) -> int:
        """Number of vertices ``N``."""
        return int(self._positions.shape[0])

    @property
    def n_triangles(self) -> int:
        """Number of triangles ``M``."""
        return int(self._indices.shape[0])

    @property
    def has_normals(self) -> bool:
        """Whether the mesh carries vertex normals."""
        return self._normals is not None

    @property
    def has_colors(self) -> bool:
        """Whether the mesh carries vertex colours."""
        return self._colors is not None

    @property
    def has_texcoords(self) -> bool:
        """Whether the mesh carries texture coordinates."""
        return self._texcoords is not None

    @property
    def attributes(self) -> tuple[str, ...]:
        """Names of the attributes present, in the order of :data:`ATTRIBUTES`.

        For example ``("position", "normal", "color")``.  ``"position"`` is
        always first.
        """
        present = (True, self.has_normals, self.has_colors, self.has_texcoords)
        return tuple(a for a, p in zip(ATTRIBUTES, present, strict=True) if p)

    @property
    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Axis-aligned bounding box ``(min_xyz, max_xyz)`` of all vertices, float64.

        An empty mesh has the bounds ``((0, 0, 0), (0, 0, 0))``.
        """
        if self.n_vertices == 0:
            return np.zeros(3), np.zeros(3)
        lo = self._positions.min(axis=0).astype(np.float64)
        hi = self._positions.max(axis=0).astype(np.float64)
        if self._origin is not None:
            lo, hi = lo + self._origin, hi + self._origin
        return lo, hi

    @property
    def centroid(self) -> NDArray[np.float64]:
        """Mean of all vertex positions (float64); ``(0, 0, 0)`` for an empty mesh."""
        if self.n_vertices == 0:
            return np.zeros(3)
        c = self._positions.mean(axis=0, dtype=np.float64)
        return c if self._origin is None else c + self._origin

    def __repr__(self) -> str:
        label = f"{self._name!r}, " if self._name is not None else ""
        at = "" if self._origin is None else f", origin={self._origin.tolist()}"
        return (
            f"Mesh({label}n_vertices={self.n_vertices}, n_triangles={self.n_triangles}, "
            f"attributes={self.attributes}{at})"
        )

    # ---------------------------------------------------------------- face geometry
    def _corners(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Float64 corners ``p0`` and the edge vectors ``e1 = p1 - p0``, ``e2 = p2 - p0``."""
        p = self._positions
        i = self._indices
        p0 = p[i[:, 0]].astype(np.float64)
        e1 = p[i[:, 1]].astype(np.float64) - p0
        e2 = p[i[:, 2]].astype(np.float64) - p0
        return p0, e1, e2

    def _cross_and_degenerate(
        self, rtol: float
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
        """Raw cross products, the degenerate mask, and the edges e1, e2 (float64)."""
        _, e1, e2 = self._corners()
        cross = np.cross(e1, e2)
        c2 = np.einsum("ij,ij->i", cross, cross)
        e3 = e2 - e1
        lmax2 = np.maximum.reduce(
            [np.einsum("ij,ij->i", e, e) for e in (e1, e2, e3)]
        ) if len(e1) else np.zeros(0)
        # |c| <= rtol * L^2  <=>  |c|^2 <= rtol^2 * L^4  (also catches |c| == 0)
        degenerate = (c2 <= (rtol * lmax2) ** 2) | (c2 == 0.0)
        return cross, degenerate, e1, e2

    def degenerate_faces(self, rtol: float = DEGENERATE_RTOL) -> NDArray[np.bool_]:
        """Boolean mask (M,) of degenerate triangles.

        A triangle is degenerate when ``|(p1 - p0) x (p2 - p0)| <= rtol * L_max**2``
        with ``L_max`` its longest edge, i.e. its height over the longest edge
        is at most ``rtol`` times that edge (collinear or repeated vertices,
        slivers).  See :data:`DEGENERATE_RTOL`.

        Parameters
        ----------
        rtol : float, optional
            The relative height below which a triangle is degenerate.

        Returns
        -------
        numpy.ndarray
            (M,) bool, True for a degenerate triangle.
        """
        return self._cross_and_degenerate(_check_rtol(rtol))[1]

    def face_normals(self, normalize: bool = True, rtol: float = DEGENERATE_RTOL) -> NDArray[np.float64]:
        """Face normals (M, 3), float64.

        ``n = (p1 - p0) x (p2 - p0)``, computed in float64 after subtracting
        ``p0``; it points to the side from which ``p0 p1 p2`` is
        counter-clockwise (the front, outwards for a closed mesh).

        Parameters
        ----------
        normalize : bool
            ``True``: unit normals ``n / |n|``.  ``False``: the raw cross
            product, whose length is twice the triangle's area.
        rtol : float
            Degeneracy threshold (see :meth:`degenerate_faces`).  Degenerate
            faces get a zero normal in both modes.

        Returns
        -------
        numpy.ndarray
            (M, 3) float64 (zero for degenerate faces).
        """
        cross, degenerate, _, _ = self._cross_and_degenerate(_check_rtol(rtol))
        out = _normalize_rows(cross) if normalize else cross
        out[degenerate] = 0.0
        return out

    def face_areas(self) -> NDArray[np.float64]:
        """Triangle areas (M,), float64: ``|(p1 - p0) x (p2 - p0)| / 2``.

        Returns
        -------
        numpy.ndarray
            (M,) float64.
        """
        _, e1, e2 = self._corners()
        return 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)

    # ---------------------------------------------------------------- vertex normals
    def compute_vertex_normals(
        self,
        weighting: Literal["mean", "area", "angle"] = "mean",
        rtol: float = DEGENERATE_RTOL,
    ) -> "Mesh":
        """Return a copy with smooth vertex normals computed from the faces.

        For each vertex ``v`` the normal is ``normalize(sum_f w_f * n_f)`` over
        the non-degenerate faces ``f`` that use ``v``, ``n_f`` the unit face
        normal and the weight ``w_f``:

        ``"mean"`` (default, the course's formula)
            ``w_f = 1``: ``v_n = normalize((n_0 + ... + n_{k-1}) / k)``, e.g.
            ``(n_0 + n_1 + n_2) / 3`` for three faces (dividing by ``k`` does
            not change the direction).  Note that it counts *triangles*: a quad
            split in two counts twice at the ends of its diagonal.
        ``"area"``
            ``w_f = |c_f| = 2 * area_f``, i.e. the sum of the unnormalised
            cross products ``c_f = (p1 - p0) x (p2 - p0)``.
        ``"angle"``
            ``w_f`` = the interior angle of ``f`` at ``v``,
            ``atan2(|c_f|, a . b)`` for the two edges ``a``, ``b`` leaving ``v``
            (independent of how a polygon is triangulated).

        Degenerate faces (:meth:`degenerate_faces`) are skipped: they
        contribute nothing.  A face that uses a vertex twice contributes to
        it once per corner.

        **Fallback.**  A vertex with no usable direction -- no non-degenerate
        face uses it, or its weighted sum vanishes (``|sum| <= 1e-10 *
        sum_f |w_f|``, e.g. two opposite faces) -- gets the unit vector from
        the mesh centroid (:attr:`centroid`, the mean of all positions) to the
        vertex; if the vertex sits on the centroid, ``(0, 0, 1)``
        (:data:`FALLBACK_NORMAL`).

        Parameters
        ----------
        weighting : {"mean", "area", "angle"}
            How adjacent faces are weighted (see above).
        rtol : float
            Degeneracy threshold (see :meth:`degenerate_faces`).

        Returns
        -------
        Mesh
            The same mesh (sharing its arrays) with unit float32 normals.

        Raises
        ------
        InvalidArgumentError
            For an unknown *weighting*.

        Notes
        -----
        Fully vectorised (``np.bincount``, no per-vertex Python loop): about
        0.5 s for 1M triangles on one CPU core.
        """
        if weighting not in WEIGHTINGS:
            raise InvalidArgumentError(
                f"weighting: expected one of {', '.join(repr(w) for w in WEIGHTINGS)}, got {weighting!r}"
            )
        rtol = _check_rtol(rtol)
        n = self.n_vertices
        cross, degenerate, e1, e2 = self._cross_and_degenerate(rtol)
        keep = ~degenerate
        cross, e1, e2 = cross[keep], e1[keep], e2[keep]
        tri = self._indices[keep]
        unit = _normalize_rows(cross)

        if weighting == "mean":
            w3 = np.ones((len(tri), 3))
            vec = unit
        elif weighting == "area":
            w3 = np.repeat(np.linalg.norm(cross, axis=1)[:, None], 3, axis=1)
            vec = unit
        else:  # angle
            c = np.linalg.norm(cross, axis=1)
            e3 = e2 - e1  # p2 - p1
            dots = np.stack(
                [
                    np.einsum("ij,ij->i", e1, e2),     # at p0: (p1-p0).(p2-p0)
                    -np.einsum("ij,ij->i", e1, e3),    # at p1: (p0-p1).(p2-p1)
                    np.einsum("ij,ij->i", e2, e3),     # at p2: (p0-p2).(p1-p2)
                ],
                axis=1,
            )
            w3 = np.arctan2(c[:, None], dots)
            vec = unit

        flat_idx = tri.reshape(-1).astype(np.intp)
        weights = w3.reshape(-1)  # per corner, same order as flat_idx
        acc = np.empty((n, 3))
        for k in range(3):
            acc[:, k] = np.bincount(flat_idx, weights=weights * np.repeat(vec[:, k], 3), minlength=n)
        total = np.bincount(flat_idx, weights=np.abs(weights), minlength=n)

        length = np.linalg.norm(acc, axis=1)
        ok = length > 1e-10 * total
        normals = np.zeros((n, 3))
        normals[ok] = acc[ok] / length[ok, None]
        if not ok.all():
            normals[~ok] = self._fallback_normals(~ok)
        return self._replace(normals=_readonly(normals.astype(np.float32)))

    def _fallback_normals(self, which: NDArray[np.bool_]) -> NDArray[np.float64]:
        d = self._positions[which].astype(np.float64) - self._positions.mean(axis=0, dtype=np.float64)
        length = np.linalg.norm(d, axis=1)
        out = np.tile(np.asarray(FALLBACK_NORMAL, np.float64), (len(d), 1))
        good = length > np.finfo(np.float64).tiny
        out[good] = d[good] / length[good, None]
        return out

    # ---------------------------------------------------------------- derived meshes
    def flat(self, rtol: float = DEGENERATE_RTOL, first_vertex_color: bool = False) -> "Mesh":
        """Return a de-indexed copy for flat shading.

        Every triangle gets its own three vertices (``3M`` vertices,
        ``indices = arange(3M).reshape(M, 3)``); its normals are the
        triangle's unit face normal (computed in float64, stored float32;
        degenerate faces keep a zero normal).  Colours and texture
        coordinates are de-indexed with the positions.

        Parameters
        ----------
        rtol : float
            Degeneracy threshold (see :meth:`degenerate_faces`).
        first_vertex_color : bool
            If ``True`` all three corners take the colour of the triangle's
            FIRST vertex -- the course's flat shading ("fills the polygon with
            the first vertex colour") without relying on the GL provoking
            vertex (OpenGL's default is the last one).

        Returns
        -------
        Mesh
            The de-indexed copy.
        """
        flat_idx = self._indices.reshape(-1)
        m = self.n_triangles
        normals = np.repeat(self.face_normals(True, rtol), 3, axis=0).astype(np.float32)
        colors = None
        if self._colors is not None:
            if first_vertex_color:
                colors = np.repeat(self._colors[self._indices[:, 0]], 3, axis=0)
            else:
                colors = self._colors[flat_idx]
        tex = None if self._texcoords is None else self._texcoords[flat_idx]
        return Mesh._trusted(
            positions=_readonly(self._positions[flat_idx]),
            indices=_readonly(np.arange(3 * m, dtype=np.uint32).reshape(m, 3)),
            normals=_readonly(normals),
            colors=None if colors is None else _readonly(colors),
            texcoords=None if tex is None else _readonly(tex),
            name=self._name,
            origin=self._origin,
        )

    def transformed(self, matrix: ArrayLike, flip_winding: bool | None = None) -> "Mesh":
        """Return a copy transformed by an affine 4x4 matrix (row-vector convention).

        Positions: ``p' = [p, 1] @ M`` (translation in ``M[3, :3]``), computed
        in float64.  Normals: ``n' = normalize(n @ inv(M3).T)`` with ``M3 =
        M[:3, :3]`` -- the inverse transpose, which keeps normals
        perpendicular to the surface under non-uniform scale.  It is evaluated
        as ``n @ cof(M3) / det(M3)`` (cofactor matrix), and for a singular
        ``M3`` as ``n @ cof(M3)`` (the limit ``det -> 0+``); normals that
        become zero stay zero.

        Parameters
        ----------
        matrix : array_like, shape (4, 4) or (16,)
            Affine transform; its last column must be ``(0, 0, 0, 1)``.
        flip_winding : bool, optional
            Reverse each triangle's winding (swap its 2nd and 3rd index).  The
            default, ``None``, flips exactly when ``det(M3) < 0``: a mirror
            turns counter-clockwise faces clockwise, and flipping keeps the
            winding front side and the (outward) normals agreeing.

        Returns
        -------
        Mesh
            The transformed copy.

        Raises
        ------
        InvalidArgumentError
            For a wrong shape, non-finite or projective matrix.
        InvalidMeshError
            If transformed positions overflow float32.
        """
        m = number_array("matrix", matrix, "a 4x4 matrix of numbers")
        if m.shape == (16,):
            m = m.reshape(4, 4)
        if m.shape != (4, 4):
            raise InvalidArgumentError(f"matrix: expected a 4x4 matrix, got shape {m.shape}")
        if not np.all(np.isfinite(m)):
            raise InvalidArgumentError("matrix: expected finite values, got NaN/Inf")
        if not (np.all(m[:3, 3] == 0.0) and m[3, 3] == 1.0):
            raise InvalidArgumentError(
                "matrix: expected an affine matrix in the row-vector convention "
                f"(last column (0, 0, 0, 1)), got last column {m[:, 3].tolist()}"
            )
        m3 = m[:3, :3]
        pos = self.absolute_positions @ m3 + m[3, :3]
        origin, positions = _place(pos, None)   # far from the origin or not, by the result

        det = float(np.linalg.det(m3))
        normals = None
        if self._normals is not None:
            cof = np.stack(
                [np.cross(m3[1], m3[2]), np.cross(m3[2], m3[0]), np.cross(m3[0], m3[1])]
            )  # cof(M3) = det(M3) * inv(M3).T
            scale = np.sign(det) if det != 0.0 else 1.0
            nn = _normalize_rows(self._normals.astype(np.float64) @ (cof * scale))
            normals = _readonly(nn.astype(np.float32))

        flip = (det < 0.0) if flip_winding is None else bool(flip_winding)
        indices = self._indices
        if flip:
            indices = _readonly(indices[:, [0, 2, 1]])
        return self._replace(positions=positions, normals=normals, indices=indices, origin=origin)

    def with_colors(self, colors: ArrayLike) -> "Mesh":
        """Return a copy with these vertex colours ((N, 3), (N, 4) or one colour).

        Parameters
        ----------
        colors : array_like
            (N, 3) or (N, 4) linear colours, or one colour for every vertex.

        Returns
        -------
        Mesh
            The copy.

        Raises
        ------
        InvalidMeshError
            When the colours do not fit the vertices or are not finite.
        """
        return self._replace(colors=_validate_colors(colors, self.n_vertices))

    def with_normals(self, normals: ArrayLike) -> "Mesh":
        """Return a copy with these (N, 3) vertex normals (used as given).

        Parameters
        ----------
        normals : array_like
            (N, 3) finite normals.

        Returns
        -------
        Mesh
            The copy.

        Raises
        ------
        InvalidMeshError
            When the normals do not fit the vertices or are not finite.
        """
        return self._replace(normals=_validate_vectors("normals", normals, self.n_vertices, 3))

    def with_texcoords(self, texcoords: ArrayLike) -> "Mesh":
        """Return a copy with these (N, 2) texture coordinates.

        Parameters
        ----------
        texcoords : array_like
            (N, 2) finite texture coordinates.

        Returns
        -------
        Mesh
            The copy.

        Raises
        ------
        InvalidMeshError
            When the coordinates do not fit the vertices or are not finite.
        """
        return self._replace(texcoords=_validate_texcoords(texcoords, self.n_vertices))

    def without(self, *attrs: str) -> "Mesh":
        """Return a copy without the named attributes.

        Names are ``"normal"``, ``"color"``, ``"texcoord"`` (plurals accepted);
        an attribute that is absent is ignored.  ``"position"`` cannot be
        removed.

        Parameters
        ----------
        *attrs : str
            ``"normal"``, ``"color"`` or ``"texcoord"`` (or their plurals).

        Returns
        -------
        Mesh
            The copy.

        Raises
        ------
        InvalidArgumentError
            For another name, or ``"position"``.
        """
        changes: dict[str, Any] = {}
        for attr in attrs:
            name = _attr_name(attr)
            if name == "position":
                raise InvalidArgumentError("attr: 'position' cannot be removed from a mesh")
            changes[name + "s"] = None
        return self._replace(**changes)

    def merged(self, other: "Mesh") -> "Mesh":
        """Return this mesh and *other* as one mesh (see :meth:`concatenate`).

        Parameters
        ----------
        other : Mesh
            The mesh appended to this one.

        Returns
        -------
        Mesh
            The joined mesh.

        Raises
        ------
        InvalidMeshError
            When the two carry different optional attributes.
        """
        return Mesh.concatenate([self, other], name=self._name)

    @classmethod
    def concatenate(cls, meshes: Iterable["Mesh"], name: str | None = None) -> "Mesh":
        """Join meshes into one: vertices appended, indices offset.

        All meshes must carry the same optional attributes (normals, colours,
        texture coordinates); a mismatch raises :class:`InvalidMeshError`
        rather than silently dropping or inventing data.  No meshes give an
        empty mesh.

        Parameters
        ----------
        meshes : iterable of Mesh
            The meshes, in order.
        name : str, optional
            The joined mesh's name.

        Returns
        -------
        Mesh
            The joined mesh.

        Raises
        ------
        InvalidArgumentError
            When an item is not a Mesh.
        InvalidMeshError
            When the meshes carry different optional attributes.
        """
        items: Sequence[Mesh] = list(meshes)
        for i, mesh in enumerate(items):
            if not isinstance(mesh, Mesh):
                raise InvalidArgumentError(f"meshes: item {i} is a {type(mesh).__name__}, not a Mesh")
        if not items:
            return cls(np.zeros((0, 3)), np.zeros((0, 3), np.uint32), name=name)
        first = items[0]
        for i, mesh in enumerate(items[1:], start=1):
            if mesh.attributes != first.attributes:
                missing = set(first.attributes) ^ set(mesh.attributes)
                raise InvalidMeshError(
                    f"meshes: mesh {i} has attributes {mesh.attributes} but mesh 0 has "
                    f"{first.attributes} (differing: {sorted(missing)}); add or drop them "
                    "first (compute_vertex_normals(), with_colors(), without(...))"
                )
        total = sum(m.n_vertices for m in items)
        if total > _MAX_VERTICES:
            raise InvalidMeshError(
                f"meshes: at most {_MAX_VERTICES} vertices fit uint32 indices, got {total}"
            )
        offsets = np.cumsum([0] + [m.n_vertices for m in items[:-1]])
        indices = np.concatenate(
            [m.indices.astype(np.int64) + off for m, off in zip(items, offsets, strict=True)]
        ).astype(np.uint32)

        def cat(attr: str) -> NDArray[np.float32] | None:
            arrays = [getattr(m, attr) for m in items]
            return None if arrays[0] is None else _readonly(np.concatenate(arrays))

        origin, positions = None, cat("positions")
        if any(m._origin is not None for m in items):   # one origin for all, in float64
            origin, positions = _place(np.concatenate([m.absolute_positions for m in items]), None)
        return cls._trusted(
            origin=origin,
            positions=positions,  # type: ignore[arg-type]
            indices=_readonly(indices),
            normals=cat("normals"),
            colors=cat("colors"),
            texcoords=cat("texcoords"),
            name=name,
        )

    # ---------------------------------------------------------------- I/O (trimesh)
    @classmethod
    def from_trimesh(cls, tm: Any, include_normals: bool = True, name: str | None = None,
                     recenter: bool | None = None) -> "Mesh":
        """Convert a ``trimesh.Trimesh``.

        Positions and faces are taken as they are.  Vertex normals are taken
        only if the trimesh *holds* them (loaded from the file or assigned);
        trimesh's lazily computed normals are never triggered -- use
        :meth:`compute_vertex_normals` for those.  Vertex colours (trimesh's
        uint8 RGBA) become ``byte / 255`` (no sRGB decoding); texture
        coordinates are taken from a texture visual when present.

        Parameters
        ----------
        tm : trimesh.Trimesh
            The triangle mesh.
        include_normals : bool, optional
            Take the vertex normals the trimesh holds.
        name : str, optional
            The mesh's name.
        recenter : bool or None, optional
            As for :class:`Mesh`: store the positions relative to a float64 origin (None: when far from 0).

        Returns
        -------
        Mesh
            The mesh.

        Raises
        ------
        InvalidArgumentError
            If *tm* is not a triangle mesh.
        InvalidMeshError
            If its arrays do not validate (NaN, bad indices, ...).
        """
        if not (hasattr(tm, "vertices") and hasattr(tm, "faces")):
            raise InvalidArgumentError(
                f"tm: expected a trimesh.Trimesh, got {type(tm).__name__}"
            )
        normals = None
        if include_normals:
            cache = getattr(tm, "_cache", None)
            try:
                stored = cache["vertex_normals"] if cache is not None and "vertex_normals" in cache else None
            except Exception:  # pragma: no cover - trimesh internals changed
                stored = None
            if stored is not None and np.shape(stored) == np.shape(tm.vertices):
                normals = np.asarray(stored)
        colors = texcoords = None
        visual: Any = getattr(tm, "visual", None)
        kind = getattr(visual, "kind", None)
        if kind == "vertex":
            colors = np.asarray(visual.vertex_colors)
        elif kind == "texture":
            uv = getattr(visual, "uv", None)
            if uv is not None and len(uv) == len(tm.vertices):
                texcoords = np.asarray(uv)
        if name is None:
            meta = getattr(tm, "metadata", None) or {}
            label = meta.get("name") or meta.get("file_name")
            name = str(label) if label else None
        faces = np.asarray(tm.faces)
        return cls(
            np.asarray(tm.vertices),
            faces.reshape(0, 3) if faces.size == 0 else faces,
            normals=normals,
            colors=colors,
            texcoords=texcoords,
            name=name,
            recenter=recenter,
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str], recenter: bool | None = None, **kw: Any) -> "Mesh":
        """Load a mesh file (OBJ, PLY, STL, glTF, OFF, ...) with trimesh.

        Needs the optional ``mesh`` extra (``pip install 'shadelab[mesh]'``).
        The file is read as a scene and every mesh instance in it is
        converted with :meth:`from_trimesh`, moved by its node transform
        (:meth:`transformed`, so normals use the inverse transpose) and joined
        into one mesh; an attribute that not every part has is dropped.
        Keyword arguments go to trimesh's loader; ``process`` defaults to
        ``False`` so that vertices, normals and texture coordinates arrive as
        written in the file (pass ``process=True`` for trimesh's vertex merging
        and clean-up).  Vertices are read in float64; ``recenter`` is the
        constructor's (far from the origin they are stored relative to a
        float64 :attr:`origin`).

        Parameters
        ----------
        path : str or path-like
            The mesh file.
        recenter : bool or None, optional
            As for :class:`Mesh`: store the positions relative to a float64 origin (None: when far from 0).
        **kw
            Passed to ``trimesh.load`` (``process`` defaults to False).

        Returns
        -------
        Mesh
            The file's meshes joined into one.

        Raises
        ------
        ImportError
            If trimesh is not installed.
        FileNotFoundError
            If *path* is not a file.
        InvalidMeshError
            If the file holds no triangle mesh or its data do not validate.
        """
        try:
            import trimesh
        except ImportError:
            raise ImportError(
                "Mesh.load needs the optional 'mesh' extra: pip install 'shadelab[mesh]'"
            ) from None
        fspath = os.fspath(path)
        if not os.path.isfile(fspath):
            raise FileNotFoundError(f"path: no such file: {fspath!r}")
        kw.setdefault("process", False)
        load_scene = getattr(trimesh, "load_scene", None)
        loaded: Any = load_scene(fspath, **kw) if load_scene else trimesh.load(fspath, force="scene", **kw)

        parts: list[Mesh] = []
        if isinstance(loaded, trimesh.Trimesh):
            parts.append(cls.from_trimesh(loaded))
        else:
            for node in loaded.graph.nodes_geometry:
                transform, geometry_name = loaded.graph[node]
                geometry = loaded.geometry[geometry_name]
                if not isinstance(geometry, trimesh.Trimesh):
                    continue  # paths, point clouds
                part = cls.from_trimesh(geometry)
                t = np.asarray(transform, np.float64)
                if not np.array_equal(t, np.eye(4)):
                    part = part.transformed(t.T)  # trimesh is column-vector: M = T.T
                parts.append(part)
        if not parts:
            raise InvalidMeshError(f"path: {fspath!r} holds no triangle mesh")
        common = set.intersection(*(set(p.attributes) for p in parts))
        drop = sorted({a for p in parts for a in p.attributes} - common)
        if drop:
            parts = [p.without(*drop) for p in parts]
        mesh = cls.concatenate(parts, name=os.path.basename(fspath))
        if recenter is not None and recenter != mesh.recentered:
            origin, positions = _place(mesh.absolute_positions, recenter)
            mesh = mesh._replace(positions=positions, origin=origin)
        return mesh
