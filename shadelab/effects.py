"""Effects: what a draw computes, and which shader variant computes it.

:class:`BasicEffect` follows XNA 4.0's BasicEffect (every property has a
snake_case twin with XNA's default) and extends it with point and spot
lights, a full :class:`~shadelab.lights.Material`, flat / Gouraud / Phong
shading, Blinn or Phong specular, local or infinite viewer and three fog
modes.  The lighting equation is written once in ``docs/LIGHTING.md``.

Model only what a scene needs: the effect derives its shader variant from its
own state (:attr:`Effect.defines`) -- a disabled light, specular that cannot
show, or fog that is off cost nothing -- and its uniforms from dirty flags.

Dirty flags (as XNA's EffectDirtyFlags)::

    setter changes value          -> raise bit (WORLD_VIEW, PROJECTION, MATERIAL, LIGHTS, FOG)
    prepare():  WORLD_VIEW        -> world_view = world @ view (float64),
                                     world_view_normal = inv(world_view[:3,:3]).T
                WORLD_VIEW|LIGHTS -> light positions/directions into view space
                MATERIAL          -> material colours (unlit: diffuse := diffuse + emissive, XNA's fold)
                                     and back_material's (two_sided)
    renderer:   uploads only uniforms whose bytes differ from what that
                program last received.
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ._validate import F32_MAX, StrictAttributes, as_f4, choice, color3, finite_float, flag
from .camera import as_matrix
from .errors import InvalidArgumentError, LimitExceededError
from .formats import U1, PixelFormat, pixel_format
from .glsl import ProgramKey
from .lights import LIGHT_TYPES, MAX_LIGHTS_PER_TYPE, DirectionalLight, Light, LightingState, Material, PointLight, SpotLight
from .texture import Texture
from .variants import _EXTRA_SWITCHES, ALWAYS_DEFINED as _ALWAYS_DEFINED, TERM_SWITCHES, all_variant_defines, premultiplied, term_defines  # noqa: F401

__all__ = [
    "Effect",
    "BasicEffect",
    "EffectDirtyFlags",
    "PreparedDraw",
    "TargetFormat",
    "MAX_LIGHTS_PER_TYPE",
    "SHADING_MODES",
    "SPECULAR_MODELS",
    "FOG_MODES",
    "CULL_MODES",
    "BLEND_MODES",
]

SHADING_MODES = ("flat", "gouraud", "phong")
SPECULAR_MODELS = ("blinn", "phong")
FOG_MODES = ("linear", "exp", "exp2")
#: Face culling: "none" (default; every face drawn), "back" or "front" faces removed.
CULL_MODES = ("none", "back", "front")
#: "opaque" (no blending), "alpha" (straight alpha: rgb SRC_ALPHA, ONE_MINUS_SRC_ALPHA),
#: "premultiplied" (XNA 4's BlendState.AlphaBlend: the shader outputs rgb*alpha,
#: blended ONE, ONE_MINUS_SRC_ALPHA).  Alpha itself always blends ONE, ONE_MINUS_SRC_ALPHA.
BLEND_MODES = ("opaque", "alpha", "premultiplied")
#: How a blended draw is ordered: "object" (default: the draw as a whole, by the view depth of
#: its bounding-box centre; its triangles in index order) or "triangles" (its triangles too,
#: back to front by the view depth of their centroids, re-sorted every frame).
DEPTH_SORTS = ("object", "triangles")
_IDENTITY = np.eye(4)


class EffectDirtyFlags(enum.Flag):
    NONE = 0
    WORLD_VIEW = enum.auto()
    PROJECTION = enum.auto()
    MATERIAL = enum.auto()
    LIGHTS = enum.auto()
    FOG = enum.auto()
    ALL = WORLD_VIEW | PROJECTION | MATERIAL | LIGHTS | FOG


@dataclass(frozen=True)
class TargetFormat:
    """What the effect needs to know of the target it draws into."""

    dtype: str = U1.name
    hdr: bool = False
    srgb: bool = False  # encode the output with the sRGB curve (SRGB_OUTPUT)

    @property
    def format(self) -> PixelFormat:
        """The :class:`~shadelab.formats.PixelFormat` of ``dtype``."""
        return pixel_format(self.dtype)


@dataclass
class PreparedDraw:
    """Everything a renderer needs for one draw, computed before any GL call."""

    key: ProgramKey
    attributes: tuple[str, ...]  # mesh attributes the variant reads, e.g. ("position", "normal")
    uniforms: dict[str, bytes]
    flat: bool  # draw the de-indexed mesh with face normals
    state: tuple  # changes whenever any uniform may have changed
    textures: tuple = ()  # (unit, Texture) pairs to bind for this draw
    cull: str = "none"  # one of CULL_MODES
    blend: str = "opaque"  # one of BLEND_MODES
    depth_sort: str = "object"  # one of DEPTH_SORTS (blended draws only)
    mirrored: bool = False  # det(world @ view) < 0: the front faces wind clockwise on screen
    world_view: Any = None  # float64 4x4 (row-vector), for sorting blended draws by depth
    defines: dict | None = None  # the variant's switches (BasicEffect), for the reference
    _lighting: Any = field(default=None, repr=False)  # a LightingState, or a callable making it on first use
    normal_matrix: Any = None  # float64 inv(world_view[:3, :3]).T of a lit BasicEffect draw (unscaled)

    @property
    def lighting(self) -> Any:
        """The float64 view-space lights (:class:`~shadelab.lights.LightingState`) of a lit
        BasicEffect draw; None otherwise."""
        lt = self._lighting
        if callable(lt):
            lt = self._lighting = lt()
        return lt


def frame_matrix(name: str, m: Any) -> NDArray[np.float64]:
    """A frame's view or projection for :meth:`Effect.prepare`: a float64 (4, 4) array as is
    (the camera's), anything else through :func:`~shadelab.camera.as_matrix`."""
    if type(m) is np.ndarray and m.dtype == np.float64 and m.shape == (4, 4):
        return m
    return as_matrix(name, m)


_ALL = EffectDirtyFlags.ALL.value
_WORLD_VIEW = EffectDirtyFlags.WORLD_VIEW.value
_PROJECTION = EffectDirtyFlags.PROJECTION.value
_LIGHTS = EffectDirtyFlags.LIGHTS.value


def _det3(a: NDArray[np.float64]) -> float:
    """The determinant of a 3x3 (cofactor expansion in Python floats: only its sign and its size
    against the matrix's scale are used, and numpy's LU costs ~10x more on a 3x3)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a.tolist()
    return a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20) + a02 * (a10 * a21 - a11 * a20)


@dataclass(eq=False)
class _StaticDraw:
    """What :meth:`BasicEffect.prepare` keeps between frames whose only change is the matrices."""

    key: tuple                 # BasicEffect._static_key
    defines: dict[str, int]
    lights: tuple              # the variant's (light type, lights) groups: light_groups()
    lit: bool
    uniforms: dict[str, bytes]  # material, fog, texture unit, light colours
    textures: tuple
    state: tuple               # the upload state without the matrix counter
    program_key: ProgramKey
    attributes: tuple[str, ...]
    flat: bool
    limit_ok: int | None = None  # the uniform limit check_uniform_limits last passed for this state


class Effect:
    """Base class: an effect names its shader files and derives defines and uniforms."""

    #: stem of the shader files under ``shaders/`` (``basic_effect`` -> basic_effect.vert/.frag)
    shader_name: str = ""

    #: 4x4 view and projection matrices (row-vector); every effect has them.  A frame's
    #: camera (``Renderer.render(camera=...)``) overrides them for that frame only
    #: (:meth:`prepare`'s ``view`` / ``projection``).  Declared here for typing only.
    view: Any
    projection: Any

    def prepare(self, target: TargetFormat, glsl_version: int = 330, *, view: Any = None,
                projection: Any = None) -> PreparedDraw:
        """Everything one draw needs, without GL; ``view`` / ``projection`` (float64 4x4), when
        given, replace the effect's own for this draw and leave its properties untouched."""
        raise NotImplementedError

    def fold_origin(self, p: PreparedDraw, origin: NDArray[np.float64]) -> PreparedDraw:
        """``p`` for a mesh stored relative to the float64 ``origin`` (``Mesh.origin``).

        ``world_view`` becomes ``translation(origin) @ world @ view``, composed in
        float64 (the translations of a mesh and a camera both far from 0 cancel
        there, not in float32 on the GPU).  The 3x3, so the normal matrix, is unchanged.
        """
        if p.world_view is None or "world_view" not in p.uniforms:
            raise InvalidArgumentError(
                f"mesh: it is stored relative to an origin (Mesh.recentered) and {type(self).__name__} "
                "cannot fold one into its matrices; build the mesh with recenter=False")
        wv = np.array(p.world_view, dtype=np.float64)
        wv[3, :3] = np.asarray(origin, dtype=np.float64) @ wv[:3, :3] + wv[3, :3]
        u = dict(p.uniforms)
        u["world_view"] = as_f4(wv)
        return replace(p, uniforms=u, world_view=wv, state=(p.state, np.asarray(origin).tobytes()))


class BasicEffect(StrictAttributes, Effect):
    """XNA's BasicEffect in GLSL, extended with point/spot lights and shading modes.

    Parameters are the properties below, all settable as keyword arguments.

    Properties (XNA default)
    ------------------------
    world, view, projection : 4x4, row-vector convention (identity)
    diffuse_color (1,1,1), emissive_color (0,0,0), specular_color (1,1,1),
    specular_power 16, alpha 1 : views of :attr:`material`
    ambient_light_color (0,0,0) : global ambient A_global
    directional_light0..2 : :class:`DirectionalLight`; only light 0 enabled
    lighting_enabled False, prefer_per_pixel_lighting False, vertex_color_enabled False
    fog_enabled False, fog_start 0, fog_end 1, fog_color (0,0,0)
    texture_enabled False, texture None : a :class:`~shadelab.Texture`; the texel
        multiplies emissive + ambient + diffuse (and alpha), specular is added after

    Extensions
    ----------
    point_lights, spot_lights : lists of :class:`PointLight` / :class:`SpotLight`
    shading : "flat" | "gouraud" | "phong" (None: "phong" when
        prefer_per_pixel_lighting, else "gouraud")
    specular_model : "blinn" (BasicEffect, OpenGL) | "phong" (the HLSL effects)
    local_viewer : True (BasicEffect) | False (OpenGL's infinite viewer, V = +Z in view space)
    fog_mode : "linear" (BasicEffect) | "exp" | "exp2"; fog_density for the latter
    two_sided : False | True (OpenGL's two-sided light model: back faces lit with -N)
    back_material : :class:`Material` for back faces when two_sided (None: `material`)
    cull : "none" (default) | "back" | "front"; mirrored world matrices keep the right faces
    blend : "opaque" (default) | "alpha" (straight) | "premultiplied" (XNA 4); blended
        draws are drawn after the opaque ones, back to front, without depth writes
    depth_sort : "object" (default) | "triangles": a blended draw's triangles are also
        drawn back to front (by their centroids' view depth, every frame), so a
        transparent closed or self-overlapping mesh blends in the right order
    """

    shader_name = "basic_effect"
    # plain public attributes (the rest are properties); StrictAttributes refuses any other name
    directional_light0: DirectionalLight
    directional_light1: DirectionalLight
    directional_light2: DirectionalLight
    point_lights: list[PointLight]
    spot_lights: list[SpotLight]
    lights: list[Light]

    def __init__(self, **kwargs: Any) -> None:
        self._dirty = _ALL  # EffectDirtyFlags bits as an int (Flag arithmetic costs per frame)
        self._token = object()  # identity of this effect in program upload state
        self._version = 0         # every change but the matrices'
        self._matrix_version = 0  # world, view, projection (and a frame's view / projection)
        self._world = _IDENTITY.copy()
        self._view = _IDENTITY.copy()
        self._projection = _IDENTITY.copy()
        self._material = Material()
        self._ambient_light_color = (0.0, 0.0, 0.0)
        self.directional_light0 = DirectionalLight(enabled=True)
        self.directional_light1 = DirectionalLight(enabled=False)
        self.directional_light2 = DirectionalLight(enabled=False)
        self.point_lights: list[PointLight] = []
        self.spot_lights: list[SpotLight] = []
        self.lights: list[Light] = []  # lights of any registered type (shadelab.lights.LIGHT_TYPES)
        self._lighting_enabled = False
        self._prefer_per_pixel_lighting = False
        self._shading: str | None = None
        self._vertex_color_enabled = False
        self._specular_model = "blinn"
        self._local_viewer = True
        self._fog_enabled = False
        self._fog_mode = "linear"
        self._fog_start = 0.0
        self._fog_end = 1.0
        self._fog_density = 1.0
        self._fog_color = (0.0, 0.0, 0.0)
        self._texture_enabled = False
        self._texture: Texture | None = None
        self._two_sided = False
        self._back_material: Material | None = None
        self._cull = "none"
        self._blend = "opaque"
        self._depth_sort = "object"
        self._cache: dict[str, Any] = {}
        self._last_state: tuple | None = None
        for k, v in kwargs.items():
            if not hasattr(type(self), k) and k not in ("material", "point_lights", "spot_lights", "lights",
                                                        "directional_light0", "directional_light1",
                                                        "directional_light2"):
                raise InvalidArgumentError(f"BasicEffect: unknown property {k!r}")
            setattr(self, k, v)

    # -- dirty-flag plumbing -------------------------------------------------
    def _set(self, attr: str, value: Any, bit: EffectDirtyFlags) -> None:
        old = getattr(self, attr)
        same = np.array_equal(old, value) if isinstance(old, np.ndarray) else old == value
        if not same:
            object.__setattr__(self, attr, value)
            self._dirty |= bit.value
            self._version += 1

    def _set_matrix(self, attr: str, value: NDArray[np.float64], bits: int) -> None:
        """A matrix property: its change moves only the matrix state (the variant and the other
        uniforms stay as prepared); ``bits``: EffectDirtyFlags values."""
        old = getattr(self, attr)
        if not bool((old == value).all()):
            object.__setattr__(self, attr, value)
            self._dirty |= bits
            self._matrix_version += 1

    @property
    def dirty(self) -> EffectDirtyFlags:
        """Bits raised since the last :meth:`prepare` (for tests and curious users)."""
        return EffectDirtyFlags(self._dirty)

    # -- matrices ------------------------------------------------------------
    @property
    def world(self) -> NDArray[np.float64]:
        return self._world.copy()

    @world.setter
    def world(self, m: Any) -> None:
        self._set_matrix("_world", as_matrix("world", m), _WORLD_VIEW)

    @property
    def view(self) -> NDArray[np.float64]:
        return self._view.copy()

    @view.setter
    def view(self, m: Any) -> None:
        self._set_matrix("_view", as_matrix("view", m), _WORLD_VIEW | _LIGHTS)

    @property
    def projection(self) -> NDArray[np.float64]:
        return self._projection.copy()

    @projection.setter
    def projection(self, m: Any) -> None:
        self._set_matrix("_projection", as_matrix("projection", m), _PROJECTION)

    def copy(self) -> "BasicEffect":
        """An independent copy (materials and lights copied, the texture shared) with fresh upload state."""
        import copy as _copy

        tex = self._texture
        dup = _copy.deepcopy(self, {} if tex is None else {id(tex): tex})
        dup._token = object()  # a new identity: programs must not take it for this effect
        dup._cache, dup._last_state, dup._dirty = {}, None, _ALL
        return dup

    @property
    def material(self) -> Material:
        """The front :class:`Material`; the BasicEffect colour properties are views of it."""
        return self._material

    @material.setter
    def material(self, m: Material) -> None:
        if not isinstance(m, Material):
            raise InvalidArgumentError(f"material: expected a shadelab.Material, got {type(m).__name__}")
        self._material = m

    # -- material views (BasicEffect's colour properties) --------------------
    def _mat_prop(name: str, doc: str):  # type: ignore[misc]
        def get(self):
            return getattr(self.material, name)

        def set_(self, v):
            setattr(self.material, name, v)

        return property(get, set_, doc=doc)

    diffuse_color = _mat_prop("diffuse_color", "M_d (view of material.diffuse_color); default (1, 1, 1).")
    emissive_color = _mat_prop("emissive_color", "M_e (view of material.emissive_color); default (0, 0, 0).")
    specular_color = _mat_prop("specular_color", "M_s (view of material.specular_color); default (1, 1, 1).")
    specular_power = _mat_prop("specular_power", "p (view of material.specular_power); default 16.")
    alpha = _mat_prop("alpha", "Opacity in [0, 1] (view of material.alpha); default 1.")
    ambient_color = _mat_prop("ambient_color", "M_a (None: follows diffuse_color, BasicEffect's folding).")
    del _mat_prop

    @property
    def ambient_light_color(self) -> tuple[float, float, float]:
        return self._ambient_light_color

    @ambient_light_color.setter
    def ambient_light_color(self, v: Any) -> None:
        self._set("_ambient_light_color", color3("ambient_light_color", v), EffectDirtyFlags.MATERIAL)

    # -- switches ----------------------------------------------------------------
    def _switch(attr: str, validate, bit=EffectDirtyFlags.NONE, doc: str = ""):  # type: ignore[misc]
        def get(self):
            return getattr(self, attr)

        def set_(self, v):
            self._set(attr, validate(v), bit)

        return property(get, set_, doc=doc)

    lighting_enabled = _switch("_lighting_enabled", lambda v: flag("lighting_enabled", v),
                               EffectDirtyFlags.MATERIAL, "Light with materials and lights (default False).")
    prefer_per_pixel_lighting = _switch("_prefer_per_pixel_lighting", lambda v: flag("prefer_per_pixel_lighting", v),
                                        doc="True means Phong shading when `shading` is None.")
    vertex_color_enabled = _switch("_vertex_color_enabled", lambda v: flag("vertex_color_enabled", v),
                                   doc="Multiply the diffuse (and alpha) by the mesh's vertex colours.")
    specular_model = _switch("_specular_model", lambda v: choice("specular_model", v, SPECULAR_MODELS),
                             doc="'blinn' (half vector; BasicEffect/OpenGL) or 'phong' (reflection vector).")
    local_viewer = _switch("_local_viewer", lambda v: flag("local_viewer", v),
                           doc="True: V towards the eye per point (BasicEffect); False: V = +Z in view space.")
    fog_enabled = _switch("_fog_enabled", lambda v: flag("fog_enabled", v), EffectDirtyFlags.FOG)
    fog_mode = _switch("_fog_mode", lambda v: choice("fog_mode", v, FOG_MODES), EffectDirtyFlags.FOG)
    fog_start = _switch("_fog_start", lambda v: finite_float("fog_start", v), EffectDirtyFlags.FOG)
    fog_end = _switch("_fog_end", lambda v: finite_float("fog_end", v), EffectDirtyFlags.FOG)
    fog_density = _switch("_fog_density", lambda v: finite_float("fog_density", v, lo=0.0), EffectDirtyFlags.FOG)
    fog_color = _switch("_fog_color", lambda v: color3("fog_color", v), EffectDirtyFlags.FOG)
    texture_enabled = _switch("_texture_enabled", lambda v: flag("texture_enabled", v),
                              doc="Multiply by `texture` sampled at the mesh's texcoords (default False).")
    texture = _switch("_texture", lambda v: _texture_arg(v), doc="A shadelab.Texture (or None).")
    two_sided = _switch("_two_sided", lambda v: flag("two_sided", v), EffectDirtyFlags.MATERIAL,
                        "Light back faces with the flipped normal and `back_material` (default False).")
    back_material = _switch("_back_material", lambda v: _material_arg("back_material", v), EffectDirtyFlags.MATERIAL,
                            "Material of back faces when two_sided (None: the front material).")
    cull = _switch("_cull", lambda v: choice("cull", v, CULL_MODES),
                   doc="'none' (default), 'back' or 'front': faces to remove (CCW is front, flipped when mirrored).")
    blend = _switch("_blend", lambda v: choice("blend", v, BLEND_MODES),
                    doc="'opaque' (default), 'alpha' (straight) or 'premultiplied' (XNA 4's AlphaBlend).")
    depth_sort = _switch("_depth_sort", lambda v: choice("depth_sort", v, DEPTH_SORTS),
                         doc="'object' (default) or 'triangles': also sort a blended draw's triangles back to front.")
    del _switch

    @property
    def shading(self) -> str:
        """'flat', 'gouraud' or 'phong' (derived from prefer_per_pixel_lighting until set)."""
        if self._shading is not None:
            return self._shading
        return "phong" if self._prefer_per_pixel_lighting else "gouraud"

    @shading.setter
    def shading(self, v: str | None) -> None:
        self._set("_shading", None if v is None else choice("shading", v, SHADING_MODES), EffectDirtyFlags.NONE)

    def enable_default_lighting(self) -> None:
        """XNA's key / fill / back three-light rig and its ambient colour."""
        self.lighting_enabled = True
        self.ambient_light_color = (0.05333332, 0.09882354, 0.1819608)
        rig = (
            ((-0.5265408, -0.5735765, -0.6275069), (1.0, 0.9607844, 0.8078432), (1.0, 0.9607844, 0.8078432)),
            ((0.7198464, 0.3420201, 0.6040227), (0.9647059, 0.7607844, 0.4078432), (0.0, 0.0, 0.0)),
            ((0.4545195, -0.7660444, 0.4545195), (0.3231373, 0.3607844, 0.3937255), (0.3231373, 0.3607844, 0.3937255)),
        )
        for light, (d, diff, spec) in zip(self.directional_lights, rig):
            light.direction, light.diffuse_color, light.specular_color = d, diff, spec
            light.ambient_color = (0.0, 0.0, 0.0)
            light.enabled = True

    @property
    def directional_lights(self) -> tuple[DirectionalLight, DirectionalLight, DirectionalLight]:
        return (self.directional_light0, self.directional_light1, self.directional_light2)

    def active_lights(self) -> tuple[list[DirectionalLight], list[PointLight], list[SpotLight]]:
        """Enabled directional, point and spot lights, in slot order (:meth:`light_groups` has every type).

        Returns
        -------
        tuple of list
            The enabled lights of the three slot types (empty where lighting is off).

        Raises
        ------
        InvalidArgumentError, LimitExceededError
            As :meth:`light_groups`.
        """
        groups = dict(self.light_groups())
        return groups[DirectionalLight], groups[PointLight], groups[SpotLight]

    def light_groups(self) -> tuple[tuple[type[Light], list[Light]], ...]:
        """Every registered light type with its enabled lights, in :data:`~shadelab.lights.LIGHT_TYPES` order.

        The directional slots, ``point_lights`` and ``spot_lights`` come first in their
        types (a light in a slot list shines as that list's type), then ``lights`` by type.

        Returns
        -------
        tuple of (type, list)
            One pair per registered type (empty lists where lighting is off).

        Raises
        ------
        InvalidArgumentError
            An entry of a light list that is not a light of the expected type.
        LimitExceededError
            More than MAX_LIGHTS_PER_TYPE enabled lights of one type.
        """
        groups: dict[type[Light], list[Light]] = {cls: [] for cls in LIGHT_TYPES.values()}
        if not self._lighting_enabled:
            return tuple(groups.items())
        slots: tuple[tuple[str, Sequence[Any], type[Light]], ...] = (
            ("point_lights", self.point_lights, PointLight), ("spot_lights", self.spot_lights, SpotLight),
            ("lights", self.lights, Light))
        for kind, lst, cls in slots:
            for i, light in enumerate(lst):
                if not isinstance(light, cls) or type(light).type_name not in LIGHT_TYPES:
                    what = cls.__name__ if cls is not Light else f"light of a registered type {sorted(LIGHT_TYPES)}"
                    raise InvalidArgumentError(f"{kind}[{i}]: expected a {what}, got {type(light).__name__}")
        groups[DirectionalLight] += [l for l in self.directional_lights if l.enabled]
        groups[PointLight] += [l for l in self.point_lights if l.enabled]
        groups[SpotLight] += [l for l in self.spot_lights if l.enabled]
        for light in self.lights:
            if light.enabled:
                groups[LIGHT_TYPES[type(light).type_name]].append(light)
        for cls, lst in groups.items():
            if len(lst) > MAX_LIGHTS_PER_TYPE:
                raise LimitExceededError(f"{cls.type_name} lights: at most MAX_LIGHTS_PER_TYPE={MAX_LIGHTS_PER_TYPE} "
                                         f"enabled per effect, got {len(lst)}")
        return tuple(groups.items())

    def _lit_materials(self) -> tuple[tuple[Material, ...], bool]:
        """The materials this draw lights (the back one too when two-sided) and whether M_a shows."""
        m = self.material
        two = self._lighting_enabled and self._two_sided
        mats = (m,) if not two else (m, m if self._back_material is None else self._back_material)
        return mats, any(any(x.effective_ambient) for x in mats)

    def _variant_groups(self) -> tuple[tuple[type[Light], list[Light]], ...]:
        """:meth:`light_groups` less the lights whose terms cannot show (``Light.takes_part``)."""
        m_amb = self._lit_materials()[1]
        return tuple((cls, [l for l in lst if l.takes_part(m_amb)]) for cls, lst in self.light_groups())

    # -- variant -------------------------------------------------------------
    def defines(self, target: TargetFormat = TargetFormat()) -> dict[str, int]:
        """The ``#define`` switches of the variant this state needs (model only what the scene needs).

        Parameters
        ----------
        target : TargetFormat
            The target the draw renders into.

        Returns
        -------
        dict
            Define name -> value.

        Raises
        ------
        InvalidArgumentError
            ``texture_enabled`` without a texture, or a bad light list entry.
        """
        groups = self._variant_groups()
        lit = self._lighting_enabled
        shading = self.shading
        m = self.material
        mats, m_amb = self._lit_materials()
        m_spec = any(any(x.specular_color) for x in mats)
        spec = lit and m_spec and any(l.shows_specular() for _, lst in groups for l in lst)
        vc = 0
        if self._vertex_color_enabled:
            vc = 2 if (lit and m.ambient_color is not None) else 1
        fmt = pixel_format(target.dtype)
        tex = self._texture_enabled
        if tex and self._texture is None:
            raise InvalidArgumentError(
                "texture: texture_enabled is True but texture is None; set effect.texture = shadelab.Texture(...)")
        counts = {cls.count_define: len(lst) for cls, lst in groups
                  if lst or cls.type_name in _ALWAYS_DEFINED}
        return {
            "LIGHTING_ENABLED": int(lit),
            "FLAT_SHADING": int(shading == "flat"),
            "PER_PIXEL_LIGHTING": int(lit and shading == "phong"),
            **counts,
            "SPECULAR_ENABLED": int(spec),
            "SPECULAR_BLINN": int(spec and self._specular_model == "blinn"),
            "LOCAL_VIEWER": int(spec and self._local_viewer),
            "VERTEX_COLOR_ENABLED": vc,
            "FOG_MODE": (FOG_MODES.index(self._fog_mode) + 1) if self._fog_enabled else 0,
            "CLAMP_VERTEX_COLOR": int(lit and shading != "phong" and not fmt.keeps_hdr(target.hdr)),
            **fmt.shader_defines(),
            "TEXTURE_ENABLED": int(tex),
            "TEXTURE_PREMULTIPLIED": int(bool(tex and self._texture is not None and self._texture.premultiplied)),
            "TWO_SIDED": int(lit and self._two_sided),
            "SRGB_OUTPUT": int(bool(getattr(target, "srgb", False))),
            "PREMULTIPLY_ALPHA": int(self._blend == "premultiplied"),
            **term_defines(lit, mats, m_amb, spec, self._ambient_light_color,
                           [g for g in groups if g[0].type_name in _ALWAYS_DEFINED or g[1]], vc),
        }

    @property
    def variant(self) -> ProgramKey:
        """The program key of the variant the current state selects (for an RGBA8 target)."""
        return ProgramKey.make(self.shader_name, self.defines())

    def check_uniform_limits(self, max_vertex_components: int, max_fragment_components: int) -> None:
        """Raise :class:`LimitExceededError` if the active lights exceed the GL uniform limits."""
        limit = min(max_vertex_components, max_fragment_components)
        static = self._cache.get("static")
        if static is not None and static.key[0] == self._version and static.limit_ok == limit \
                and static.key == self._static_key(static.key[-2], static.key[-1]):
            return
        need = 64 + (16 if self._lighting_enabled and self._two_sided else 0) + sum(
            len(lst) * cls.uniform_components for cls, lst in self.light_groups())
        if need > limit:
            raise LimitExceededError(
                f"lights: this variant needs ~{need} uniform components, the GL limit is {limit} "
                "(GL_MAX_VERTEX/FRAGMENT_UNIFORM_COMPONENTS); use fewer lights"
            )
        if static is not None and static.key == self._static_key(static.key[-2], static.key[-1]):
            static.limit_ok = limit

    # -- uniforms ----------------------------------------------------------------
    def _frame_matrices(self, view: Any, projection: Any) -> None:
        """Use ``view`` / ``projection`` for this draw (None: the effect's own), leaving the
        effect's properties untouched; a change from the matrices last used raises the bits
        (and bumps the upload state) as setting the property would."""
        c = self._cache
        v = self._view if view is None else frame_matrix("view", view)
        p = self._projection if projection is None else frame_matrix("projection", projection)
        vb = v.tobytes()
        if vb != c.get("view_bytes"):
            c["view"], c["view_bytes"] = v, vb
            self._dirty |= _WORLD_VIEW | _LIGHTS
            self._matrix_version += 1
        pb = p.tobytes()
        if pb != c.get("projection_in"):
            c["projection_matrix"], c["projection_in"] = p, pb
            self._dirty |= _PROJECTION
            self._matrix_version += 1

    def _derived(self) -> dict[str, Any]:
        c = self._cache
        dirty = self._dirty
        if dirty & _WORLD_VIEW or "world_view" not in c:
            wv = self._world @ c["view"]
            _check_f32(wv, "world: world @ view (the world matrix and the camera's view) has entries beyond "
                       "the float32 range the GPU computes in; scale the world down or move the camera eye nearer")
            c["world_view"] = wv
            c["world_view_bytes"] = as_f4(wv)
            c["normal_error"] = None
            c["normal_matrix"] = None
            a = wv[:3, :3]
            det = _det3(a)
            c["mirrored"] = bool(det < 0.0)
            scale = float(abs(a).max()) ** 3
            if not math.isfinite(det) or scale == 0.0 or abs(det) <= 1e-12 * scale:
                c["normal_bytes"] = None
                c["normal_error"] = (
                    "world: the world matrix is singular (det of world*view's 3x3 = "
                    f"{det:.3g}), so normals cannot be transformed; lighting needs an invertible world matrix"
                )
            else:
                nm = np.linalg.inv(a).T
                c["normal_matrix"] = nm
                # scale to a largest entry of 1: directions are unchanged and the
                # shader's normalize never sees tiny or huge vectors
                c["normal_bytes"] = as_f4(nm / abs(nm).max())
        if dirty & _PROJECTION or "projection" not in c:
            _check_f32(c["projection_matrix"], "projection: the projection matrix (camera fov_y, near, far, "
                       "aspect or ortho_height) has entries beyond the float32 range the GPU computes in")
            c["projection"] = as_f4(c["projection_matrix"])
        return c

    def view_lighting(self, target: TargetFormat = TargetFormat(), view: Any = None) -> LightingState:
        """The float64 view-space lights and specular switches this effect draws with.

        ``view`` (None: the effect's own) places the lights: directions
        ``normalize(d @ view[:3, :3])``, positions ``[p, 1] @ view``
        (:func:`~shadelab.lights.view_direction`, :func:`~shadelab.lights.view_position`).
        The switches come from :meth:`defines` (SPECULAR_ENABLED, SPECULAR_BLINN,
        LOCAL_VIEWER), so specular that cannot show is skipped as the variant skips it.
        """
        return self._lighting(self.defines(target), self._view if view is None else as_matrix("view", view))

    def _lighting(self, defines: dict[str, int], view: Any) -> LightingState:
        recs = tuple(light.placed(view, None, cls) for cls, lst in self._variant_groups() for light in lst)
        return self._lighting_state(defines, recs)

    def _lighting_state(self, defines: dict[str, int], records: tuple) -> LightingState:
        """The LightingState of the view-space light ``records`` (in light-type order)."""
        return LightingState(np.asarray(self._ambient_light_color, dtype=np.float64), records,
                             bool(defines["SPECULAR_ENABLED"]), bool(defines["SPECULAR_BLINN"]),
                             bool(defines["LOCAL_VIEWER"]))

    def _material_uniforms(self, u: dict[str, bytes], lit: bool, two_sided: bool, defines: dict[str, int]) -> None:
        m = self.material
        if premultiplied(lit, two_sided):
            # the light uniforms hold L (x) M (_light_colour_uniforms); M_e + A_global (x) M_a is one
            # constant unless a vertex colour replaces M_a (VERTEX_COLOR_ENABLED 1: A (x) M_a apart)
            ga = np.multiply(self._ambient_light_color, m.effective_ambient)
            if defines["VERTEX_COLOR_ENABLED"] == 1:
                u["material.emissive"] = as_f4(m.emissive_color)
                u["ambient_light_color"] = as_f4(ga)
            else:
                u["material.emissive"] = as_f4(np.add(m.emissive_color, ga))
            u["material.specular_power"] = as_f4([m.specular_power])
        elif lit:
            u["material.diffuse"] = as_f4(m.diffuse_color)
            u["material.ambient"] = as_f4(m.effective_ambient)
            u["material.emissive"] = as_f4(m.emissive_color)
            u["material.specular"] = as_f4(m.specular_color)
            u["material.specular_power"] = as_f4([m.specular_power])
            u["ambient_light_color"] = as_f4(self._ambient_light_color)
        else:
            # XNA: with lighting off the emissive colour is added to the diffuse.
            u["material.diffuse"] = as_f4(np.add(m.diffuse_color, m.emissive_color))
        u["material.alpha"] = as_f4([m.alpha])
        if two_sided:
            back = self._back_material
            b = m if back is None else back
            u["back_material.diffuse"] = as_f4(b.diffuse_color)
            u["back_material.ambient"] = as_f4(b.effective_ambient)
            u["back_material.emissive"] = as_f4(b.emissive_color)
            u["back_material.specular"] = as_f4(b.specular_color)
            u["back_material.specular_power"] = as_f4([b.specular_power])
            u["back_material.alpha"] = as_f4([b.alpha])

    def _light_colour_uniforms(self, u: dict[str, bytes], groups: tuple, two_sided: bool) -> None:
        """The light uniforms that do not move with the view (:meth:`Light.pack_colors`): times the
        material's colours in float64 where the variant is premultiplied."""
        if premultiplied(True, two_sided):
            m = self.material
            ma, md, ms = m.effective_ambient, m.diffuse_color, m.specular_color
        else:
            ma = md = ms = (1.0, 1.0, 1.0)
        for cls, lst in groups:
            for i, light in enumerate(lst):
                cls.pack_colors(light, u, f"{cls.glsl_array}[{i}].", ma, md, ms)

    def _fog_uniforms(self, u: dict[str, bytes]) -> None:
        u["fog_color"] = as_f4(self._fog_color)
        u["fog_start"] = as_f4([self._fog_start])
        u["fog_end"] = as_f4([self._fog_end])
        u["fog_density"] = as_f4([self._fog_density])

    @staticmethod
    def _attributes(defines: dict[str, int]) -> tuple[str, ...]:
        attrs = ["position"]
        if defines["LIGHTING_ENABLED"]:
            attrs.append("normal")
        if defines["VERTEX_COLOR_ENABLED"]:
            attrs.append("color")
        if defines["TEXTURE_ENABLED"]:
            attrs.append("texcoord")
        return tuple(attrs)

    def _static_key(self, target: TargetFormat, glsl_version: int) -> tuple:
        """Everything but the matrices that the variant and its uniforms depend on: the effect's
        change counter, the material and every light slot (objects and their counters), the target."""
        lights = tuple((l, getattr(l, "version", None))
                       for l in (*self.directional_lights, *self.point_lights, *self.spot_lights, *self.lights))
        m, back = self._material, self._back_material
        return (self._version, m, m.version, lights, back, None if back is None else back.version,
                target, glsl_version)

    def _static(self, target: TargetFormat, glsl_version: int) -> "_StaticDraw":
        """The part of a draw that does not move with the matrices, rebuilt only when its key changes."""
        key = self._static_key(target, glsl_version)
        st = self._cache.get("static")
        if st is not None and st.key == key:
            return st
        defines = self.defines(target)
        groups = tuple((cls, tuple(lst)) for cls, lst in self._variant_groups() if lst)
        lit = bool(defines["LIGHTING_ENABLED"])
        u: dict[str, bytes] = {}
        self._material_uniforms(u, lit, bool(defines["TWO_SIDED"]), defines)
        textures: tuple = ()
        if defines["TEXTURE_ENABLED"]:
            u["texture_sampler"] = np.int32(0).tobytes()
            textures = ((0, self._texture),)
        if lit:
            self._light_colour_uniforms(u, groups, bool(defines["TWO_SIDED"]))
        if defines["FOG_MODE"]:
            self._fog_uniforms(u)
        back = self._back_material
        light_state = tuple((l, l.version) for _, lst in groups for l in lst)
        state = (self._token, self._version, self.material, self.material.version, light_state,
                 defines["VERTEX_COLOR_ENABLED"], back, None if back is None else back.version)
        old = self._cache.get("key")
        pkey = old if (old is not None and self._cache.get("defines") == defines
                       and old.glsl_version == glsl_version) else ProgramKey.make(self.shader_name, defines, glsl_version)
        st = _StaticDraw(key, defines, groups, lit, u, textures, state, pkey, self._attributes(defines),
                         bool(lit and defines["FLAT_SHADING"]))
        self._cache.update(static=st, key=pkey, defines=defines)
        return st

    def prepare(self, target: TargetFormat = TargetFormat(), glsl_version: int = 330, *,
                view: Any = None, projection: Any = None) -> PreparedDraw:
        """Validate the state, pick the variant and compute uniforms (no GL calls).

        ``view`` / ``projection`` (float64 4x4, row-vector), when given, are used
        for this draw instead of the effect's own (a frame's camera:
        :func:`shadelab.plan.plan_frame`); the effect's properties are not changed.

        Two parts, each rebuilt only when its inputs change: :meth:`_static` (the
        variant, the material, fog and light-colour uniforms) and the matrices
        (world-view, normal matrix, projection, the lights in view space).
        """
        self._frame_matrices(view, projection)
        st = self._static(target, glsl_version)
        state = (*st.state, self._matrix_version)
        prepared = self._cache.get("prepared")
        if prepared is not None and state == self._last_state:
            return prepared
        c = self._derived()
        u = self._matrix_uniforms(c, st.lit)
        u.update(st.uniforms)
        lighting = self._light_view_uniforms(u, st, c) if st.lit else None
        prepared = PreparedDraw(st.program_key, st.attributes, u, st.flat, state, textures=st.textures,
                                cull=self._cull, blend=self._blend, depth_sort=self._depth_sort,
                                mirrored=bool(c.get("mirrored", False)),
                                world_view=c["world_view"], defines=st.defines, _lighting=lighting,
                                normal_matrix=c["normal_matrix"] if st.lit else None)
        c.update(attributes=st.attributes, uniforms=u, flat=st.flat, prepared=prepared)
        self._dirty = 0
        self._last_state = state
        return prepared

    @staticmethod
    def _matrix_uniforms(c: dict[str, Any], lit: bool) -> dict[str, bytes]:
        """Step of :meth:`prepare`: world-view, projection and (lit) the normal matrix."""
        if lit and c["normal_bytes"] is None:
            raise InvalidArgumentError(c["normal_error"])
        u: dict[str, bytes] = {"world_view": c["world_view_bytes"], "projection": c["projection"]}
        if lit:
            u["world_view_normal"] = c["normal_bytes"]
        return u

    def _light_view_uniforms(self, u: dict[str, bytes], st: "_StaticDraw", c: dict[str, Any]) -> Any:
        """Step of :meth:`prepare`: each light's view-space uniforms (:meth:`Light.pack_view`), its record
        placed once per frame and light state; returns the maker of the float64 LightingState."""
        view, key = c["view"], c["view_bytes"]
        records = []
        for cls, lst in st.lights:
            for i, light in enumerate(lst):
                rec = light.placed(view, key, cls)
                cls.pack_view(light, u, f"{cls.glsl_array}[{i}].", rec)
                records.append(rec)
        # the reference reads the float64 LightingState; GL needs only the bytes: built on first use
        return functools.partial(self._lighting_state, st.defines, tuple(records))

    def __repr__(self) -> str:
        return f"BasicEffect(lighting_enabled={self._lighting_enabled}, shading={self.shading!r}, variant={self.variant})"


def _check_f32(a: Any, message: str) -> None:
    """Raise ``message`` unless every entry of the float64 array ``a`` fits a float32 (no inf on the GPU)."""
    m = float(abs(a).max())
    if not m <= F32_MAX:
        raise InvalidArgumentError(f"{message} (|v| up to {m:.4g} > {F32_MAX:.4g})")


def _texture_arg(v: Any) -> Texture | None:
    if v is None or isinstance(v, Texture):
        return v
    raise InvalidArgumentError(
        f"texture: expected a shadelab.Texture or None, got {type(v).__name__} "
        "(wrap images, arrays and paths with shadelab.Texture(...))")


def _material_arg(name: str, v: Any) -> Material | None:
    if v is None or isinstance(v, Material):
        return v
    raise InvalidArgumentError(f"{name}: expected a shadelab.Material or None, got {type(v).__name__}")


