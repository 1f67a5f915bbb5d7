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

import difflib
import inspect
import json
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping, cast

import numpy as np

from .._validate import MAX_COLOR, finite_float, flag, show, vec3
from ..camera import Camera, as_matrix
from ..color import Color
from ..effects import BasicEffect
from ..errors import InvalidArgumentError, ShadelabError
from ..formats import DTYPES
from ..gl.target import check_samples, check_size
from ..mesh import WEIGHTINGS, Mesh
from ..transforms import rotation_x, rotation_y, rotation_z, scaling, translation

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 reads TOML with tomli (a dependency there)
    import tomli as tomllib

from .codec import (
    INLINE,
    MESH_CACHE,
    MESH_KEYS,
    PRIMITIVES,
    SCENE_FORMAT_VERSION,
    SCENE_KEYS,
    TRANSFORM_KEYS,
    as_int,
    cached,
    camera_from_dict,
    camera_to_dict,
    check_keys,
    dumps_scene,
    effect_from_dict,
    effect_to_dict,
    file_format,
    frozen,
    join_path,
    key_error,
    plain_value,
    relative,
    reprefix,
)
from .overrides import apply_overrides

__all__ = ["Scene", "SceneMesh", "Transform"]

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
        """The file form: ``{"matrix": ...}`` or the translate/rotate/scale that are set."""
        if self.matrix is not None:
            return {"matrix": self.matrix.tolist()}
        return {"translate": list(self.translate), "rotate": list(self.rotate), "scale": list(self.scale)}

    @classmethod
    def from_dict(cls, d: Any, path: str = "transform") -> "Transform":
        """Validate and build a transform from its file form; errors name ``path``."""
        d = check_keys(path, d, TRANSFORM_KEYS)
        if "matrix" in d and len(d) > 1:
            others = sorted(set(d) - {"matrix"})
            raise key_error(join_path(path, "matrix"),
                            f"give either matrix or translate/rotate/scale, not both (also got {others})")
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
                raise reprefix(join_path(path, k), exc) from None
        return cls(**kw)


# ----------------------------------------------------------------------------- meshes


