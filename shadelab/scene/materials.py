"""Materials of imported files mapped to :class:`~shadelab.BasicEffect`: written once, here.

The table of this mapping is in ``docs/SCENES.md`` ("Importing glTF, OBJ, PLY and STL"); every
number below is one of its rows.  Each function returns the effect and the names of what the
material holds that the mapping drops (``not_mapped``), which the importer reports once per file.

glTF's metallic-roughness material has no Blinn-Phong equivalent; the approximation (three.js's
and Filament's split of the base colour, and the Blinn-Phong exponent of a GGX lobe of the same
width, alpha = roughness^2) is::

    diffuse  = base.rgb * (1 - metallic)
    specular = 0.04 * (1 - metallic) + base.rgb * metallic      (F0 of the metallic workflow)
    power    = clamp(2 / alpha^2 - 2, 1, 1024),  alpha = roughness^2
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..effects import BasicEffect
from ..errors import InvalidArgumentError
from ..texture import Texture
from .gltf_json import field_number, field_object

__all__ = ["GLTF_WRAP", "MIN_POWER", "MAX_POWER", "metallic_roughness", "gltf_effect", "mtl_effect",
           "read_texture", "default_effect", "gltf_sampler"]

#: glTF sampler wrap codes -> shadelab wrap modes.
GLTF_WRAP = {10497: "repeat", 33071: "clamp", 33648: "mirror"}
_NEAREST, _LINEAR = 9728, 9729
_MIPMAP_MIN = {9984: "nearest", 9985: "linear", 9986: "nearest", 9987: "linear"}   # the filter within a level
#: The specular power range of the roughness approximation (roughness 1 -> 1, not 0: p = 0 lights every pixel).
MIN_POWER, MAX_POWER = 1.0, 1024.0
#: MTL keys the mapping reads (trimesh lower-cases them); any other key is reported as not mapped.
_MTL_MAPPED = {"kd", "ka", "ks", "ns", "ke", "d", "tr", "illum", "name"}


def metallic_roughness(base: Any, metallic: float, roughness: float) -> tuple[tuple[float, ...], tuple[float, ...],
                                                                               float]:
    """The Blinn-Phong ``(diffuse, specular, power)`` of a glTF metallic-roughness material.

    Parameters
    ----------
    base : sequence of float
        The base colour, linear RGB (its first three components are read).
    metallic : float
        ``metallicFactor``, 0..1.
    roughness : float
        ``roughnessFactor``, 0..1.

    Returns
    -------
    diffuse : tuple of float
        ``base * (1 - metallic)``.
    specular : tuple of float
        ``0.04 * (1 - metallic) + base * metallic``.
    power : float
        ``2 / alpha**2 - 2`` with ``alpha = roughness**2``, clamped to [MIN_POWER, MAX_POWER].
    """
    b = np.asarray(base, np.float64)[:3]
    m = min(max(float(metallic), 0.0), 1.0)
    r = min(max(float(roughness), 0.0), 1.0)
    diffuse = tuple(float(c) for c in b * (1.0 - m))
    specular = tuple(float(c) for c in 0.04 * (1.0 - m) + b * m)
    a2 = r ** 4
    power = MAX_POWER if a2 == 0.0 else min(max(2.0 / a2 - 2.0, MIN_POWER), MAX_POWER)
    return diffuse, specular, float(power)


def default_effect(shading: str, lights: str) -> BasicEffect:
    """The effect of a mesh without a material: BasicEffect's white material, lit as ``lights`` says.

    Parameters
    ----------
    shading : str
        The effect's ``shading``.
    lights : {"rig", "scene", "none"}
        "rig": XNA's default lighting (``enable_default_lighting``); "scene": lit, with no light of
        its own (the scene's lights, from the file, light it); "none": unlit.

    Returns
    -------
    BasicEffect
        The effect.
    """
    e = BasicEffect(shading=shading)
    if lights == "rig":
        e.enable_default_lighting()
    elif lights == "scene":
        e.lighting_enabled = True
        e.directional_light0.enabled = False
    return e


def read_texture(source: bytes | Path, what: str, **sampler: Any) -> Texture:
    """A :class:`~shadelab.Texture` from an image file or the bytes a file embeds.

    Parameters
    ----------
    source : bytes or Path
        The image.
    what : str
        What error messages call it (``node 'box' material 'checker': baseColorTexture 'checker.png'``).
    **sampler
        Texture keyword arguments (filter, mipmaps, wrap, srgb).

    Returns
    -------
    Texture
        The texture (with its ``path`` when read from a file).

    Raises
    ------
    InvalidArgumentError
        When Pillow cannot decode it, starting with ``what``.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        if isinstance(source, Path):
            return Texture(str(source), **sampler)
        with Image.open(io.BytesIO(source)) as img:
            img.load()
            return Texture(img.copy(), **sampler)
    except (OSError, SyntaxError, UnidentifiedImageError, InvalidArgumentError) as exc:
        reason = str(exc).split(": ", 1)[-1] if isinstance(exc, InvalidArgumentError) else str(exc)
        raise InvalidArgumentError(f"{what}: Pillow cannot decode it ({reason})") from None


def gltf_sampler(s: dict[str, Any], not_mapped: set[str]) -> dict[str, Any]:
    """A glTF sampler as Texture keyword arguments (approximations added to ``not_mapped``)."""
    mag, minf = s.get("magFilter"), s.get("minFilter")
    filt = "nearest" if mag == _NEAREST else "linear"
    if minf is None:
        mipmaps = True   # glTF leaves it to the renderer: trilinear, as three.js
    elif minf in _MIPMAP_MIN:
        mipmaps = True
        if minf in (9985, 9986):
            not_mapped.add(f"sampler minFilter {minf} (a filter mixing nearest and linear: "
                           f"{'trilinear' if filt == 'linear' else 'nearest-mipmap-nearest'} used)")
        if _MIPMAP_MIN[minf] != filt and minf not in (9985, 9986):
            not_mapped.add(f"sampler minFilter {minf} with magFilter {mag} (one filter: magFilter's)")
    else:
        mipmaps = False
        if (minf == _NEAREST) != (filt == "nearest"):
            not_mapped.add(f"sampler minFilter {minf} with magFilter {mag} (one filter: magFilter's)")
    wrap = []
    for key in ("wrapS", "wrapT"):
        code = s.get(key, 10497)
        if code not in GLTF_WRAP:
            raise InvalidArgumentError(f"sampler {key}: unknown wrap mode {code!r} (expected 10497, 33071 or 33648)")
        wrap.append(GLTF_WRAP[code])
    return {"filter": filt, "mipmaps": mipmaps, "wrap": (wrap[0], wrap[1])}


def _texture_info_extras(info: dict[str, Any], key: str, not_mapped: set[str]) -> None:
    if int(info.get("texCoord", 0)) != 0:
        not_mapped.add(f"{key}.texCoord {info['texCoord']} (TEXCOORD_0 is used)")
    for ext in info.get("extensions", {}) or {}:
        not_mapped.add(f"{key} extension {ext}")


def gltf_effect(material: dict[str, Any] | None, where: str, *, texture: Callable[[int, str, dict], Texture],
                shading: str, lights: str, not_mapped: set[str], alpha_cutoff: bool = False) -> BasicEffect:
    """A glTF material (its JSON object) as a :class:`~shadelab.BasicEffect`.

    Parameters
    ----------
    material : dict or None
        The glTF material; None: the mesh has none (:func:`default_effect`).
    where : str
        ``node 'n' material 'm'``, the prefix of error messages.
    texture : callable
        ``texture(index, what, sampler_kw)`` -> the Texture of ``textures[index]``.
    shading : str
        The effect's shading mode.
    lights : {"rig", "scene", "none"}
        How the effect is lit (:func:`default_effect`).
    not_mapped : set of str
        Receives what the material holds that is not mapped.
    alpha_cutoff : bool
        Whether BasicEffect has ``alpha_cutoff`` (alphaMode MASK); without it MASK renders opaque.

    Returns
    -------
    BasicEffect
        The effect.
    """
    if material is None:
        return default_effect(shading, lights)
    e = default_effect(shading, lights)
    pbr = material.get("pbrMetallicRoughness", {}) or {}
    base = [float(c) for c in pbr.get("baseColorFactor", (1.0, 1.0, 1.0, 1.0))]
    diffuse, specular, power = metallic_roughness(base, pbr.get("metallicFactor", 1.0),
                                                  pbr.get("roughnessFactor", 1.0))
    e.diffuse_color, e.specular_color, e.specular_power = diffuse, specular, power
    exts = field_object(where, "extensions", material.get("extensions", {}) or {})
    es = field_object(where, "KHR_materials_emissive_strength", exts.get("KHR_materials_emissive_strength", {}))
    strength = field_number(where, "KHR_materials_emissive_strength.emissiveStrength",
                            es.get("emissiveStrength", 1.0), ">=0")
    e.emissive_color = tuple(float(c) * strength for c in material.get("emissiveFactor", (0.0, 0.0, 0.0)))
    mode = material.get("alphaMode", "OPAQUE")
    if mode == "BLEND":
        e.alpha, e.blend = base[3], "alpha"
    elif mode == "MASK":
        if alpha_cutoff:
            e.alpha = base[3]
            e.alpha_cutoff = float(material.get("alphaCutoff", 0.5))  # type: ignore[attr-defined]
        else:
            not_mapped.add("alphaMode MASK (rendered opaque)")
    elif mode != "OPAQUE":
        raise InvalidArgumentError(f"{where}: alphaMode {mode!r} (expected OPAQUE, BLEND or MASK)")
    if material.get("doubleSided", False):
        e.two_sided, e.cull = True, "none"
    else:
        e.cull = "back"
    info = pbr.get("baseColorTexture")
    if isinstance(info, dict) and "index" in info:
        _texture_info_extras(info, "baseColorTexture", not_mapped)
        e.texture = texture(int(info["index"]), f"{where}: baseColorTexture", {"srgb": True})
        e.texture_enabled = True
    for key, holder in (("metallicRoughnessTexture", pbr), ("normalTexture", material),
                        ("occlusionTexture", material), ("emissiveTexture", material)):
        if key in holder:
            not_mapped.add(key)
    for ext in exts:
        if ext != "KHR_materials_emissive_strength":
            not_mapped.add(f"material extension {ext}")
    return e


def _floats(v: Any, n: int, where: str) -> list[float]:
    vals = [float(x) for x in (v if isinstance(v, (list, tuple)) else [v])]
    if len(vals) == 1 and n == 3:
        vals = vals * 3
    if len(vals) < n:
        raise InvalidArgumentError(f"{where}: expected {n} numbers, got {v!r}")
    return vals[:n]


def mtl_effect(kw: dict[str, Any], where: str, *, texture: Texture | None, shading: str, lights: str,
               not_mapped: set[str]) -> BasicEffect:
    """An OBJ material (trimesh's ``SimpleMaterial.kwargs``: MTL keys lower-cased) as a BasicEffect.

    Parameters
    ----------
    kw : dict
        The MTL statements of the material (``kd``, ``ks``, ``ns``, ``ka``, ``ke``, ``d``, ``tr``, ``illum`` ...).
    where : str
        ``node 'n' material 'm'``, the prefix of error messages.
    texture : Texture or None
        The material's ``map_Kd``, read by the importer.
    shading : str
        The effect's shading mode.
    lights : {"rig", "scene", "none"}
        How the effect is lit (:func:`default_effect`).
    not_mapped : set of str
        Receives the MTL statements that are not mapped.

    Returns
    -------
    BasicEffect
        The effect.
    """
    e = default_effect(shading, lights)
    try:
        if "kd" in kw:
            e.diffuse_color = _floats(kw["kd"], 3, "Kd")
        if "ka" in kw:
            e.ambient_color = _floats(kw["ka"], 3, "Ka")
        if "ks" in kw:
            e.specular_color = _floats(kw["ks"], 3, "Ks")
        if "ns" in kw:
            e.specular_power = _floats(kw["ns"], 1, "Ns")[0]
        if "ke" in kw:
            e.emissive_color = _floats(kw["ke"], 3, "Ke")
        alpha = (_floats(kw["d"], 1, "d")[0] if "d" in kw
                 else 1.0 - _floats(kw["tr"], 1, "Tr")[0] if "tr" in kw else 1.0)
        if alpha < 1.0:
            e.alpha, e.blend = alpha, "alpha"
        illum = int(_floats(kw["illum"], 1, "illum")[0]) if "illum" in kw else 2
    except (InvalidArgumentError, ValueError, TypeError) as exc:
        raise InvalidArgumentError(f"{where}: {exc}") from None
    if illum == 0:
        e.lighting_enabled = False            # "colour on, ambient off": Kd unlit
    elif illum == 1:
        e.specular_color = (0.0, 0.0, 0.0)    # no specular highlight
    elif illum > 2:
        not_mapped.add(f"illum {illum} (treated as 2)")
    if texture is not None:
        e.texture, e.texture_enabled = texture, True
    for k in kw:
        if k not in _MTL_MAPPED:
            not_mapped.add(k if k.startswith("map_") or k in ("bump", "norm", "disp", "decal", "refl")
                           else f"MTL {k}")
    return e
