"""The scene file codec.

The dict form of effects, lights, textures and cameras, key checks with did-you-mean errors, the mesh /
texture caches, and reading / writing TOML (tomllib / tomli-w) and JSON.
"""

from __future__ import annotations

import difflib
import json
import os
import re
import sys
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence, TypeVar

import numpy as np
import tomli_w

from .. import primitives as _primitives
from .._validate import argument_path, finite_float, flag, show, vec3
from ..camera import Camera
from ..effects import LIGHT_LISTS, BasicEffect
from ..errors import InvalidArgumentError, LimitExceededError
from ..lights import LIGHT_TYPES, DirectionalLight, Light, Material, light_type
from ..mesh import Mesh
from ..texture import Texture

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - Python 3.10 reads TOML with tomli (a dependency there)
    pass


__all__ = ["SCENE_FORMAT_VERSION", "PRIMITIVES", "dumps_toml", "lights_from_list", "lights_to_list"]

#: The ``version`` a scene file may declare (and :meth:`Scene.to_dict` writes).
SCENE_FORMAT_VERSION = 1

#: Primitive names a scene mesh may use, with their builders.
PRIMITIVES: dict[str, Callable[..., Mesh]] = {
    "cube": _primitives.cube,
    "plane": _primitives.plane,
    "uv_sphere": _primitives.uv_sphere,
    "icosphere": _primitives.icosphere,
    "torus": _primitives.torus,
    "color_cube": _primitives.color_cube,
}

SCENE_KEYS = ("version", "import", "size", "samples", "dtype", "hdr", "srgb", "background", "camera", "lights",
              "outputs", "meshes")
_CAMERA_KEYS = ("eye", "target", "up", "fov_y", "near", "far", "aspect", "ortho_height", "reversed_z")
MESH_KEYS = ("name", "id", "primitive", "params", "file", "positions", "indices", "normals", "colors", "texcoords",
              "compute_normals", "crease_angle", "weld", "casts_shadow", "receives_shadow", "transform", "effect")
#: The [[meshes]] keys that set the mesh's effect's shadow switches (docs/SHADOWS.md).
SHADOW_MESH_KEYS = ("casts_shadow", "receives_shadow")
INLINE = ("positions", "indices", "normals", "colors", "texcoords")
TRANSFORM_KEYS = ("translate", "rotate", "scale", "matrix")
#: BasicEffect properties a scene sets directly, in the order they are applied.
EFFECT_PROPERTIES = (
    "lighting_enabled", "prefer_per_pixel_lighting", "vertex_color_enabled", "shading", "specular_model",
    "local_viewer", "diffuse_color", "ambient_color", "emissive_color", "specular_color", "specular_power",
    "alpha", "ambient_light_color", "fog_enabled", "fog_mode", "fog_start", "fog_end", "fog_density",
    "fog_color", "texture_enabled", "two_sided", "cull", "blend", "depth_sort", "alpha_cutoff",
)
_EFFECT_LIGHT_KEYS = ("directional_light0", "directional_light1", "directional_light2",
                      *(k for k, _ in LIGHT_LISTS))
_EFFECT_KEYS = ("default_lighting", "material", "back_material", "texture", *EFFECT_PROPERTIES,
                *_EFFECT_LIGHT_KEYS)
_TEXTURE_KEYS = ("file", "filter", "mipmaps", "wrap", "srgb", "premultiplied")
_SET_BY_SCENE = {"world": "transform", "view": "camera", "projection": "camera"}
_MATERIAL_KEYS = tuple(Material._fields)


# ----------------------------------------------------------------------------- errors

_NAME_PREFIX = re.compile(r"^[A-Za-z_][\w.\[\]]*: ")


def key_error(path: str, message: str) -> InvalidArgumentError:
    return InvalidArgumentError(f"{path}: {message}" if path else message)


def reprefix(path: str, exc: Exception) -> InvalidArgumentError:
    """Re-raise a validator's ``name: problem`` message under the scene key path (a limit stays a limit)."""
    msg = str(exc)
    m = _NAME_PREFIX.match(msg)
    if m:
        msg = msg[m.end():]
    err = key_error(path, msg)
    return LimitExceededError(str(err)) if isinstance(exc, LimitExceededError) else err


