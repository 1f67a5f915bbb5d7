"""Scenes: a camera, meshes with transforms and effects, and render settings.

A :class:`Scene` can be built in code or loaded from a TOML or JSON file
(the format is documented in ``docs/SCENES.md``)::

    scene = shadelab.Scene.load("examples/torus.toml")
    frame = scene.render()                 # its own Renderer, released after
    scene.save("copy.json")                # TOML or JSON, by suffix

A scene file is validated as a whole before anything is drawn: every error
names the key path and the problem (``meshes[1].effect.specular_power:
expected >= 0, got -1``), and unknown keys are rejected with a did-you-mean.

The dictionary form (:meth:`Scene.to_dict` / :meth:`Scene.from_dict`) is the
file form; a scene round-trips through it exactly.  :func:`apply_overrides`
sets values in it by key path (``"camera.eye"``, ``"meshes[0].transform.rotate[1]"``,
``"effect.diffuse_color"`` for every mesh's effect), which is how
:func:`shadelab.render_many` varies a scene per job.
"""

from __future__ import annotations

import copy
import difflib
import inspect
import json
import os
import re
import sys
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal, Mapping, Sequence, TypeVar, cast

import numpy as np
import tomli_w

from . import primitives as _primitives
from ._validate import MAX_COLOR, argument_path, finite_float, flag, show, vec3
from .camera import Camera, as_matrix
from .color import Color
from .effects import LIGHT_LISTS, BasicEffect
from .errors import InvalidArgumentError, ShadelabError
from .formats import DTYPES
from .lights import LIGHT_TYPES, DirectionalLight, Light, Material, _Versioned, light_type
from .mesh import WEIGHTINGS, Mesh
from .target import check_samples, check_size
from .texture import Texture
from .transforms import rotation_x, rotation_y, rotation_z, scaling, translation

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 reads TOML with tomli (a dependency there)
    import tomli as tomllib

__all__ = ["Scene", "SceneMesh", "Transform", "apply_overrides", "SCENE_FORMAT_VERSION", "PRIMITIVES",
           "dumps_toml"]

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

_DTYPES = DTYPES
_SCENE_KEYS = ("version", "size", "samples", "dtype", "hdr", "srgb", "background", "camera", "meshes")
_CAMERA_KEYS = ("eye", "target", "up", "fov_y", "near", "far", "aspect", "ortho_height", "reversed_z")
_MESH_KEYS = ("name", "primitive", "params", "file", "positions", "indices", "normals", "colors", "texcoords",
              "compute_normals", "transform", "effect")
