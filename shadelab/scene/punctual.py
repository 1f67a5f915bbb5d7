"""glTF ``KHR_lights_punctual`` lights as shadelab scene lights (``Scene.lights``).

trimesh does not read the extension, so the lights come from the glTF document
(:mod:`shadelab.scene.gltf_json`): each node of the default scene whose
``extensions.KHR_lights_punctual.light`` names a light places it with its world matrix (the
light shines down the node's -Z, from its origin).  The conversion (docs/SCENES.md, "Lights"):

* ``color`` x ``intensity`` -> ``diffuse_color`` and ``specular_color`` (no photometric units:
  an intensity of 1 is a light of colour ``color``); ``ambient_color`` 0;
* point and spot: glTF's inverse-square falloff, ``intensity / d^2`` -> ``attenuation = (0, 0, 1)``;
  ``range`` (glTF's smooth cut-off to zero at the range) is not mapped (reported);
* spot: ``outerConeAngle`` -> ``cutoff`` and ``innerConeAngle`` -> ``inner_cutoff`` (radians to
  degrees), ``exponent`` 0: full intensity inside the inner cone and a smoothstep of the cosine
  between the cones (glTF's reference falloff is the square of the same linear ramp);
* directional: ``direction`` = the node's -Z.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import InvalidArgumentError, LimitExceededError
from ..lights import MAX_LIGHTS_PER_TYPE, DirectionalLight, Light, PointLight, SpotLight
from .gltf_json import GltfDocument, field_number, field_object, field_vector

__all__ = ["EXTENSION", "gltf_lights"]

#: The extension's name.
EXTENSION = "KHR_lights_punctual"


def _unit(v: Any) -> tuple[float, float, float]:
    a = np.asarray(v, np.float64)
    n = float(np.linalg.norm(a))
    return (float(a[0] / n), float(a[1] / n), float(a[2] / n))


def _light(d: Any, world: np.ndarray, what: str, not_mapped: set[str]) -> Light:
    if not isinstance(d, dict):
        raise InvalidArgumentError(f"{what}: expected a JSON object, got {d!r}")
    kind = d.get("type")
    color = field_vector(what, "color", d.get("color", [1.0, 1.0, 1.0]), 3, nonnegative=True)
    color = color * field_number(what, "intensity", d.get("intensity", 1.0), ">=0")
    rgb = (float(color[0]), float(color[1]), float(color[2]))
    axis = -world[:3, 2]
    if not np.all(np.isfinite(world)) or float(np.linalg.norm(axis)) == 0.0:
        raise InvalidArgumentError(f"{what}: its node's world matrix has no direction (singular or NaN)")
    pos = tuple(float(c) for c in world[:3, 3])
    common = {"diffuse_color": rgb, "specular_color": rgb, "ambient_color": (0.0, 0.0, 0.0)}
    if kind not in ("directional", "point", "spot"):
        raise InvalidArgumentError(f"{what}: type {kind!r} (expected 'directional', 'point' or 'spot')")
    if "range" in d and kind != "directional":
        not_mapped.add(f"{EXTENSION} range (inverse-square falloff without a cut-off)")
    try:   # what the light classes refuse (a colour beyond MAX_COLOR, a position beyond float32, a cone)
        if kind == "directional":
            return DirectionalLight(direction=_unit(axis), enabled=True, **common)
        if kind == "point":
            return PointLight(position=pos, attenuation=(0.0, 0.0, 1.0), **common)
        spot = field_object(what, "spot", d.get("spot", {}) or {})
        outer = math.degrees(field_number(what, "spot.outerConeAngle", spot.get("outerConeAngle", math.pi / 4), ">=0"))
        inner = math.degrees(field_number(what, "spot.innerConeAngle", spot.get("innerConeAngle", 0.0), ">=0"))
        return SpotLight(position=pos, direction=_unit(axis), attenuation=(0.0, 0.0, 1.0), cutoff=outer,
                         inner_cutoff=inner, exponent=0.0, **common)
    except InvalidArgumentError as exc:
        if str(exc).startswith(what):
            raise
        raise InvalidArgumentError(f"{what}: {exc}") from None


def gltf_lights(doc: GltfDocument, not_mapped: set[str]) -> list[Light]:
    """The lights the document's nodes place, in node order.

    Parameters
    ----------
    doc : GltfDocument
        The glTF document.
    not_mapped : set of str
        Receives what is not mapped (``range``).

    Returns
    -------
    list of Light
        Directional, point and spot lights in world space.

    Raises
    ------
    InvalidArgumentError
        Naming the file, the node and the light (a bad index or type).
    LimitExceededError
        When the file holds more lights of a type than :data:`~shadelab.lights.MAX_LIGHTS_PER_TYPE`.
    """
    exts = field_object(doc.label, "extensions", doc.json.get("extensions", {}) or {})
    defs = field_object(doc.label, f"extensions.{EXTENSION}", exts.get(EXTENSION, {}) or {}).get("lights", []) or []
    if not isinstance(defs, list):
        raise InvalidArgumentError(f"{doc.label}: extensions.{EXTENSION}.lights: expected a list of lights, "
                                   f"got {defs!r}")
    worlds = doc.node_worlds()
    out: list[Light] = []
    for i in sorted(worlds):
        node = doc.node_label(i)
        where = f"{doc.label}: node {node!r}"
        node_exts = field_object(where, "extensions", doc.items("nodes")[i].get("extensions", {}) or {})
        ref = field_object(where, f"extensions.{EXTENSION}", node_exts.get(EXTENSION, {}) or {}).get("light")
        if ref is None:
            continue
        if isinstance(ref, bool) or not isinstance(ref, int) or not 0 <= ref < len(defs):
            raise InvalidArgumentError(f"{doc.label}: node {node!r}: {EXTENSION} light {ref!r} is not one of the "
                                       f"file's {len(defs)} lights")
        name = (defs[ref].get("name") if isinstance(defs[ref], dict) else None) or f"lights[{ref}]"
        out.append(_light(defs[ref], worlds[i], f"{doc.label}: node {node!r} light {name!r}", not_mapped))
    for cls in (DirectionalLight, PointLight, SpotLight):
        n = sum(type(light) is cls for light in out)
        if n > MAX_LIGHTS_PER_TYPE:
            raise LimitExceededError(f"{doc.label}: {n} {cls.type_name} lights in {EXTENSION}; at most "
                                     f"MAX_LIGHTS_PER_TYPE={MAX_LIGHTS_PER_TYPE} of a type light a scene")
    return out
