"""Lights and materials.

Every setter validates its value (a clear :class:`InvalidArgumentError`
before any GL call) and bumps the object's ``version`` only on a real
change; effects compare versions to know what to re-upload.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import color3, finite_float, flag, unknown_attribute, vec3
from .errors import InvalidArgumentError

__all__ = ["DirectionalLight", "PointLight", "SpotLight", "Material", "ViewDirectionalLight", "ViewPointLight",
           "ViewSpotLight", "LightingState", "view_direction", "view_position"]


class _Versioned:
    """Attribute storage with validation and a change counter."""

    _fields: dict[str, Any] = {}

    def __init__(self, **kwargs: Any) -> None:
        object.__setattr__(self, "version", 0)
        unknown = set(kwargs) - set(self._fields)
        if unknown:
            raise InvalidArgumentError(
                f"{type(self).__name__}: unknown argument(s) {sorted(unknown)}; expected some of {sorted(self._fields)}"
            )
        for name in self._fields:
            object.__setattr__(self, name, None)
        object.__setattr__(self, "_initialising", True)
        for name, default in self._fields.items():
            setattr(self, name, kwargs.get(name, default))
        object.__setattr__(self, "_initialising", False)
        self._check()
        object.__setattr__(self, "version", 0)

    def _check(self) -> None:
        """Cross-field checks (after every set)."""

    def _validate(self, name: str, value: Any) -> Any:
        raise NotImplementedError

    def __setattr__(self, name: str, value: Any) -> None:
        if name not in self._fields:
            raise unknown_attribute(self, name, self._fields)
        v = self._validate(name, value)
        old = self.__dict__[name]
        if old != v:
            object.__setattr__(self, name, v)  # plain instance attribute: reads are direct
            if self._initialising:
                return
            try:
                self._check()
            except InvalidArgumentError:
                object.__setattr__(self, name, old)
                raise
            object.__setattr__(self, "version", self.version + 1)

    def __getattr__(self, name: str) -> Any:
        if name in type(self)._fields:
            return self.__dict__[name]
        if name.startswith("__"):  # copy/pickle probe dunders: plain AttributeError
            raise AttributeError(name)
        raise unknown_attribute(self, name, type(self)._fields)

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self._fields}

    def copy(self):
        return type(self)(**self.as_dict())

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and self.as_dict() == other.as_dict()  # type: ignore[attr-defined]

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.as_dict().items())
        return f"{type(self).__name__}({args})"


class DirectionalLight(_Versioned):
    """An infinitely distant light (XNA's ``DirectionalLight``).

    ``direction`` is the way the light travels, from the light into the scene
    (normalised when used; must be finite and non-zero).  shadelab's defaults:
    direction (0, -1, 0), white diffuse, black specular and ambient.
    """

    _fields = {
        "direction": (0.0, -1.0, 0.0),
        "diffuse_color": (1.0, 1.0, 1.0),
        "specular_color": (0.0, 0.0, 0.0),
        "ambient_color": (0.0, 0.0, 0.0),
        "enabled": True,
    }

    def _validate(self, name: str, value: Any) -> Any:
        if name == "direction":
            return vec3(f"{type(self).__name__}.direction", value, nonzero=True)
        if name == "enabled":
            return flag(f"{type(self).__name__}.enabled", value)
        return color3(f"{type(self).__name__}.{name}", value)


def _attenuation(name: str, value: Any) -> tuple[float, float, float]:
    k = vec3(name, value)
    if min(k) < 0.0:
        raise InvalidArgumentError(f"{name}: expected (k0, k1, k2) all >= 0, got {list(k)}")
    if not any(k):
        raise InvalidArgumentError(f"{name}: expected at least one of (k0, k1, k2) > 0, got {list(k)} (1/0 everywhere)")
    return k


class PointLight(_Versioned):
    """A positional light with attenuation ``1 / (k0 + k1 d + k2 d^2)``.

    ``attenuation`` = (k0, k1, k2), default (1, 0, 0) (no fall-off); all must
    be >= 0 and not all zero.
    """

    _fields = {
        "position": (0.0, 0.0, 0.0),
        "diffuse_color": (1.0, 1.0, 1.0),
        "specular_color": (1.0, 1.0, 1.0),
        "ambient_color": (0.0, 0.0, 0.0),
        "attenuation": (1.0, 0.0, 0.0),
        "enabled": True,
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

    def _validate_extra(self, name: str, value: Any) -> Any:
        return color3(f"{type(self).__name__}.{name}", value)


class SpotLight(PointLight):
    """A point light restricted to a cone (OpenGL spot semantics).

    ``cutoff`` is the half-angle of the cone in degrees, in [0, 90], or 180
    for no cone (then the light equals a :class:`PointLight`).  Inside the
    cone the light is scaled by ``cos(angle to the axis) ** exponent``.  An
    optional ``inner_cutoff`` (degrees, <= ``cutoff``) fades smoothly from
    the inner to the outer cone; ``None`` or equal to ``cutoff`` is a hard edge.
    """

    _fields = {
        **PointLight._fields,
        "direction": (0.0, 0.0, -1.0),
        "cutoff": 45.0,
        "exponent": 0.0,
        "inner_cutoff": None,
    }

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
        return super()._validate_extra(name, value)

    def _check(self) -> None:
        ic, cut = self.inner_cutoff, self.cutoff
        if ic is not None and cut is not None and cut != 180.0 and ic > cut:
            raise InvalidArgumentError(
                f"SpotLight.inner_cutoff: expected <= cutoff ({cut:g}), got {ic:g}"
            )

    @property
    def cos_cutoff(self) -> float:
        return -1.0 if self.cutoff == 180.0 else math.cos(math.radians(self.cutoff))

    @property
    def cos_inner(self) -> float:
        if self.inner_cutoff is None or self.cutoff == 180.0:
            return -2.0  # <= cos_cutoff: hard edge
        return math.cos(math.radians(self.inner_cutoff))


class Material(_Versioned):
    """Surface reflectances (linear RGB) and specular power ("sharpness").

    ``ambient_color=None`` folds M_a to M_d as BasicEffect does (and then a
    vertex colour replaces both); ``alpha`` in [0, 1]; ``specular_power`` >= 0
    (0 gives a constant specular of 1 on the lit side, OpenGL's limit).
    Defaults are BasicEffect's: white diffuse, black emissive, white specular,
    power 16, alpha 1.
    """

    _fields = {
        "diffuse_color": (1.0, 1.0, 1.0),
        "ambient_color": None,
        "specular_color": (1.0, 1.0, 1.0),
        "emissive_color": (0.0, 0.0, 0.0),
        "specular_power": 16.0,
        "alpha": 1.0,
    }

    def _validate(self, name: str, value: Any) -> Any:
        if name == "specular_power":
            return finite_float("specular_power", value, lo=0.0)
        if name == "alpha":
            return finite_float("alpha", value, lo=0.0, hi=1.0)
        if name == "ambient_color" and value is None:
            return None
        return color3(name, value)

    @property
    def effective_ambient(self) -> tuple[float, float, float]:
        """M_a: the ambient colour, or the diffuse colour when none is set."""
        return self.diffuse_color if self.ambient_color is None else self.ambient_color


# =============================================================================
# Lights in view space, float64: what BasicEffect uploads and the reference shades with
# =============================================================================

_F = NDArray[np.float64]


def view_direction(direction: Any, view: _F) -> _F:
    """A world direction in view space, unit length: ``normalize(d @ view[:3, :3])`` (float64)."""
    d = direction
    m = max(abs(float(x)) for x in d)
    if m > 0.0 and not 1e-30 < m < 1e30:  # a direction of 1e300 would overflow the norm (1e-300 underflow it)
        d = [float(x) / m for x in d]
    v = np.asarray(d, dtype=np.float64) @ view[:3, :3]
    n = math.sqrt(v.dot(v))   # what np.linalg.norm computes for a float64 vector, without its overhead
    return v / n if n > 0 else v


def view_position(position: Any, view: _F) -> _F:
    """A world point in view space: ``([p, 1] @ view)[:3]`` (float64)."""
    return (np.append(np.asarray(position, dtype=np.float64), 1.0) @ view)[:3]


def _a3(v: Any) -> _F:
    return np.asarray(v, dtype=np.float64).reshape(3)


@dataclass(frozen=True)
class ViewDirectionalLight:
    direction: _F          # unit, view space, the way the light travels
    ambient_color: _F
    diffuse_color: _F
    specular_color: _F

    @classmethod
    def of(cls, light: DirectionalLight, view: _F) -> "ViewDirectionalLight":
        return cls.placed(light, view_direction(light.direction, view))

    @classmethod
    def placed(cls, light: DirectionalLight, direction: _F) -> "ViewDirectionalLight":
        """``light`` with its view-space ``direction`` (:func:`view_direction`) already computed."""
        return cls(direction, _a3(light.ambient_color), _a3(light.diffuse_color), _a3(light.specular_color))


@dataclass(frozen=True)
class ViewPointLight:
    position: _F           # view space
    ambient_color: _F
    diffuse_color: _F
    specular_color: _F
    attenuation: _F        # (k0, k1, k2)

    @classmethod
    def of(cls, light: PointLight, view: _F) -> "ViewPointLight":
        return cls.placed(light, view_position(light.position, view))

    @classmethod
    def placed(cls, light: PointLight, position: _F) -> "ViewPointLight":
        """``light`` with its view-space ``position`` (:func:`view_position`) already computed."""
        return cls(position, _a3(light.ambient_color), _a3(light.diffuse_color), _a3(light.specular_color),
                   _a3(light.attenuation))


@dataclass(frozen=True)
class ViewSpotLight(ViewPointLight):
    direction: _F = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    cos_cutoff: float = -1.0
    cos_inner: float = -2.0
    exponent: float = 0.0

    @classmethod
    def of(cls, light: PointLight, view: _F) -> "ViewSpotLight":
        assert isinstance(light, SpotLight)
        return cls.placed_spot(light, view_position(light.position, view), view_direction(light.direction, view))

    @classmethod
    def placed_spot(cls, light: SpotLight, position: _F, direction: _F) -> "ViewSpotLight":
        """``light`` with its view-space position and direction already computed."""
        return cls(position, _a3(light.ambient_color), _a3(light.diffuse_color), _a3(light.specular_color),
                   _a3(light.attenuation), direction, float(light.cos_cutoff), float(light.cos_inner),
                   float(light.exponent))


@dataclass(frozen=True)
class LightingState:
    """Everything ``shade`` needs besides the material: view-space lights and switches."""

    ambient_light_color: _F
    dir_lights: tuple[ViewDirectionalLight, ...] = ()
    point_lights: tuple[ViewPointLight, ...] = ()
    spot_lights: tuple[ViewSpotLight, ...] = ()
    specular_enabled: bool = True
    specular_blinn: bool = True
    local_viewer: bool = True
