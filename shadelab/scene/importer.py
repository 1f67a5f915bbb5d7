"""Scene import: a glTF 2.0 (.gltf/.glb), OBJ+MTL, PLY or STL file as a :class:`~shadelab.Scene`.

trimesh reads the file as a scene (``trimesh.load(path, force="scene")``): one
:class:`~shadelab.scene.SceneMesh` per node instance of its graph, with the node's world matrix
from the graph (``Transform(matrix=...)``, row-vector: trimesh's column-vector matrix transposed),
its own material mapped to a :class:`~shadelab.BasicEffect` (``shadelab.scene.materials``) and
its texture with the glTF sampler.  The file's camera is used when it has one; otherwise a camera
frames the bounds (:func:`framing_camera`).  The rules are documented in ``docs/SCENES.md``
("Importing glTF, OBJ, PLY and STL").

Bad input fails before anything is drawn, with the file and the item named: a file trimesh
cannot read, a texture file that is missing or that Pillow cannot decode, an unsupported
extension in ``extensionsRequired``, a node with a singular transform.  What a file holds that
the mapping drops is reported once per file as one ``UserWarning`` naming the file and the items.
"""

from __future__ import annotations

import math
import os
import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._validate import choice
from ..camera import Camera
from ..effect_properties import SHADING_MODES
from ..effects import BasicEffect
from ..errors import InvalidArgumentError, ShadelabError
from ..gl.target import check_size
from ..mesh import Mesh
from .gltf_json import GltfDocument, field_number, field_object, read_gltf
from .materials import default_effect, gltf_effect, gltf_sampler, mtl_effect, read_texture
from .meshes import SceneMesh, Transform
from .punctual import gltf_lights

__all__ = ["SUFFIXES", "SUPPORTED_EXTENSIONS", "LIGHTING", "load_scene", "framing_camera"]

#: The file suffixes :func:`load_scene` reads.
SUFFIXES = (".gltf", ".glb", ".obj", ".ply", ".stl")
#: glTF extensions the importer implements (any other in ``extensionsRequired`` is refused).
SUPPORTED_EXTENSIONS = ("KHR_lights_punctual", "KHR_materials_emissive_strength")
#: ``lighting`` choices: "default" (the file's KHR_lights_punctual lights as scene lights when it has
#: some, else XNA's key/fill/back rig on every mesh), "none" (unlit).
LIGHTING = ("default", "none")
#: A node whose 3x3 has |det| below this times the product of its column lengths is singular.
_SINGULAR = 1e-9
#: The framing camera's view direction (from the bounds' centre towards the eye) and field of view.
FRAMING_DIRECTION = (0.0, 0.5, 1.0)
FRAMING_FOV_Y = 45.0
#: load_scene's size without one given (a glTF perspective camera's aspectRatio widens it)
_DEFAULT_SIZE = (256, 256)
_MAX_DEFAULT_WIDTH = 16384


def _trimesh() -> Any:
    try:
        import trimesh
    except ImportError:
        raise ImportError("load_scene needs the optional 'mesh' extra: pip install 'shadelab[mesh]'") from None
    return trimesh


def _check_world(world: NDArray[np.float64], label: str, node: str) -> None:
    if not np.all(np.isfinite(world)):
        raise InvalidArgumentError(f"{label}: node {node!r}: its world matrix holds NaN or Inf")
    m = world[:3, :3]
    det = float(np.linalg.det(m))
    norms = float(np.prod(np.linalg.norm(m, axis=0)))
    if norms == 0.0 or abs(det) <= _SINGULAR * norms:
        raise InvalidArgumentError(
            f"{label}: node {node!r}: singular transform (determinant {det:.3g}): a zero scale flattens the mesh "
            f"and leaves its normals undefined")


