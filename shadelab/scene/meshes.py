"""Scene meshes: :class:`SceneMesh` (geometry, transform, effect) and :class:`Transform`.

A scene mesh names its geometry (a primitive with its arguments, a mesh file or an
inline :class:`~shadelab.Mesh`), its world :class:`Transform` and its effect, and
round-trips through the file form (``to_dict`` / ``from_dict``) that
:class:`~shadelab.scene.Scene` writes under ``[[meshes]]``.
"""

from __future__ import annotations

import difflib
import inspect
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping, cast

import numpy as np

from .._validate import finite_float, show, vec3
from ..camera import as_matrix
from ..effects import BasicEffect
from ..errors import InvalidArgumentError, ShadelabError
from ..mesh import WEIGHTINGS, Mesh
from ..outputs import check_object_id
from ..transforms import rotation_x, rotation_y, rotation_z, scaling, translation
from . import geometry
from .codec import (
    INLINE,
    MESH_CACHE,
    MESH_KEYS,
    PRIMITIVES,
    SHADOW_MESH_KEYS,
    TRANSFORM_KEYS,
    cached,
    check_keys,
    effect_from_dict,
    effect_to_dict,
    frozen,
    join_path,
    key_error,
    plain_value,
    relative,
    reprefix,
)

__all__ = ["SceneMesh", "Transform"]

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
    ("mean") only for a file or inline mesh that has none.  The file keys
    ``casts_shadow`` / ``receives_shadow`` (default true) set the effect's
    switches of the same names (docs/SHADOWS.md).
    ``weld`` (True, or a tolerance) merges duplicate positions first (:meth:`Mesh.weld`, which
    drops normals); ``crease_angle`` (degrees) computes the normals with hard edges above it --
    default 30 for a ``file`` mesh, smooth for the others (:mod:`shadelab.scene.geometry`).
    ``id`` (an integer 0 .. 2**31 - 1; several meshes may share one, a label) is what the
    ``object_id`` output records for the mesh; default None: its index in ``scene.meshes``.
    """

    primitive: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    file: str | None = None
    mesh: Mesh | None = None
    effect: BasicEffect = field(default_factory=BasicEffect)
    transform: Transform = field(default_factory=Transform)
    name: str | None = None
    compute_normals: str | bool | None = None
    crease_angle: float | None = None
    weld: bool | float = False
    id: int | None = None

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
        self.crease_angle = geometry.crease_from_file(self.crease_angle, "crease_angle") \
            if self.crease_angle is not None else None
        geometry.weld_arg(self.weld)
        if self.id is not None:
            self.id = check_object_id("id", self.id)
        if cn is False and self.crease_angle is not None:
            raise key_error("crease_angle", "needs computed normals, but compute_normals is false")

    def _finish(self, mesh: Mesh, from_file: bool) -> Mesh:
        """The mesh welded and its normals computed as the keys ask (:func:`geometry.finish`)."""
        cn, tol = self.compute_normals, geometry.weld_arg(self.weld)
        if cn is False:
            return mesh if tol is None else mesh.weld(tol)
        # __post_init__ checked that a string compute_normals is one of WEIGHTINGS
        w = None if cn is None else "mean" if cn is True else cast('Literal["mean", "area", "angle"]', cn)
        return geometry.finish(mesh, w, tol, self.crease_angle, from_file)

    def resolve(self, base_dir: str | os.PathLike | None = None, path: str = "mesh") -> Mesh:
        """The :class:`Mesh` to draw (primitives and files are cached by their spec)."""
        if self.primitive is not None:
            mesh = cached(MESH_CACHE, ("primitive", self.primitive, frozen(self.params)),
                           lambda: _build_primitive(cast(str, self.primitive), self.params, path))
            return self._finish(mesh, False)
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
                return self._finish(m, True)

            return cached(MESH_CACHE, ("file", str(p.resolve()), st.st_mtime_ns, st.st_size, self.compute_normals,
                                       self.crease_angle, self.weld), load)
        mesh = cast(Mesh, self.mesh)  # neither primitive nor file: __post_init__ made sure of a mesh
        return self._finish(mesh, False)

    def to_dict(self, full: bool = False, arrays: str = "list", base_dir: str | None = None,
                path: str = "mesh", rel_to: str | None = None) -> dict[str, Any]:
        """The file form.

        ``base_dir``: where a relative ``file`` is read from; ``rel_to``: the
        folder file paths are written relative to (default: as given / ``base_dir``).
        """
        out: dict[str, Any] = {}
        if self.name is not None:
            out["name"] = self.name
        if self.id is not None:
            out["id"] = self.id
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
        if self.crease_angle is not None:
            out["crease_angle"] = self.crease_angle
        if self.weld is not False:
            out["weld"] = geometry.weld_to_file(self.weld)
        for k in SHADOW_MESH_KEYS:   # written where not the default (True)
            if not getattr(self.effect, k):
                out[k] = bool(getattr(self.effect, k))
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
        if "id" in d:
            try:
                kw["id"] = check_object_id("id", d["id"])
            except InvalidArgumentError as exc:
                raise reprefix(join_path(path, "id"), exc) from None
        if "compute_normals" in d:
            cn = d["compute_normals"]
            if not (isinstance(cn, bool) or cn in WEIGHTINGS):
                raise key_error(join_path(path, "compute_normals"),
                           f"expected one of {', '.join(map(repr, WEIGHTINGS))}, true or false, got {cn!r}")
            kw["compute_normals"] = cn
        if "crease_angle" in d:
            kw["crease_angle"] = geometry.crease_from_file(d["crease_angle"], join_path(path, "crease_angle"))
        if "weld" in d:
            kw["weld"] = geometry.weld_from_file(d["weld"], join_path(path, "weld"))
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
        for k in SHADOW_MESH_KEYS:   # the mesh's shadow switches live on its effect
            if k in d:
                try:
                    setattr(kw["effect"], k, d[k])
                except InvalidArgumentError as exc:
                    raise reprefix(join_path(path, k), exc) from None
        try:
            return cls(**kw)
        except InvalidArgumentError as exc:
            raise key_error(path, str(exc)) from None
