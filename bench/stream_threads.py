"""bench_stream.py --threads: render_stream against the render() loop at several llvmpipe thread counts.

llvmpipe reads its rasteriser thread count once per process (``shadelab.set_raster_threads``,
``LP_NUM_THREADS``), so each setting runs in its own child process; the children are interleaved
(settings A B C, then B C A, ... over ``--reps`` rounds, so no setting always runs first or last),
each child timing ``--child-reps`` interleaved repetitions of three loops over the orbit after one
warm-up each:

* ``render() loop``: one ``render()`` per frame (issue 14's synchronous loop);
* ``render_stream (deferred)``: ``r.render_stream(cameras, mesh, effect)``, llvmpipe's default mode;
* ``shadelab draw only``: ``render(read=False)`` into a ring of targets, ``glFlush`` per frame (no reads).

Each child first checks that every frame of ``render_stream`` is identical to ``render()``'s at its
own thread count, and that the thread count asked for is the one llvmpipe runs (threads named
``llvmpipe-N``).  Per loop it also records the process's CPU time (``os.times``) and the CPU time
other processes took meanwhile (``/proc/stat`` busy time minus the process's own): on this shared
machine a loop that other work slowed down says so.

Reported per setting: median fps of each loop; ``same process`` = render_stream / render() loop in
the same child (paired per repetition, median); ``vs default render()`` = the row's median fps over
the default setting's render() loop median fps, and its paired form (round k of this setting over
round k of the default, median over rounds).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

LOOPS = ("render() loop", "render_stream (deferred)", "shadelab draw only")


def _busy_seconds():
    """Seconds of CPU time all processes used so far (/proc/stat: all but idle and iowait), or None."""
    try:
        with open("/proc/stat") as fh:
            parts = [int(x) for x in fh.readline().split()[1:]]
    except OSError:
        return None
    busy = sum(parts[:8]) - parts[3] - parts[4]
    return busy / os.sysconf("SC_CLK_TCK")


def _own_seconds():
    t = os.times()
    return t.user + t.system


def child(args):
    """One child: ``--child-threads`` (an int, or ``default``), check the frames, time the three loops."""
    from bench_core import CLEAR, SPHERE_LEVEL, orbit_eyes

    import shadelab as sl
    from shadelab.bench import SCENES, machine_info
    from shadelab.gl.rawgl import gl_functions
    from shadelab.gl.target import RenderTarget

    setting = args.child_threads
    if setting != "default":
        sl.set_raster_threads(int(setting))
    sc = SCENES["sphere"]
    mesh, e = sc.make_mesh(SPHERE_LEVEL), sc.effect("phong")
    cams = [sl.Camera(eye=tuple(eye), fov_y=40.0, near=0.5, far=20.0) for eye in orbit_eyes(args.frames)]
    res = {"setting": setting, "load average before": os.getloadavg()}
    with sl.Renderer(args.size, samples=args.samples, dtype=args.dtype) as r:
        res["machine"] = machine_info(r)
        res["raster threads running"] = sl.raster_threads()
        res["info.raster_threads"] = r.info.raster_threads
        if setting != "default" and r.info.is_software and res["raster threads running"] not in (None, int(setting)):
            raise SystemExit(f"asked for {setting} raster threads, llvmpipe runs {res['raster threads running']}")
        t = r.target
        ring = [RenderTarget(r.context, args.size, samples=t.samples, dtype=t.dtype, depth_dtype=t.depth_dtype,
                             srgb=t.srgb) for _ in range(args.in_flight)]
        gl = gl_functions(r.ctx)
        try:
            want = [r.render(mesh, e, camera=c, clear_color=CLEAR).rgba.copy() for c in cams]
            got = [f.rgba for f in r.render_stream(cams, mesh, e, clear_color=CLEAR, in_flight=args.in_flight,
                                                   readback="deferred")]
            if len(got) != len(want) or not all(np.array_equal(a, b) for a, b in zip(got, want, strict=True)):
                raise SystemExit(f"threads {setting}: render_stream frames differ from render()'s")
            res["frames identical to render()"] = True
            res["frame sha"] = _digest(want)
            del got

            def loop_render():
                for c in cams:
                    r.render(mesh, e, camera=c, clear_color=CLEAR)

            def loop_stream():
                for _ in r.render_stream(cams, mesh, e, clear_color=CLEAR, in_flight=args.in_flight,
                                         readback="deferred"):
                    pass

            def loop_draw_only():
                for i, c in enumerate(cams):
                    r.render(mesh, e, camera=c, clear_color=CLEAR, read=False, target=ring[i % len(ring)])
                    gl.glFlush()
                r.ctx.finish()

            loops = dict(zip(LOOPS, (loop_render, loop_stream, loop_draw_only), strict=True))
            for fn in loops.values():
                fn()
            ms = {k: [] for k in loops}
            cpu = {k: [] for k in loops}
            other = {k: [] for k in loops}
            for _ in range(args.child_reps):
                for k, fn in loops.items():
                    b0, c0, t0 = _busy_seconds(), _own_seconds(), time.perf_counter()
                    fn()
                    t1, c1, b1 = time.perf_counter(), _own_seconds(), _busy_seconds()
                    ms[k].append((t1 - t0) * 1e3)
                    cpu[k].append((c1 - c0) / (t1 - t0))
                    if b0 is not None and b1 is not None:
                        other[k].append(max(0.0, (b1 - b0) - (c1 - c0)) / (t1 - t0))
        finally:
            for tg in ring:
                tg.release()
    res.update(loop_ms=ms, cpu_cores=cpu, other_cores=other, load_average_after=os.getloadavg())
    with open(args.json, "w") as fh:
        json.dump(res, fh)
    return res


def _digest(frames):
    import hashlib

    h = hashlib.sha256()
    for f in frames:
        h.update(np.ascontiguousarray(f).tobytes())
    return h.hexdigest()


def sweep(args, script):
    """The parent: the children, interleaved, and the table."""
    settings = [s.strip() for s in args.threads.split(",") if s.strip()]
    if "default" not in settings:
        settings.insert(0, "default")
    for s in settings:
        if s != "default":
            from shadelab.gl.llvmpipe import check_raster_threads

            try:
                check_raster_threads(int(s) if s.lstrip("-").isdigit() else s, "--threads")
            except Exception as exc:
                raise SystemExit(str(exc)) from None
    env = {k: v for k, v in os.environ.items() if k != "LP_NUM_THREADS"}   # each child sets its own
    runs = {s: [] for s in settings}
    load0 = os.getloadavg()
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(args.reps):
            order = settings[rnd % len(settings):] + settings[:rnd % len(settings)]
            for s in order:
                out = os.path.join(tmp, f"{s}-{rnd}.json")
                cmd = [sys.executable, script, "--child-threads", s, "--json", out, "--frames", str(args.frames),
                       "--child-reps", str(args.child_reps), "--size", f"{args.size[0]}x{args.size[1]}",
                       "--samples", str(args.samples), "--dtype", args.dtype, "--in-flight", str(args.in_flight)]
                subprocess.run(cmd, env=env, check=True)
                with open(out) as fh:
                    runs[s].append(json.load(fh))
    res = {"settings": settings, "frames": args.frames, "rounds": args.reps, "child_reps": args.child_reps,
           "size": list(args.size), "samples": args.samples, "dtype": args.dtype, "in_flight": args.in_flight,
           "load average before": load0, "load average after": os.getloadavg(),
           "seconds": time.perf_counter() - t_start, "machine": runs[settings[0]][0]["machine"], "runs": runs}
    shas = {c["frame sha"] for s in settings for c in runs[s]}
    res["frames identical across settings"] = len(shas) == 1
    res["table"] = _aggregate(runs, settings, args.frames)
    return res


def _aggregate(runs, settings, frames):
    def med_child(c, k):
        return float(np.median(c["loop_ms"][k]))

    base = [med_child(c, "render() loop") for c in runs["default"]]
    base_fps = frames / (float(np.median([t for c in runs["default"] for t in c["loop_ms"]["render() loop"]])) / 1e3)
    table = {}
    for s in settings:
        cs = runs[s]
        row = {"raster threads": cs[0]["raster threads running"]}
        for k in LOOPS:
            all_ms = [t for c in cs for t in c["loop_ms"][k]]
            fps = frames / (float(np.median(all_ms)) / 1e3)
            same = [rb / t for c in cs for rb, t in zip(c["loop_ms"]["render() loop"], c["loop_ms"][k], strict=True)]
            paired_default = [b / med_child(c, k) for b, c in zip(base, cs, strict=False)]
            row[k] = {"fps": fps, "same process": float(np.median(same)), "vs default render()": fps / base_fps,
                      "vs default render() paired": float(np.median(paired_default)),
                      "cpu cores": float(np.median([x for c in cs for x in c["cpu_cores"][k]])),
                      "other cores max": float(max([x for c in cs for x in c["other_cores"][k]], default=0.0))}
        table[s] = row
    return table


def print_sweep(res):
    m = res["machine"]
    w, h = res["size"]
    la, lb = res["load average before"], res["load average after"]
    print(f"{res['frames']}-frame orbit, {w}x{h}, samples {res['samples']}, {res['dtype']}, in_flight "
          f"{res['in_flight']}; {m.get('cpu', '?')}, {m.get('cores', '?')} cores, {m.get('gl_renderer', '?')}; "
          f"{res['rounds']} interleaved rounds of one child process per setting, {res['child_reps']} interleaved "
          f"repetitions per child, medians; 1-minute load average {la[0]:.1f} before, {lb[0]:.1f} after "
          f"({res['seconds']:.0f} s)")
    print("| raster threads | loop | fps | vs render() loop, same process (paired) | vs default render() loop "
          "(paired) | process CPU, cores | other processes, cores (max) |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for s, row in res["table"].items():
        label = f"{s} ({row['raster threads']})" if s == "default" else s
        for k in LOOPS:
            v = row[k]
            print(f"| {label} | {k} | {v['fps']:.1f} | {v['same process']:.2f}x | {v['vs default render()']:.2f}x "
                  f"({v['vs default render() paired']:.2f}x) | {v['cpu cores']:.2f} | {v['other cores max']:.2f} |")
    print(f"every render_stream frame identical to render() in every child: True; frames identical across "
          f"settings: {res['frames identical across settings']}")
