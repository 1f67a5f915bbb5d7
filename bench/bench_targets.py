"""A reversed-Z target's float depth allocated once against twice: a fresh renderer and its first frame.

    PYTHONPATH=. .venv/bin/python bench/bench_targets.py                         # 4096^2 and 16384^2, no MSAA
    PYTHONPATH=. .venv/bin/python bench/bench_targets.py --sizes 4096 --samples 0,4 --reps 5
    PYTHONPATH=. .venv/bin/python bench/bench_targets.py --sizes 4096 --memory   # peak RSS, a process per run

``Renderer(size, reversed_z=True, samples=S)`` makes a RenderTarget whose depth is GL_DEPTH_COMPONENT32F
(shadelab/gl/target.py).  The contenders, on one shared context, alternating (order reversed every
other round; medians of ``--reps``):

* ``once``  -- GL 4.3+: the depth texture (with MSAA: the multisampled depth renderbuffer and the
  resolved depth texture) allocated by one raw GL call each, as 32F;
* ``twice`` -- the older-GL path (forced by lowering the context's ``version_code`` below 430 while
  the renderer is made): moderngl's DEPTH_COMPONENT24 buffer, then re-specified as 32F.

Each timed run is ``Renderer(...)`` (the target; "make") and its first frame ("frame": a lit
960-triangle sphere seen from afar, ~8 % of the width, so that the clear and not the shading is most of
the frame; ``read=False``: the readback is the same on both paths, and at 16384^2 a 1 GiB copy), each
followed by ``ctx.finish()``, then ``release()``; "both" is the median of their sums.  Before any
timing one round at 256^2 warms the programs (Mesa's shader cache) for both.  After each timed
frame a 256 x 256 centre crop of the colour and the depth is read (untimed): the two paths' crops
must be identical.

With ``--memory`` each (size, samples, path) runs once in a fresh process and reports its peak RSS
(``VmHWM``: llvmpipe's buffers are process memory) less the RSS after import and context creation.
Prints a markdown table and the machine.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np

import shadelab as sl
from shadelab.bench.run import machine_info

CAMERA = sl.Camera(eye=(0.0, 0.4, 30.0), reversed_z=True)   # the sphere ~8 % of the width: the draw is small
CROP = 256
MODES = ("once", "twice")


def scene() -> list:
    """One lit sphere (960 triangles)."""
    e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.8, 0.4, 0.2))
    e.enable_default_lighting()
    return [(sl.uv_sphere(16, 32, 1.0), e)]


def first_frame(ctx: sl.Context, n: int, samples: int, mode: str) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Seconds to make an ``n x n`` reversed-Z renderer and to draw its first frame; the centre crops read after."""
    gl = ctx.ctx
    real = gl.version_code
    draws = scene()
    t0 = time.perf_counter()
    gl.version_code = real if mode == "once" else 330       # below 4.3: the older path
    try:
        r = sl.Renderer((n, n), context=ctx, reversed_z=True, samples=samples)
    finally:
        gl.version_code = real
    try:
        gl.finish()
        t1 = time.perf_counter()
        assert r.target.single_allocation is (mode == "once")
        r.render(draws, camera=CAMERA, read=False)
        gl.finish()
        t2 = time.perf_counter()
        tgt = r.target
        tgt.resolve()
        x = (n - CROP) // 2
        view = (x, x, CROP, CROP)
        colour = np.frombuffer(tgt.resolve_fbo.read(viewport=view, components=4), np.uint8).copy()
        depth = np.frombuffer(tgt.resolve_fbo.read(viewport=view, components=1, attachment=-1, dtype="f4"),
                              np.float32).copy()
    finally:
        r.release()
    return t1 - t0, t2 - t1, colour, depth


def sweep(sizes: list[int], samples: list[int], reps: int) -> list[dict]:
    """The interleaved medians, one row per (size, samples)."""
    ctx = sl.create_context()
    rows = []
    try:
        for mode in MODES:                                   # warm-up: the programs of both paths
            first_frame(ctx, 256, 0, mode)
        for n in sizes:
            for s in samples:
                times: dict[str, list[tuple[float, float]]] = {m: [] for m in MODES}
                crops: dict[str, tuple] = {}
                for i in range(reps):
                    for mode in MODES if i % 2 == 0 else MODES[::-1]:
                        make, frame, colour, depth = first_frame(ctx, n, s, mode)
                        times[mode].append((make, frame))
                        crops.setdefault(mode, (colour, depth))
                (c1, d1), (c2, d2) = crops["once"], crops["twice"]
                if not (np.array_equal(c1, c2) and np.array_equal(d1, d2)):
                    raise AssertionError(f"{n}^2 x{s}: the two paths drew different pixels")
                if not ((d1 > 0) & (d1 < 1)).any():
                    raise AssertionError(f"{n}^2 x{s}: the sphere is not in the centre crop")
                med = {m: [statistics.median(v[k] for v in times[m]) for k in (0, 1)] +
                       [statistics.median(sum(v) for v in times[m])] for m in MODES}
                rows.append({"size": n, "samples": s, "reps": reps, **med})
    finally:
        ctx.release()
    return rows


def _rss_kb(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(field)


def child(n: int, samples: int, mode: str) -> int:
    """One run in this process: print the peak RSS (MiB) above the RSS after context creation."""
    ctx = sl.create_context()
    base = _rss_kb("VmRSS")
    first_frame(ctx, n, samples, mode)
    print(f"{(_rss_kb('VmHWM') - base) / 1024:.0f}")
    ctx.release()
    return 0


def memory(sizes: list[int], samples: list[int]) -> list[dict]:
    """Peak RSS above the start of each run, one fresh process per (size, samples, path)."""
    rows = []
    for n in sizes:
        for s in samples:
            peak = {}
            for mode in MODES:
                p = subprocess.run([sys.executable, __file__, "--child", f"{n},{s},{mode}"], capture_output=True,
                                   text=True, check=True)
                peak[mode] = float(p.stdout.split()[-1])
            rows.append({"size": n, "samples": s, **peak})
    return rows


def _ints(text: str) -> list[int]:
    return [int(v) for v in text.split(",")]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=_ints, default=[4096, 16384], help="square sizes, comma-separated")
    ap.add_argument("--samples", type=_ints, default=[0], help="MSAA sample counts, comma-separated")
    ap.add_argument("--reps", type=int, default=5, help="timed runs of each path per row")
    ap.add_argument("--memory", action="store_true", help="peak RSS per run instead (a process per run)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        n, s, mode = args.child.split(",")
        return child(int(n), int(s), mode)
    if args.memory:
        print("| size | samples | peak MiB once | peak MiB twice | twice - once |")
        print("|---|---|---|---|---|")
        for row in memory(args.sizes, args.samples):
            print(f"| {row['size']}^2 | {row['samples']} | {row['once']:.0f} | {row['twice']:.0f} "
                  f"| {row['twice'] - row['once']:.0f} |")
    else:
        print("| size | samples | make once s | make twice s | frame once s | frame twice s "
              "| both once s | both twice s | twice / once |")
        print("|---|---|---|---|---|---|---|---|---|")
        for row in sweep(args.sizes, args.samples, args.reps):
            (m1, f1, b1), (m2, f2, b2) = row["once"], row["twice"]
            print(f"| {row['size']}^2 | {row['samples']} | {m1:.3f} | {m2:.3f} | {f1:.3f} | {f2:.3f} "
                  f"| {b1:.3f} | {b2:.3f} | {b2 / b1:.2f} |")
    print(f"machine: {machine_info()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
