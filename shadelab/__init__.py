"""shadelab: render lit 3D scenes offscreen with GLSL and prove the pixels right.

Conventions (right-handed, camera down -Z, row-vector matrices as XNA and
pyrr, linear colour, top-left readback) are written once in
``docs/CONVENTIONS.md``; the lighting equation in ``docs/LIGHTING.md``.
"""

from __future__ import annotations

from .camera import Camera, look_at, orthographic, perspective
from .color import Color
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
from .gl.renderer import Renderer
from .gl.target import RenderTarget
from .hlsl_effects import AmbientEffect, DiffuseEffect, SpecularEffect
from .lights import DirectionalLight, HemisphereLight, Material, PointLight, SpotLight
from .mesh import Mesh
from .montage import montage
from .primitives import color_cube, cube, icosphere, plane, torus, uv_sphere
from .scene import Scene
from .scene.batch import render_many
from .texture import Texture
from .transforms import rotation, rotation_x, rotation_y, rotation_z, scaling, translation

__version__ = "0.1.0"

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
    "cube",
    "icosphere",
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
