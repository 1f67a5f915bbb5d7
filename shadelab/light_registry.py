"""The registry of light types: what BasicEffect, the reference, the shader and the scene files read.

A light class (:class:`shadelab.lights.Light`) joins with :func:`register_light_type`;
:func:`light_chunk_source` makes the shader's ``chunks/lights/all.glsl`` from the registry.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from .errors import InvalidArgumentError
from .gl.resources import register_generated_shader

if TYPE_CHECKING:
    from .lights import Light

__all__ = ["LIGHT_TYPES", "register_light_type", "light_type", "light_chunk_source"]


#: The light types, in the order the shader and the reference add their terms.
LIGHT_TYPES: dict[str, type[Light]] = {}


def register_light_type(cls: type[Light]) -> type[Light]:
    """Add the light class ``cls`` to :data:`LIGHT_TYPES` (a class decorator).

    Parameters
    ----------
    cls : type
        A :class:`~shadelab.lights.Light` subclass with its class attributes set.

    Returns
    -------
    type
        ``cls``.

    Raises
    ------
    ValueError
        If its ``type_name`` is already registered to another class.
    """
    old = LIGHT_TYPES.get(cls.type_name)
    if old is not None and old is not cls:
        raise ValueError(f"light type {cls.type_name!r} is already registered to {old.__name__}")
    LIGHT_TYPES[cls.type_name] = cls
    return cls


def light_type(name: Any) -> type[Light]:
    """The registered light class named ``name`` (a scene file's ``type``).

    Parameters
    ----------
    name : str
        One of the keys of :data:`LIGHT_TYPES`.

    Returns
    -------
    type
        The :class:`~shadelab.lights.Light` subclass.

    Raises
    ------
    InvalidArgumentError
        If no light type has that name.
    """
    cls = LIGHT_TYPES.get(name) if isinstance(name, str) else None
    if cls is None:
        raise InvalidArgumentError(f"type: expected one of {sorted(LIGHT_TYPES)}, got {name!r}")
    return cls


def light_chunk_source() -> str:
    """The generated ``chunks/lights/all.glsl``: every registered type's chunk and ``add_lights()``.

    Returns
    -------
    str
        GLSL text: one ``#include`` per type of :data:`LIGHT_TYPES`, then
        ``add_lights(acc, P, N, V, m)`` calling each type's function where the
        variant has lights of that type (its count define > 0).
    """
    out = ["// Generated from shadelab.lights.LIGHT_TYPES (shadelab/lights.py: light_chunk_source)."]
    types = list(LIGHT_TYPES.values())
    out += [f'#include "{t.glsl_chunk}"' for t in types]
    out.append("void add_lights(inout vec3 acc, vec3 P, vec3 N, vec3 V, Material m) {")
    for t in types:
        out += [f"#if {t.count_define} > 0", f"    {t.glsl_function}(acc, P, N, V, m);", "#endif"]
    out.append("}")
    return "\n".join(out) + "\n"


register_generated_shader("chunks/lights/all.glsl", light_chunk_source)
