"""The exact shadow's cost: float64 rays from every point of a floor grid to the light.

    PYTHONPATH=. .venv/bin/python bench/bench_visibility.py              # ~1 min: 3 repeats per row
    PYTHONPATH=. .venv/bin/python bench/bench_visibility.py --size 256 --repeats 1

Casters: a torus (``major_segments`` x ``minor_segments`` x 2 triangles) standing on a floor of
32 triangles, under a directional and a point light; receivers: a size x size grid on the floor
(the number of rays a size x size frame of that floor casts per light).  Reported: the BVH build
and the rays, medians of ``--repeats``, and the shadowed fraction (the same in every repeat).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import shadelab as s
from shadelab.reference.visibility import Occluders, light_visibility, triangles_of


class _Sun:
    direction = np.array([0.3, 0.2, -0.93])


class _Bulb:
    position = np.array([1.5, -1.0, 3.0])


def _casters(major: int, minor: int) -> np.ndarray:
    torus = s.torus(major_radius=1.0, minor_radius=0.35, major_segments=major, minor_segments=minor)
    up = np.eye(4)
    up[3, 2] = 1.0
    floor = s.plane(size=8.0, segments=4)
    return np.concatenate([triangles_of(np.asarray(torus.positions, float), torus.indices, up),
                           triangles_of(np.asarray(floor.positions, float), floor.indices)])


def main(argv: list[str] | None = None) -> None:
    """Print one row per (triangles, light): build ms, rays s, shadowed fraction."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=512, help="receiver grid side (rays = size**2)")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    g = np.linspace(-4.0, 4.0, a.size)
    x, y = np.meshgrid(g, g)
    P = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    print(f"rays per light: {len(P)}")
    print("| triangles | light | build ms | rays s | rays per s | shadowed |")
    print("|---:|---|---:|---:|---:|---:|")
    for major, minor in ((50, 20), (200, 50)):
        tris = _casters(major, minor)
        for name, light in (("directional", _Sun()), ("point", _Bulb())):
            build, rays, frac = [], [], 0.0
            for _ in range(a.repeats):
                t0 = time.perf_counter()
                occ = Occluders(tris)
                t1 = time.perf_counter()
                v = light_visibility(P, occ, light)
                t2 = time.perf_counter()
                build.append(t1 - t0)
                rays.append(t2 - t1)
                frac = 1.0 - float(v.mean())
            med = statistics.median(rays)
            print(f"| {len(tris)} | {name} | {statistics.median(build) * 1e3:.0f} | {med:.2f} | "
                  f"{len(P) / med:.3g} | {frac:.4f} |")


if __name__ == "__main__":
    main()
