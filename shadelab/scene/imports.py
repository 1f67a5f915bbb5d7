"""A scene file's ``import = "asset.gltf"``: the imported file, remembered for the file form.

A scene that imports a file starts with the file's meshes (:func:`shadelab.load_scene`) and takes
its camera unless the scene file has a ``[camera]`` table; with neither ``size`` nor ``[camera]`` it
takes load_scene's size too (256 high, as wide as the file camera's aspect asks).  :class:`ImportedFile` remembers what
was imported, so that ``Scene.to_dict`` / ``save`` write ``import = "..."`` again (and only the
scene's own meshes) while the imported meshes are as they were read; once one of them has been
changed (an override, an edit in code), every mesh is written out in full instead, so that no
change is lost.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..camera import Camera
from ..errors import InvalidArgumentError
from ..lights import Light
from .codec import effect_to_dict, lights_to_list, relative
from .meshes import SceneMesh

__all__ = ["ImportedFile", "import_file"]


def _snapshot(m: SceneMesh) -> tuple[Any, ...]:
    n = m.mesh.n_vertices if m.mesh is not None else None
    return (m.name, m.id, n, m.transform.to_dict(), effect_to_dict(m.effect, texture_objects=True))


@dataclass(eq=False)
class ImportedFile:
    """What a scene file's ``import`` read: the file, its meshes and camera.

    Parameters
    ----------
    file : str
        The path as the scene file gives it (relative to the scene file's folder).
    path : str
        The file read.
    meshes : list of SceneMesh
        The meshes read (the scene holds copies).
    camera : Camera
        The file's camera (or the framing camera).
    lights : list of Light
        The file's lights (the scene holds copies, before its own ``[[lights]]``).
    size : (int, int) or None
        :func:`shadelab.load_scene`'s size for the file (its camera's aspect), the scene's size when the
        scene file gives neither ``size`` nor ``[camera]``; None: the scene's default.
    """

    file: str
    path: str
    meshes: list[SceneMesh]
    camera: Camera
    lights: list[Light] = field(default_factory=list)
    size: tuple[int, int] | None = None
    _snapshots: list[tuple[Any, ...]] = field(default_factory=list, repr=False)
    _light_snapshot: list[dict[str, Any]] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        self._snapshots = [_snapshot(m) for m in self.meshes]
        self._light_snapshot = lights_to_list(self.lights)

    def light_copies(self) -> list[Light]:
        """Copies of the file's lights (a scene's lights are its own).

        Returns
        -------
        list of Light
            One per light of the file.
        """
        return [light.copy() for light in self.lights]

    def copies(self) -> list[SceneMesh]:
        """Fresh scene meshes (own effects; meshes and textures shared: they are immutable).

        Returns
        -------
        list of SceneMesh
            One per imported mesh.
        """
        return [SceneMesh(mesh=m.mesh, effect=m.effect.copy(), transform=copy.deepcopy(m.transform), name=m.name)
                for m in self.meshes]

    def unchanged(self, meshes: list[SceneMesh], lights: list[Light]) -> bool:
        """Whether a scene's first meshes and lights are still the imported ones, as read.

        Parameters
        ----------
        meshes : list of SceneMesh
            The scene's meshes.
        lights : list of Light
            The scene's lights.

        Returns
        -------
        bool
            True when ``import`` alone writes them.
        """
        n = len(self.meshes)
        if len(lights) < len(self.lights) or lights_to_list(lights[:len(self.lights)]) != self._light_snapshot:
            return False
        return len(meshes) >= n and all(_snapshot(m) == s for m, s in zip(meshes[:n], self._snapshots, strict=True))

    def file_form(self, base_dir: str | None, rel_to: str | None) -> str:
        """The ``import`` value to write (relative to ``rel_to`` when the scene is saved elsewhere).

        Parameters
        ----------
        base_dir : str or None
            The scene's folder.
        rel_to : str or None
            The folder the scene is written into.

        Returns
        -------
        str
            The path.
        """
        if rel_to is None or os.path.isabs(self.file):
            return self.file
        return relative(os.path.join(base_dir or os.getcwd(), self.file), rel_to)


def import_file(value: Any, base_dir: str | os.PathLike | None) -> ImportedFile:
    """Read a scene file's ``import`` (a path relative to ``base_dir``) with :func:`shadelab.load_scene`.

    Parameters
    ----------
    value : str
        The ``import`` value.
    base_dir : str or path-like or None
        The scene file's folder.

    Returns
    -------
    ImportedFile
        The file's meshes and camera.

    Raises
    ------
    InvalidArgumentError
        ``import: ...`` naming the file and the item.
    """
    from .importer import load_scene

    if not isinstance(value, str) or not value:
        raise InvalidArgumentError(
            f"import: expected the path of a .gltf, .glb, .obj, .ply or .stl file, got {value!r}")
    p = Path(value)
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    try:
        scene = load_scene(p)
    except InvalidArgumentError as exc:
        raise type(exc)(f"import: {exc}") from None
    return ImportedFile(file=value, path=str(p), meshes=scene.meshes, camera=scene.camera, lights=scene.lights,
                        size=scene.size)