def framing_camera(bounds: NDArray[np.float64] | None) -> Camera:
    """A camera that frames world-space bounds: the rule for a file without a camera.

    The bounding sphere (centre ``c``, radius ``r`` = half the box's diagonal) is seen with a
    45 degree field of view from ``eye = c + d * (0, 0.5, 1) / |(0, 0.5, 1)|``, ``d = r / sin(22.5 deg)``
    (the sphere touches the top and bottom of the image), ``near = (d - r) / 2``, ``far = 2 (d + r)``.

    Parameters
    ----------
    bounds : (2, 3) array or None
        The world-space box (min, max); None: an empty file (the default Camera).

    Returns
    -------
    Camera
        The camera.
    """
    if bounds is None:
        return Camera()
    lo, hi = np.asarray(bounds, np.float64)
    c = (lo + hi) / 2.0
    r = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6 * max(1.0, float(np.abs(c).max())))
    d = r / np.sin(np.radians(FRAMING_FOV_Y / 2.0))
    v = np.asarray(FRAMING_DIRECTION) / np.linalg.norm(FRAMING_DIRECTION)
    eye = c + d * v
    return Camera(eye=_vec(eye), target=_vec(c), fov_y=FRAMING_FOV_Y, near=float(d - r) / 2.0,
                  far=2.0 * float(d + r))


def _vec(v: Any) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _bounds(meshes: list[SceneMesh]) -> NDArray[np.float64] | None:
    boxes = []
    for m in meshes:
        mesh = m.mesh
        if mesh is None or mesh.n_vertices == 0:
            continue
        p = mesh.absolute_positions.astype(np.float64)
        lo, hi = p.min(axis=0), p.max(axis=0)
        corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        w = corners @ m.transform.world()
        boxes.append(w[:, :3] / w[:, 3:])
    if not boxes:
        return None
    allp = np.concatenate(boxes)
    return np.stack([allp.min(axis=0), allp.max(axis=0)])


def _gltf_camera(doc: GltfDocument, bounds: NDArray[np.float64] | None) -> tuple[Camera | None, float | None]:
    """The camera of the first node (in the default scene's order) that holds one, and its ``aspectRatio``.

    Every field is checked (the file and the item named) before the :class:`Camera` is made; what the
    Camera itself refuses (``far`` not beyond ``near``, a position beyond float32) names the camera too.
    """
    worlds = doc.node_worlds()
    cams = doc.items("cameras")
    for i in sorted(worlds):
        node = doc.items("nodes")[i]
        ci = node.get("camera")
        if isinstance(ci, bool) or not isinstance(ci, int) or not 0 <= ci < len(cams):
            continue
        label = doc.node_label(i)
        w = worlds[i]
        if not np.all(np.isfinite(w)):
            raise InvalidArgumentError(f"{doc.label}: node {label!r}: its world matrix holds NaN or Inf")
        z, y = np.linalg.norm(w[:3, 2]), np.linalg.norm(w[:3, 1])
        if not (z > 0 and y > 0):
            raise InvalidArgumentError(f"{doc.label}: node {label!r}: the camera's world matrix has no view "
                                       "direction or up (a zero scale)")
        cam = field_object(doc.label, f"cameras[{ci}]", cams[ci])
        eye = w[:3, 3]
        fwd = -w[:3, 2] / z
        up = w[:3, 1] / y
        try:
            return _camera(doc, ci, cam, eye, fwd, up, bounds)
        except InvalidArgumentError as exc:
            msg = str(exc)
            if msg.startswith(doc.label + ": "):
                raise
            raise InvalidArgumentError(f"{doc.label}: cameras[{ci}] (node {label!r}): {msg}") from None
    return None, None


