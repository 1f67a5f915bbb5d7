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

import functools
from typing import Any

import numpy as np

from ._validate import StrictAttributes, as_f4
from .camera import as_matrix
from .draw import Effect, EffectDirtyFlags, PreparedDraw, TargetFormat, derive_matrices, frame_matrix  # noqa: F401
from .draw import StaticDraw as _StaticDraw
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
from .gl.glsl import ProgramKey
from .lights import (
    LIGHT_TYPES,
    MAX_LIGHTS_PER_TYPE,
    DirectionalLight,
    Light,
    LightingState,
    Material,
    PointLight,
    SpotLight,
)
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

__all__ = [
    "Effect",
    "BasicEffect",
    "EffectDirtyFlags",
    "PreparedDraw",
    "TargetFormat",
    "MAX_LIGHTS_PER_TYPE",
    "LIGHT_LISTS",
    "SHADING_MODES",
    "SPECULAR_MODELS",
    "FOG_MODES",
    "CULL_MODES",
    "BLEND_MODES",
]

_IDENTITY = np.eye(4)
_ALL = EffectDirtyFlags.ALL.value
_WORLD_VIEW = EffectDirtyFlags.WORLD_VIEW.value
_PROJECTION = EffectDirtyFlags.PROJECTION.value
#: BasicEffect's light lists and the type of their entries (``lights``: any registered type); the
#: directional lights are the three slots ``directional_light0..2``.
LIGHT_LISTS: tuple[tuple[str, type[Light]], ...] = (("point_lights", PointLight), ("spot_lights", SpotLight),
                                                     ("lights", Light))


class BasicEffect(StrictAttributes, EffectProperties, Effect):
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

    def enable_default_lighting(self) -> None:
        """XNA's key / fill / back three-light rig and its ambient colour."""
        self.lighting_enabled = True
        self.ambient_light_color = (0.05333332, 0.09882354, 0.1819608)
        rig = (
            ((-0.5265408, -0.5735765, -0.6275069), (1.0, 0.9607844, 0.8078432), (1.0, 0.9607844, 0.8078432)),
            ((0.7198464, 0.3420201, 0.6040227), (0.9647059, 0.7607844, 0.4078432), (0.0, 0.0, 0.0)),
            ((0.4545195, -0.7660444, 0.4545195), (0.3231373, 0.3607844, 0.3937255), (0.3231373, 0.3607844, 0.3937255)),
        )
        for light, (d, diff, spec) in zip(self.directional_lights, rig, strict=True):
            light.direction, light.diffuse_color, light.specular_color = d, diff, spec
            light.ambient_color = (0.0, 0.0, 0.0)
            light.enabled = True

    @property
    def directional_lights(self) -> tuple[DirectionalLight, DirectionalLight, DirectionalLight]:
        """``(directional_light0, directional_light1, directional_light2)``."""
        return (self.directional_light0, self.directional_light1, self.directional_light2)

    def active_lights(self) -> tuple[list[DirectionalLight], list[PointLight], list[SpotLight]]:
        """Enabled directional, point and spot lights, in slot order (:meth:`light_groups` has every type).

        Returns
        -------
        directional : list of DirectionalLight
            The enabled directional lights.
        point : list of PointLight
            The enabled point lights.
        spot : list of SpotLight
            The enabled spot lights.

        Raises
        ------
        InvalidArgumentError
            When a light list holds something that is not a light of its type.
        LimitExceededError
            When more than :data:`MAX_LIGHTS_PER_TYPE` lights of a type are enabled.
        """
        groups: dict[type[Light], Any] = dict(self.light_groups())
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
        for kind, cls in LIGHT_LISTS:
            for i, light in enumerate(getattr(self, kind)):
                if not isinstance(light, cls) or type(light).type_name not in LIGHT_TYPES:
                    what = cls.__name__ if cls is not Light else f"light of a registered type {sorted(LIGHT_TYPES)}"
                    raise InvalidArgumentError(f"{kind}[{i}]: expected a {what}, got {type(light).__name__}")
        groups[DirectionalLight] += [light for light in self.directional_lights if light.enabled]
        groups[PointLight] += [light for light in self.point_lights if light.enabled]
        groups[SpotLight] += [light for light in self.spot_lights if light.enabled]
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
        return tuple((cls, [light for light in lst if light.takes_part(m_amb)]) for cls, lst in self.light_groups())

    # -- variant -------------------------------------------------------------
    def defines(self, target: TargetFormat = TargetFormat()) -> dict[str, int]:
        """The ``#define`` switches of the variant this state needs (model only what the scene needs).

        Parameters
        ----------
        target : TargetFormat, optional
            The target format (its defines are included).

        Returns
        -------
        dict of str to int
            ``#define`` name -> value.

        Raises
        ------
        InvalidArgumentError
            When the state cannot be drawn (e.g. texture_enabled without a texture).
        """
        groups = self._variant_groups()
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
            **term_defines(lit, mats, m_amb, spec, self._ambient_light_color,
                           [g for g in groups if g[0].type_name in _ALWAYS_DEFINED or g[1]], vc),
        }

    @property
    def variant(self) -> ProgramKey:
        """The program key of the variant the current state selects (for an RGBA8 target)."""
        return ProgramKey.make(self.shader_name, self.defines())

    def check_uniform_limits(self, max_vertex_components: int, max_fragment_components: int) -> None:
        """Raise :class:`LimitExceededError` if the active lights exceed the GL uniform limits.

        Parameters
        ----------
        max_vertex_components : int
            GL_MAX_VERTEX_UNIFORM_COMPONENTS of the context.
        max_fragment_components : int
            GL_MAX_FRAGMENT_UNIFORM_COMPONENTS of the context.

        Raises
        ------
        LimitExceededError
            When the variant's uniforms would not fit.
        """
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

    def view_lighting(self, target: TargetFormat = TargetFormat(), view: Any = None) -> LightingState:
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

        Returns
        -------
        LightingState
            The float64 view-space lights, global ambient and switches.

        Raises
        ------
        InvalidArgumentError
            When ``view`` is not a finite 4x4 matrix or the state cannot be drawn.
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
        """Everything but the matrices that the variant and its uniforms depend on.

        The effect's change counter, the material and every light slot (objects and their counters), the target.
        """
        lights = tuple((light, getattr(light, "version", None))
                       for light in (*self.directional_lights, *self.point_lights, *self.spot_lights, *self.lights))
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
        material_uniforms(u, self._material, self._back_material, self._ambient_light_color, lit,
                          bool(defines["TWO_SIDED"]), defines)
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
                view: Any = None, projection: Any = None) -> PreparedDraw:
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
        self._frame_matrices(view, projection)
        st = self._static(target, glsl_version)
        state = (*st.state, self._matrix_version, target, glsl_version)  # the target picks the variant too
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
        """Step of :meth:`prepare`: each light's view-space uniforms (:meth:`Light.pack_view`).

        Its record is placed once per frame and light state; returns the maker of the float64 LightingState.
        """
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
        return (f"BasicEffect(lighting_enabled={self._lighting_enabled}, shading={self.shading!r},"
                f" variant={self.variant})")
