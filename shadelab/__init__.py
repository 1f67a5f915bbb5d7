"""shadelab: render lit 3D scenes offscreen with GLSL and prove the pixels right.

Conventions (right-handed, camera down -Z, row-vector matrices as XNA and
pyrr, linear colour, top-left readback) are written once in
``docs/CONVENTIONS.md``; the lighting equation in ``docs/LIGHTING.md``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .camera import Camera, look_at, orthographic, perspective
from .effects import MAX_LIGHTS_PER_TYPE, BasicEffect, Effect
from .errors import (
    ContextUnavailable,
    InvalidArgumentError,
    InvalidMeshError,
    LimitExceededError,
    ShadelabError,
    ShaderCompileError,
)
from .frame import Frame, to_pil, to_uint8
from .gl.context import Context, ContextInfo, create_context
from .gl.llvmpipe import raster_threads, set_raster_threads
from .gl.renderer import Renderer
from .gl.target import RenderTarget
from .lights import DirectionalLight, HemisphereLight, Material, PointLight, SpotLight
from .mesh import Mesh
from .montage import montage
from .primitives import color_cube, cube, icosphere, plane, torus, uv_sphere
from .texture import Texture
from .transforms import rotation, rotation_x, rotation_y, rotation_z, scaling, translation

if TYPE_CHECKING:  # imported on first use (see __getattr__): a cold `shadelab render` needs none of them
    from .color import Color
    from .hlsl_effects import AmbientEffect, DiffuseEffect, SpecularEffect
    from .scene import Scene, load_scene
    from .scene.batch import render_many

__version__ = "0.1.0"

#: Public names whose modules load on first use, and the submodule of each: the scene files
#: (TOML, JSON, the worker pool) and the HLSL ports cost a cold `shadelab render` of a demo
#: ~60 ms of imports it never uses; Color (its class and 141 named colours, ~5 ms) loads with the
#: first colour given as a name, hex, bytes or Color (a clear colour of plain floats needs none).
_LAZY = {
    "Color": "color",
    "AmbientEffect": "hlsl_effects",
    "DiffuseEffect": "hlsl_effects",
    "SpecularEffect": "hlsl_effects",
    "Scene": "scene",
    "load_scene": "scene",
    "render_many": "scene.batch",
    "hlsl_effects": "hlsl_effects",
    "scene": "scene",
}

__all__ = [
    "AmbientEffect",
    "DiffuseEffect",
    "SpecularEffect",
    "BasicEffect",
    "Camera",
    "Color",
    "Context",
    "ContextInfo",
    "ContextUnavailable",
    "DirectionalLight",
    "HemisphereLight",
    "Effect",
    "Frame",
    "InvalidArgumentError",
    "InvalidMeshError",
    "LimitExceededError",
    "MAX_LIGHTS_PER_TYPE",
    "Material",
    "Mesh",
    "PointLight",
    "RenderTarget",
    "Renderer",
    "Scene",
    "render_many",
    "ShadelabError",
    "ShaderCompileError",
    "SpotLight",
    "Texture",
    "color_cube",
    "create_context",
    "raster_threads",
    "set_raster_threads",
    "cube",
    "icosphere",
    "load_scene",
    "look_at",
    "orthographic",
    "perspective",
    "plane",
    "torus",
    "uv_sphere",
    "montage",
    "rotation",
    "rotation_x",
    "rotation_y",
    "rotation_z",
    "scaling",
    "to_pil",
    "to_uint8",
    "translation",
    "__version__",
]


def __getattr__(name: str) -> Any:
    """Import a lazily exported name (:data:`_LAZY`) on first use and keep it."""
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f".{where}", __name__)
    value = module if where == name else getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the lazily imported ones included."""
    return sorted(set(globals()) | set(_LAZY))