def _camera(doc: GltfDocument, ci: int, cam: dict[str, Any], eye: NDArray[np.float64], fwd: NDArray[np.float64],
            up: NDArray[np.float64], bounds: NDArray[np.float64] | None) -> tuple[Camera, float | None]:
    """Step of :func:`_gltf_camera`: one camera object as a Camera and its aspect."""
    where = doc.label
    if cam.get("type") == "orthographic":
        item = f"cameras[{ci}].orthographic"
        o = field_object(where, item, cam.get("orthographic", {}))
        xmag = o.get("xmag")
        aspect = None if xmag is None else abs(field_number(where, f"{item}.xmag", xmag, "!=0"))
        ymag = field_number(where, f"{item}.ymag", o.get("ymag"))
        near = field_number(where, f"{item}.znear", o.get("znear", 0.01), ">=0")
        far = field_number(where, f"{item}.zfar", o.get("zfar"))
        return Camera(eye=_vec(eye), target=_vec(eye + fwd), up=_vec(up), near=near, far=far,
                      ortho_height=2.0 * ymag), (None if aspect is None else aspect / ymag)
    item = f"cameras[{ci}].perspective"
    p = field_object(where, item, cam.get("perspective", {}))
    yfov = field_number(where, f"{item}.yfov", p.get("yfov"))
    if yfov >= math.pi:
        raise InvalidArgumentError(f"{where}: {item}.yfov: expected radians in (0, pi), got {p['yfov']!r}")
    near = field_number(where, f"{item}.znear", p.get("znear", 0.01))
    if p.get("zfar") is None:   # an infinite projection: reach twice past the farthest corner of the bounds
        reach = 10.0 * near if bounds is None else float(np.linalg.norm(bounds - eye, axis=1).max())
        far = max(2.0 * reach, 10.0 * near)
    else:
        far = field_number(where, f"{item}.zfar", p["zfar"])
    given = p.get("aspectRatio")
    aspect = None if given is None else field_number(where, f"{item}.aspectRatio", given)
    return Camera(eye=_vec(eye), target=_vec(eye + fwd), up=_vec(up), fov_y=float(np.degrees(yfov)),
                  near=near, far=far), aspect


def _default_size(aspect: float | None) -> tuple[int, int]:
    """256 texels high, and as wide as the file camera's ``aspectRatio`` asks (256 x 256 without one)."""
    if aspect is None:
        return _DEFAULT_SIZE
    h = _DEFAULT_SIZE[1]
    return max(1, min(_MAX_DEFAULT_WIDTH, round(h * aspect))), h


def _names(doc: GltfDocument, key: str) -> list[str]:
    """``extensionsUsed`` / ``extensionsRequired``: a list of names, or an error naming the file and the key."""
    names = doc.json.get(key, []) or []
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise InvalidArgumentError(f"{doc.label}: {key}: expected a list of extension names, got {names!r}")
    return names


def _check_required(doc: GltfDocument) -> None:
    required = _names(doc, "extensionsRequired")
    bad = [e for e in required if e not in SUPPORTED_EXTENSIONS]
    if bad:
        raise InvalidArgumentError(
            f"{doc.label}: extensionsRequired names {', '.join(map(repr, bad))}, which shadelab does not support "
            f"(supported: {', '.join(SUPPORTED_EXTENSIONS)})")


def _gltf_primitives(doc: GltfDocument, scene: Any) -> dict[str, tuple[int, int]]:
    """Pair trimesh's geometry names with the document's (mesh, primitive).

    trimesh adds one geometry per primitive it keeps (points, lines, triangles, strips) in the file's
    order; each pair is checked by its vertex count.
    """
    kept = [(mi, pi, p) for mi, m in enumerate(doc.items("meshes")) for pi, p in enumerate(m.get("primitives", []))
            if p.get("mode", 4) in (0, 1, 4, 5)]
    names = list(scene.geometry)
    accessors = doc.items("accessors")
    if len(kept) != len(names):
        raise ShadelabError(f"{doc.label}: trimesh read {len(names)} meshes from {len(kept)} primitives; "
                            "the importer cannot pair them (a trimesh change?)")
    out = {}
    for name, (mi, pi, p) in zip(names, kept, strict=True):
        count = accessors[p["attributes"]["POSITION"]]["count"]
        if len(scene.geometry[name].vertices) != count:
            raise ShadelabError(f"{doc.label}: trimesh's mesh {name!r} has {len(scene.geometry[name].vertices)} "
                                f"vertices, primitive {pi} of mesh {mi} {count}; the importer cannot pair them")
        out[name] = (mi, pi)
    return out


