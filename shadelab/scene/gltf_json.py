"""The glTF 2.0 document itself: the JSON of a ``.gltf`` or the JSON chunk of a ``.glb``.

trimesh decodes the geometry and the node graph of a glTF file (``shadelab.scene.importer``), but
it rounds material colours to bytes, drops a texture it cannot find without a word, keeps no
sampler, reads only the first perspective camera as if it hung from the root, and does not read
``KHR_lights_punctual``.  What the importer needs of those it reads here, from the document:
materials, textures and their samplers and image bytes, cameras and lights with the world matrix
of the node that holds them (``matrix`` or ``T * R * S``, glTF's column-vector form).
"""

from __future__ import annotations

import base64
import json
import math
import os
import struct
import urllib.parse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidArgumentError

__all__ = ["GltfDocument", "read_gltf", "field_number", "field_vector", "field_object"]

_GLB_MAGIC = 0x46546C67   # b"glTF"
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942


@dataclass
class GltfDocument:
    """A glTF file's JSON and, for a ``.glb``, its binary chunk."""

    path: Path
    json: dict[str, Any]
    bin: bytes | None = None

    @property
    def label(self) -> str:
        """The file's name, as error messages give it."""
        return self.path.name

    def items(self, key: str) -> list[dict[str, Any]]:
        """The top-level array ``key`` (``materials``, ``nodes`` ...), empty when absent."""
        v = self.json.get(key, [])
        return v if isinstance(v, list) else []

    def material_name(self, index: int | None) -> str:
        """A material's ``name``, or ``materials[i]`` when it has none (None: the default material)."""
        if index is None:
            return "(default)"
        mats = self.items("materials")
        name = mats[index].get("name") if 0 <= index < len(mats) else None
        return str(name) if name else f"materials[{index}]"

    def image_source(self, texture_index: int, what: str) -> tuple[bytes | Path, str]:
        """The image a texture reads: a file next to the document, or the bytes it embeds.

        Returns ``(path or bytes, the name to give in messages)``; raises
        :class:`InvalidArgumentError` (starting with ``what``) when the file is missing.
        """
        textures = self.items("textures")
        if not 0 <= texture_index < len(textures):
            raise InvalidArgumentError(f"{what}: texture index {texture_index} is not in the file's "
                                       f"{len(textures)} textures")
        source = textures[texture_index].get("source")
        images = self.items("images")
        if not isinstance(source, int) or not 0 <= source < len(images):
            raise InvalidArgumentError(f"{what}: texture {texture_index} has no image source the importer can read "
                                       f"(an extension's image, e.g. WebP or KTX2, is not supported)")
        image = images[source]
        uri = image.get("uri")
        if isinstance(uri, str) and uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            raw = base64.b64decode(payload) if head.endswith(";base64") else urllib.parse.unquote_to_bytes(payload)
            return raw, f"images[{source}] (data URI)"
        if isinstance(uri, str):
            rel = urllib.parse.unquote(uri)
            p = self.path.parent / rel
            if not p.is_file():
                raise InvalidArgumentError(f"{what} {rel!r} not found next to {self.label}")
            return p, rel
        view = image.get("bufferView")
        if isinstance(view, int):
            return self.buffer_view(view), f"images[{source}] (bufferView {view})"
        raise InvalidArgumentError(f"{what}: images[{source}] has neither a uri nor a bufferView")

    def buffer_view(self, index: int) -> bytes:
        """The bytes of ``bufferViews[index]`` (the GLB chunk, an external .bin or a data URI)."""
        v = self.items("bufferViews")[index]
        buf = self.items("buffers")[v["buffer"]]
        uri = buf.get("uri")
        if uri is None:
            data = self.bin or b""
        elif uri.startswith("data:"):
            data = base64.b64decode(uri.partition(",")[2])
        else:
            data = (self.path.parent / urllib.parse.unquote(uri)).read_bytes()
        start = int(v.get("byteOffset", 0))
        return data[start:start + int(v["byteLength"])]

    def sampler(self, texture_index: int) -> dict[str, Any]:
        """The sampler of a texture (``{}``: glTF's defaults, repeat with the filters left to us)."""
        tex = self.items("textures")[texture_index]
        s = tex.get("sampler")
        samplers = self.items("samplers")
        return dict(samplers[s]) if isinstance(s, int) and 0 <= s < len(samplers) else {}

    def node_worlds(self) -> dict[int, NDArray[np.float64]]:
        """Each node of the default scene -> its world matrix (column-vector, as glTF writes it)."""
        nodes = self.items("nodes")
        scenes = self.items("scenes")
        scene = self.json.get("scene", 0)
        ok = isinstance(scene, int) and 0 <= scene < len(scenes) and isinstance(scenes[scene], dict)
        roots = scenes[scene].get("nodes", []) if ok else []
        out: dict[int, NDArray[np.float64]] = {}
        if not isinstance(roots, list) or not all(_is_index(r) for r in roots):
            raise InvalidArgumentError(f"{self.label}: scenes[{scene}].nodes: expected a list of node indices, "
                                       f"got {roots!r}")
        stack = [(int(r), np.eye(4)) for r in roots]
        while stack:
            i, parent = stack.pop()
            if i in out or not 0 <= i < len(nodes):
                continue   # a cycle or a bad index: trimesh reports the file broken, or skips it as we do
            world = parent @ local_matrix(nodes[i], f"{self.label}: node {self.node_label(i)!r}")
            out[i] = world
            children = nodes[i].get("children", [])
            if not isinstance(children, list) or not all(_is_index(c) for c in children):
                raise InvalidArgumentError(f"{self.label}: node {self.node_label(i)!r}: children: expected a list "
                                           f"of node indices, got {children!r}")
            stack.extend((int(c), world) for c in children)
        return out

    def node_label(self, index: int) -> str:
        """A node's ``name``, or ``nodes[i]``."""
        node = self.items("nodes")[index]
        name = node.get("name") if isinstance(node, dict) else None
        return str(name) if name else f"nodes[{index}]"