def _build_primitive(name: str, params: Mapping[str, Any], path: str) -> Mesh:
    fn = PRIMITIVES[name]
    try:
        return fn(**params)
    except (InvalidArgumentError, TypeError, ValueError) as exc:
        m = re.match(r"^(\w+): ", str(exc))
        sub = join_path(path, f"params.{m.group(1)}") if m and m.group(1) in params else join_path(path, "params")
        raise reprefix(sub, exc) from None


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
                raise key_error("primitive",
                                f"unknown primitive {self.primitive!r}{dym} (expected one of {', '.join(PRIMITIVES)})")
            self.params = dict(self.params)
            names = [p for p in inspect.signature(PRIMITIVES[self.primitive]).parameters]
            check_keys("params", self.params, names, what=f"a table of {self.primitive} arguments")
        elif self.params:
            raise key_error("params", "only a primitive takes params")
        if self.file is not None:
            self.file = os.fspath(self.file)
        if self.mesh is not None and not isinstance(self.mesh, Mesh):
            raise key_error("mesh", f"expected a shadelab.Mesh, got {type(self.mesh).__name__}")
        if not isinstance(self.effect, BasicEffect):
            raise key_error("effect", f"expected a shadelab.BasicEffect, got {type(self.effect).__name__}")
        if not isinstance(self.transform, Transform):
            raise key_error("transform", f"expected a shadelab.scene.Transform, got {type(self.transform).__name__}")
        cn = self.compute_normals
        if not (cn is None or isinstance(cn, bool) or cn in WEIGHTINGS):
            raise key_error("compute_normals", f"expected one of {', '.join(WEIGHTINGS)}, true or false, got {cn!r}")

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
            mesh = cached(MESH_CACHE, ("primitive", self.primitive, frozen(self.params)),
                           lambda: _build_primitive(cast(str, self.primitive), self.params, path))
            w = self._weighting(True)
            return mesh.compute_vertex_normals(w) if w else mesh
        if self.file is not None:
            p = Path(self.file)
            if not p.is_absolute() and base_dir is not None:
                p = Path(base_dir) / p
            if not p.is_file():
                raise key_error(join_path(path, "file"), f"no such file: {str(p)!r}")
            st = p.stat()

            def load() -> Mesh:
                try:
                    m = Mesh.load(p)
                except ImportError as exc:
                    raise key_error(join_path(path, "file"), str(exc)) from None
                except (ShadelabError, ValueError) as exc:
                    raise key_error(join_path(path, "file"), f"{str(p)!r}: {exc}") from None
                w = self._weighting(m.has_normals)
                return m.compute_vertex_normals(w) if w else m

            return cached(MESH_CACHE, ("file", str(p.resolve()), st.st_mtime_ns, st.st_size, self.compute_normals),
                           load)
        mesh = cast(Mesh, self.mesh)  # neither primitive nor file: __post_init__ made sure of a mesh
        w = self._weighting(mesh.has_normals)
        return mesh.compute_vertex_normals(w) if w else mesh

    def to_dict(self, full: bool = False, arrays: str = "list", base_dir: str | None = None,
                path: str = "mesh", rel_to: str | None = None) -> dict[str, Any]:
        """The file form.

        ``base_dir``: where a relative ``file`` is read from; ``rel_to``: the
        folder file paths are written relative to (default: as given / ``base_dir``).
        """
        out: dict[str, Any] = {}
        if self.name is not None:
            out["name"] = self.name
        if self.primitive is not None:
            out["primitive"] = self.primitive
            if self.params:
                out["params"] = plain_value(self.params)
        elif self.file is not None:
            out["file"] = self.file
            if rel_to is not None and not os.path.isabs(self.file):
                out["file"] = relative(os.path.join(base_dir or os.getcwd(), self.file), rel_to)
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
                                       path=join_path(path, "effect"), texture_objects=arrays == "numpy")
        return out

    @classmethod
    def from_dict(cls, d: Any, path: str = "mesh", base_dir: str | os.PathLike | None = None) -> "SceneMesh":
        """Validate and build a scene mesh from its file form; errors name ``path``."""
        d = check_keys(path, d, MESH_KEYS)
        given = [k for k in ("primitive", "file") if k in d] + (["positions"] if "positions" in d else [])
        if len(given) != 1:
            if not given:
                raise key_error(path, "expected one of primitive, file or positions (+ indices)")
            raise key_error(path, f"expected one of primitive, file or positions, got {', '.join(given)}")
        kw: dict[str, Any] = {}
        if "name" in d:
            if not isinstance(d["name"], str):
                raise key_error(join_path(path, "name"), f"expected a string, got {d['name']!r}")
            kw["name"] = d["name"]
        if "compute_normals" in d:
            cn = d["compute_normals"]
            if not (isinstance(cn, bool) or cn in WEIGHTINGS):
                raise key_error(join_path(path, "compute_normals"),
                           f"expected one of {', '.join(map(repr, WEIGHTINGS))}, true or false, got {cn!r}")
            kw["compute_normals"] = cn
        if "primitive" in d:
            name = d["primitive"]
            if name not in PRIMITIVES:
                close = difflib.get_close_matches(str(name), PRIMITIVES, n=1)
                dym = f"; did you mean {close[0]!r}?" if close else ""
                raise key_error(join_path(path, "primitive"),
                           f"unknown primitive {name!r}{dym} (expected one of {', '.join(PRIMITIVES)})")
            params = d.get("params", {})
            names = list(inspect.signature(PRIMITIVES[name]).parameters)
            params = check_keys(join_path(path, "params"), params, names, what=f"a table of {name} arguments")
            cached(MESH_CACHE, ("primitive", name, frozen(params)), lambda: _build_primitive(name, params, path))
            kw.update(primitive=name, params=params)
        else:
            if "params" in d:
                raise key_error(join_path(path, "params"), "only a primitive takes params")
        if "file" in d:
            if not isinstance(d["file"], str):
                raise key_error(join_path(path, "file"), f"expected a path string, got {d['file']!r}")
            kw["file"] = d["file"]
        if "positions" in d:
            if "indices" not in d:
                raise key_error(join_path(path, "indices"), "required with positions")
            try:
                kw["mesh"] = Mesh(d["positions"], d["indices"], normals=d.get("normals"), colors=d.get("colors"),
                                  texcoords=d.get("texcoords"), name=kw.get("name"))
            except (InvalidArgumentError, TypeError, ValueError) as exc:
                m = re.match(r"^(\w+): ", str(exc))
                sub = join_path(path, m.group(1)) if m and m.group(1) in INLINE else path
                raise reprefix(sub, exc) from None
        else:
            for k in INLINE:
                if k in d:
                    raise key_error(join_path(path, k), "inline arrays need positions (and indices)")
        kw["transform"] = Transform.from_dict(d.get("transform", {}), join_path(path, "transform"))
        kw["effect"] = effect_from_dict(d.get("effect", {}), join_path(path, "effect"), base_dir)
        try:
            return cls(**kw)
        except InvalidArgumentError as exc:
            raise key_error(path, str(exc)) from None