def _node_label(scene: Any, frame: str, multi: bool) -> str:
    """A graph frame's name (its parent's for the frames trimesh adds per primitive of a mesh)."""
    if multi:
        parent = scene.graph.transforms.parents.get(frame)
        if parent is not None and parent != scene.graph.base_frame:
            return str(parent)
    return str(frame)


_MAP_KD = re.compile(r"^\s*map_kd\s+(.*?)\s*$", re.IGNORECASE)


def _mtl_textures(obj: Path) -> dict[str, str]:
    """Each material's ``map_Kd`` file name, read from the OBJ's ``mtllib`` (trimesh drops a missing one)."""
    out: dict[str, str] = {}
    try:
        text = obj.read_text(errors="replace")
    except OSError:
        return out
    for lib in re.findall(r"^\s*mtllib\s+(.+?)\s*$", text, re.MULTILINE):
        mtl = obj.parent / lib
        if not mtl.is_file():
            continue
        current = None
        for line in mtl.read_text(errors="replace").splitlines():
            parts = line.split(None, 1)
            if parts and parts[0].lower() == "newmtl":
                current = parts[1].strip() if len(parts) > 1 else ""
            m = _MAP_KD.match(line)
            if m and current is not None:
                out[current] = m.group(1).split()[-1]   # options (-s, -o, ...) come first: the name is last
    return out


