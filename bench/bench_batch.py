"""Batch throughput: N small frames in a plain loop (one process) vs render_many with 1 and 2 workers.

    python bench/bench_batch.py [--frames 200] [--size 64x64] [--json out.json]

Frames are a camera orbit of examples/torus.toml (one mesh, three lights,
per-pixel shading).  The plain loop reuses one Renderer, as a worker does.
Pool timings include starting the pool (spawn, import, GL context, first
compile), which is what a user pays; "steady" excludes the first result of
each worker.  Memory per worker is the peak RSS the workers report.
Not a timed test: run it by hand and copy the table into docs/SCENES.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import shadelab as sl  # noqa: E402
from shadelab.scene.batch import turntable_jobs  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--size", default="64x64")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    w, h = map(int, args.size.split("x"))
    scene = sl.Scene.load(ROOT / "examples" / "torus.toml")
    scene.size = (w, h)
    jobs = turntable_jobs(scene, args.frames)

    rows = []
    # plain loop, one process: same jobs, one Renderer
    t0 = time.perf_counter()
    with sl.Renderer(scene.size) as r:
        t_ctx = time.perf_counter()
        for s, ov in jobs:
            s.with_overrides(ov).render(r)
    t1 = time.perf_counter()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    rows.append({"mode": "loop (1 process)", "workers": 0, "seconds": t1 - t0, "fps": len(jobs) / (t1 - t0),
                 "steady_fps": len(jobs) / (t1 - t_ctx), "rss_mb_per_worker": rss / 2**20})

    for workers in (1, 2):
        t0 = time.perf_counter()
        first: dict[str, float] = {}
        rss_by: dict[str, int] = {}
        done = 0
        lp = None
        for res in sl.render_many(jobs, workers=workers):
            assert res.ok, res.traceback
            now = time.perf_counter()
            first.setdefault(res.worker, now)
            rss_by[res.worker] = max(rss_by.get(res.worker, 0), res.max_rss or 0)
            lp = res.lp_threads
            done += 1
        t1 = time.perf_counter()
        t_warm = max(first.values())
        rows.append({"mode": f"render_many, {workers} worker(s)", "workers": workers, "lp_threads": lp,
                     "seconds": t1 - t0, "fps": done / (t1 - t0),
                     "steady_fps": (done - len(first)) / max(t1 - t_warm, 1e-9),
                     "rss_mb_per_worker": sum(rss_by.values()) / len(rss_by) / 2**20})

    base = rows[0]["fps"]
    base_steady = rows[0]["steady_fps"]
    print(f"{len(jobs)} frames {w}x{h}, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, {sl.create_context().info.renderer}")
    print(f"{'mode':28s} {'s':>7s} {'fps':>8s} {'ratio':>6s} {'steady fps':>11s} {'ratio':>6s} {'RSS/worker MB':>14s}")
    for row in rows:
        row["ratio"] = row["fps"] / base
        row["steady_ratio"] = row["steady_fps"] / base_steady
        print(f"{row['mode']:28s} {row['seconds']:7.2f} {row['fps']:8.1f} {row['ratio']:6.2f} "
              f"{row['steady_fps']:11.1f} {row['steady_ratio']:6.2f} {row['rss_mb_per_worker']:14.0f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
