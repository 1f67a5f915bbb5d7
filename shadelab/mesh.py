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

from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .creases import crease_angle_arg
from .errors import InvalidArgumentError
from .mesh_io import MeshFiles
from .mesh_ops import MeshDerived
from .mesh_validate import (
    DEGENERATE_RTOL,
    MAX_TEXCOORD,
    RECENTER_RATIO,
    PrecisionWarning,
    check_rtol,
    normalize_rows,
    readonly,
    trusted_float32,
    trusted_uint32,
    validate_colors,
    validate_mesh,
    validate_texcoords,
    validate_vectors,
)
from .normals import FALLBACK_NORMAL, cross_and_degenerate, face_corners, vertex_normals

__all__ = ["Mesh", "DEGENERATE_RTOL", "WEIGHTINGS", "ATTRIBUTES", "FALLBACK_NORMAL", "RECENTER_RATIO",
           "PrecisionWarning", "MAX_TEXCOORD"]

#: The vertex-normal weightings :meth:`Mesh.compute_vertex_normals` accepts.
WEIGHTINGS: tuple[str, ...] = ("mean", "area", "angle")

#: Names of the attributes a mesh may hold, in the order ``Mesh.attributes``
#: lists them.
ATTRIBUTES: tuple[str, ...] = ("position", "normal", "color", "texcoord")

_PLURALS = {"positions": "position", "normals": "normal", "colors": "color", "texcoords": "texcoord"}


def _attr_name(attr: str) -> str:
    if not isinstance(attr, str):
        raise InvalidArgumentError(f"attr: expected one of {ATTRIBUTES[1:]}, got {attr!r}")
    name = _PLURALS.get(attr, attr)
    if name not in ATTRIBUTES:
        raise InvalidArgumentError(f"attr: expected one of {ATTRIBUTES[1:]}, got {attr!r}")
    return name


class Mesh(MeshFiles, MeshDerived):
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
        pos, idx, nrm, col, tex, origin = validate_mesh(positions, indices, normals, colors, texcoords, name, recenter)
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
        f32, idx = trusted_float32, trusted_uint32(indices)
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
        return face_corners(self._positions, self._indices)

    def _cross_and_degenerate(
        self, rtol: float
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
        """Raw cross products, the degenerate mask, and the edges e1, e2 (float64)."""
        return cross_and_degenerate(self._positions, self._indices, rtol)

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
        return self._cross_and_degenerate(check_rtol(rtol))[1]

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
        cross, degenerate, _, _ = self._cross_and_degenerate(check_rtol(rtol))
        out = normalize_rows(cross) if normalize else cross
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
        crease_angle: float | None = None,
    ) -> "Mesh":
        """Return a copy with smooth vertex normals computed from the faces (hard edges with ``crease_angle``).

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
        crease_angle : float or None
            None (default): one smooth normal per vertex, as above.  Degrees in [0, 180]: hard
            edges -- a vertex whose adjacent faces' normals differ by more than the angle across
            an edge is split, one copy per smooth group, each with the weighted normal of its own
            faces (the rule: :mod:`shadelab.creases`); 0 gives every face its own normal (flat),
            180 is exactly the smooth result.  The copies keep the vertex's other attributes.

        Returns
        -------
        Mesh
            The same mesh (sharing its arrays) with unit float32 normals; with ``crease_angle``, the
            split vertices appended per source vertex (vertices ordered by the vertex they copy).

        Raises
        ------
        InvalidArgumentError
            For an unknown *weighting* or a *crease_angle* that is not a number in [0, 180].

        Notes
        -----
        Fully vectorised (``np.bincount``, no per-vertex Python loop): about
        0.5 s for 1M triangles on one CPU core.
        """
        if weighting not in WEIGHTINGS:
            raise InvalidArgumentError(
                f"weighting: expected one of {', '.join(repr(w) for w in WEIGHTINGS)}, got {weighting!r}"
            )
        crease = crease_angle_arg(crease_angle)
        cross, degenerate, e1, e2 = self._cross_and_degenerate(check_rtol(rtol))
        if crease is not None and crease < 180.0:
            return self._creased(cross, degenerate, e1, e2, weighting, crease)
        normals = vertex_normals(self._positions, self._indices, cross, degenerate, e1, e2, weighting)
        return self._replace(normals=readonly(normals.astype(np.float32)))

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
        return self._replace(colors=validate_colors(colors, self.n_vertices))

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
        return self._replace(normals=validate_vectors("normals", normals, self.n_vertices, 3))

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
        return self._replace(texcoords=validate_texcoords(texcoords, self.n_vertices))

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