# ----------------------------------------------------------------------------- scene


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
                raise key_error(f"meshes[{i}]", f"expected a SceneMesh, got {type(m).__name__}")
        if not isinstance(self.camera, Camera):
            raise key_error("camera", f"expected a shadelab.Camera, got {type(self.camera).__name__}")
        try:
            self.size = check_size(self.size)
        except InvalidArgumentError as exc:
            raise reprefix("size", exc) from None
        self.samples = check_samples(as_int("samples", self.samples))  # 0, 1 or a power of two
        if self.dtype not in DTYPES:
            raise key_error("dtype", f"expected one of {', '.join(map(repr, DTYPES))}, got {self.dtype!r}")
        try:
            self.hdr = flag("hdr", self.hdr)
            self.srgb = flag("srgb", self.srgb)
        except InvalidArgumentError as exc:
            raise reprefix(str(exc).split(":", 1)[0], exc) from None
        try:
            self.background = cast("tuple[float, float, float, float]",
                                   tuple(Color.from_any(self.background, argname="background")))
        except (InvalidArgumentError, TypeError, ValueError) as exc:
            raise reprefix("background", exc) from None
        if not max(abs(c) for c in self.background) <= MAX_COLOR:
            raise key_error("background", f"expected components with |v| <= {MAX_COLOR:g}, got {list(self.background)}")
        if self.base_dir is not None:
            self.base_dir = os.fspath(self.base_dir)

    # -- dict / file forms ----------------------------------------------------
    def to_dict(self, full: bool = False) -> dict[str, Any]:
        """The file form (plain lists, numbers, strings; no None).

        ``full`` writes every effect setting, not only those that differ from
        BasicEffect's defaults (what :func:`apply_overrides` needs to index into).

        Parameters
        ----------
        full : bool, optional
            Write every effect setting, not only those that differ from the defaults.

        Returns
        -------
        dict
            The file form.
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
            "camera": camera_to_dict(self.camera),
            "meshes": [m.to_dict(full=full, arrays=arrays, base_dir=self.base_dir, path=f"meshes[{i}]",
                                 rel_to=rel_to) for i, m in enumerate(self.meshes)],
        }

    @classmethod
    def from_dict(cls, d: Any, base_dir: str | os.PathLike | None = None) -> "Scene":
        """Validate and build a scene from its file form (raises :class:`InvalidArgumentError`).

        Parameters
        ----------
        d : dict
            The file form (as read from TOML or JSON).
        base_dir : str or path-like, optional
            The folder relative mesh and texture files are read from.

        Returns
        -------
        Scene
            The scene.

        Raises
        ------
        InvalidArgumentError
            Naming the key path of the first value that is not valid.
        """
        d = check_keys("", d, SCENE_KEYS, what="a scene table")
        if "version" in d:
            if d["version"] != SCENE_FORMAT_VERSION:
                raise key_error("version", f"expected {SCENE_FORMAT_VERSION}, got {d['version']!r}")
        kw: dict[str, Any] = {}
        if "size" in d:
            try:
                kw["size"] = check_size(d["size"])
            except InvalidArgumentError as exc:
                raise reprefix("size", exc) from None
        if "samples" in d:
            kw["samples"] = as_int("samples", d["samples"])
        if "dtype" in d:
            if d["dtype"] not in DTYPES:
                raise key_error("dtype", f"expected one of {', '.join(map(repr, DTYPES))}, got {d['dtype']!r}")
            kw["dtype"] = d["dtype"]
        for k in ("hdr", "srgb"):
            if k in d:
                try:
                    kw[k] = flag(k, d[k])
                except InvalidArgumentError as exc:
                    raise reprefix(k, exc) from None
        if "background" in d:
            try:
                kw["background"] = tuple(Color.from_any(d["background"], argname="background"))
            except (InvalidArgumentError, TypeError, ValueError) as exc:
                raise reprefix("background", exc) from None
        if "camera" in d:
            kw["camera"] = camera_from_dict(d["camera"])
        meshes = d.get("meshes", [])
        if not isinstance(meshes, (list, tuple)):
            raise key_error("meshes", f"expected a list of tables ([[meshes]]), got {type(meshes).__name__}")
        kw["meshes"] = [SceneMesh.from_dict(m, f"meshes[{i}]", base_dir) for i, m in enumerate(meshes)]
        return cls(base_dir=None if base_dir is None else os.fspath(base_dir), **kw)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Scene":
        """Read a ``.toml`` or ``.json`` scene file (relative mesh files are read from its folder).

        Parameters
        ----------
        path : str or path-like
            The ``.toml`` or ``.json`` file.

        Returns
        -------
        Scene
            The scene.

        Raises
        ------
        InvalidArgumentError
            When the file is missing, not UTF-8 text, not valid TOML/JSON, or a value is not valid.
        """
        p = Path(path)
        if not p.is_file():
            raise InvalidArgumentError(f"scene: no such file: {str(p)!r}")
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise InvalidArgumentError(f"{str(p)}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
        return cls.loads(text, file_format(p), base_dir=p.parent.resolve(), source=str(p))

    @classmethod
    def loads(cls, text: str, fmt: str = "toml", *, base_dir: str | os.PathLike | None = None,
              source: str = "<string>") -> "Scene":
        """Parse scene text in ``fmt`` ("toml" or "json").

        Parameters
        ----------
        text : str
            The scene text.
        fmt : {"toml", "json"}, optional
            Its format.
        base_dir : str or path-like, optional
            The folder relative mesh and texture files are read from.
        source : str, optional
            What error messages call the text (a file name).

        Returns
        -------
        Scene
            The scene.

        Raises
        ------
        InvalidArgumentError
            When the text does not parse, ``fmt`` is neither format, or a value is not valid.
        """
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
        """The scene as TOML or JSON text (file paths relative to its ``base_dir``).

        Parameters
        ----------
        fmt : {"toml", "json"}, optional
            The format.

        Returns
        -------
        str
            The text.

        Raises
        ------
        InvalidArgumentError
            When ``fmt`` is neither format.
        """
        return dumps_scene(self.to_dict(), fmt)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the scene as ``.toml`` or ``.json`` (by suffix).

        Mesh and texture files are written relative to the folder it is saved in, so the saved file
        loads from there.

        Parameters
        ----------
        path : str or path-like
            The file to write, ending in ``.toml`` or ``.json``.

        Returns
        -------
        Path
            ``path``.

        Raises
        ------
        InvalidArgumentError
            When the suffix is neither format.
        """
        p = Path(path)
        text = dumps_scene(self._to_dict(rel_to=str(p.parent.resolve())), file_format(p))
        p.write_text(text, encoding="utf-8")
        return p

    def copy(self) -> "Scene":
        """An independent copy (effects and lights are copied, meshes shared: they are immutable).

        Returns
        -------
        Scene
            The copy.
        """
        return Scene.from_dict(self._to_dict(full=True, arrays="numpy"), base_dir=self.base_dir)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scene":
        """A new scene with values set by key path (see :func:`apply_overrides`).

        Parameters
        ----------
        overrides : mapping of str to object
            Key path (``"camera.eye[0]"``, ``"meshes[1].effect.alpha"``) -> value.

        Returns
        -------
        Scene
            The new scene (this one is unchanged).

        Raises
        ------
        InvalidArgumentError
            Naming the key path of the first value that is not valid.
        """
        d = apply_overrides(self._to_dict(full=True, arrays="numpy"), overrides)
        return Scene.from_dict(d, base_dir=self.base_dir)

    # -- rendering ------------------------------------------------------------
    def draws(self) -> list[tuple[Mesh, BasicEffect]]:
        """(mesh, effect) pairs with each effect's ``world`` set from its transform.

        Returns
        -------
        list of (Mesh, BasicEffect)
            One pair per scene mesh, in order.

        Raises
        ------
        InvalidArgumentError
            When a mesh file cannot be read.
        """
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

        Parameters
        ----------
        renderer : Renderer, optional
            The renderer to draw with (resized to the scene); None: a new one, released after.
        with_depth : bool, optional
            Also read the depth buffer.

        Returns
        -------
        Frame
            The frame.

        Raises
        ------
        InvalidArgumentError
            When a mesh file cannot be read or a draw is not valid.
        ContextUnavailable
            When no renderer is given and no GL context can be created.
        """
        from ..gl.renderer import Renderer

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