def check_keys(path: str, d: Any, allowed: Sequence[str], what: str = "a table") -> dict:
    if not isinstance(d, Mapping):
        raise key_error(path or "scene", f"expected {what}, got {type(d).__name__} {d!r}")
    for k in d:
        if not isinstance(k, str):
            raise key_error(path or "scene", f"keys must be strings, got {k!r}")
        if k in allowed:
            continue
        where = f"{path}.{k}" if path else k
        hint = _SET_BY_SCENE.get(k) if tuple(allowed) == _EFFECT_KEYS else None
        if hint:
            raise key_error(where, f"is set by the scene; use the mesh's {hint} instead")
        close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
        if close:
            raise key_error(where, f"unknown key; did you mean {close[0]!r}?")
        raise key_error(where, f"unknown key (expected one of {', '.join(allowed)})")
    return dict(d)


def join_path(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def as_int(path: str, v: Any, lo: int = 0) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise key_error(path, f"expected an integer, got {show(v)}")
    if v < lo:
        raise key_error(path, f"expected >= {lo}, got {v}")
    return int(v)


def plain_value(v: Any) -> Any:
    """Numpy scalars/arrays and tuples -> plain Python lists, floats and ints."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, (tuple, list)):
        return [plain_value(x) for x in v]
    if isinstance(v, Mapping):
        return {k: plain_value(x) for k, x in v.items()}
    return v


# ----------------------------------------------------------------------------- effect <-> dict

def _light_from_dict(cls: Any, d: Any, path: str, base: Any = None) -> Any:
    allowed = tuple(cls._fields)
    d = check_keys(path, d, allowed)
    light = base if base is not None else cls()
    for k, v in d.items():
        try:
            with argument_path(join_path(path, k)):
                setattr(light, k, v)
        except (InvalidArgumentError, TypeError, ValueError) as exc:
            raise reprefix(join_path(path, k), exc) from None
    return light


def _typed_light_from_dict(cls: type[Light], d: Any, path: str) -> Any:
    """An entry of an effect's light list: of ``cls``, or (``lights``) of the registered ``type`` it names."""
    if cls is not Light:
        return _light_from_dict(cls, d, path)
    if not isinstance(d, Mapping) or "type" not in d:
        raise key_error(path, f"expected a table with a 'type' (one of {sorted(LIGHT_TYPES)}), got {d!r}")
    try:
        kind = light_type(d["type"])
    except InvalidArgumentError as exc:
        raise reprefix(join_path(path, "type"), exc) from None
    return _light_from_dict(kind, {k: v for k, v in d.items() if k != "type"}, path)


def lights_from_list(lst: Any, path: str = "lights") -> list[Light]:
    """A scene's top-level ``[[lights]]`` (or an effect's ``lights``): tables with a ``type`` and its fields.

    Parameters
    ----------
    lst : list of dict
        One table per light: ``type`` (a key of :data:`~shadelab.lights.LIGHT_TYPES`) and the
        fields of that light class, as an effect's ``lights`` entries.
    path : str, optional
        The key path errors name (``lights[1].cutoff: ...``).

    Returns
    -------
    list of Light
        The lights, in order.

    Raises
    ------
    InvalidArgumentError
        Naming the key path of the first entry or value that is not valid.
    """
    if not isinstance(lst, (list, tuple)):
        raise key_error(path, f"expected a list of tables ([[{path}]]), got {type(lst).__name__}")
    return [_typed_light_from_dict(Light, item, f"{path}[{j}]") for j, item in enumerate(lst)]


def lights_to_list(lights: Sequence[Light], full: bool = False) -> list[dict[str, Any]]:
    """The file form of scene lights: ``{"type": ..., fields}`` (only fields off their defaults unless ``full``).

    Parameters
    ----------
    lights : sequence of Light
        Lights of registered types.
    full : bool, optional
        Write every field.

    Returns
    -------
    list of dict
        One table per light.
    """
    return [{"type": type(light).type_name, **_light_to_dict(light, type(light)(), full)} for light in lights]


def _light_to_dict(light: Any, default: Any, full: bool) -> dict[str, Any]:
    out = {}
    for k in type(light)._fields:
        v = getattr(light, k)
        if v is None:
            continue
        if full or v != getattr(default, k):
            out[k] = plain_value(v)
    return out


def _set_material(m: Material, table: Mapping[str, Any], path: str) -> Material:
    """Set the (already key-checked) material ``table`` on ``m``; errors name ``path.key``."""
    for k, v in table.items():
        try:
            with argument_path(join_path(path, k)):
                setattr(m, k, v)
        except (InvalidArgumentError, TypeError, ValueError) as exc:
            raise reprefix(join_path(path, k), exc) from None
    return m


def _texture_kw(t: Mapping[str, Any]) -> dict[str, Any]:
    """Texture keyword arguments from a texture table (a wrap pair may come as a list)."""
    return {k: (tuple(v) if k == "wrap" and isinstance(v, list) else v)
            for k, v in t.items() if k not in ("file", "source")}


_TEXTURE_CACHE: "OrderedDict[Any, Texture]" = OrderedDict()


def texture_table(t: Texture) -> dict[str, Any]:
    """A texture in the table form overrides can index (``texture.filter`` ...), holding the object."""
    return {"source": t, "filter": t.filter, "mipmaps": t.mipmaps, "wrap": list(t.wrap), "srgb": t.srgb,
            "premultiplied": t.premultiplied}


def _texture_from_source(src: Texture, d: Mapping[str, Any], path: str) -> Texture:
    """``d`` (from :func:`texture_table`, perhaps overridden) applied to the texture it holds.

    The same pixels, path and name (one derived texture per settings, see Texture.derived).
    """
    t = check_keys(path, {k: v for k, v in d.items() if k != "source"}, _TEXTURE_KEYS[1:])
    try:
        return src.derived(**_texture_kw(t))
    except InvalidArgumentError as exc:
        name = str(exc).split(":", 1)[0]
        raise reprefix(join_path(path, name if name in _TEXTURE_KEYS else "source"), exc) from None


def _texture_from_dict(d: Any, path: str, base_dir: str | os.PathLike | None) -> Texture:
    if isinstance(d, Texture):  # a scene's own in-memory form (Scene.with_overrides)
        return d
    if isinstance(d, Mapping) and isinstance(d.get("source"), Texture):
        if "file" not in d:
            return _texture_from_source(d["source"], d, path)
        d = {k: v for k, v in d.items() if k != "source"}   # an overridden file: read it
    t = check_keys(path, d, _TEXTURE_KEYS)
    f = t.get("file")
    if not isinstance(f, str) or not f:
        raise key_error(join_path(path, "file"), f"expected the path of an image file, got {f!r}")
    p = Path(f)
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    kw = _texture_kw(t)
    try:
        st = p.stat()
        key = (str(p.resolve()), st.st_mtime_ns, st.st_size, frozen(kw))
        if not p.is_file():
            raise key_error(join_path(path, "file"), f"not a file: {str(p)!r}")
        # one Texture per file and sampler (a renderer uploads it once)
        return cached(_TEXTURE_CACHE, key, lambda: Texture(str(p), **kw))
    except (FileNotFoundError, NotADirectoryError):
        raise key_error(join_path(path, "file"), f"no such file: {str(p)!r}") from None
    except InvalidArgumentError as exc:
        name = str(exc).split(":", 1)[0]
        raise reprefix(join_path(path, name if name in _TEXTURE_KEYS else "file"), exc) from None


def relative(f: str, folder: str) -> str:
    """``f`` relative to ``folder`` (absolute where that is impossible, e.g. another drive)."""
    try:
        return os.path.relpath(os.path.abspath(f), os.path.abspath(folder))
    except ValueError:
        return os.path.abspath(f)


def _texture_to_dict(t: Texture, base_dir: str | None, path: str) -> dict[str, Any]:
    if t.path is None:
        raise key_error(path, "a texture made from an array or a Pillow image has no file form; "
                         "save the image and use shadelab.Texture(path)")
    f = t.path if base_dir is None else relative(t.path, base_dir)
    out: dict[str, Any] = {"file": f}
    ref = Texture(np.zeros((1, 1, 4), np.uint8))
    for k in ("filter", "mipmaps", "srgb", "premultiplied"):
        if getattr(t, k) != getattr(ref, k):
            out[k] = getattr(t, k)
    if t.wrap != ref.wrap:
        out["wrap"] = t.wrap[0] if t.wrap[0] == t.wrap[1] else list(t.wrap)
    return out


def effect_from_dict(d: Any, path: str = "effect", base_dir: str | os.PathLike | None = None) -> BasicEffect:
    """Build a :class:`BasicEffect` from its scene-file table (see docs/SCENES.md).

    ``base_dir``: the folder a relative ``texture.file`` is read from.
    """
    d = check_keys(path, d, _EFFECT_KEYS)
    e = BasicEffect()
    if "default_lighting" in d:
        try:
            on = flag("default_lighting", d["default_lighting"])
        except InvalidArgumentError as exc:
            raise reprefix(join_path(path, "default_lighting"), exc) from None
        if on:
            e.enable_default_lighting()
    if "material" in d:
        mpath = join_path(path, "material")
        mat = check_keys(mpath, d["material"], _MATERIAL_KEYS)
        for k in mat:
            if k in d:
                raise key_error(join_path(mpath, k), f"also given as {join_path(path, k)}; give it once")
        _set_material(e.material, mat, mpath)
    for k in EFFECT_PROPERTIES:
        if k in d:
            try:
                with argument_path(join_path(path, k)):
                    setattr(e, k, d[k])
            except (InvalidArgumentError, TypeError, ValueError) as exc:
                raise reprefix(join_path(path, k), exc) from None
    if "back_material" in d:
        bpath = join_path(path, "back_material")
        e.back_material = _set_material(Material(), check_keys(bpath, d["back_material"], _MATERIAL_KEYS), bpath)
    if "texture" in d:
        e.texture = _texture_from_dict(d["texture"], join_path(path, "texture"), base_dir)
    if e.texture_enabled and e.texture is None:
        raise key_error(join_path(path, "texture_enabled"), "true but the effect has no texture; add a texture table")
    for i in range(3):
        k = f"directional_light{i}"
        if k in d:
            _light_from_dict(DirectionalLight, d[k], join_path(path, k), base=getattr(e, k))
    for k, cls in LIGHT_LISTS:
        if k in d:
            lst = d[k]
            if not isinstance(lst, (list, tuple)):
                raise key_error(join_path(path, k), f"expected a list of tables, got {type(lst).__name__}")
            setattr(e, k, [_typed_light_from_dict(cls, item, f"{join_path(path, k)}[{j}]")
                           for j, item in enumerate(lst)])
    try:
        e.active_lights()  # light-count limits, before any draw
    except InvalidArgumentError as exc:
        raise type(exc)(f"{path}: {exc}") from None
    return e


def effect_to_dict(e: BasicEffect, full: bool = False, base_dir: str | None = None,
                   path: str = "effect", texture_objects: bool = False) -> dict[str, Any]:
    """The scene-file table of ``e``: only what differs from ``BasicEffect()`` unless ``full``.

    ``world``, ``view`` and ``projection`` are not part of it (a scene sets
    them from the mesh's transform and the camera).  A texture is written as its
    file (relative to ``base_dir`` when given); one made from an array has no
    file form (an error naming ``path``).
    """
    if not isinstance(e, BasicEffect):
        raise InvalidArgumentError(f"effect: only a BasicEffect has a file form, got {type(e).__name__}")
    ref = BasicEffect()
    out: dict[str, Any] = {}
    for k in EFFECT_PROPERTIES:
        v = e._shading if k == "shading" else getattr(e, k)  # noqa: SLF001 - None: derived
        if v is None:
            continue
        r = ref._shading if k == "shading" else getattr(ref, k)  # noqa: SLF001
        if full or v != r:
            out[k] = plain_value(v)
    if e.back_material is not None:
        base = Material()
        out["back_material"] = {k: plain_value(getattr(e.back_material, k)) for k in _MATERIAL_KEYS
                                if getattr(e.back_material, k) is not None
                                and (full or getattr(e.back_material, k) != getattr(base, k))}
    if e.texture is not None:
        out["texture"] = (e.texture if texture_objects
                          else _texture_to_dict(e.texture, base_dir, join_path(path, "texture")))
    for i in range(3):
        k = f"directional_light{i}"
        dl = _light_to_dict(getattr(e, k), getattr(ref, k), full)
        if dl:
            out[k] = dl
    for k, cls in LIGHT_LISTS:
        lst = getattr(e, k)
        if lst or full:
            out[k] = [_light_to_dict(light, type(light)(), full) if cls is not Light
                      else {"type": type(light).type_name, **_light_to_dict(light, type(light)(), full)}
                      for light in lst]
    return out


MESH_CACHE: "OrderedDict[Any, Mesh]" = OrderedDict()
_MESH_CACHE_SIZE = 32


_CACHE_LOCK = threading.RLock()   # scenes may be built on several threads (a thread-pool batch)


T = TypeVar("T")


def cached(cache: "OrderedDict[Any, T]", key: Any, build: Callable[[], T]) -> T:
    """``cache[key]``, built on a miss; least recently used entries beyond _MESH_CACHE_SIZE go."""
    with _CACHE_LOCK:
        hit = cache.get(key)
        if hit is not None:
            cache.move_to_end(key)
            return hit
    made = build()                # outside the lock: loading a large file must not block others
    with _CACHE_LOCK:
        made = cache.setdefault(key, made)
        cache.move_to_end(key)
        while len(cache) > _MESH_CACHE_SIZE:
            cache.popitem(last=False)
    return made


def frozen(v: Any) -> Any:
    if isinstance(v, Mapping):
        return tuple(sorted((k, frozen(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return tuple(frozen(x) for x in v)
    return v


def camera_from_dict(d: Any, path: str = "camera") -> Camera:
    d = check_keys(path, d, _CAMERA_KEYS)
    kw: dict[str, Any] = {}
    for k, v in d.items():
        p = join_path(path, k)
        try:
            if k in ("eye", "target", "up"):
                kw[k] = vec3(k, v)
            elif k == "reversed_z":
                kw[k] = flag(k, v)
            elif v is None and k in ("aspect", "ortho_height"):
                kw[k] = None
            else:
                kw[k] = finite_float(k, v)
        except InvalidArgumentError as exc:
            raise reprefix(p, exc) from None
    try:
        return Camera(**kw)
    except InvalidArgumentError as exc:
        m = re.match(r"^(\w+): ", str(exc))
        sub = join_path(path, m.group(1)) if m and m.group(1) in _CAMERA_KEYS else path
        raise reprefix(sub, exc) from None


def camera_to_dict(c: Camera) -> dict[str, Any]:
    out = {"eye": plain_value(c.eye), "target": plain_value(c.target), "up": plain_value(c.up), "fov_y": float(c.fov_y),
           "near": float(c.near), "far": float(c.far)}
    if c.aspect is not None:
        out["aspect"] = float(c.aspect)
    if c.ortho_height is not None:
        out["ortho_height"] = float(c.ortho_height)
    if c.reversed_z:
        out["reversed_z"] = True
    return out


def dumps_scene(d: dict[str, Any], fmt: str) -> str:
    if fmt == "json":
        return json.dumps(d, indent=2) + "\n"
    if fmt == "toml":
        return dumps_toml(d)
    raise InvalidArgumentError(f"fmt: expected 'toml' or 'json', got {fmt!r}")


def file_format(p: Path) -> str:
    s = p.suffix.lower()
    if s == ".toml":
        return "toml"
    if s == ".json":
        return "json"
    raise InvalidArgumentError(f"scene: expected a .toml or .json file, got {str(p)!r}")


# ----------------------------------------------------------------------------- TOML writer

def _without_none(v: Any) -> Any:
    """``v`` (plain values, see :func:`plain_value`) with every ``None`` table entry left out (TOML has no null)."""
    if isinstance(v, Mapping):
        return {k: _without_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, list):
        if any(x is None for x in v):
            raise InvalidArgumentError("TOML has no null; leave the key out")
        return [_without_none(x) for x in v]
    return v


def dumps_toml(d: Mapping[str, Any]) -> str:
    """Write a dict of plain values (NumPy scalars and arrays allowed) as TOML, with tomli-w."""
    try:
        return tomli_w.dumps(_without_none(plain_value(d)))
    except TypeError as exc:
        raise InvalidArgumentError(f"cannot write to TOML: {exc}") from None
