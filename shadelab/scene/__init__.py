"""Scenes as data: the model, the file codec, key-path overrides and batch rendering.

:mod:`.model` (Scene), :mod:`.meshes` (SceneMesh, Transform), :mod:`.codec` (dict / TOML / JSON),
:mod:`.overrides` (:func:`apply_overrides`), :mod:`.batch` (:func:`render_many`).

The public names are re-exported here; ``shadelab.Scene`` and ``shadelab.render_many`` are the
same objects.
"""

from .batch import render_many
from .codec import PRIMITIVES, SCENE_FORMAT_VERSION, dumps_toml
from .importer import load_scene
from .model import Scene, SceneMesh, Transform
from .overrides import apply_overrides

__all__ = ["Scene", "SceneMesh", "Transform", "apply_overrides", "SCENE_FORMAT_VERSION", "PRIMITIVES",
           "dumps_toml", "load_scene", "render_many"]
