"""Write the example assets of examples/assets/ with trimesh (nothing is downloaded).

    python examples/assets/make_assets.py            # rewrites the files next to this script

* ``toys.gltf`` (+ ``toys.bin``, ``checker.png``): a textured floor, a crate and two instances of
  one ball mesh, each node with its own transform; materials ``checker`` (baseColorTexture with a
  nearest / mipmapped / repeating sampler), ``paint`` (red, emissive, double-sided) and ``gold``
  (metallic); a perspective camera node.  The geometry is shadelab's primitives, written by
  trimesh's glTF exporter; the materials, sampler, image file and camera are then set in the JSON
  with exact numbers (trimesh's exporter rounds colours to bytes and embeds images).
* ``pair.obj`` + ``pair.mtl`` (+ ``bricks.png``): a cube with a textured material ``brick``
  (map_Kd) and a torus with ``glaze`` (Kd Ks Ns Ka Ke d), written by trimesh's OBJ exporter with
  the MTL rewritten with exact numbers.

The images these assets render to are held to the float64 reference by ``tests/test_import.py``
and by ``shadelab verify examples/toys.toml`` / ``examples/pair.toml``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

import shadelab as sl

HERE = Path(__file__).resolve().parent

#: The glTF materials, exactly as written (tests/test_import.py builds the same scene by hand).
GLTF_MATERIALS = [
    {"name": "checker", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.85, 0.8, 1.0], "metallicFactor": 0.0,
                                                 "roughnessFactor": 0.75, "baseColorTexture": {"index": 0}}},
    {"name": "paint", "doubleSided": True, "emissiveFactor": [0.05, 0.0, 0.0],
     "pbrMetallicRoughness": {"baseColorFactor": [0.55, 0.1, 0.07, 1.0], "metallicFactor": 0.0,
                              "roughnessFactor": 0.5}},
    {"name": "gold", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.75, 0.3, 1.0], "metallicFactor": 0.7,
                                              "roughnessFactor": 0.35}},
]
#: The sampler of the checker texture: NEAREST mag, NEAREST_MIPMAP_NEAREST min, REPEAT.
GLTF_SAMPLER = {"magFilter": 9728, "minFilter": 9984, "wrapS": 10497, "wrapT": 10497}
#: Node name -> (mesh name, material index, translation, rotation quaternion xyzw, scale).
GLTF_NODES = {
    "floor": ("floor", 0, [0.0, -0.5, 0.0], [-0.7071067811865476, 0.0, 0.0, 0.7071067811865476], [1.0, 1.0, 1.0]),
    "crate": ("crate", 1, [-0.7, -0.15, 0.1], [0.0, 0.3826834323650898, 0.0, 0.9238795325112867], [1.0, 1.0, 1.0]),
    "ball": ("ball", 2, [0.75, -0.05, 0.2], [0.0, 0.0, 0.0, 1.0], [0.45, 0.45, 0.45]),
    "ball_small": ("ball", 2, [0.2, -0.3, 0.9], [0.0, 0.0, 0.0, 1.0], [0.2, 0.2, 0.2]),
}
#: The camera node: (translation, rotation xyzw) and its perspective projection.
GLTF_CAMERA = {"translation": [0.0, 1.2, 3.4], "rotation": [-0.17364817766693033, 0.0, 0.0, 0.984807753012208]}
GLTF_PERSPECTIVE = {"yfov": 0.7, "znear": 0.5, "zfar": 20.0}

#: The MTL of pair.obj, exactly as written.
MTL = """# written by examples/assets/make_assets.py
newmtl brick
Kd 0.9 0.8 0.75
Ka 0.2 0.15 0.1
Ks 0.1 0.1 0.1
Ns 8
map_Kd bricks.png

