"""Python per frame: the tiny frame, shadelab against raw moderngl on the same context.

    PYTHONPATH=. .venv/bin/python bench/bench_tiny.py              # ~20 s: 2000 frames each, interleaved
    PYTHONPATH=. .venv/bin/python bench/bench_tiny.py --frames 300 --profile   # + where shadelab's time goes

A 32x32 frame of a 960-triangle sphere (``bench_minimal``'s scene: one white
directional light, Blinn-Phong, back faces culled) with the world AND the camera
moving every frame, so the per-frame Python work (look-at, perspective,
world-view, normal matrix, view-space light, uniform writes) is most of the
frame.  The contenders are ``bench_minimal``'s (the same images, checked within
1/255 first): ``shadelab`` builds a ``Camera`` per frame and calls
``Renderer.render(mesh, effect, camera=cam)``; ``raw`` is the hand-written
moderngl program doing the same matrix work in numpy.  Frames are timed A B A
B ..., medians reported, with the difference in microseconds (the issue's
target: at most 60 us above raw).  Also reported, without GL: ``plan`` -- the
Python of shadelab's frame up to the first GL call (``Renderer.plan``).

The two frames are timed in one pass (A B A B ...: each frame follows the
other's frame) and the two GL-free contenders in a second pass.  In one pass
of all four (``--one-pass``, this script's order before 2026-12-17) the
shadelab frame was the only one to follow GL-free work: it alone paid
llvmpipe's raster threads waking from sleep (on a loaded machine a scheduler
delay of milliseconds: 1.9x to 2.3x at load 4.5 to 5 against 0.8x with the
GL-free calls each placed before one frame), and the Python before it ran on
caches the numpy work had just filled.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_minimal as bm  # noqa: E402

import shadelab as sl  # noqa: E402
from shadelab.bench import interleave  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=2000, help="timed frames per contender (default 2000)")
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--profile", action="store_true", help="also profile shadelab's frames (cProfile, top 25)")
    ap.add_argument("--one-pass", action="store_true",
                    help="time the four contenders in one interleaved pass (shadelab raw plan raw_py ...), the "
                         "order this script had before: shadelab then follows GL-free work and pays the "
                         "raster threads' wake-up alone")
    args = ap.parse_args(argv)

    r = sl.Renderer(bm.TINY["size"])
    mesh = sl.uv_sphere(*bm.TINY["sphere"])
    shade = bm.Shadelab(r, mesh, moving_camera=True)
    raw = bm.HandWritten(r.ctx, r.size, mesh, moving_camera=True)
    try:
        check = bm.check_contenders({"shadelab": shade.frame, "raw": raw.frame}, "raw", interior=False,
                                    label="tiny frame")["shadelab"]
        w, h = r.size

        def plan_only(i=[0]):  # noqa: B006 - a frame counter
            i[0] += 1
            shade.effect.world = bm.rotation_y(i[0] * bm.STEP)
            cam = sl.Camera(eye=bm.tiny_eye(i[0]), fov_y=bm.FOV_Y, near=bm.NEAR, far=bm.FAR)
            return r.plan(mesh, shade.effect, camera=cam, clear_color=bm.CLEAR)

        def raw_python(i=[0]):  # noqa: B006 - the raw frame's matrix work alone (no GL)
            i[0] += 1
            model = bm.rotation_y(i[0] * bm.STEP)
            view = bm.user_look_at(bm.tiny_eye(i[0]))
            proj = bm.user_perspective(bm.FOV_Y, w / h, bm.NEAR, bm.FAR)
            mv = model @ view
            ld = np.asarray(bm.LIGHT_DIR) @ view[:3, :3]
            return (mv.astype("f4").tobytes(), np.linalg.inv(mv[:3, :3]).T.astype("f4").tobytes(),
                    (ld / np.linalg.norm(ld)).astype("f4").tobytes(), proj.astype("f4").tobytes())

        frames = {"shadelab": shade.frame, "raw": raw.frame}
        python = {"plan": plan_only, "raw_py": raw_python}
        if args.one_pass:   # the order before 2026-12-17 05:00 UTC: shadelab alone follows a GL-free call
            times = interleave({**frames, **python}, frames=args.frames, warmup=args.warmup)
        else:               # each frame follows the other's frame; the GL-free work is timed apart
            times = interleave(frames, frames=args.frames, warmup=args.warmup)
            times.update(interleave(python, frames=args.frames, warmup=args.warmup))
        med = {k: statistics.median(v) * 1e3 for k, v in times.items()}
        low = {k: statistics.quantiles(v, n=10)[0] * 1e3 for k, v in times.items()}
        print(f"machine:  {bm.machine_info(r).get('cpu', '?')}; {r.info.renderer}")
        print(f"tiny frame {w}x{h}, {mesh.n_triangles} triangles, world and camera moving; "
              f"{args.frames} frames each, interleaved; images within {check['max_diff']}/255")
        print(f"{'':12s}{'median':>9s}{'10th pct':>10s}  us/frame")
        for k, label in (("shadelab", "shadelab"), ("raw", "raw"), ("plan", "plan only"), ("raw_py", "raw numpy")):
            print(f"  {label:10s}{med[k]:9.1f}{low[k]:10.1f}")
        print(f"  over raw  {med['shadelab'] - med['raw']:9.1f}{low['shadelab'] - low['raw']:10.1f}   "
              f"ratio {med['shadelab'] / med['raw']:.3f} (median)")
        print("  (plan only: shadelab's Python up to the first GL call; raw numpy: the raw frame's matrix work)")
        if args.profile:
            prof = cProfile.Profile()
            t0 = time.perf_counter()
            prof.enable()
            for _ in range(args.frames):
                shade.frame()
            prof.disable()
            print(f"\nprofiled {args.frames} frames in {time.perf_counter() - t0:.2f} s")
            pstats.Stats(prof).sort_stats("tottime").print_stats(25)
    finally:
        raw.release()
        r.release()
    return 0


if __name__ == "__main__":
    sys.exit(main())
