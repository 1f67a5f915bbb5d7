"""Hard edges: the cost of ``crease_angle`` and ``weld`` against the smooth normals, side by side.

Run: ``.venv/bin/python bench/bench_creases.py [--subdivisions 7] [--repeats 5] [--compare-with TREE]``.
One icosphere (``subdivisions`` 7: 327,680 triangles); each step timed ``repeats`` times in turn, the
median of CPU time (``time.process_time``: the shared machine's other load does not count) and wall
time.  ``--compare-with TREE`` also imports another checkout's ``shadelab`` (e.g. the previous main,
``git archive``-d into a folder) into this process under the name ``shadelab_base``, checks that
every step gives the same arrays bit for bit in both, and times the two interleaved (this, base,
then base, this in the next round).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import shadelab as s


def _load_base(tree: str):
    """The ``shadelab`` package of another checkout, imported as ``shadelab_base``."""
    pkg = Path(tree).resolve() / "shadelab"
    if pkg == Path(s.__file__).resolve().parent:
        raise SystemExit(f"--compare-with: {pkg} is this checkout's shadelab")
    spec = importlib.util.spec_from_file_location("shadelab_base", pkg / "__init__.py",
                                                  submodule_search_locations=[str(pkg)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules["shadelab_base"] = mod
    spec.loader.exec_module(mod)
    return mod


def _steps(lib, subdivisions: int) -> dict:
    mesh = lib.icosphere(subdivisions)
    soup = mesh.flat().without("normal")
    cube = lib.cube().without("normal", "texcoord")
    return {
        "compute_vertex_normals()  (smooth, the baseline)": lambda: mesh.compute_vertex_normals(),
        "compute_vertex_normals(crease_angle=30)": lambda: mesh.compute_vertex_normals(crease_angle=30),
        "compute_vertex_normals(crease_angle=0)  (every face split)":
            lambda: mesh.compute_vertex_normals(crease_angle=0),
        "weld()  of the triangle soup (3 x triangles vertices)": lambda: soup.weld(),
        "weld(1e-6)  of the triangle soup": lambda: soup.weld(1e-6),
        "cube weld + crease 30 (12 triangles)": lambda: cube.weld().compute_vertex_normals(crease_angle=30),
    }


def _arrays(m) -> list[bytes]:
    return [np.ascontiguousarray(a).tobytes() if a is not None else b"" for a in
            (m.positions, m.indices, m.normals, m.colors, m.texcoords)]


def _once(fn) -> tuple[float, float]:
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c0, time.perf_counter() - w0


def main() -> None:
    """Print the median CPU and wall times of each step (and of the other tree's, with --compare-with)."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--subdivisions", type=int, default=7)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--compare-with", default=None, metavar="TREE",
                    help="another checkout whose shadelab runs the same steps, interleaved in this process")
    args = ap.parse_args()
    trees = {"this": _steps(s, args.subdivisions)}
    if args.compare_with:
        trees["base"] = _steps(_load_base(args.compare_with), args.subdivisions)
        for name in trees["this"]:                       # the same arrays, bit for bit, before any timing
            if _arrays(trees["this"][name]()) != _arrays(trees["base"][name]()):
                raise SystemExit(f"{name}: this tree and the base give different arrays")
        print("every step gives the same arrays in both trees (checked bit for bit)")
    mesh = s.icosphere(args.subdivisions)
    print(f"icosphere({args.subdivisions}): {mesh.n_triangles} triangles, {mesh.n_vertices} vertices; "
          f"median of {args.repeats}; load average {os.getloadavg()[0]:.2f} before")
    times = {tag: {name: ([], []) for name in steps} for tag, steps in trees.items()}
    for r in range(args.repeats):
        for name in trees["this"]:
            for tag in (list(trees) if r % 2 == 0 else list(trees)[::-1]):
                cpu, wall = _once(trees[tag][name])
                times[tag][name][0].append(cpu)
                times[tag][name][1].append(wall)
    med = {tag: {name: (statistics.median(c), statistics.median(w)) for name, (c, w) in t.items()}
           for tag, t in times.items()}
    smooth = next(iter(trees["this"]))
    for name in trees["this"]:
        for tag in trees:
            cpu, wall = med[tag][name]
            line = (f"  {name:60s}{'' if len(trees) == 1 else ' [' + tag + ']'} cpu {cpu * 1e3:8.1f} ms   "
                    f"wall {wall * 1e3:8.1f} ms   {cpu / med[tag][smooth][0]:5.2f}x its smooth (cpu)")
            if tag == "this" and len(trees) > 1:
                line += f"   {cpu / med['base'][name][0]:5.2f}x base (cpu)"
            print(line)
    print(f"load average {os.getloadavg()[0]:.2f} after")


if __name__ == "__main__":
    main()
