"""Lights and materials: the registered light types (their base and :class:`Material`: :mod:`shadelab.light_base`).

Every setter validates its value (a clear :class:`InvalidArgumentError`
before any GL call) and bumps the object's ``version`` only on a real
change; effects compare versions to know what to re-upload.
"""

from __future__ import annotations

import importlib
import math
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from ._validate import F32_MAX, as_f4, color3, finite_float, flag, vec3
from .errors import InvalidArgumentError
from .light_base import Light, Material, light_mask
from .light_registry import LIGHT_TYPES, light_chunk_source, light_type, register_light_type  # noqa: F401
from .shadows import DIR_SHADOW_FIELDS, POINT_SHADOW_FIELDS, SPOT_SHADOW_FIELDS, check_spot_shadow, shadow_field

if TYPE_CHECKING:  # loaded with the first light placed in view space (see __getattr__): an unlit draw needs none
    from .light_views import (
        LightingState,
        ViewDirectionalLight,
        ViewHemisphereLight,
        ViewPointLight,
        ViewSpotLight,
        view_direction,
        view_position,
    )

#: The view-space records and functions of :mod:`shadelab.light_views`, re-exported here: five frozen
#: dataclasses (~30 generated methods compiled at import) that an unlit draw never makes.
_VIEW_NAMES = ("LightingState", "ViewDirectionalLight", "ViewHemisphereLight", "ViewPointLight", "ViewSpotLight",
               "view_direction", "view_position")


