"""Hard edges: the cost of ``crease_angle`` and ``weld`` against the smooth normals, side by side.

Run: ``.venv/bin/python bench/bench_creases.py [--subdivisions 7] [--repeats 5]``.  One icosphere
(``subdivisions`` 7: 327,680 triangles); each step timed ``repeats`` times in turn, the median of
CPU time (``time.process_time``: the shared machine's other load does not count) and wall time.
"""

from __future__ import annotations

import argparse
import statistics
import time

import shadelab as s


def _time(fn, repeats: int) -> tuple[float, float]:
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(cpu), statistics.median(wall)


def main() -> None:
    """Print the median CPU and wall times of each step."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--subdivisions", type=int, default=7)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    mesh = s.icosphere(args.subdivisions)
    soup = mesh.flat().without("normal")
    cube = s.cube().without("normal", "texcoord")
    print(f"icosphere({args.subdivisions}): {mesh.n_triangles} triangles, {mesh.n_vertices} vertices; "
          f"median of {args.repeats}")
    steps = {
        "compute_vertex_normals()  (smooth, the baseline)": lambda: mesh.compute_vertex_normals(),
        "compute_vertex_normals(crease_angle=30)": lambda: mesh.compute_vertex_normals(crease_angle=30),
        "compute_vertex_normals(crease_angle=0)  (every face split)":
            lambda: mesh.compute_vertex_normals(crease_angle=0),
        "weld()  of the triangle soup (3 x triangles vertices)": lambda: soup.weld(),
        "weld(1e-6)  of the triangle soup": lambda: soup.weld(1e-6),
        "cube weld + crease 30 (12 triangles)": lambda: cube.weld().compute_vertex_normals(crease_angle=30),
    }
    for name, fn in steps.items():
        cpu, wall = _time(fn, args.repeats)
        print(f"  {name:60s} cpu {cpu * 1e3:8.1f} ms   wall {wall * 1e3:8.1f} ms")


if __name__ == "__main__":
    main()
