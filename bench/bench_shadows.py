"""Shadows on against off: the same scene per frame, side by side, at 512x512 and 1920x1080.

    PYTHONPATH=. .venv/bin/python bench/bench_shadows.py               # ~1 min on llvmpipe
    PYTHONPATH=. .venv/bin/python bench/bench_shadows.py --frames 20 --sizes 512x512
    PYTHONPATH=. .venv/bin/python bench/bench_shadows.py --uncached --plan-only   # the shadow plan's Python
    PYTHONPATH=. .venv/bin/python bench/bench_shadows.py --first-frame 16384 --frames 3   # a map's first frame
    PYTHONPATH=. .venv/bin/python bench/bench_shadows.py --plan-only --uncached --compare-with ../main --rounds 7

The scene of tests/test_shadows.py: a 2-triangle floor and a 960-triangle sphere above it under
one directional light, Blinn-Phong per pixel.  The contenders, timed A B C ... interleaved
(medians of ``--frames`` frames each, after warm-up), each on its own renderer:

* ``off``      -- the light with ``cast_shadows=False`` (the variant of a scene without shadows);
* ``hard``     -- ``cast_shadows=True``, a 1024 x 1024 map, ``shadow_filter="hard"``;
* ``redraw``   -- ``hard`` with the sphere moved by 0.01 every other frame, so that the map is drawn
  every frame (a static scene's map is drawn once and kept: shadelab/gl/shadowmap.py);
* ``pcf3``     -- the same with a 3 x 3 PCF kernel;
* ``poisson``  -- ``"pcf_poisson"`` (16 taps);
* ``uncached`` (with ``--uncached``) -- ``hard`` with the renderer's shadow plan cache off
  (``shadelab.shadow_cache.ShadowPlanCache``: every frame computes the light matrices and uniforms again).

With ``--first-frame N``: the first frame of a fresh renderer with an N x N ``hard`` map (its texture
allocated once, as on GL 4.3+, against the older-GL path: moderngl's depth texture re-specified as
32F, two allocations), ``--frames`` of each alternating, on one shared context; the images are equal.

With ``--plan-only`` each contender is ``Renderer.plan`` alone (the frame's Python, no GL): the per-frame
cost of planning shadows, with and without the cache, against the unshadowed plan.

With ``--compare-with TREE`` (another checkout, e.g. the previous main) the same command runs in child
processes of this tree and of TREE, alternating round by round (the order swapped every round), and
prints each contender's median over ``--rounds`` of the rounds' medians, for both trees.

Each frame is ``Renderer.render`` with its readback (synchronous: wall time is frame time); the
``redraw`` frames include drawing the map, the others draw it in their first (warm-up) frame only.
Prints one markdown table and the machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import shadelab as sl
from shadelab.bench import interleave
from shadelab.bench.run import machine_info
from shadelab.transforms import rotation_x, translation


def scene(light: sl.DirectionalLight) -> list:
    """The floor and the sphere, both lit by ``light``."""
    out = []
    for mesh, world, colour in ((sl.plane(6.0, 1), rotation_x(-90), (0.8, 0.8, 0.8)),
                                (sl.uv_sphere(16, 32, 0.8), translation((0.0, 1.0, 0.0)), (0.9, 0.3, 0.2))):
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=colour,
                           ambient_light_color=(0.15, 0.15, 0.15))
        e.directional_light0 = light
        e.world = world
        out.append((mesh, e))
    return out


def first_frame(n: int, reps: int) -> int:
    """Print the median first frame (512x512) with an ``n x n`` map, allocated once against twice."""
    cam = sl.Camera(eye=(3.0, 4.0, 6.0), target=(0.0, 0.3, 0.0))
    d = scene(sl.DirectionalLight(direction=(-0.4, -1.0, -0.3), cast_shadows=True, shadow_bias=0.004,
                                  shadow_map_size=n))
    ctx = sl.create_context()
    gl43 = ctx.ctx.version_code
    t: dict[str, list[float]] = {"once": [], "twice": []}
    images = {}
    for i in range(reps):
        for mode in ("once", "twice") if i % 2 == 0 else ("twice", "once"):
            r = sl.Renderer((512, 512), context=ctx)
            ctx.ctx.version_code = gl43 if mode == "once" else 330    # below 4.3: the older path
            t0 = time.perf_counter()
            images.setdefault(mode, r.render(d, camera=cam).rgba.copy())
            t[mode].append(time.perf_counter() - t0)
            ctx.ctx.version_code = gl43
            r.release()
    assert (images["once"] == images["twice"]).all()
    once, twice = statistics.median(t["once"]), statistics.median(t["twice"])
    print(f"{n}x{n} map, first 512x512 frame: allocated once {once:.3f} s, twice {twice:.3f} s "
          f"(medians of {reps}, alternating); twice / once {twice / once:.2f}; machine: {machine_info()}")
    ctx.release()
    return 0


def _table_row(out: str) -> dict[str, dict[str, float]]:
    """The rows of a printed table: size -> {contender: value} (the ratio columns left out)."""
    lines = [ln for ln in out.splitlines() if ln.startswith("| ")]
    head = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = {}
    for ln in lines[1:]:
        cells = [c.strip() for c in ln.strip("|").split("|")]
        rows[cells[0]] = {h.rsplit(" ", 1)[0]: float(v) for h, v in zip(head[1:], cells[1:], strict=True)
                          if " / " not in h}
    return rows


def compare_with(other: str, argv: list[str], rounds: int) -> int:
    """Run this script's ``argv`` in this tree and in ``other``, alternating, and print both trees' medians."""
    here = Path(__file__).resolve().parent.parent
    trees = {"this": here, "base": Path(other).resolve()}
    if trees["base"] == here:
        raise SystemExit(f"--compare-with: {other} is this checkout")
    got: dict[str, list[dict[str, dict[str, float]]]] = {k: [] for k in trees}
    for i in range(rounds):
        for tag in (("this", "base") if i % 2 == 0 else ("base", "this")):
            tree = trees[tag]
            env = {**os.environ, "PYTHONPATH": str(tree)}
            out = subprocess.run([sys.executable, str(tree / "bench" / "bench_shadows.py"), *argv], cwd=tree, env=env,
                                 check=True, capture_output=True, text=True).stdout
            got[tag].append(_table_row(out))
    for size in got["this"][0]:
        names = list(got["this"][0][size])
        print(f"| {size} | " + " | ".join(names) + " |")
        print("|---|" + "---|" * len(names))
        for tag in trees:
            med = {k: statistics.median(r[size][k] for r in got[tag]) for k in names}
            print(f"| {tag} ({trees[tag]}) | " + " | ".join(f"{med[k]:.4g}" for k in names) + " |")
    print(f"\nmedians of {rounds} rounds (each the median of its frames), the trees alternating; "
          f"machine: {machine_info()}")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--warmup", type=int, default=3)
    ap.add_argument("--sizes", default="512x512,1920x1080")
    ap.add_argument("--uncached", action="store_true", help="add 'hard' without the shadow plan cache")
    ap.add_argument("--plan-only", action="store_true", help="time Renderer.plan only (no GL)")
    ap.add_argument("--first-frame", type=int, default=0, metavar="N", help="time a map's first frame at N x N")
    ap.add_argument("--compare-with", default=None, metavar="TREE", help="alternate with another checkout's run")
    ap.add_argument("--rounds", type=int, default=5, help="rounds of --compare-with")
    args = ap.parse_args(argv)
    if args.compare_with:
        rest = list(sys.argv[1:] if argv is None else argv)
        for opt in ("--compare-with", "--rounds"):
            while opt in rest:
                i = rest.index(opt)
                del rest[i:i + 2]
        return compare_with(args.compare_with, rest, args.rounds)
    if args.first_frame:
        return first_frame(args.first_frame, args.frames)
    cam = sl.Camera(eye=(3.0, 4.0, 6.0), target=(0.0, 0.3, 0.0))
    common = {"direction": (-0.4, -1.0, -0.3), "specular_color": (0.5, 0.5, 0.5), "shadow_map_size": 1024}
    lights = {
        "off": sl.DirectionalLight(**common),
        "hard": sl.DirectionalLight(cast_shadows=True, shadow_bias=0.004, **common),
        "pcf3": sl.DirectionalLight(cast_shadows=True, shadow_bias=0.008, shadow_filter="pcf", **common),
        "poisson": sl.DirectionalLight(cast_shadows=True, shadow_bias=0.008, shadow_filter="pcf_poisson", **common),
    }
    rows = []
    info = None
    for size in args.sizes.split(","):
        w, h = (int(v) for v in size.split("x"))
        # one renderer per contender: each keeps its own maps (a map is kept while its casters are unchanged)
        names = ["off", "hard", "redraw", "pcf3", "poisson"] + (["uncached"] if args.uncached else [])
        rs = {k: sl.Renderer((w, h)) for k in names}
        if args.uncached:
            rs["uncached"]._shadow_plans = None
        try:
            info = info or machine_info(rs["off"])
            scenes = {k: scene(light) for k, light in lights.items()}
            moving = [scene(lights["hard"]), scene(lights["hard"])]
            moving[1][1][1].world = translation((0.0, 1.01, 0.0))
            flip = [0]

            def redraw(r: sl.Renderer = rs["redraw"]) -> None:
                flip[0] ^= 1
                (r.plan if args.plan_only else r.render)(moving[flip[0]], camera=cam)

            call = "plan" if args.plan_only else "render"
            fns = {k: (lambda r=rs[k], d=scenes[k]: getattr(r, call)(d, camera=cam)) for k in lights}
            fns = {"off": fns["off"], "hard": fns["hard"], "redraw": redraw, "pcf3": fns["pcf3"],
                   "poisson": fns["poisson"]}
            if args.uncached:
                fns["uncached"] = lambda r=rs["uncached"], d=scenes["hard"]: getattr(r, call)(d, camera=cam)
            for k in fns if args.plan_only else ():      # the maps drawn once: a plan alone draws nothing
                rs[k].render(scenes.get(k, scenes["hard"]) if k != "redraw" else moving[0], camera=cam)
            t = interleave(fns, frames=args.frames, warmup=args.warmup)
        finally:
            for r in rs.values():
                r.release()
        med = {k: statistics.median(v) for k, v in t.items()}
        rows.append((f"{w}x{h}", med))
    names = list(rows[0][1])
    unit, digits = ("us", 1) if args.plan_only else ("ms", 2)
    scale = 1e3 if args.plan_only else 1.0
    extra = " uncached / hard |" if args.uncached else ""
    head = " | ".join(f"{k} {unit}" for k in names)
    print(f"| size | {head} | hard / off | redraw / off | pcf3 / off |{extra}")
    print("|---|" + "---|" * (len(names) + 3 + bool(extra)))
    for size, med in rows:
        cells = " | ".join(f"{med[k] * scale:.{digits}f}" for k in names)
        ratio = f" {med['uncached'] / med['hard']:.2f} |" if args.uncached else ""
        print(f"| {size} | {cells} | {med['hard'] / med['off']:.2f} | {med['redraw'] / med['off']:.2f} "
              f"| {med['pcf3'] / med['off']:.2f} |{ratio}")
    what = "Renderer.plan calls" if args.plan_only else "frames"
    print(f"\nmedians of {args.frames} {what} each, interleaved; machine: {info}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