_RULES = {">0": (lambda v: v > 0, "a finite number > 0"), ">=0": (lambda v: v >= 0, "a finite number >= 0"),
          "!=0": (lambda v: v != 0, "a finite number != 0"), "any": (lambda v: True, "a finite number")}


def _is_index(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, int)


def _is_json_number(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def field_number(where: str, item: str, value: Any, rule: str = ">0") -> float:
    """A number field of the document as a float, or an :class:`InvalidArgumentError` ``where: item: ...``.

    ``rule``: ``">0"``, ``">=0"``, ``"!=0"`` or ``"any"`` (finite in every case; a bool is not a number).
    """
    test, want = _RULES[rule]
    if not (_is_json_number(value) and test(value)):
        raise InvalidArgumentError(f"{where}: {item}: expected {want}, got {value!r}")
    return float(value)


def field_vector(where: str, item: str, value: Any, n: int, *, nonnegative: bool = False) -> NDArray[np.float64]:
    """An array field of ``n`` finite numbers (each >= 0 when ``nonnegative``), or an error naming ``item``."""
    ok = (isinstance(value, list) and len(value) == n and all(_is_json_number(v) for v in value)
          and (not nonnegative or all(v >= 0 for v in value)))
    if not ok:
        want = f"{n} finite numbers{' >= 0' if nonnegative else ''}"
        raise InvalidArgumentError(f"{where}: {item}: expected {want}, got {value!r}")
    return np.asarray(value, np.float64)


def field_object(where: str, item: str, value: Any) -> dict[str, Any]:
    """An object field (a JSON object: a dict), or an error naming ``item``."""
    if not isinstance(value, dict):
        raise InvalidArgumentError(f"{where}: {item}: expected a JSON object, got {value!r}")
    return value


def local_matrix(node: dict[str, Any], where: str = "node") -> NDArray[np.float64]:
    """A node's local matrix, column-vector: ``matrix`` (column-major in the file) or ``T @ R @ S``.

    ``where`` (``"toys.gltf: node 'ball'"``) begins the message when a field is not what glTF says it is.
    """
    if not isinstance(node, dict):
        raise InvalidArgumentError(f"{where}: expected a JSON object, got {node!r}")
    if "matrix" in node:
        return field_vector(where, "matrix", node["matrix"], 16).reshape(4, 4).T
    m = np.eye(4)
    if "translation" in node:
        m[:3, 3] = field_vector(where, "translation", node["translation"], 3)
    if "rotation" in node:
        x, y, z, w = field_vector(where, "rotation", node["rotation"], 4).tolist()
        r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        m[:3, :3] = r
    if "scale" in node:
        m[:3, :3] = m[:3, :3] * field_vector(where, "scale", node["scale"], 3)[None, :]
    return m


def read_gltf(path: Path) -> GltfDocument:
    """Read the JSON of a ``.gltf`` (or the JSON and BIN chunks of a ``.glb``).

    Raises :class:`InvalidArgumentError` naming the file when it is not a glTF document.
    """
    raw = path.read_bytes()
    label = os.path.basename(path)
    binary = None
    if raw[:4] == b"glTF":
        if len(raw) < 20:
            raise InvalidArgumentError(f"{label}: trimesh cannot read it: a truncated GLB header")
        _, version, _ = struct.unpack_from("<III", raw, 0)
        if version != 2:
            raise InvalidArgumentError(f"{label}: a GLB of version {version}; glTF 2.0 files only")
        offset, text = 12, None
        while offset + 8 <= len(raw):
            length, kind = struct.unpack_from("<II", raw, offset)
            chunk = raw[offset + 8:offset + 8 + length]
            if kind == _CHUNK_JSON and text is None:
                text = chunk
            elif kind == _CHUNK_BIN and binary is None:
                binary = bytes(chunk)
            offset += 8 + length + (-length % 4)
        if text is None:
            raise InvalidArgumentError(f"{label}: trimesh cannot read it: a GLB without a JSON chunk")
        raw = text
    try:
        doc = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidArgumentError(f"{label}: trimesh cannot read it: not glTF JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise InvalidArgumentError(f"{label}: trimesh cannot read it: not glTF JSON (a {type(doc).__name__})")
    version = str(doc.get("asset", {}).get("version", ""))
    if not version.startswith("2."):
        raise InvalidArgumentError(f"{label}: glTF asset version {version!r}; glTF 2.0 files only")
    return GltfDocument(path=path, json=doc, bin=binary)
