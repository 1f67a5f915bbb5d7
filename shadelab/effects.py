"""Effects: what a draw computes, and which shader variant computes it.

:class:`BasicEffect` follows XNA 4.0's BasicEffect (every property has a
snake_case twin with XNA's default) and extends it with point and spot
lights, a full :class:`~shadelab.lights.Material`, flat / Gouraud / Phong
shading, Blinn or Phong specular, local or infinite viewer and three fog
modes.  The lighting equation is written once in ``docs/LIGHTING.md``.

Model only what a scene needs: the effect derives its shader variant from its
own state (:attr:`Effect.defines`) -- a disabled light, specular that cannot
show, or fog that is off cost nothing -- and recomputes only what changed.

What changed, and what prepare() recomputes::

    world / view set (or a frame's camera moves) -> WORLD_VIEW bit
                       -> world_view = world @ view (float64),
                          world_view_normal = inv(world_view[:3,:3]).T, the view-space lights
    projection set     -> PROJECTION bit -> the projection uniform
    anything else      -> a change counter (the effect's, each light's and material's ``version``)
                          in the key of the cached variant and its uniforms, rebuilt when the key moves
    renderer:   uploads only uniforms whose bytes differ from what that
                program last received.

Only the matrix bits are flags (:attr:`BasicEffect.dirty`, as XNA's EffectDirtyFlags): everything else is
keyed by counters, because lights and materials are shared objects whose changes an effect cannot flag.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ._validate import StrictAttributes, as_f4
from .alpha_test import alpha_test_defines, alpha_test_uniforms
from .camera import as_matrix
from .draw import Effect, EffectDirtyFlags, PreparedDraw, TargetFormat, derive_matrices, frame_matrix  # noqa: F401
from .draw import StaticDraw as _StaticDraw
from .effect_lights import LIGHT_LISTS, EffectLights
from .effect_properties import (  # noqa: F401
    BLEND_MODES,
    CULL_MODES,
    DEPTH_SORTS,
    FOG_MODES,
    SHADING_MODES,
    SPECULAR_MODELS,
    EffectProperties,
)
from .errors import InvalidArgumentError, LimitExceededError
from .formats import pixel_format
from .frame_lights import FrameLights, frame_lights
from .gl.glsl import ProgramKey
from .lights import (
    MAX_LIGHTS_PER_TYPE,
    DirectionalLight,
    Light,
    Material,
    PointLight,
    SpotLight,
)
from .shadows import shadow_defines
from .texture import Texture
from .variants import ALWAYS_DEFINED as _ALWAYS_DEFINED
from .variants import EXTRA_SWITCHES as _EXTRA_SWITCHES  # noqa: F401
from .variants import (  # noqa: F401
    TERM_SWITCHES,
    all_variant_defines,
    light_colour_uniforms,
    material_uniforms,
    term_defines,
)

if TYPE_CHECKING:
    from .light_views import LightingState

__all__ = ["Effect", "BasicEffect", "EffectDirtyFlags", "PreparedDraw", "TargetFormat", "MAX_LIGHTS_PER_TYPE",
           "LIGHT_LISTS", "SHADING_MODES", "SPECULAR_MODELS", "FOG_MODES", "CULL_MODES", "BLEND_MODES"]

_IDENTITY = np.eye(4)
_ALL = EffectDirtyFlags.ALL.value
_WORLD_VIEW = EffectDirtyFlags.WORLD_VIEW.value
_PROJECTION = EffectDirtyFlags.PROJECTION.value


class BasicEffect(StrictAttributes, EffectProperties, EffectLights, Effect):
    """XNA's BasicEffect in GLSL, extended with point/spot lights and shading modes.

    Parameters
    ----------
    **kwargs
        Initial values of the properties listed in the notes, by name (an unknown name is refused).

    Raises
    ------
    InvalidArgumentError
        When a keyword names no property or its value is not valid for it.

    Notes
    -----
    Properties, with XNA's defaults:

    world, view, projection : 4x4, row-vector convention (identity)
    diffuse_color (1,1,1), emissive_color (0,0,0), specular_color (1,1,1),
    specular_power 16, alpha 1 : views of :attr:`material`
    ambient_light_color (0,0,0) : global ambient A_global
    directional_light0..2 : :class:`DirectionalLight`; only light 0 enabled
    lighting_enabled False, prefer_per_pixel_lighting False, vertex_color_enabled False
    fog_enabled False, fog_start 0, fog_end 1, fog_color (0,0,0)
    texture_enabled False, texture None : a :class:`~shadelab.Texture`; the texel
        multiplies emissive + ambient + diffuse (and alpha), specular is added after

    Extensions of XNA's:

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
    alpha_cutoff : None (default) | a number in [0, 1]: the alpha test (glTF's MASK): a fragment
        whose alpha (material x vertex colour x texel) is below it is discarded (:mod:`shadelab.alpha_test`)
    """

    shader_name = "basic_effect"
    takes_scene_lights = True   # lit by a frame's scene lights after its own (shadelab.frame_lights)
    draws_outputs = True  # basic_effect.frag includes chunks/outputs.glsl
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

    def copy(self) -> "BasicEffect":
        """An independent copy (materials and lights copied, the texture shared) with fresh upload state.

        Returns
        -------
        BasicEffect
            The copy.
        """
        import copy as _copy

        tex = self._texture
        dup = _copy.deepcopy(self, {} if tex is None else {id(tex): tex})
        dup._token = object()  # a new identity: programs must not take it for this effect
        dup._cache, dup._last_state, dup._dirty = {}, None, _ALL
        return dup

    # -- variant -------------------------------------------------------------
    def defines(self, target: TargetFormat = TargetFormat(), lights: Any = None) -> dict[str, int]:
        """The ``#define`` switches of the variant this state needs (model only what the scene needs).

        Parameters
        ----------
        target : TargetFormat, optional
            The target format (its defines are included).
        lights : sequence of Light or FrameLights, optional
            A frame's scene lights, counted after the effect's own (:mod:`shadelab.frame_lights`).

        Returns
        -------
        dict of str to int
            ``#define`` name -> value.

        Raises
        ------
        InvalidArgumentError
            When the state cannot be drawn (e.g. texture_enabled without a texture).
        LimitExceededError
            When more lights of a type are enabled than a variant holds.
        """
        groups = self._variant_groups(frame_lights(lights))
        lit = self._lighting_enabled
        shading = self.shading
        m = self.material
        mats, m_amb = self._lit_materials()
        m_spec = any(any(x.specular_color) for x in mats)
        spec = lit and m_spec and any(light.shows_specular() for _, lst in groups for light in lst)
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
            **alpha_test_defines(self._alpha_cutoff),   # ALPHA_TEST only when there is a cutoff
            **term_defines(lit, mats, m_amb, spec, self._ambient_light_color,
                           [g for g in groups if g[0].type_name in _ALWAYS_DEFINED or g[1]], vc),
            **shadow_defines(groups, self._receives_shadow, lit),   # {} without shadows: the variant of old
        }

    @property
    def variant(self) -> ProgramKey:
        """The program key of the variant the current state selects (for an RGBA8 target)."""
        return ProgramKey.make(self.shader_name, self.defines())

    def check_uniform_limits(self, max_vertex_components: int, max_fragment_components: int,
                             lights: Any = None) -> None:
        """Raise :class:`LimitExceededError` if the active lights exceed the GL uniform limits.

        Parameters
        ----------
        max_vertex_components : int
            GL_MAX_VERTEX_UNIFORM_COMPONENTS of the context.
        max_fragment_components : int
            GL_MAX_FRAGMENT_UNIFORM_COMPONENTS of the context.
        lights : sequence of Light or FrameLights, optional
            A frame's scene lights (they count with the effect's own).

        Raises
        ------
        LimitExceededError
            When the variant's uniforms would not fit.
        """
        limit = min(max_vertex_components, max_fragment_components)
        scene = frame_lights(lights)
        static = self._cache.get("static")
        if static is not None and static.key[0] == self._version and static.limit_ok == limit \
                and static.key == self._static_key(static.key[-2], static.key[-1], scene):
            return
        need = 64 + (16 if self._lighting_enabled and self._two_sided else 0) + sum(
            len(lst) * cls.uniform_components for cls, lst in self.light_groups(scene))
        if need > limit:
            raise LimitExceededError(
                f"lights: this variant needs ~{need} uniform components, the GL limit is {limit} "
                "(GL_MAX_VERTEX/FRAGMENT_UNIFORM_COMPONENTS); use fewer lights"
            )
        if static is not None and static.key == self._static_key(static.key[-2], static.key[-1], scene):
            static.limit_ok = limit

    # -- uniforms ----------------------------------------------------------------
    def _frame_matrices(self, view: Any, projection: Any) -> None:
        """Use ``view`` / ``projection`` for this draw (None: the effect's own).

        The effect's properties are left untouched; a change from the matrices last used raises the bits
        (and bumps the upload state) as setting the property would.
        """
        c = self._cache
        v = self._view if view is None else frame_matrix("view", view)
        p = self._projection if projection is None else frame_matrix("projection", projection)
        vb = v.tobytes()
        if vb != c.get("view_bytes"):
            c["view"], c["view_bytes"] = v, vb
            self._dirty |= _WORLD_VIEW
            self._matrix_version += 1
        pb = p.tobytes()
        if pb != c.get("projection_in"):
            c["projection_matrix"], c["projection_in"] = p, pb
            self._dirty |= _PROJECTION
            self._matrix_version += 1

    def _derived(self) -> dict[str, Any]:
        return derive_matrices(self._cache, self._world, self._dirty)

    def view_lighting(self, target: TargetFormat = TargetFormat(), view: Any = None,
                      lights: Any = None) -> LightingState:
        """The float64 view-space lights and specular switches this effect draws with.

        ``view`` (None: the effect's own) places the lights: directions
        ``normalize(d @ view[:3, :3])``, positions ``[p, 1] @ view``
        (:func:`~shadelab.lights.view_direction`, :func:`~shadelab.lights.view_position`).
        The switches come from :meth:`defines` (SPECULAR_ENABLED, SPECULAR_BLINN,
        LOCAL_VIEWER), so specular that cannot show is skipped as the variant skips it.

        Parameters
        ----------
        target : TargetFormat, optional
            The target format (decides the specular switches through the defines).
        view : array_like, optional
            The 4x4 view matrix that places the lights; None: the effect's own.
        lights : sequence of Light or FrameLights, optional
            A frame's scene lights, after the effect's own (:mod:`shadelab.frame_lights`).

        Returns
        -------
        LightingState
            The float64 view-space lights, global ambient and switches.

        Raises
        ------
        InvalidArgumentError
            When ``view`` is not a finite 4x4 matrix or the state cannot be drawn.
        LimitExceededError
            When more lights of a type are enabled than a variant holds.
        """
        scene = frame_lights(lights)
        return self._lighting(self.defines(target, scene), self._view if view is None else as_matrix("view", view),
                              scene)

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

    def _static_key(self, target: TargetFormat, glsl_version: int, scene: FrameLights | None = None) -> tuple:
        """Everything but the matrices that the variant and its uniforms depend on.

        The effect's change counter, the material, every light slot and scene light (objects and their
        counters), the target.
        """
        lights = tuple((light, getattr(light, "version", None))
                       for light in (*self.directional_lights, *self.point_lights, *self.spot_lights, *self.lights))
        m, back = self._material, self._back_material
        return (self._version, m, m.version, lights, back, None if back is None else back.version,
                None if scene is None else scene.key, target, glsl_version)

    def _static(self, target: TargetFormat, glsl_version: int, scene: FrameLights | None = None) -> "_StaticDraw":
        """The part of a draw that does not move with the matrices, rebuilt only when its key changes."""
        key = self._static_key(target, glsl_version, scene)
        st = self._cache.get("static")
        if st is not None and st.key == key:
            return st
        defines = self.defines(target, scene)
        groups = tuple((cls, tuple(lst)) for cls, lst in self._variant_groups(scene) if lst)
        lit = bool(defines["LIGHTING_ENABLED"])
        u: dict[str, bytes] = {}
        material_uniforms(u, self._material, self._back_material, self._ambient_light_color, lit,
                          bool(defines["TWO_SIDED"]), defines)
        alpha_test_uniforms(u, self._alpha_cutoff)
        textures: tuple = ()
        if defines["TEXTURE_ENABLED"]:
            u["texture_sampler"] = np.int32(0).tobytes()
            textures = ((0, self._texture),)
        if lit:
            light_colour_uniforms(u, self._material, groups, bool(defines["TWO_SIDED"]))
        if defines["FOG_MODE"]:
            self._fog_uniforms(u)
        back = self._back_material
        light_state = tuple((light, light.version) for _, lst in groups for light in lst)
        state = (self._token, self._version, self.material, self.material.version, light_state,
                 defines["VERTEX_COLOR_ENABLED"], back, None if back is None else back.version)
        old = self._cache.get("key")
        pkey = old if (old is not None and self._cache.get("defines") == defines
                       and old.glsl_version == glsl_version) \
            else ProgramKey.make(self.shader_name, defines, glsl_version)
        st = _StaticDraw(key, defines, groups, lit, u, textures, state, pkey, self._attributes(defines),
                         bool(lit and defines["FLAT_SHADING"]))
        self._cache.update(static=st, key=pkey, defines=defines)
        return st

    def prepare(self, target: TargetFormat = TargetFormat(), glsl_version: int = 330, *,
                view: Any = None, projection: Any = None, lights: Any = None) -> PreparedDraw:
        """Validate the state, pick the variant and compute uniforms (no GL calls).

        ``view`` / ``projection`` (float64 4x4, row-vector), when given, are used
        for this draw instead of the effect's own (a frame's camera:
        :func:`shadelab.plan.plan_frame`); the effect's properties are not changed.

        Two parts, each rebuilt only when its inputs change: :meth:`_static` (the
        variant, the material, fog and light-colour uniforms) and the matrices
        (world-view, normal matrix, projection, the lights in view space).

        Parameters
        ----------
        target : TargetFormat, optional
            The target format the variant is built for (its shader defines).
        glsl_version : int, optional
            The ``#version`` of the shaders.
        view, projection : array_like, optional
            float64 4x4 row-vector matrices for this draw (a frame's camera); None: the effect's own.
        lights : sequence of Light or FrameLights, optional
            The frame's scene lights, which light this draw after the effect's own where lighting is
            on (:mod:`shadelab.frame_lights`); None: none.

        Returns
        -------
        PreparedDraw
            The program key, uniforms, textures, attributes and view-space lighting of the draw.

        Raises
        ------
        InvalidArgumentError
            When the state cannot be drawn (a singular world matrix with lighting, a texture missing ...).
        LimitExceededError
            When more lights of a type are enabled than a variant holds.
        """
        scene = frame_lights(lights)
        self._frame_matrices(view, projection)
        st = self._static(target, glsl_version, scene)
        state = (*st.state, self._matrix_version, target, glsl_version)  # the target picks the variant too
        prepared = self._cache.get("prepared")
        if prepared is not None and state == self._last_state:
            return prepared
        c = self._derived()
        u = self._matrix_uniforms(c, st.lit)
        u.update(st.uniforms)
        lighting = self._light_view_uniforms(u, st, c, scene) if st.lit else None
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

    def __repr__(self) -> str:
        return (f"BasicEffect(lighting_enabled={self._lighting_enabled}, shading={self.shading!r},"
                f" variant={self.variant})")
