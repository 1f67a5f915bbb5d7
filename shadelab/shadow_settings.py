"""The shadow settings of a light: their defaults and validation (no GL).

Re-exported by :mod:`shadelab.shadows`, whose docstring and docs/SHADOWS.md ("Settings") say what
each field means; the light classes (:mod:`shadelab.lights`) validate their shadow fields here.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

from ._validate import choice, finite_float, flag, show, vec3
from .errors import InvalidArgumentError

__all__ = ["SHADOW_FIELDS", "DIR_SHADOW_FIELDS", "SPOT_SHADOW_FIELDS", "POINT_SHADOW_FIELDS", "SHADOW_FILTERS",
           "MAX_SHADOW_MAP_SIZE", "shadow_field", "check_spot_shadow"]

#: The filters a shadow-casting light takes.
SHADOW_FILTERS = ("hard", "pcf", "pcf_poisson")
#: The largest ``shadow_map_size`` a light takes (a frame also checks the context's GL_MAX_TEXTURE_SIZE).
MAX_SHADOW_MAP_SIZE = 1 << 15
#: The fields every shadow-casting light type has, with their defaults.
SHADOW_FIELDS: dict[str, Any] = {
    "cast_shadows": False,
    "shadow_map_size": 1024,
    "shadow_bias": 0.002,
    "shadow_slope_bias": 0.002,
    "normal_offset": 0.0,
    "shadow_filter": "hard",
    "shadow_pcf_size": 3,
}
DIR_SHADOW_FIELDS: dict[str, Any] = {**SHADOW_FIELDS, "shadow_bounds": None}
SPOT_SHADOW_FIELDS: dict[str, Any] = {**SHADOW_FIELDS, "shadow_range": None}
POINT_SHADOW_FIELDS: dict[str, Any] = {**SHADOW_FIELDS, "shadow_range": None}

def _size(name: str, value: Any) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise InvalidArgumentError(f"{name}: expected a positive int (texels), got {show(value)}")
    n = int(value)
    if not 1 <= n <= MAX_SHADOW_MAP_SIZE:
        raise InvalidArgumentError(f"{name}: expected a positive int up to {MAX_SHADOW_MAP_SIZE}, got {n}")
    return n


def _kernel(name: str, value: Any) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) \
            or not (1 <= int(value) <= 15 and int(value) % 2 == 1):
        raise InvalidArgumentError(f"{name}: expected an odd int in [1, 15] (texels), got {show(value)}")
    return int(value)


def _filter(name: str, value: Any) -> str:
    if isinstance(value, str) and value not in SHADOW_FILTERS:
        import difflib

        close = difflib.get_close_matches(value, SHADOW_FILTERS, n=1, cutoff=0.5)
        if close:
            raise InvalidArgumentError(f"{name}: unknown filter {value!r}; did you mean {close[0]!r}? "
                                       f"(expected one of {', '.join(map(repr, SHADOW_FILTERS))})")
    return choice(name, value, SHADOW_FILTERS)


def _bounds(name: str, value: Any) -> Any:
    if value is None:
        return None
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
        raise InvalidArgumentError(f"{name}: expected None or a world box ((x0, y0, z0), (x1, y1, z1)), "
                                   f"got {show(value)}")
    lo, hi = vec3(f"{name}[0]", value[0]), vec3(f"{name}[1]", value[1])
    if not all(a <= b for a, b in zip(lo, hi, strict=True)):
        raise InvalidArgumentError(f"{name}: expected lo <= hi on every axis, got {[list(lo), list(hi)]}")
    return (lo, hi)


def _range(name: str, value: Any) -> Any:
    if value is None:
        return None
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
        raise InvalidArgumentError(f"{name}: expected None or (near, far) with 0 < near < far, got {show(value)}")
    near, far = finite_float(f"{name}[0]", value[0]), finite_float(f"{name}[1]", value[1])
    if not 0.0 < near < far:
        raise InvalidArgumentError(f"{name}: expected (near, far) with 0 < near < far, got {[near, far]}")
    return (near, far)


def shadow_field(cls: str, name: str, value: Any) -> Any:
    """Validate the shadow field ``name`` of a light of class ``cls``; errors name ``cls.name``.

    Parameters
    ----------
    cls : str
        The light class's name (for the message).
    name : str
        A key of :data:`DIR_SHADOW_FIELDS` or :data:`SPOT_SHADOW_FIELDS`.
    value : object
        The value given.

    Returns
    -------
    object
        The validated value.

    Raises
    ------
    InvalidArgumentError
        When the value is not valid for the field.
    """
    arg = f"{cls}.{name}"
    if name == "cast_shadows":
        return flag(arg, value)
    if name == "shadow_map_size":
        return _size(arg, value)
    if name in ("shadow_bias", "shadow_slope_bias", "normal_offset"):
        return finite_float(arg, value, lo=0.0)
    if name == "shadow_filter":
        return _filter(arg, value)
    if name == "shadow_pcf_size":
        return _kernel(arg, value)
    if name == "shadow_bounds":
        return _bounds(arg, value)
    return _range(arg, value)


def check_spot_shadow(light: Any) -> None:
    """A shadow-casting spot light needs a cone narrower than 90 degrees (its map is one perspective view).

    Parameters
    ----------
    light : SpotLight
        The light.

    Raises
    ------
    InvalidArgumentError
        When ``cast_shadows`` is True and ``cutoff`` >= 90.
    """
    if light.cast_shadows and light.cutoff is not None and light.cutoff >= 90.0:
        raise InvalidArgumentError(f"SpotLight.cast_shadows: a shadow-casting spot light needs cutoff < 90 "
                                   f"degrees (one perspective shadow map), got cutoff={light.cutoff:g}")
