"""BasicEffect's lights: its light slots, XNA's default rig, and the lights a draw is lit by.

:class:`EffectLights` is a mixin of :class:`~shadelab.effects.BasicEffect` (the effect holds
the state).  A draw's lights are the effect's own enabled lights of each registered type,
followed by the frame's scene lights of that type (:mod:`shadelab.frame_lights`), where
lighting is on; the view-space records and uniforms of each light are made here.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InvalidArgumentError, LimitExceededError
from .frame_lights import FrameLights, combine_groups, frame_lights
from .lights import (
    LIGHT_TYPES,
    MAX_LIGHTS_PER_TYPE,
    DirectionalLight,
    Light,
    Material,
    PointLight,
    SpotLight,
)

if TYPE_CHECKING:
    from .light_views import LightingState

__all__ = ["EffectLights", "LIGHT_LISTS", "DEFAULT_LIGHTING_RIG", "DEFAULT_AMBIENT_LIGHT"]

#: BasicEffect's light lists and the type of their entries (``lights``: any registered type); the
#: directional lights are the three slots ``directional_light0..2``.
LIGHT_LISTS: tuple[tuple[str, type[Light]], ...] = (("point_lights", PointLight), ("spot_lights", SpotLight),
                                                     ("lights", Light))

#: XNA's EnableDefaultLighting: (direction, diffuse, specular) of the key, fill and back lights.
DEFAULT_LIGHTING_RIG = (
    ((-0.5265408, -0.5735765, -0.6275069), (1.0, 0.9607844, 0.8078432), (1.0, 0.9607844, 0.8078432)),
    ((0.7198464, 0.3420201, 0.6040227), (0.9647059, 0.7607844, 0.4078432), (0.0, 0.0, 0.0)),
    ((0.4545195, -0.7660444, 0.4545195), (0.3231373, 0.3607844, 0.3937255), (0.3231373, 0.3607844, 0.3937255)),
)
#: XNA's EnableDefaultLighting ambient light colour.
DEFAULT_AMBIENT_LIGHT = (0.05333332, 0.09882354, 0.1819608)


class EffectLights:
    """The lights of :class:`~shadelab.effects.BasicEffect` (a mixin: the effect holds the state)."""

    directional_light0: DirectionalLight
    directional_light1: DirectionalLight
    directional_light2: DirectionalLight
    point_lights: list[PointLight]
    spot_lights: list[SpotLight]
    lights: list[Light]
    _lighting_enabled: bool
    _two_sided: bool
    _material: Material
    _back_material: Material | None
    _ambient_light_color: tuple[float, float, float]

    def enable_default_lighting(self) -> None:
        """XNA's key / fill / back three-light rig and its ambient colour."""
        self.lighting_enabled = True
        self.ambient_light_color = DEFAULT_AMBIENT_LIGHT
        for light, (d, diff, spec) in zip(self.directional_lights, DEFAULT_LIGHTING_RIG, strict=True):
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

    def light_groups(self, lights: Any = None) -> tuple[tuple[type[Light], list[Light]], ...]:
        """Every registered light type with its enabled lights, in :data:`~shadelab.lights.LIGHT_TYPES` order.

        The directional slots, ``point_lights`` and ``spot_lights`` come first in their
        types (a light in a slot list shines as that list's type), then ``lights`` by type,
        then the frame's scene lights ``lights`` of the type, in the order given.

        Parameters
        ----------
        lights : sequence of Light or FrameLights, optional
            A frame's scene lights (:func:`shadelab.frame_lights.frame_lights`); None: the effect's own only.

        Returns
        -------
        tuple of (type, list)
            One pair per registered type (empty lists where lighting is off).

        Raises
        ------
        InvalidArgumentError
            An entry of a light list that is not a light of the expected type.
        LimitExceededError
            More than MAX_LIGHTS_PER_TYPE enabled lights of one type (the effect's and the frame's together).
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
        return combine_groups(tuple(groups.items()), frame_lights(lights))

    def _lit_materials(self) -> tuple[tuple[Material, ...], bool]:
        """The materials this draw lights (the back one too when two-sided) and whether M_a shows."""
        m = self._material
        two = self._lighting_enabled and self._two_sided
        mats = (m,) if not two else (m, m if self._back_material is None else self._back_material)
        return mats, any(any(x.effective_ambient) for x in mats)

    def _variant_groups(self, scene: FrameLights | None = None) -> tuple[tuple[type[Light], list[Light]], ...]:
        """:meth:`light_groups` less the lights whose terms cannot show (``Light.takes_part``)."""
        m_amb = self._lit_materials()[1]
        return tuple((cls, [light for light in lst if light.takes_part(m_amb)])
                     for cls, lst in self.light_groups(scene))

    def _lighting(self, defines: dict[str, int], view: Any, scene: FrameLights | None = None) -> LightingState:
        recs = tuple(light.placed(view, None, cls) for cls, lst in self._variant_groups(scene) for light in lst)
        return self._lighting_state(defines, recs)

    def _lighting_state(self, defines: dict[str, int], records: tuple) -> LightingState:
        """The LightingState of the view-space light ``records`` (in light-type order)."""
        from .light_views import LightingState

        return LightingState(np.asarray(self._ambient_light_color, dtype=np.float64), records,
                             bool(defines["SPECULAR_ENABLED"]), bool(defines["SPECULAR_BLINN"]),
                             bool(defines["LOCAL_VIEWER"]))

    def _light_view_uniforms(self, u: dict[str, bytes], st: Any, c: dict[str, Any],
                             scene: FrameLights | None = None) -> Any:
        """Step of :meth:`BasicEffect.prepare`: each light's view-space uniforms (:meth:`Light.pack_view`).

        An effect's own light is placed once per frame and light state; a scene light is placed and
        packed once per frame and view (:meth:`FrameLights.view_form`) and only named with its slot
        here.  Returns the maker of the float64 LightingState.
        """
        view, key = c["view"], c["view_bytes"]
        records = []
        for cls, lst in st.lights:
            for i, light in enumerate(lst):
                prefix = f"{cls.glsl_array}[{i}]."
                if scene is not None and light in scene:
                    rec, packed = scene.view_form(light, cls, view, key)
                    for name, b in packed.items():
                        u[prefix + name] = b
                else:
                    rec = light.placed(view, key, cls)
                    cls.pack_view(light, u, prefix, rec)
                records.append(rec)
        # the reference reads the float64 LightingState; GL needs only the bytes: built on first use
        return functools.partial(self._lighting_state, st.defines, tuple(records))

    # set by the effect's properties (declared for the type checker)
    lighting_enabled: bool
    ambient_light_color: Any
