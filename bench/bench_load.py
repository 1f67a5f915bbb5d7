"""Loading cost of an imported asset: a generated 100k-triangle glTF, against trimesh's own load.

    PYTHONPATH=. .venv/bin/python bench/bench_load.py              # ~1 min: 7 rounds
    PYTHONPATH=. .venv/bin/python bench/bench_load.py --rounds 3 --triangles 20000

The asset (written into a temporary folder with trimesh, as ``examples/assets/make_assets.py``
writes the examples) is four nodes, each a UV sphere of a quarter of the triangles with its own
material, one of them textured (a 256x256 PNG next to the file).  Each round times, in this
order and side by side:

* ``trimesh.load``: ``trimesh.load(path, force="scene", process=False)`` alone (the baseline);
* ``load_scene``: ``shadelab.load_scene(path)`` -- trimesh's load plus the glTF document, the
  material mapping, the texture read and the ``Mesh`` validation;
* ``first frame``: ``scene.render(renderer)`` of that freshly loaded scene on a renderer created
  (untimed) for the round: shader compilation, the mesh and texture uploads, the draw, the readback;
* ``steady frame``: the median of 10 more ``scene.render(renderer)`` of the same scene.

Medians over the rounds are printed as a markdown table (milliseconds, and each figure over
trimesh's load).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def write_asset(folder: Path, triangles: int) -> Path:
    """Write a glTF of about ``triangles`` triangles (four sphere nodes) into ``folder``."""
    import trimesh
    from PIL import Image

    import shadelab as sl

    # a uv_sphere(stacks, slices) has 2 * slices * (stacks - 1) triangles: slices = 2 * stacks
    per = triangles / 4
    stacks = max(4, int(round((1 + np.sqrt(1 + per)) / 2)))
    scene = trimesh.Scene()
    for k in range(4):
        m = sl.uv_sphere(stacks, 2 * stacks, radius=0.5)
        mat = trimesh.visual.material.PBRMaterial(name=f"m{k}", metallicFactor=0.1 * k, roughnessFactor=0.6,
                                                  baseColorFactor=[0.2 + 0.2 * k, 0.5, 0.8 - 0.15 * k, 1.0])
        tm = trimesh.Trimesh(np.asarray(m.positions, np.float64), np.asarray(m.indices),
                             vertex_normals=np.asarray(m.normals, np.float64), process=False,
                             visual=trimesh.visual.TextureVisuals(uv=np.asarray(m.texcoords, np.float64), material=mat))
        scene.add_geometry(tm, geom_name=f"sphere{k}", node_name=f"sphere{k}",
                           transform=trimesh.transformations.translation_matrix([(k % 2) - 0.5, (k // 2) - 0.5, 0.0]))
    files = trimesh.exchange.gltf.export_gltf(scene, merge_buffers=True, include_normals=True)
    doc = json.loads(files["model.gltf"])
    for name, data in files.items():
        if name != "model.gltf":
            (folder / name).write_bytes(data)
    y, x = np.indices((256, 256))
    Image.fromarray(((((x // 16) + (y // 16)) % 2) * 180 + 40).astype(np.uint8)).convert("RGB").save(
        folder / "tex.png")
    doc["images"] = [{"uri": "tex.png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"][0].setdefault("pbrMetallicRoughness", {})["baseColorTexture"] = {"index": 0}
    out = folder / "big.gltf"
    out.write_text(json.dumps(doc))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7, help="timed rounds (default 7)")
    ap.add_argument("--triangles", type=int, default=100_000, help="triangles in the asset (default 100000)")
    ap.add_argument("--size", type=int, nargs=2, default=(256, 256), metavar=("W", "H"))
    args = ap.parse_args(argv)

    import trimesh

    import shadelab as sl

    times: dict[str, list[float]] = {"trimesh.load": [], "load_scene": [], "first frame": [], "steady frame": []}
    with tempfile.TemporaryDirectory() as tmp:
        path = write_asset(Path(tmp), args.triangles)
        n_tri = sum(len(m.mesh.indices) for m in sl.load_scene(path).meshes)
        for _ in range(args.rounds):
            t0 = time.perf_counter()
            trimesh.load(str(path), force="scene", process=False)
            times["trimesh.load"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            scene = sl.load_scene(path, size=tuple(args.size))
            times["load_scene"].append(time.perf_counter() - t0)
            with sl.Renderer(tuple(args.size)) as r:
                t0 = time.perf_counter()
                first = scene.render(r)
                times["first frame"].append(time.perf_counter() - t0)
                steady = []
                for _ in range(10):
                    t0 = time.perf_counter()
                    frame = scene.render(r)
                    steady.append(time.perf_counter() - t0)
                times["steady frame"].append(statistics.median(steady))
                assert np.array_equal(first.rgba, frame.rgba)
                renderer = r.info.renderer
    base = statistics.median(times["trimesh.load"])
    print(f"asset: {n_tri} triangles in 4 nodes (one textured, 256x256 PNG), {args.size[0]}x{args.size[1]} RGBA8, "
          f"{args.rounds} rounds, medians; renderer: {renderer}")
    print()
    print("| step | median ms | / trimesh.load |")
    print("|---|---:|---:|")
    for k, v in times.items():
        med = statistics.median(v)
        print(f"| {k} | {med * 1e3:.1f} | {med / base:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