_INLINE = ("positions", "indices", "normals", "colors", "texcoords")
_TRANSFORM_KEYS = ("translate", "rotate", "scale", "matrix")
#: BasicEffect properties a scene sets directly, in the order they are applied.
EFFECT_PROPERTIES = (
    "lighting_enabled", "prefer_per_pixel_lighting", "vertex_color_enabled", "shading", "specular_model",
    "local_viewer", "diffuse_color", "ambient_color", "emissive_color", "specular_color", "specular_power",
    "alpha", "ambient_light_color", "fog_enabled", "fog_mode", "fog_start", "fog_end", "fog_density",
    "fog_color", "texture_enabled", "two_sided", "cull", "blend", "depth_sort",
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


def _err(path: str, message: str) -> InvalidArgumentError:
    return InvalidArgumentError(f"{path}: {message}" if path else message)


def _reprefix(path: str, exc: Exception) -> InvalidArgumentError:
    """Re-raise a validator's ``name: problem`` message under the scene key path."""
    msg = str(exc)
    m = _NAME_PREFIX.match(msg)
    if m:
        msg = msg[m.end():]
    return _err(path, msg)


def _check_keys(path: str, d: Any, allowed: Sequence[str], what: str = "a table") -> dict:
    if not isinstance(d, Mapping):
        raise _err(path or "scene", f"expected {what}, got {type(d).__name__} {d!r}")
    for k in d:
        if not isinstance(k, str):
            raise _err(path or "scene", f"keys must be strings, got {k!r}")
        if k in allowed:
            continue
        where = f"{path}.{k}" if path else k
        hint = _SET_BY_SCENE.get(k) if tuple(allowed) == _EFFECT_KEYS else None
        if hint:
            raise _err(where, f"is set by the scene; use the mesh's {hint} instead")
        close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
        if close:
            raise _err(where, f"unknown key; did you mean {close[0]!r}?")
        raise _err(where, f"unknown key (expected one of {', '.join(allowed)})")
    return dict(d)


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _int(path: str, v: Any, lo: int = 0) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise _err(path, f"expected an integer, got {show(v)}")
    if v < lo:
        raise _err(path, f"expected >= {lo}, got {v}")
    return int(v)


def _plain(v: Any) -> Any:
    """numpy scalars/arrays and tuples -> plain Python lists, floats and ints."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    return v


# ----------------------------------------------------------------------------- transform

def _scale(v: Any) -> tuple[float, float, float]:
    """A uniform (one number) or per-axis (three) scale, every factor non-zero."""
    s = (finite_float("scale", v),) * 3 if np.ndim(v) == 0 else vec3("scale", v)
    if 0.0 in s:
        raise InvalidArgumentError(
            f"scale: expected non-zero factors (a zero factor flattens the mesh: its world matrix is singular "
            f"and its normals undefined), got {show(v)}")
    return s


@dataclass(eq=False)
class Transform:
    """A mesh's world matrix: scale, then rotate about X, Y, Z (degrees), then translate.

    Row-vector form (docs/CONVENTIONS.md): ``world = S @ Rx @ Ry @ Rz @ T``.
    Alternatively ``matrix``, a 4x4 row-vector matrix (translation in the last
    row), which excludes the other three.
    """

    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    matrix: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.translate = vec3("translate", self.translate)
        self.rotate = vec3("rotate", self.rotate)
        self.scale = _scale(self.scale)
        if self.matrix is not None:
            self.matrix = as_matrix("matrix", self.matrix)
            if (self.translate, self.rotate, self.scale) != ((0.0,) * 3, (0.0,) * 3, (1.0,) * 3):
                raise InvalidArgumentError("matrix: give either matrix or translate/rotate/scale, not both")

    def world(self) -> np.ndarray:
        """The 4x4 row-vector world matrix."""
        if self.matrix is not None:
            return self.matrix.copy()
        rx, ry, rz = self.rotate
        return scaling(self.scale) @ rotation_x(rx) @ rotation_y(ry) @ rotation_z(rz) @ translation(self.translate)

    def to_dict(self) -> dict[str, Any]:
        if self.matrix is not None:
            return {"matrix": self.matrix.tolist()}
        return {"translate": list(self.translate), "rotate": list(self.rotate), "scale": list(self.scale)}

    @classmethod
    def from_dict(cls, d: Any, path: str = "transform") -> "Transform":
        d = _check_keys(path, d, _TRANSFORM_KEYS)
        if "matrix" in d and len(d) > 1:
            others = sorted(set(d) - {"matrix"})
            raise _err(_join(path, "matrix"), f"give either matrix or translate/rotate/scale, not both (also got {others})")
        kw: dict[str, Any] = {}
        for k in d:
            try:
                if k == "matrix":
                    kw[k] = as_matrix(k, d[k])
                elif k == "scale":
                    kw[k] = _scale(d[k])
                else:
                    kw[k] = vec3(k, d[k])
            except (InvalidArgumentError, TypeError, ValueError) as exc:
                raise _reprefix(_join(path, k), exc) from None
        return cls(**kw)


# ----------------------------------------------------------------------------- effect <-> dict

def _light_from_dict(cls: type[_Versioned], d: Any, path: str, base: Any = None) -> Any:
    allowed = tuple(cls._fields)
    d = _check_keys(path, d, allowed)
    light = base if base is not None else cls()
    for k, v in d.items():
        try:
            with argument_path(_join(path, k)):
                setattr(light, k, v)
        except (InvalidArgumentError, TypeError, ValueError) as exc:
            raise _reprefix(_join(path, k), exc) from None
    return light


def _typed_light_from_dict(cls: type[Light], d: Any, path: str) -> Any:
    """An entry of an effect's light list: of ``cls``, or (``lights``) of the registered ``type`` it names."""
    if cls is not Light:
        return _light_from_dict(cls, d, path)
    if not isinstance(d, Mapping) or "type" not in d:
        raise _err(path, f"expected a table with a 'type' (one of {sorted(LIGHT_TYPES)}), got {d!r}")
    try:
        kind = light_type(d["type"])
    except InvalidArgumentError as exc:
        raise _reprefix(_join(path, "type"), exc) from None
    return _light_from_dict(kind, {k: v for k, v in d.items() if k != "type"}, path)


def _light_to_dict(light: Any, default: Any, full: bool) -> dict[str, Any]:
    out = {}
    for k in type(light)._fields:
        v = getattr(light, k)
        if v is None:
            continue
        if full or v != getattr(default, k):
            out[k] = _plain(v)
    return out


def _set_material(m: Material, table: Mapping[str, Any], path: str) -> Material:
    """Set the (already key-checked) material ``table`` on ``m``; errors name ``path.key``."""
    for k, v in table.items():
        try:
            with argument_path(_join(path, k)):
                setattr(m, k, v)
        except (InvalidArgumentError, TypeError, ValueError) as exc:
            raise _reprefix(_join(path, k), exc) from None
    return m


def _texture_kw(t: Mapping[str, Any]) -> dict[str, Any]:
    """Texture keyword arguments from a texture table (a wrap pair may come as a list)."""
    return {k: (tuple(v) if k == "wrap" and isinstance(v, list) else v)
            for k, v in t.items() if k not in ("file", "source")}


_TEXTURE_CACHE: "OrderedDict[Any, Texture]" = OrderedDict()


def _texture_table(t: Texture) -> dict[str, Any]:
    """A texture in the table form overrides can index (``texture.filter`` ...), holding the object."""
    return {"source": t, "filter": t.filter, "mipmaps": t.mipmaps, "wrap": list(t.wrap), "srgb": t.srgb,
            "premultiplied": t.premultiplied}


def _texture_from_source(src: Texture, d: Mapping[str, Any], path: str) -> Texture:
    """``d`` (from :func:`_texture_table`, perhaps overridden) applied to the texture it holds:
    the same pixels, path and name (one derived texture per settings, see Texture.derived)."""
    t = _check_keys(path, {k: v for k, v in d.items() if k != "source"}, _TEXTURE_KEYS[1:])
    try:
        return src.derived(**_texture_kw(t))
    except InvalidArgumentError as exc:
        name = str(exc).split(":", 1)[0]
        raise _reprefix(_join(path, name if name in _TEXTURE_KEYS else "source"), exc) from None


def _texture_from_dict(d: Any, path: str, base_dir: str | os.PathLike | None) -> Texture:
    if isinstance(d, Texture):  # a scene's own in-memory form (Scene.with_overrides)
        return d
    if isinstance(d, Mapping) and isinstance(d.get("source"), Texture):
        if "file" not in d:
            return _texture_from_source(d["source"], d, path)
        d = {k: v for k, v in d.items() if k != "source"}   # an overridden file: read it
    t = _check_keys(path, d, _TEXTURE_KEYS)
    f = t.get("file")
    if not isinstance(f, str) or not f:
        raise _err(_join(path, "file"), f"expected the path of an image file, got {f!r}")
    p = Path(f)
    if not p.is_absolute() and base_dir is not None:
        p = Path(base_dir) / p
    kw = _texture_kw(t)
    try:
        st = p.stat()
        key = (str(p.resolve()), st.st_mtime_ns, st.st_size, _frozen(kw))
        if not p.is_file():
            raise _err(_join(path, "file"), f"not a file: {str(p)!r}")
        # one Texture per file and sampler (a renderer uploads it once)
        return _cached(_TEXTURE_CACHE, key, lambda: Texture(str(p), **kw))
    except (FileNotFoundError, NotADirectoryError):
        raise _err(_join(path, "file"), f"no such file: {str(p)!r}") from None
    except InvalidArgumentError as exc:
        name = str(exc).split(":", 1)[0]
        raise _reprefix(_join(path, name if name in _TEXTURE_KEYS else "file"), exc) from None


def _relative(f: str, folder: str) -> str:
    """``f`` relative to ``folder`` (absolute where that is impossible, e.g. another drive)."""
    try:
        return os.path.relpath(os.path.abspath(f), os.path.abspath(folder))
    except ValueError:
        return os.path.abspath(f)


def _texture_to_dict(t: Texture, base_dir: str | None, path: str) -> dict[str, Any]:
    if t.path is None:
        raise _err(path, "a texture made from an array or a Pillow image has no file form; "
                         "save the image and use shadelab.Texture(path)")
    f = t.path if base_dir is None else _relative(t.path, base_dir)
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
    d = _check_keys(path, d, _EFFECT_KEYS)
    e = BasicEffect()
    if "default_lighting" in d:
        try:
            on = flag("default_lighting", d["default_lighting"])
        except InvalidArgumentError as exc:
            raise _reprefix(_join(path, "default_lighting"), exc) from None
        if on:
            e.enable_default_lighting()
    if "material" in d:
        mpath = _join(path, "material")
        mat = _check_keys(mpath, d["material"], _MATERIAL_KEYS)
        for k in mat:
            if k in d:
                raise _err(_join(mpath, k), f"also given as {_join(path, k)}; give it once")
        _set_material(e.material, mat, mpath)
    for k in EFFECT_PROPERTIES:
        if k in d:
            try:
                with argument_path(_join(path, k)):
                    setattr(e, k, d[k])
            except (InvalidArgumentError, TypeError, ValueError) as exc:
                raise _reprefix(_join(path, k), exc) from None
    if "back_material" in d:
        bpath = _join(path, "back_material")
        e.back_material = _set_material(Material(), _check_keys(bpath, d["back_material"], _MATERIAL_KEYS), bpath)
    if "texture" in d:
        e.texture = _texture_from_dict(d["texture"], _join(path, "texture"), base_dir)
    if e.texture_enabled and e.texture is None:
        raise _err(_join(path, "texture_enabled"), "true but the effect has no texture; add a texture table")
    for i in range(3):
        k = f"directional_light{i}"
        if k in d:
            _light_from_dict(DirectionalLight, d[k], _join(path, k), base=getattr(e, k))
    for k, cls in LIGHT_LISTS:
        if k in d:
            lst = d[k]
            if not isinstance(lst, (list, tuple)):
                raise _err(_join(path, k), f"expected a list of tables, got {type(lst).__name__}")
            setattr(e, k, [_typed_light_from_dict(cls, item, f"{_join(path, k)}[{j}]")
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
            out[k] = _plain(v)
    if e.back_material is not None:
        base = Material()
        out["back_material"] = {k: _plain(getattr(e.back_material, k)) for k in _MATERIAL_KEYS
                                if getattr(e.back_material, k) is not None
                                and (full or getattr(e.back_material, k) != getattr(base, k))}
    if e.texture is not None:
        out["texture"] = e.texture if texture_objects else _texture_to_dict(e.texture, base_dir, _join(path, "texture"))
    for i in range(3):
        k = f"directional_light{i}"
        dl = _light_to_dict(getattr(e, k), getattr(ref, k), full)
        if dl:
            out[k] = dl
    for k, cls in LIGHT_LISTS:
        lst = getattr(e, k)
        if lst or full:
            out[k] = [_light_to_dict(l, type(l)(), full) if cls is not Light
                      else {"type": type(l).type_name, **_light_to_dict(l, type(l)(), full)} for l in lst]
    return out


# ----------------------------------------------------------------------------- meshes

_MESH_CACHE: "OrderedDict[Any, Mesh]" = OrderedDict()
_MESH_CACHE_SIZE = 32


_CACHE_LOCK = threading.RLock()   # scenes may be built on several threads (a thread-pool batch)


T = TypeVar("T")


def _cached(cache: "OrderedDict[Any, T]", key: Any, build: Callable[[], T]) -> T:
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


def _frozen(v: Any) -> Any:
    if isinstance(v, Mapping):
        return tuple(sorted((k, _frozen(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return tuple(_frozen(x) for x in v)
    return v


def _build_primitive(name: str, params: Mapping[str, Any], path: str) -> Mesh:
    fn = PRIMITIVES[name]
    try:
        return fn(**params)
    except (InvalidArgumentError, TypeError, ValueError) as exc:
        m = re.match(r"^(\w+): ", str(exc))
        sub = _join(path, f"params.{m.group(1)}") if m and m.group(1) in params else _join(path, "params")
        raise _reprefix(sub, exc) from None


@dataclass(eq=False)
class SceneMesh:
    """One mesh of a scene: its geometry, transform and effect.

    Give exactly one geometry source: ``primitive`` (a name of
    :data:`PRIMITIVES`) with ``params`` (its keyword arguments), ``file`` (a
    mesh file read with trimesh; relative to the scene file) or ``mesh`` (a
    :class:`~shadelab.Mesh` built in code; written inline as arrays).
    ``compute_normals`` ("mean" / "area" / "angle", True = "mean", False =
    never) computes vertex normals; its default ``None`` computes them
    ("mean") only for a file or inline mesh that has none.
    """

    primitive: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    file: str | None = None
    mesh: Mesh | None = None
    effect: BasicEffect = field(default_factory=BasicEffect)
    transform: Transform = field(default_factory=Transform)
    name: str | None = None
    compute_normals: str | bool | None = None

    def __post_init__(self) -> None:
        sources = [k for k in ("primitive", "file", "mesh") if getattr(self, k) is not None]
        if len(sources) != 1:
            raise InvalidArgumentError(
                f"SceneMesh: expected exactly one of primitive, file or mesh, got {sources or 'none'}")
        if self.primitive is not None:
            if self.primitive not in PRIMITIVES:
                close = difflib.get_close_matches(str(self.primitive), PRIMITIVES, n=1)
                dym = f"; did you mean {close[0]!r}?" if close else ""
                raise _err("primitive", f"unknown primitive {self.primitive!r}{dym} (expected one of {', '.join(PRIMITIVES)})")
            self.params = dict(self.params)
            names = [p for p in inspect.signature(PRIMITIVES[self.primitive]).parameters]
            _check_keys("params", self.params, names, what=f"a table of {self.primitive} arguments")
        elif self.params:
            raise _err("params", "only a primitive takes params")
        if self.file is not None:
            self.file = os.fspath(self.file)
        if self.mesh is not None and not isinstance(self.mesh, Mesh):
            raise _err("mesh", f"expected a shadelab.Mesh, got {type(self.mesh).__name__}")
        if not isinstance(self.effect, BasicEffect):
            raise _err("effect", f"expected a shadelab.BasicEffect, got {type(self.effect).__name__}")
        if not isinstance(self.transform, Transform):
            raise _err("transform", f"expected a shadelab.scene.Transform, got {type(self.transform).__name__}")
        cn = self.compute_normals
        if not (cn is None or isinstance(cn, bool) or cn in WEIGHTINGS):
            raise _err("compute_normals", f"expected one of {', '.join(WEIGHTINGS)}, true or false, got {cn!r}")

    def _weighting(self, has_normals: bool) -> Literal["mean", "area", "angle"] | None:
        cn = self.compute_normals
        if cn is None:
            return None if has_normals else "mean"
        if cn is False:
            return None
        # __post_init__ checked that a string compute_normals is one of WEIGHTINGS
        return "mean" if cn is True else cast('Literal["mean", "area", "angle"]', cn)

    def resolve(self, base_dir: str | os.PathLike | None = None, path: str = "mesh") -> Mesh:
        """The :class:`Mesh` to draw (primitives and files are cached by their spec)."""
        if self.primitive is not None:
            mesh = _cached(_MESH_CACHE, ("primitive", self.primitive, _frozen(self.params)),
                           lambda: _build_primitive(cast(str, self.primitive), self.params, path))
            w = self._weighting(True)
            return mesh.compute_vertex_normals(w) if w else mesh
        if self.file is not None:
            p = Path(self.file)
            if not p.is_absolute() and base_dir is not None:
                p = Path(base_dir) / p
            if not p.is_file():
                raise _err(_join(path, "file"), f"no such file: {str(p)!r}")
            st = p.stat()

            def load() -> Mesh:
                try:
                    m = Mesh.load(p)
                except ImportError as exc:
                    raise _err(_join(path, "file"), str(exc)) from None
                except (ShadelabError, ValueError) as exc:
                    raise _err(_join(path, "file"), f"{str(p)!r}: {exc}") from None
                w = self._weighting(m.has_normals)
                return m.compute_vertex_normals(w) if w else m

            return _cached(_MESH_CACHE, ("file", str(p.resolve()), st.st_mtime_ns, st.st_size, self.compute_normals),
                           load)
        mesh = cast(Mesh, self.mesh)  # neither primitive nor file: __post_init__ made sure of a mesh
        w = self._weighting(mesh.has_normals)
        return mesh.compute_vertex_normals(w) if w else mesh

    def to_dict(self, full: bool = False, arrays: str = "list", base_dir: str | None = None,
                path: str = "mesh", rel_to: str | None = None) -> dict[str, Any]:
        """The file form.  ``base_dir``: where a relative ``file`` is read from; ``rel_to``: the
        folder file paths are written relative to (default: as given / ``base_dir``)."""
        out: dict[str, Any] = {}
        if self.name is not None:
            out["name"] = self.name
        if self.primitive is not None:
            out["primitive"] = self.primitive
            if self.params:
                out["params"] = _plain(self.params)
        elif self.file is not None:
            out["file"] = self.file
            if rel_to is not None and not os.path.isabs(self.file):
                out["file"] = _relative(os.path.join(base_dir or os.getcwd(), self.file), rel_to)
        else:
            m = cast(Mesh, self.mesh)  # the one source left
            pos = m.absolute_positions if m.recentered else m.positions   # float64 far from 0: exact
            for k, attr in (("positions", pos), ("indices", m.indices), ("normals", m.normals),
                            ("colors", m.colors), ("texcoords", m.texcoords)):
                if attr is not None:
                    out[k] = attr if arrays == "numpy" else attr.tolist()
        if self.compute_normals is not None:
            out["compute_normals"] = self.compute_normals
        out["transform"] = self.transform.to_dict()
        out["effect"] = effect_to_dict(self.effect, full=full, base_dir=base_dir if rel_to is None else rel_to,
                                       path=_join(path, "effect"), texture_objects=arrays == "numpy")
        return out

    @classmethod
    def from_dict(cls, d: Any, path: str = "mesh", base_dir: str | os.PathLike | None = None) -> "SceneMesh":
        d = _check_keys(path, d, _MESH_KEYS)
        given = [k for k in ("primitive", "file") if k in d] + (["positions"] if "positions" in d else [])
        if len(given) != 1:
            if not given:
                raise _err(path, "expected one of primitive, file or positions (+ indices)")
            raise _err(path, f"expected one of primitive, file or positions, got {', '.join(given)}")
        kw: dict[str, Any] = {}
        if "name" in d:
            if not isinstance(d["name"], str):
                raise _err(_join(path, "name"), f"expected a string, got {d['name']!r}")
            kw["name"] = d["name"]
        if "compute_normals" in d:
            cn = d["compute_normals"]
            if not (isinstance(cn, bool) or cn in WEIGHTINGS):
                raise _err(_join(path, "compute_normals"),
                           f"expected one of {', '.join(map(repr, WEIGHTINGS))}, true or false, got {cn!r}")
            kw["compute_normals"] = cn
        if "primitive" in d:
            name = d["primitive"]
            if name not in PRIMITIVES:
                close = difflib.get_close_matches(str(name), PRIMITIVES, n=1)
                dym = f"; did you mean {close[0]!r}?" if close else ""
                raise _err(_join(path, "primitive"),
                           f"unknown primitive {name!r}{dym} (expected one of {', '.join(PRIMITIVES)})")
            params = d.get("params", {})
            names = list(inspect.signature(PRIMITIVES[name]).parameters)
            params = _check_keys(_join(path, "params"), params, names, what=f"a table of {name} arguments")
            _cached(_MESH_CACHE, ("primitive", name, _frozen(params)), lambda: _build_primitive(name, params, path))
            kw.update(primitive=name, params=params)
        else:
            if "params" in d:
                raise _err(_join(path, "params"), "only a primitive takes params")
        if "file" in d:
            if not isinstance(d["file"], str):
                raise _err(_join(path, "file"), f"expected a path string, got {d['file']!r}")
            kw["file"] = d["file"]
        if "positions" in d:
            if "indices" not in d:
                raise _err(_join(path, "indices"), "required with positions")
            try:
                kw["mesh"] = Mesh(d["positions"], d["indices"], normals=d.get("normals"), colors=d.get("colors"),
                                  texcoords=d.get("texcoords"), name=kw.get("name"))
            except (InvalidArgumentError, TypeError, ValueError) as exc:
                m = re.match(r"^(\w+): ", str(exc))
                sub = _join(path, m.group(1)) if m and m.group(1) in _INLINE else path
                raise _reprefix(sub, exc) from None
        else:
            for k in _INLINE:
                if k in d:
                    raise _err(_join(path, k), "inline arrays need positions (and indices)")
        kw["transform"] = Transform.from_dict(d.get("transform", {}), _join(path, "transform"))
        kw["effect"] = effect_from_dict(d.get("effect", {}), _join(path, "effect"), base_dir)
        try:
            return cls(**kw)
        except InvalidArgumentError as exc:
            raise _err(path, str(exc)) from None


# ----------------------------------------------------------------------------- scene

def _camera_from_dict(d: Any, path: str = "camera") -> Camera:
    d = _check_keys(path, d, _CAMERA_KEYS)
    kw: dict[str, Any] = {}
    for k, v in d.items():
        p = _join(path, k)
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
            raise _reprefix(p, exc) from None
    try:
        return Camera(**kw)
    except InvalidArgumentError as exc:
        m = re.match(r"^(\w+): ", str(exc))
        sub = _join(path, m.group(1)) if m and m.group(1) in _CAMERA_KEYS else path
        raise _reprefix(sub, exc) from None


def _camera_to_dict(c: Camera) -> dict[str, Any]:
    out = {"eye": _plain(c.eye), "target": _plain(c.target), "up": _plain(c.up), "fov_y": float(c.fov_y),
           "near": float(c.near), "far": float(c.far)}
    if c.aspect is not None:
        out["aspect"] = float(c.aspect)
    if c.ortho_height is not None:
        out["ortho_height"] = float(c.ortho_height)
    if c.reversed_z:
        out["reversed_z"] = True
    return out


@dataclass(eq=False)
class Scene:
    """What to render: a camera, meshes and the target's settings.

    Parameters
    ----------
    meshes : list of SceneMesh
    camera : Camera
    size : (width, height), default (256, 256)
    samples : MSAA samples (0 = none)
    dtype : "u1" (RGBA8), "f2" or "f4" (float targets)
    hdr : keep per-vertex lit colours above 1 in float targets
    srgb : an sRGB output target (colour encoded with the sRGB transfer function)
    background : the clear colour (RGBA, linear); default opaque black
    base_dir : folder that relative mesh ``file`` paths are read from
        (the scene file's folder for :meth:`load`)
    """

    meshes: list[SceneMesh] = field(default_factory=list)
    camera: Camera = field(default_factory=Camera)
    size: tuple[int, int] = (256, 256)
    samples: int = 0
    dtype: str = "u1"
    hdr: bool = False
    srgb: bool = False
    background: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    base_dir: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        self.meshes = list(self.meshes)
        for i, m in enumerate(self.meshes):
            if not isinstance(m, SceneMesh):
                raise _err(f"meshes[{i}]", f"expected a SceneMesh, got {type(m).__name__}")
        if not isinstance(self.camera, Camera):
            raise _err("camera", f"expected a shadelab.Camera, got {type(self.camera).__name__}")
        try:
            self.size = check_size(self.size)
        except InvalidArgumentError as exc:
            raise _reprefix("size", exc) from None
        self.samples = check_samples(_int("samples", self.samples))  # 0, 1 or a power of two
        if self.dtype not in _DTYPES:
            raise _err("dtype", f"expected one of {', '.join(map(repr, _DTYPES))}, got {self.dtype!r}")
        try:
            self.hdr = flag("hdr", self.hdr)
            self.srgb = flag("srgb", self.srgb)
        except InvalidArgumentError as exc:
            raise _reprefix(str(exc).split(":", 1)[0], exc) from None
        try:
            self.background = cast("tuple[float, float, float, float]",
                                   tuple(Color.from_any(self.background, argname="background")))
        except (InvalidArgumentError, TypeError, ValueError) as exc:
            raise _reprefix("background", exc) from None
        if not max(abs(c) for c in self.background) <= MAX_COLOR:
            raise _err("background", f"expected components with |v| <= {MAX_COLOR:g}, got {list(self.background)}")
        if self.base_dir is not None:
            self.base_dir = os.fspath(self.base_dir)

    # -- dict / file forms ----------------------------------------------------
    def to_dict(self, full: bool = False) -> dict[str, Any]:
        """The file form (plain lists, numbers, strings; no None).

        ``full`` writes every effect setting, not only those that differ from
        BasicEffect's defaults (what :func:`apply_overrides` needs to index into).
        """
        return self._to_dict(full=full)

    def _to_dict(self, full: bool = False, arrays: str = "list", rel_to: str | None = None) -> dict[str, Any]:
        return {
            "version": SCENE_FORMAT_VERSION,
            "size": list(self.size),
            "samples": self.samples,
            "dtype": self.dtype,
            "hdr": self.hdr,
            "srgb": self.srgb,
            "background": [float(c) for c in self.background],
            "camera": _camera_to_dict(self.camera),
            "meshes": [m.to_dict(full=full, arrays=arrays, base_dir=self.base_dir, path=f"meshes[{i}]",
                                 rel_to=rel_to) for i, m in enumerate(self.meshes)],
        }

    @classmethod
    def from_dict(cls, d: Any, base_dir: str | os.PathLike | None = None) -> "Scene":
        """Validate and build a scene from its file form (raises :class:`InvalidArgumentError`)."""
        d = _check_keys("", d, _SCENE_KEYS, what="a scene table")
        if "version" in d:
            if d["version"] != SCENE_FORMAT_VERSION:
                raise _err("version", f"expected {SCENE_FORMAT_VERSION}, got {d['version']!r}")
        kw: dict[str, Any] = {}
        if "size" in d:
            try:
                kw["size"] = check_size(d["size"])
            except InvalidArgumentError as exc:
                raise _reprefix("size", exc) from None
        if "samples" in d:
            kw["samples"] = _int("samples", d["samples"])
        if "dtype" in d:
            if d["dtype"] not in _DTYPES:
                raise _err("dtype", f"expected one of {', '.join(map(repr, _DTYPES))}, got {d['dtype']!r}")
            kw["dtype"] = d["dtype"]
        for k in ("hdr", "srgb"):
            if k in d:
                try:
                    kw[k] = flag(k, d[k])
                except InvalidArgumentError as exc:
                    raise _reprefix(k, exc) from None
        if "background" in d:
            try:
                kw["background"] = tuple(Color.from_any(d["background"], argname="background"))
            except (InvalidArgumentError, TypeError, ValueError) as exc:
                raise _reprefix("background", exc) from None
        if "camera" in d:
            kw["camera"] = _camera_from_dict(d["camera"])
        meshes = d.get("meshes", [])
        if not isinstance(meshes, (list, tuple)):
            raise _err("meshes", f"expected a list of tables ([[meshes]]), got {type(meshes).__name__}")
        kw["meshes"] = [SceneMesh.from_dict(m, f"meshes[{i}]", base_dir) for i, m in enumerate(meshes)]
        return cls(base_dir=None if base_dir is None else os.fspath(base_dir), **kw)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Scene":
        """Read a ``.toml`` or ``.json`` scene file (relative mesh files are read from its folder)."""
        p = Path(path)
        if not p.is_file():
            raise InvalidArgumentError(f"scene: no such file: {str(p)!r}")
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise InvalidArgumentError(f"{str(p)}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
        return cls.loads(text, _format(p), base_dir=p.parent.resolve(), source=str(p))

    @classmethod
    def loads(cls, text: str, fmt: str = "toml", *, base_dir: str | os.PathLike | None = None,
              source: str = "<string>") -> "Scene":
        """Parse scene text in ``fmt`` ("toml" or "json")."""
        if fmt == "toml":
            try:
                d = tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                raise InvalidArgumentError(f"{source}: invalid TOML: {exc}") from None
        elif fmt == "json":
            try:
                d = json.loads(text)
            except json.JSONDecodeError as exc:
                raise InvalidArgumentError(f"{source}: invalid JSON: {exc}") from None
        else:
            raise InvalidArgumentError(f"fmt: expected 'toml' or 'json', got {fmt!r}")
        return cls.from_dict(d, base_dir=base_dir)

    def dumps(self, fmt: str = "toml") -> str:
        """The scene as TOML or JSON text (file paths relative to its ``base_dir``)."""
        return _dumps(self.to_dict(), fmt)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the scene as ``.toml`` or ``.json`` (by suffix); mesh and texture files are
        written relative to the folder it is saved in, so the saved file loads from there."""
        p = Path(path)
        text = _dumps(self._to_dict(rel_to=str(p.parent.resolve())), _format(p))
        p.write_text(text, encoding="utf-8")
        return p

    def copy(self) -> "Scene":
        """An independent copy (effects and lights are copied, meshes shared: they are immutable)."""
        return Scene.from_dict(self._to_dict(full=True, arrays="numpy"), base_dir=self.base_dir)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scene":
        """A new scene with values set by key path (see :func:`apply_overrides`)."""
        d = apply_overrides(self._to_dict(full=True, arrays="numpy"), overrides)
        return Scene.from_dict(d, base_dir=self.base_dir)

    # -- rendering ------------------------------------------------------------
    def draws(self) -> list[tuple[Mesh, BasicEffect]]:
        """(mesh, effect) pairs with each effect's ``world`` set from its transform."""
        out = []
        seen: set[int] = set()
        for i, m in enumerate(self.meshes):
            mesh = m.resolve(self.base_dir, f"meshes[{i}]")
            effect = m.effect
            if id(effect) in seen:  # one effect on several meshes: each draw needs its own world
                effect = effect.copy()
            seen.add(id(m.effect))
            effect.world = m.transform.world()
            out.append((mesh, effect))
        return out

    def render(self, renderer: Any = None, *, with_depth: bool = False):
        """Render into a :class:`~shadelab.Frame`.

        Without ``renderer`` a Renderer of the scene's size, samples and dtype
        is created (on the default backend) and released after.  A given
        renderer is resized to the scene's settings (it keeps its context,
        program cache and mesh buffers, which is what makes many frames fast).
        """
        from .renderer import Renderer

        draws = self.draws()
        if renderer is None:
            with Renderer(self.size, samples=self.samples, dtype=self.dtype, hdr=self.hdr, srgb=self.srgb,
                          reversed_z=self.camera.reversed_z) as r:
                return r.render(draws, camera=self.camera, clear_color=self.background, with_depth=with_depth)
        renderer.resize(self.size, self.samples, self.dtype, self.srgb)
        old_hdr = renderer.hdr
        renderer.hdr = self.hdr
        try:
            return renderer.render(draws, camera=self.camera, clear_color=self.background, with_depth=with_depth)
        finally:
            renderer.hdr = old_hdr

    def __repr__(self) -> str:
        w, h = self.size
        names = [m.name or m.primitive or (os.path.basename(m.file) if m.file else "mesh") for m in self.meshes]
        return f"Scene({w}x{h}, dtype={self.dtype!r}, samples={self.samples}, meshes={names})"


def _dumps(d: dict[str, Any], fmt: str) -> str:
    if fmt == "json":
        return json.dumps(d, indent=2) + "\n"
    if fmt == "toml":
        return dumps_toml(d)
    raise InvalidArgumentError(f"fmt: expected 'toml' or 'json', got {fmt!r}")


def _format(p: Path) -> str:
    s = p.suffix.lower()
    if s == ".toml":
        return "toml"
    if s == ".json":
        return "json"
    raise InvalidArgumentError(f"scene: expected a .toml or .json file, got {str(p)!r}")


# ----------------------------------------------------------------------------- overrides

_TOKEN = re.compile(r"([A-Za-z_]\w*)((?:\[\d+\])*)$")


def _parse_path(path: str) -> list[str | int]:
    if not isinstance(path, str) or not path:
        raise InvalidArgumentError(f"overrides: expected key paths such as 'camera.eye', got {path!r}")
    out: list[str | int] = []
    for part in path.split("."):
        m = _TOKEN.match(part)
        if not m:
            raise InvalidArgumentError(f"overrides[{path!r}]: cannot parse {part!r} (expected name or name[i])")
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return out


def _set_path(d: Any, keys: list[str | int], value: Any, full: str) -> None:
    cur = d
    for j, k in enumerate(keys):
        last = j == len(keys) - 1
        where = "".join(f"[{x}]" if isinstance(x, int) else f".{x}" for x in keys[: j + 1]).lstrip(".")
        if isinstance(k, int):
            if not isinstance(cur, (list, np.ndarray)):
                raise InvalidArgumentError(f"overrides[{full!r}]: {where} indexes something that is not a list")
            if k >= len(cur):
                raise InvalidArgumentError(f"overrides[{full!r}]: {where} is out of range (length {len(cur)})")
            if last:
                cur[k] = value
            else:
                if isinstance(cur[k], tuple):
                    cur[k] = list(cur[k])  # a tuple inside a list (e.g. a list of colours) becomes settable
                cur = cur[k]
        else:
            if not isinstance(cur, dict):
                raise InvalidArgumentError(f"overrides[{full!r}]: {where} is inside something that is not a table")
            if last:
                cur[k] = value
            else:
                if k not in cur and isinstance(keys[j + 1], int):
                    # indexing a key the table lacks: a misspelling (camera.eyes[0]), not a new table
                    close = difflib.get_close_matches(k, [str(x) for x in cur], n=1, cutoff=0.6)
                    hint = f"; did you mean {close[0]!r}?" if close else ""
                    raise InvalidArgumentError(f"overrides[{full!r}]: {where}: unknown key{hint}")
                if k not in cur:
                    cur[k] = {}
                elif isinstance(cur[k], tuple):
                    cur[k] = list(cur[k])
                elif isinstance(cur[k], Texture):
                    cur[k] = _texture_table(cur[k])  # texture.filter, texture.mipmaps ... overridable
                cur = cur[k]


def apply_overrides(d: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of scene dict ``d`` with ``overrides`` set by key path.

    Paths are dotted with list indices: ``"camera.eye"``, ``"camera.eye[0]"``,
    ``"meshes[1].effect.diffuse_color"``, ``"meshes[0].transform.rotate[1]"``.
    A path starting with ``effect.`` or ``transform.`` applies to every mesh.
    Setting ``effect.default_lighting = true`` replaces that effect's lights
    (and ambient light colour) with XNA's rig.  The result is validated by
    :meth:`Scene.from_dict`, so a misspelt key fails there with a did-you-mean.
    """
    if not isinstance(overrides, Mapping):
        raise InvalidArgumentError(f"overrides: expected a mapping of key path -> value, got {type(overrides).__name__}")
    out = copy.deepcopy(dict(d))
    for path, value in overrides.items():
        keys = _parse_path(path)
        value = _plain(value)
        targets: list[list[str | int]]
        if keys[0] in ("effect", "transform"):
            n = len(out.get("meshes", []))
            if n == 0:
                raise InvalidArgumentError(f"overrides[{path!r}]: the scene has no meshes")
            targets = [["meshes", i, *keys] for i in range(n)]
        else:
            targets = [keys]
        for t in targets:
            if t[-1] == "default_lighting" and len(t) >= 2 and t[-2] == "effect" and value is True:
                eff: Any = out
                try:
                    for k in t[:-1]:
                        eff = eff[k]
                except (KeyError, IndexError, TypeError):
                    eff = None
                if isinstance(eff, dict):
                    for k in ("directional_light0", "directional_light1", "directional_light2",
                              "ambient_light_color", "lighting_enabled"):
                        eff.pop(k, None)
            _set_path(out, t, value, path)
    return out


# ----------------------------------------------------------------------------- TOML writer

def _without_none(v: Any) -> Any:
    """``v`` (plain values, see :func:`_plain`) with every ``None`` table entry left out (TOML has no null)."""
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
        return tomli_w.dumps(_without_none(_plain(d)))
    except TypeError as exc:
        raise InvalidArgumentError(f"cannot write to TOML: {exc}") from None