def __getattr__(name: str) -> Any:
    """The names of :data:`_VIEW_NAMES`, from :mod:`shadelab.light_views` on first use."""
    if name not in _VIEW_NAMES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(".light_views", __package__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the lazily re-exported ones included."""
    return sorted(set(globals()) | set(_VIEW_NAMES))


__all__ = ["DirectionalLight", "PointLight", "SpotLight", "HemisphereLight", "Material", "ViewDirectionalLight",
           "ViewPointLight", "ViewSpotLight", "ViewHemisphereLight", "LightingState", "view_direction",
           "view_position", "LIGHT_TYPES", "register_light_type", "light_type", "MAX_LIGHTS_PER_TYPE"]

#: Lights of each type one BasicEffect draw may use.  Each light costs up to 21
#: uniform components (:attr:`Light.uniform_components`); 8 of each type stays
#: far below the GL 3.3 minimum of 1024 components per stage.
MAX_LIGHTS_PER_TYPE = 8


@register_light_type
class DirectionalLight(Light):
    """An infinitely distant light (XNA's ``DirectionalLight``).

    ``direction`` is the way the light travels, from the light into the scene
    (normalised when used; must be finite and non-zero).  shadelab's defaults:
    direction (0, -1, 0), white diffuse, black specular and ambient.

    Parameters
    ----------
    **kwargs
        Initial values of the fields, by name; others keep their defaults.
        The fields: ``direction``, the colours, ``enabled``; ``cast_shadows`` and its settings (docs/SHADOWS.md).

    Raises
    ------
    InvalidArgumentError
        When a keyword names no field or its value is not valid for it.
    """

    _fields = {
        "direction": (0.0, -1.0, 0.0),
        "diffuse_color": (1.0, 1.0, 1.0),
        "specular_color": (0.0, 0.0, 0.0),
        "ambient_color": (0.0, 0.0, 0.0),
        "enabled": True,
        **DIR_SHADOW_FIELDS,   # cast_shadows and its settings: shadelab/shadows.py
    }

    type_name = "directional"
    glsl_array, count_define = "dir_lights", "NUM_DIR_LIGHTS"
    glsl_chunk, glsl_function = "chunks/lights/directional.glsl", "add_dir_lights"
    uniform_components = 12
    term_switches = ("DIR_AMBIENT_MASK", "DIR_SPECULAR_MASK")

    def _validate(self, name: str, value: Any) -> Any:
        if name == "direction":
            return vec3(f"{type(self).__name__}.direction", value, nonzero=True)
        if name == "enabled":
            return flag(f"{type(self).__name__}.enabled", value)
        if name in DIR_SHADOW_FIELDS:
            return shadow_field(type(self).__name__, name, value)
        return color3(f"{type(self).__name__}.{name}", value)

    def _place(self, view: Any) -> "ViewDirectionalLight":
        from .light_views import ViewDirectionalLight

        return ViewDirectionalLight.of(self, view)

    def pack_view(self, u: dict, prefix: str, record: Any) -> None:  # noqa: D102 - Light's
        u[prefix + "direction"] = as_f4(record.direction)

    @classmethod
    def term_defines(cls, lights: Sequence[Any], m_amb: bool, spec: bool) -> dict[str, int]:  # noqa: D102
        return {"DIR_AMBIENT_MASK": light_mask(lights, lambda light: m_amb and any(light.ambient_color)),
                "DIR_SPECULAR_MASK": light_mask(lights, lambda light: spec and any(light.specular_color))}


def _view_position_f4(prefix: str, pos: Any) -> bytes:
    """A view-space light position as float32 bytes; an error naming the light where it does not fit a float32."""
    m = float(abs(pos).max())
    if not m <= F32_MAX:
        raise InvalidArgumentError(f"{prefix}position: in view space (position @ view) it lies beyond the float32 "
                                   f"range the GPU computes in; move the light or the camera nearer "
                                   f"(|v| up to {m:.4g} > {F32_MAX:.4g})")
    return as_f4(pos)


def _attenuation(name: str, value: Any) -> tuple[float, float, float]:
    k = vec3(name, value)
    if min(k) < 0.0:
        raise InvalidArgumentError(f"{name}: expected (k0, k1, k2) all >= 0, got {list(k)}")
    if not any(k):
        raise InvalidArgumentError(f"{name}: expected at least one of (k0, k1, k2) > 0, got {list(k)} (1/0 everywhere)")
    return k


#: The fields a point light and a spot light share (a spot light's own and its shadow settings follow them).
_POSITIONAL_FIELDS = {
    "position": (0.0, 0.0, 0.0),
    "diffuse_color": (1.0, 1.0, 1.0),
    "specular_color": (1.0, 1.0, 1.0),
    "ambient_color": (0.0, 0.0, 0.0),
    "attenuation": (1.0, 0.0, 0.0),
    "enabled": True,
}


@register_light_type
class PointLight(Light):
    """A positional light with attenuation ``1 / (k0 + k1 d + k2 d^2)``.

    ``attenuation`` = (k0, k1, k2), default (1, 0, 0) (no fall-off); all must
    be >= 0 and not all zero.

    Parameters
    ----------
    **kwargs
        Initial values of the fields, by name; others keep their defaults.
        The fields: ``position``, the colours, ``attenuation``, ``enabled``; ``cast_shadows`` and its
        settings (a cube of six faces; ``shadow_range`` along each face's axis: docs/SHADOWS.md).

    Raises
    ------
    InvalidArgumentError
        When a keyword names no field or its value is not valid for it.
    """

    _fields = {
        **_POSITIONAL_FIELDS,
        **POINT_SHADOW_FIELDS,   # cast_shadows and its settings: shadelab/shadows.py, shadelab/shadow_cube.py
    }

    def _validate(self, name: str, value: Any) -> Any:
        cls = type(self).__name__
        if name == "position":
            return vec3(f"{cls}.position", value)
        if name == "enabled":
            return flag(f"{cls}.enabled", value)
        if name == "attenuation":
            return _attenuation(f"{cls}.attenuation", value)
        return self._validate_extra(name, value)

    type_name = "point"
    glsl_array, count_define = "point_lights", "NUM_POINT_LIGHTS"
    glsl_chunk, glsl_function = "chunks/lights/point.glsl", "add_point_lights"
    uniform_components = 15
    term_switches: tuple[str, ...] = ("POINT_AMBIENT_MASK", "POINT_SPECULAR_MASK", "POINT_ATTENUATION_MASK")

    def _validate_extra(self, name: str, value: Any) -> Any:
        if name in POINT_SHADOW_FIELDS:
            return shadow_field(type(self).__name__, name, value)
        return color3(f"{type(self).__name__}.{name}", value)

    def _place(self, view: Any) -> "ViewPointLight":
        from .light_views import ViewPointLight

        return ViewPointLight.of(self, view)

    def pack_colors(self, u: dict, prefix: str, ma: Any, md: Any, ms: Any) -> None:  # noqa: D102 - Light's
        Light.pack_colors(self, u, prefix, ma, md, ms)
        u[prefix + "attenuation"] = as_f4(self.attenuation)

    def pack_view(self, u: dict, prefix: str, record: Any) -> None:  # noqa: D102 - Light's
        u[prefix + "position"] = _view_position_f4(prefix, record.position)

    @classmethod
    def term_defines(cls, lights: Sequence[Any], m_amb: bool, spec: bool) -> dict[str, int]:  # noqa: D102
        return {"POINT_AMBIENT_MASK": light_mask(lights, lambda light: m_amb and any(light.ambient_color)),
                "POINT_SPECULAR_MASK": light_mask(lights, lambda light: spec and any(light.specular_color)),
                "POINT_ATTENUATION_MASK": light_mask(lights, lambda light: tuple(light.attenuation) != (1.0, 0.0, 0.0))}


@register_light_type
class SpotLight(PointLight):
    """A point light restricted to a cone (OpenGL spot semantics).

    ``cutoff`` is the half-angle of the cone in degrees, in [0, 90], or 180
    for no cone (then the light equals a :class:`PointLight`).  Inside the
    cone the light is scaled by ``cos(angle to the axis) ** exponent``.  An
    optional ``inner_cutoff`` (degrees, <= ``cutoff``) fades smoothly from
    the inner to the outer cone; ``None`` or equal to ``cutoff`` is a hard edge.

    Parameters
    ----------
    **kwargs
        Initial values of the fields, by name; others keep their defaults.
        The fields: those of :class:`PointLight`, ``direction``, ``cutoff``, ``inner_cutoff``,
        ``exponent``; ``cast_shadows`` and its settings (docs/SHADOWS.md; cutoff < 90 to cast).

    Raises
    ------
    InvalidArgumentError
        When a keyword names no field or its value is not valid for it.
        Also when ``inner_cutoff`` exceeds ``cutoff``.
    """

    _fields = {
        **_POSITIONAL_FIELDS,
        "direction": (0.0, 0.0, -1.0),
        "cutoff": 45.0,
        "exponent": 0.0,
        "inner_cutoff": None,
        **SPOT_SHADOW_FIELDS,   # cast_shadows and its settings: shadelab/shadows.py
    }

    type_name = "spot"
    glsl_array, count_define = "spot_lights", "NUM_SPOT_LIGHTS"
    glsl_chunk, glsl_function = "chunks/lights/spot.glsl", "add_spot_lights"
    uniform_components = 21
    term_switches: tuple[str, ...] = ("SPOT_AMBIENT_MASK", "SPOT_SPECULAR_MASK", "SPOT_ATTENUATION_MASK",
                                      "SPOT_CONE_MASK")

    def _place(self, view: Any) -> "ViewSpotLight":
        from .light_views import ViewSpotLight

        return ViewSpotLight.of(self, view)

    def pack_colors(self, u: dict, prefix: str, ma: Any, md: Any, ms: Any) -> None:  # noqa: D102 - Light's
        PointLight.pack_colors(self, u, prefix, ma, md, ms)
        u[prefix + "cos_cutoff"] = as_f4([self.cos_cutoff])
        u[prefix + "cos_inner"] = as_f4([self.cos_inner])
        u[prefix + "exponent"] = as_f4([self.exponent])

    def pack_view(self, u: dict, prefix: str, record: Any) -> None:  # noqa: D102 - Light's
        u[prefix + "position"] = _view_position_f4(prefix, record.position)
        u[prefix + "direction"] = as_f4(record.direction)

    @classmethod
    def term_defines(cls, lights: Sequence[Any], m_amb: bool, spec: bool) -> dict[str, int]:  # noqa: D102
        return {"SPOT_AMBIENT_MASK": light_mask(lights, lambda light: m_amb and any(light.ambient_color)),
                "SPOT_SPECULAR_MASK": light_mask(lights, lambda light: spec and any(light.specular_color)),
                "SPOT_ATTENUATION_MASK": light_mask(lights, lambda light: tuple(light.attenuation) != (1.0, 0.0, 0.0)),
                "SPOT_CONE_MASK": light_mask(lights, lambda light: light.cos_cutoff > -1.0)}

    def _validate_extra(self, name: str, value: Any) -> Any:
        if name == "direction":
            return vec3("SpotLight.direction", value, nonzero=True)
        if name == "cutoff":
            c = finite_float("SpotLight.cutoff", value, lo=0.0)
            if not (c <= 90.0 or c == 180.0):
                raise InvalidArgumentError(f"SpotLight.cutoff: expected degrees in [0, 90] or exactly 180, got {c:g}")
            return c
        if name == "exponent":
            return finite_float("SpotLight.exponent", value, lo=0.0)
        if name == "inner_cutoff":
            return None if value is None else finite_float("SpotLight.inner_cutoff", value, lo=0.0, hi=90.0)
        if name in SPOT_SHADOW_FIELDS:
            return shadow_field("SpotLight", name, value)
        return super()._validate_extra(name, value)

    def _check(self) -> None:
        check_spot_shadow(self)
        ic, cut = self.inner_cutoff, self.cutoff
        if ic is not None and cut is not None and cut != 180.0 and ic > cut:
            raise InvalidArgumentError(
                f"SpotLight.inner_cutoff: expected <= cutoff ({cut:g}), got {ic:g}"
            )

    @property
    def cos_cutoff(self) -> float:
        """``cos(cutoff)``, or -1 for ``cutoff`` 180 (no cone)."""
        return -1.0 if self.cutoff == 180.0 else math.cos(math.radians(self.cutoff))

    @property
    def cos_inner(self) -> float:
        """``cos(inner_cutoff)``, or -2 (below any ``cos_cutoff``: a hard edge) without an inner cone."""
        if self.inner_cutoff is None or self.cutoff == 180.0:
            return -2.0  # <= cos_cutoff: hard edge
        return math.cos(math.radians(self.inner_cutoff))


@register_light_type
class HemisphereLight(Light):
    """A sky / ground light (three.js's ``HemisphereLight``): an ambient term that depends on the normal.

    colour += mix(ground_color, sky_color, 0.5 + 0.5 N.up) (x) M_a, with ``up`` (normalised,
    finite and non-zero) the world direction towards the sky, placed in view space like a
    directional light's direction.  No diffuse or specular term; attenuation and cone do
    not apply.  shadelab's defaults: white sky, black ground, up (0, 1, 0).

    Parameters
    ----------
    **kwargs
        Initial values of the fields, by name; others keep their defaults.
        The fields: ``sky_color``, ``ground_color``, ``up``, ``enabled``.

    Raises
    ------
    InvalidArgumentError
        When a keyword names no field or its value is not valid for it.
    """

    _fields = {
        "sky_color": (1.0, 1.0, 1.0),
        "ground_color": (0.0, 0.0, 0.0),
        "up": (0.0, 1.0, 0.0),
        "enabled": True,
    }
    type_name = "hemisphere"
    glsl_array, count_define = "hemisphere_lights", "NUM_HEMISPHERE_LIGHTS"
    glsl_chunk, glsl_function = "chunks/lights/hemisphere.glsl", "add_hemisphere_lights"
    uniform_components = 9

    def _validate(self, name: str, value: Any) -> Any:
        if name == "up":
            return vec3("HemisphereLight.up", value, nonzero=True)
        if name == "enabled":
            return flag("HemisphereLight.enabled", value)
        return color3(f"HemisphereLight.{name}", value)

    def takes_part(self, m_amb: bool) -> bool:
        """Only where the term can show: M_a and one of the two colours not black.

        Parameters
        ----------
        m_amb : bool
            The lit materials' ambient colour is not black.

        Returns
        -------
        bool
            Whether the light is in the variant.
        """
        return m_amb and (any(self.sky_color) or any(self.ground_color))

    def shows_specular(self) -> bool:
        """A hemisphere light has no specular term.

        Returns
        -------
        bool
            False.
        """
        return False

    def _place(self, view: Any) -> "ViewHemisphereLight":
        from .light_views import ViewHemisphereLight, a3, view_direction

        return ViewHemisphereLight(view_direction(self.up, view), a3(self.sky_color), a3(self.ground_color))

    def pack_colors(self, u: dict, prefix: str, ma: Any, md: Any, ms: Any) -> None:  # noqa: D102 - Light's
        u[prefix + "sky_color"] = as_f4(np.multiply(self.sky_color, ma))
        u[prefix + "ground_color"] = as_f4(np.multiply(self.ground_color, ma))

    def pack_view(self, u: dict, prefix: str, record: Any) -> None:  # noqa: D102 - Light's
        u[prefix + "up"] = as_f4(record.up)