newmtl glaze
Kd 0.1 0.35 0.8
Ka 0.05 0.1 0.2
Ks 0.9 0.9 0.9
Ns 64
Ke 0.02 0.02 0.05
d 1.0
"""
#: Where pair.obj's two meshes sit (baked into the vertices: OBJ has no nodes).
OBJ_OFFSETS = {"brick": (-0.7, 0.0, 0.0), "glaze": (0.75, 0.0, 0.0)}


def _trimesh(mesh: sl.Mesh, material: object) -> trimesh.Trimesh:
    """A shadelab primitive as a trimesh with its normals and texture coordinates."""
    return trimesh.Trimesh(vertices=np.asarray(mesh.positions, np.float64), faces=np.asarray(mesh.indices),
                           vertex_normals=np.asarray(mesh.normals, np.float64), process=False,
                           visual=trimesh.visual.TextureVisuals(uv=np.asarray(mesh.texcoords, np.float64),
                                                                material=material))


def checker_image(n: int = 8, cell: int = 4) -> Image.Image:
    """An n x n checker of ``cell``-texel squares: cream and slate."""
    i, j = np.indices((n * cell, n * cell)) // cell
    a = np.where(((i + j) % 2 == 0)[..., None], [235, 225, 200], [70, 85, 110]).astype(np.uint8)
    return Image.fromarray(a, "RGB")


def bricks_image() -> Image.Image:
    """Red bricks with light mortar, 32 x 32."""
    y, x = np.indices((32, 32))
    row = y // 8
    mortar = (y % 8 == 0) | (((x + 8 * (row % 2)) % 16) == 0)
    a = np.where(mortar[..., None], [215, 210, 195], [165, 60, 40]).astype(np.uint8)
    return Image.fromarray(a, "RGB")


def write_gltf(folder: Path = HERE) -> Path:
    """Write toys.gltf, toys.bin and checker.png into ``folder``."""
    plane = sl.plane(3.0, 2)
    floor = sl.Mesh(plane.positions, plane.indices, normals=plane.normals,
                    texcoords=np.asarray(plane.texcoords) * 3.0)   # the checker three times across
    meshes = {"floor": floor, "crate": sl.cube(0.7), "ball": sl.uv_sphere(16, 32)}
    scene = trimesh.Scene()
    for name, mesh in meshes.items():
        mat = trimesh.visual.material.PBRMaterial(name=name)
        scene.add_geometry(_trimesh(mesh, mat), geom_name=name, node_name=f"{name}_export")
    files = trimesh.exchange.gltf.export_gltf(scene, merge_buffers=True, include_normals=True)
    doc = json.loads(files["model.gltf"])
    # one buffer, renamed; the nodes, materials, sampler, image file and camera set exactly
    (buffer_name, data), = ((k, v) for k, v in files.items() if k.endswith(".bin"))
    (folder / "toys.bin").write_bytes(data)
    doc["buffers"] = [{"uri": "toys.bin", "byteLength": len(data)}]
    mesh_index = {m["name"]: i for i, m in enumerate(doc["meshes"])}
    for m in doc["meshes"]:
        m.pop("extras", None)
    for name, i in mesh_index.items():
        mat = [k for k, (mesh, *_rest) in GLTF_NODES.items() if mesh == name][0]
        doc["meshes"][i]["primitives"][0]["material"] = GLTF_NODES[mat][1]
    doc["materials"] = json.loads(json.dumps(GLTF_MATERIALS))
    checker_image().save(folder / "checker.png")
    doc["images"] = [{"uri": "checker.png", "mimeType": "image/png"}]
    doc["samplers"] = [dict(GLTF_SAMPLER)]
    doc["textures"] = [{"source": 0, "sampler": 0}]
    nodes = []
    for name, (mesh, _mat, t, r, s) in GLTF_NODES.items():
        nodes.append({"name": name, "mesh": mesh_index[mesh], "translation": t, "rotation": r, "scale": s})
    nodes.append({"name": "camera", "camera": 0, **GLTF_CAMERA})
    doc["nodes"] = nodes
    doc["cameras"] = [{"type": "perspective", "perspective": dict(GLTF_PERSPECTIVE)}]
    doc["scenes"] = [{"nodes": list(range(len(nodes)))}]
    doc["scene"] = 0
    doc["asset"] = {"version": "2.0", "generator": "shadelab examples/assets/make_assets.py (trimesh)"}
    out = folder / "toys.gltf"
    out.write_text(json.dumps(doc, indent=1) + "\n")
    return out


def write_obj(folder: Path = HERE) -> Path:
    """Write pair.obj, pair.mtl and bricks.png into ``folder``."""
    scene = trimesh.Scene()
    parts = {"brick": sl.cube(0.9), "glaze": sl.torus(0.45, 0.18, 32, 16)}
    for k, (name, mesh) in enumerate(parts.items()):
        # distinct colours: trimesh's exporter merges equal materials (the MTL is rewritten below)
        tm = _trimesh(mesh, trimesh.visual.material.SimpleMaterial(name=name, diffuse=[k, k, k, 255]))
        tm.apply_translation(OBJ_OFFSETS[name])
        scene.add_geometry(tm, geom_name=name, node_name=name)
    text, _files = trimesh.exchange.obj.export_obj(scene, include_normals=True, include_texture=True,
                                                   return_texture=True, mtl_name="pair.mtl")
    (folder / "pair.obj").write_text(text)
    (folder / "pair.mtl").write_text(MTL)
    bricks_image().save(folder / "bricks.png")
    return folder / "pair.obj"


if __name__ == "__main__":
    for p in (write_gltf(), write_obj()):
        print(p)