class _Importer:
    """One file's import: its document, textures, effects and the items not mapped."""

    def __init__(self, path: Path, shading: str, lighting: str) -> None:
        self.path = path
        self.label = path.name
        self.shading = shading
        self.lighting = lighting
        self.lights_mode = "none" if lighting == "none" else "rig"   # "scene" once the file's lights are read
        self.not_mapped: set[str] = set()
        self.doc: GltfDocument | None = None
        self.lights: list[Any] = []
        self._textures: dict[Any, Any] = {}
        self._meshes: dict[str, Mesh] = {}

    # -- textures ----------------------------------------------------------------
    def gltf_texture(self, index: int, what: str, kw: dict[str, Any]) -> Any:
        doc = self.doc
        assert doc is not None
        source, name = doc.image_source(index, what)
        try:
            sampler = gltf_sampler(doc.sampler(index), self.not_mapped)
        except InvalidArgumentError as exc:
            raise InvalidArgumentError(f"{what} {name!r}: {exc}") from None
        key = (str(source) if isinstance(source, Path) else id(source), tuple(sorted({**sampler, **kw}.items())))
        if key not in self._textures:
            self._textures[key] = read_texture(source, f"{what} {name!r}", **sampler, **kw)
        return self._textures[key]

    # -- meshes ------------------------------------------------------------------
    def mesh(self, name: str, geometry: Any, node: str) -> Mesh:
        if name not in self._meshes:
            try:
                self._meshes[name] = Mesh.from_trimesh(geometry, name=name)
            except ShadelabError as exc:
                raise InvalidArgumentError(f"{self.label}: node {node!r}: {exc}") from None
        return self._meshes[name]

    def warn(self) -> None:
        if self.not_mapped:
            warnings.warn(f"{self.label}: not mapped (docs/SCENES.md, 'Importing'): "
                          f"{', '.join(sorted(self.not_mapped))}", UserWarning, stacklevel=3)

    # -- the whole file -----------------------------------------------------------
    def run(self) -> tuple[list[SceneMesh], Camera | None]:
        trimesh = _trimesh()
        suffix = self.path.suffix.lower()
        if suffix in (".gltf", ".glb"):
            self.doc = read_gltf(self.path)
            _check_required(self.doc)
            for ext in _names(self.doc, "extensionsUsed"):
                if ext not in SUPPORTED_EXTENSIONS:
                    self.not_mapped.add(f"extension {ext}")
            if self.lighting != "none":
                self.lights = gltf_lights(self.doc, self.not_mapped)   # the limit per type, before trimesh reads
                if self.lights:
                    self.lights_mode = "scene"     # the effects are lit by the file's lights alone
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                scene = trimesh.load(str(self.path), force="scene", process=False)
        except Exception as exc:  # noqa: BLE001 - any failure of trimesh's readers: the file is unreadable
            raise InvalidArgumentError(f"{self.label}: trimesh cannot read it: {type(exc).__name__}: {exc}") from None
        prims = _gltf_primitives(self.doc, scene) if self.doc is not None else {}
        mtl_maps = _mtl_textures(self.path) if suffix == ".obj" else {}
        per_mesh = {mi: len(m.get("primitives", [])) for mi, m in enumerate(self.doc.items("meshes"))} \
            if self.doc is not None else {}
        out: list[SceneMesh] = []
        for frame in sorted(scene.graph.nodes_geometry, key=_natural):
            transform, gname = scene.graph[frame]
            geometry = scene.geometry[gname]
            if not isinstance(geometry, trimesh.Trimesh):
                self.not_mapped.add(f"{type(geometry).__name__} geometry (points or lines)")
                continue
            mi, pi = prims.get(gname, (None, None))
            node = _node_label(scene, frame, mi is not None and per_mesh.get(mi, 1) > 1)
            world = np.asarray(transform, np.float64)
            _check_world(world, self.label, node)
            if self.doc is not None:
                effect = self._gltf_effect(mi, pi, node)
            else:
                effect = self._trimesh_effect(geometry, node, mtl_maps)
            mesh = self.mesh(str(gname), geometry, node)
            if effect.texture_enabled and not mesh.has_texcoords:
                self.not_mapped.add("a texture on a mesh without texture coordinates")
                effect.texture_enabled, effect.texture = False, None
            if mesh.has_colors:     # COLOR_0 without a material, PLY / OBJ vertex colours: they replace diffuse
                effect.vertex_color_enabled = True
            out.append(SceneMesh(mesh=mesh, effect=effect, name=node,
                                 transform=Transform(matrix=world.T)))   # row-vector: the transpose
        if not out:
            raise InvalidArgumentError(f"{self.label}: holds no triangle mesh")
        return out, None

    def _gltf_effect(self, mi: int | None, pi: int | None, node: str) -> BasicEffect:
        doc = self.doc
        assert doc is not None
        prim = doc.items("meshes")[mi]["primitives"][pi] if mi is not None and pi is not None else {}
        index = prim.get("material")
        mats = doc.items("materials")
        material = mats[index] if isinstance(index, int) and 0 <= index < len(mats) else None
        if "COLOR_0" in prim.get("attributes", {}) and material is not None:
            self.not_mapped.add("COLOR_0 on a mesh with a material")
        where = f"node {node!r} material {doc.material_name(index if material is not None else None)!r}"
        try:
            return gltf_effect(material, where, texture=self.gltf_texture, shading=self.shading,
                               lights=self.lights_mode, not_mapped=self.not_mapped,
                               alpha_cutoff=hasattr(BasicEffect, "alpha_cutoff"))
        except InvalidArgumentError as exc:
            msg = str(exc)
            raise InvalidArgumentError(msg if msg.startswith(where) else f"{where}: {msg}") from None

    def _trimesh_effect(self, geometry: Any, node: str, mtl_maps: dict[str, str]) -> BasicEffect:
        material = getattr(getattr(geometry, "visual", None), "material", None)
        kw = getattr(material, "kwargs", None)
        name = getattr(material, "name", None)
        if kw is None or name is None or (name not in mtl_maps and not kw):
            return default_effect(self.shading, self.lights_mode)
        where = f"node {node!r} material {name!r}"
        texture = None
        if name in mtl_maps:
            rel = mtl_maps[name]
            p = self.path.parent / rel
            if not p.is_file():
                raise InvalidArgumentError(f"{where}: map_Kd {rel!r} not found next to {self.label}")
            key = (str(p), "mtl")
            if key not in self._textures:
                self._textures[key] = read_texture(p, f"{where}: map_Kd {rel!r}", srgb=True, mipmaps=True)
            texture = self._textures[key]
        return mtl_effect(kw, where, texture=texture, shading=self.shading, lights=self.lights_mode,
                          not_mapped=self.not_mapped)


