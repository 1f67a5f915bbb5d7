"""Meshes joined and read from files: :class:`MeshFiles`, a base of :class:`~shadelab.mesh.Mesh`.

Its methods are :meth:`~shadelab.mesh.Mesh.concatenate`, :meth:`~shadelab.mesh.Mesh.merged`,
:meth:`~shadelab.mesh.Mesh.from_trimesh` and :meth:`~shadelab.mesh.Mesh.load` (split out of
``shadelab/mesh.py``, issue 11).

trimesh (the ``mesh`` extra) is imported only when a file is loaded.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Iterable, Sequence, cast

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidArgumentError, InvalidMeshError
from .mesh_validate import MAX_VERTICES, place_positions, readonly

if TYPE_CHECKING:
    from .mesh import Mesh

__all__ = ["MeshFiles"]


class MeshFiles:
    """The :class:`~shadelab.mesh.Mesh` methods that join meshes and read them from files.

    A base of :class:`~shadelab.mesh.Mesh` (split out of ``shadelab/mesh.py``, issue 11): use them as
    ``Mesh.concatenate``, ``Mesh.from_trimesh``, ``Mesh.load`` and ``mesh.merged``.
    """

    __slots__ = ()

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
        mesh = cast("Mesh", self)
        from .mesh import Mesh

        return Mesh.concatenate([mesh, other], name=mesh.name)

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
        klass = cast("type[Mesh]", cls)
        from .mesh import Mesh

        items: Sequence[Mesh] = list(meshes)
        for i, mesh in enumerate(items):
            if not isinstance(mesh, Mesh):
                raise InvalidArgumentError(f"meshes: item {i} is a {type(mesh).__name__}, not a Mesh")
        if not items:
            return klass(np.zeros((0, 3)), np.zeros((0, 3), np.uint32), name=name)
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
        if total > MAX_VERTICES:
            raise InvalidMeshError(
                f"meshes: at most {MAX_VERTICES} vertices fit uint32 indices, got {total}"
            )
        offsets = np.cumsum([0] + [m.n_vertices for m in items[:-1]])
        indices = np.concatenate(
            [m.indices.astype(np.int64) + off for m, off in zip(items, offsets, strict=True)]
        ).astype(np.uint32)

        def cat(attr: str) -> NDArray[np.float32] | None:
            arrays = [getattr(m, attr) for m in items]
            return None if arrays[0] is None else readonly(np.concatenate(arrays))

        origin, positions = None, cat("positions")
        if any(m.recentered for m in items):   # one origin for all, in float64
            origin, positions = place_positions(np.concatenate([m.absolute_positions for m in items]), None)
        return klass._trusted(
            origin=origin,
            positions=positions,  # type: ignore[arg-type]
            indices=readonly(indices),
            normals=cat("normals"),
            colors=cat("colors"),
            texcoords=cat("texcoords"),
            name=name,
        )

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
        klass = cast("type[Mesh]", cls)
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
        return klass(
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
        klass = cast("type[Mesh]", cls)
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
            parts.append(klass.from_trimesh(loaded))
        else:
            for node in loaded.graph.nodes_geometry:
                transform, geometry_name = loaded.graph[node]
                geometry = loaded.geometry[geometry_name]
                if not isinstance(geometry, trimesh.Trimesh):
                    continue  # paths, point clouds
                part = klass.from_trimesh(geometry)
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
        mesh = klass.concatenate(parts, name=os.path.basename(fspath))
        if recenter is not None and recenter != mesh.recentered:
            origin, positions = place_positions(mesh.absolute_positions, recenter)
            mesh = mesh._replace(positions=positions, origin=origin)
        return mesh
