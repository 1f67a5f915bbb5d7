"""Derived meshes: :class:`MeshDerived`, a base of :class:`~shadelab.mesh.Mesh`: ``flat``, ``transformed``, ``weld``.

Split out of ``shadelab/mesh.py`` (issue 11); each returns a new mesh sharing the arrays it does
not change.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import number_array
from .creases import creased_normals, tolerance_arg, weld_keys
from .errors import InvalidArgumentError
from .mesh_validate import DEGENERATE_RTOL, normalize_rows, place_positions, readonly

if TYPE_CHECKING:
    from .mesh import Mesh

__all__ = ["MeshDerived"]


class MeshDerived:
    """The :class:`~shadelab.mesh.Mesh` methods that derive a new mesh: :meth:`flat`, :meth:`transformed`, :meth:`weld`.

    A base of :class:`~shadelab.mesh.Mesh` (split out of ``shadelab/mesh.py``, issue 11).
    """

    __slots__ = ()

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
        mesh = cast("Mesh", self)
        from .mesh import Mesh

        flat_idx = mesh.indices.reshape(-1)
        m = mesh.n_triangles
        normals = np.repeat(mesh.face_normals(True, rtol), 3, axis=0).astype(np.float32)
        colors = None
        if mesh.colors is not None:
            if first_vertex_color:
                colors = np.repeat(mesh.colors[mesh.indices[:, 0]], 3, axis=0)
            else:
                colors = mesh.colors[flat_idx]
        tex = None if mesh.texcoords is None else mesh.texcoords[flat_idx]
        return Mesh._trusted(
            positions=readonly(mesh.positions[flat_idx]),
            indices=readonly(np.arange(3 * m, dtype=np.uint32).reshape(m, 3)),
            normals=readonly(normals),
            colors=None if colors is None else readonly(colors),
            texcoords=None if tex is None else readonly(tex),
            name=mesh.name,
            origin=readonly(mesh.origin) if mesh.recentered else None,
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
        mesh = cast("Mesh", self)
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
        pos = mesh.absolute_positions @ m3 + m[3, :3]
        origin, positions = place_positions(pos, None)   # far from the origin or not, by the result

        det = float(np.linalg.det(m3))
        normals = None
        if mesh.normals is not None:
            cof = np.stack(
                [np.cross(m3[1], m3[2]), np.cross(m3[2], m3[0]), np.cross(m3[0], m3[1])]
            )  # cof(M3) = det(M3) * inv(M3).T
            scale = np.sign(det) if det != 0.0 else 1.0
            nn = normalize_rows(mesh.normals.astype(np.float64) @ (cof * scale))
            normals = readonly(nn.astype(np.float32))

        flip = (det < 0.0) if flip_winding is None else bool(flip_winding)
        indices = mesh.indices
        if flip:
            indices = readonly(indices[:, [0, 2, 1]])
        return mesh._replace(positions=positions, normals=normals, indices=indices, origin=origin)

    def weld(self, tolerance: float = 0.0) -> "Mesh":
        """Return a copy with duplicate vertices merged (an STL's triangle soup becomes a connected mesh).

        Vertices merge when their positions are equal (``tolerance`` 0, the default: exact float32
        duplicates, -0.0 equal to 0.0) or round to the same point of a grid of spacing
        ``tolerance`` (per axis, ``floor(p / tolerance + 1/2)``, in the mesh's own coordinates
        :attr:`positions`): points closer than ``tolerance`` usually merge, but two on either side
        of a grid line do not; exact duplicates always do.  Vertices whose **texture
        coordinates or colours differ stay apart** (a texture or colour seam is kept, not
        smeared); the merged vertex is the first of its set (its position, texcoords, colour).
        **Normals are dropped** (the result has none): the merged vertices' normals belonged to
        faces that no longer own them alone; compute new ones, e.g.
        ``mesh.weld().compute_vertex_normals(crease_angle=30)``.  The faces keep their order and
        winding; a face whose corners merge becomes degenerate and is kept (it covers no pixel).

        Parameters
        ----------
        tolerance : float
            The grid spacing, >= 0 (0: exact duplicates only).

        Returns
        -------
        Mesh
            The welded copy (vertices in the order of their first occurrence).

        Raises
        ------
        InvalidArgumentError
            If *tolerance* is not a finite number >= 0 (NaN, inf, negative, a bool or a string).
        """
        mesh = cast("Mesh", self)
        tol = tolerance_arg(tolerance)
        extra = tuple(a for a in (mesh.texcoords, mesh.colors) if a is not None)
        first, inverse = weld_keys(mesh.positions, tol, extra)
        return mesh._replace(
            positions=readonly(mesh.positions[first]),
            indices=readonly(inverse[mesh.indices.astype(np.int64)].astype(np.uint32)),
            normals=None,
            colors=None if mesh.colors is None else readonly(mesh.colors[first]),
            texcoords=None if mesh.texcoords is None else readonly(mesh.texcoords[first]),
        )

    def _creased(self, cross: NDArray[np.float64], degenerate: NDArray[np.bool_], e1: NDArray[np.float64],
                 e2: NDArray[np.float64], weighting: str, crease_angle: float) -> "Mesh":
        """:meth:`compute_vertex_normals` with a crease angle below 180 (:func:`shadelab.creases.creased_normals`)."""
        mesh = cast("Mesh", self)
        src, indices, normals = creased_normals(mesh.positions, mesh.indices, cross, degenerate, e1, e2,
                                                weighting, crease_angle)
        if len(src) == mesh.n_vertices:     # src ascends through every vertex: it is arange(N), nothing split
            return mesh._replace(indices=readonly(indices), normals=readonly(normals.astype(np.float32)))
        return mesh._replace(
            positions=readonly(np.take(mesh.positions, src, axis=0)),
            indices=readonly(indices),
            normals=readonly(normals.astype(np.float32)),
            colors=None if mesh.colors is None else readonly(np.take(mesh.colors, src, axis=0)),
            texcoords=None if mesh.texcoords is None else readonly(np.take(mesh.texcoords, src, axis=0)),
        )