def _natural(name: str) -> tuple[Any, ...]:
    """A sort key that orders ``node_2`` before ``node_10`` (trimesh's graph order is a set's)."""
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", str(name)))


def load_scene(path: str | os.PathLike, *, shading: str = "phong", lighting: str = "default",
               size: tuple[int, int] | None = None) -> Any:
    """Import a glTF 2.0 (.gltf/.glb), OBJ+MTL, PLY or STL file as a :class:`~shadelab.Scene`.

    One :class:`~shadelab.scene.SceneMesh` per node instance (trimesh's scene graph), with the
    node's world matrix, its material mapped to a :class:`~shadelab.BasicEffect` and its texture
    (the mapping: ``docs/SCENES.md``); the file's camera, or one that frames the bounds
    (:func:`framing_camera`).  ``Scene.from_file`` is the same function.

    Parameters
    ----------
    path : str or path-like
        The file.
    shading : {"phong", "gouraud", "flat"}, optional
        Every effect's shading mode (default per-pixel, as glTF viewers light).
    lighting : {"default", "none"}, optional
        "default": the file's ``KHR_lights_punctual`` lights as the scene's lights when it has some
        (the effects then have no light of their own), else XNA's key/fill/back rig and ambient on
        every effect; "none": unlit materials and no lights.
    size : (int, int), optional
        The scene's target size.  By default 256 x 256, or, when the file's camera is a glTF
        perspective camera with an ``aspectRatio`` (an orthographic one: ``xmag / ymag``), 256 high
        and ``round(256 * aspect)`` wide (at most 16384): the field of view the file's author framed.

    Returns
    -------
    Scene
        The scene (meshes in the file's node order, by name).

    Raises
    ------
    InvalidArgumentError
        Naming the file and the item: the file is missing or trimesh cannot read it, a texture is
        missing or Pillow cannot decode it, ``extensionsRequired`` names an unsupported extension,
        a node's transform is singular, a camera's ``aspectRatio`` or ``ymag`` is not a finite number > 0
        (``xmag``: not a finite number other than 0).
    LimitExceededError
        When the file has more lights of a type than ``MAX_LIGHTS_PER_TYPE``.
    ImportError
        When trimesh (the ``mesh`` extra) is not installed.
    """
    from .model import Scene

    if not isinstance(path, (str, os.PathLike)) or isinstance(os.fspath(path), bytes):
        raise InvalidArgumentError(f"path: expected a file path (str or os.PathLike), got {type(path).__name__}")
    p = Path(os.fspath(path))
    if size is not None:
        size = check_size(size)   # before the file is read
    shading = choice("shading", shading, SHADING_MODES)
    lighting = choice("lighting", lighting, LIGHTING)
    if p.suffix.lower() not in SUFFIXES:
        raise InvalidArgumentError(f"path: expected a {', '.join(SUFFIXES)} file, got {str(p)!r}")
    if not p.is_file():
        raise InvalidArgumentError(f"path: no such file: {str(p)!r}")
    imp = _Importer(p, shading, lighting)
    meshes, _ = imp.run()
    bounds = _bounds(meshes)
    camera, aspect = _gltf_camera(imp.doc, bounds) if imp.doc is not None else (None, None)
    imp.warn()
    size = _default_size(aspect) if size is None else size
    return Scene(meshes=meshes, camera=camera or framing_camera(bounds), size=size, lights=imp.lights)
