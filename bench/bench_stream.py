"""Streaming many frames (issue 14 item 5): Renderer.render_stream against one render() at a time
and against raw moderngl's synchronous loop, on the same context.

    python bench/bench_stream.py [--frames 100] [--reps 7] [--size 512x512] [--samples 0] [--dtype u1]
                                 [--in-flight 3] [--json out.json] [--quick] [--phases]
                                 [--threads default,4 [--child-reps 2]]

The scene is bench_core's batch scene: the ~20k-triangle lit sphere of
``shadelab.bench.SCENES["sphere"]`` (per-pixel, one directional light) with
the camera orbiting it, a new ``Camera`` per frame (``--frames`` of them).
Each contender is a whole loop over the orbit that ends with every frame's
pixels in a numpy array; the loops are interleaved (A B C ... A B C ...) over
``--reps`` repetitions after one warm-up loop each, and the table gives the
median frames per second and the ratios to shadelab's own synchronous loop
(``render() loop``: issue 14's "synchronous one-frame-at-a-time loop", the
honest baseline), to the raw synchronous loop with bench_minimal's program and to the one with
shadelab's older equation; ``paired`` is the median over repetitions of
(``render() loop`` time / the contender's time in the same repetition), which other load on
the machine disturbs less than a ratio of medians:

* ``render() loop``: ``r.render(mesh, effect, camera=c)`` per frame;
* ``render_stream (deferred)`` / ``render_stream (pbo)``: the two readback
  modes of ``r.render_stream(cameras, mesh, effect, in_flight=N)``
  (``"auto"`` picks deferred on software renderers, pbo on GPUs);
* ``raw sync (minimal program)``: hand-written moderngl with the program a user
  writes for this scene, bench_minimal.py's ``MINIMAL_VS`` / ``MINIMAL_FS``
  (plain ``normalize`` / ``pow``, ambient + diffuse + gated Blinn-Phong) with
  this scene's material and light; per frame the world-view, normal-matrix
  and light-direction uniforms from numpy, use, clear, draw,
  ``fbo.read_into`` a new array;
* ``raw sync (shadelab's equation)``: the same loop with
  ``shadelab.bench.RawScene``'s program and VAO (shadelab's older, heavier
  equation: emissive, global and per-light ambient);
* ``raw pipelined``: the same raw frames through a ring of ``--in-flight``
  framebuffers with ``glFlush`` and a ``glReadPixels`` (read framebuffer only)
  ``in-flight - 1`` frames later, each frame begun after the fence of the frame
  read after it as ``"deferred"`` does: what the driver allows with no
  shadelab in the way;
* ``raw draw only``: the raw frames (shadelab's equation) with no readback, ``glFlush`` per
  frame and one ``ctx.finish()`` per loop;
* ``shadelab draw only``: ``render(camera=c, read=False)`` into a ring of
  ``--in-flight`` targets, ``glFlush`` per frame, one ``ctx.finish()`` per
  loop: the same program and work as ``render_stream`` without any readback,
  the ceiling any overlap of shadelab's frames can reach.

``--phases`` instead measures where a frame's CPU time goes, in a child
process with ``LP_NUM_THREADS=0`` (llvmpipe then rasterises on the calling
thread, at the flush) and with ``time.thread_time`` (CPU time, so other load
on the machine inflates it far less than wall time): Python + GL calls +
vertex work and binning (``render(read=False)``), rasterisation
(``glFlush`` + ``glFinish``), resolve + readback copy.  From those it prints
the frame rates a quiet machine with ``--cores`` cores allows: the synchronous
loop (binning, then rasterisation spread over the cores, then the copy) and
the best overlap (the main thread's share or all the work spread over the
cores, whichever is longer), and the share of the synchronous loop's core time
that is idle (a core waiting while the main thread bins, and the copy): what
an overlap can reclaim.

``--threads default,4,8`` instead compares llvmpipe rasteriser thread counts
(``shadelab.set_raster_threads``), one child process per setting, the children
interleaved over ``--reps`` rounds: the ``render()`` loop, ``render_stream``
(deferred) and ``shadelab draw only`` in each, against the same process's
``render()`` loop and against the default setting's (bench/stream_threads.py).

Before timing, every frame of each ``render_stream`` mode is checked to be
identical to ``render()``'s (exact array equality) and the raw image is
compared with shadelab's (max difference, informational).  Set
``LP_NUM_THREADS`` in the environment to change llvmpipe's rasteriser threads
for the one-process table.
Not a timed test: copy the table into docs/BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import stream_threads  # noqa: E402
from bench_core import CLEAR, SPHERE_LEVEL, orbit_eyes, raw_frame_uniforms  # noqa: E402
from bench_minimal import MINIMAL_FS, MINIMAL_VS  # noqa: E402

import shadelab as sl  # noqa: E402
from shadelab.bench import SCENES, interleave, machine_info, write_json  # noqa: E402
from shadelab.gl.rawgl import gl_functions  # noqa: E402
from shadelab.gl.target import RenderTarget  # noqa: E402

_GL_READ_FRAMEBUFFER = 0x8CA8


def _parse_size(text):
    w, _, h = text.lower().partition("x")
    return int(w), int(h or w)


class MinimalProgram:
    """bench_minimal.py's hand-written program on ``ctx`` with ``scene``'s material and light, and its VAO.

    The same sources, with the uniforms renamed to what :func:`raw_frame_uniforms` writes
    (``world_view``, ``d_dir``); the projection is the one ``raw`` (a RawScene of the scene) uploaded.
    """

    def __init__(self, ctx, scene, mesh, raw):
        def names(src):
            return src.replace("model_view", "world_view").replace("light_dir", "d_dir")

        prog = ctx.program(vertex_shader=names(MINIMAL_VS), fragment_shader=names(MINIMAL_FS))
        m, L = scene.material, scene.dir_light
        diffuse = m.get("diffuse", (1.0, 1.0, 1.0))
        # the scene's ambient term: ambient light x the material's ambient colour, which is its diffuse colour
        if any(L.get("ambient", (0, 0, 0))) or any(m.get("emissive", (0, 0, 0))) or m.get("ambient"):
            raise SystemExit("bench_stream's minimal program has no emissive / per-light ambient / own ambient term")
        if tuple(L.get("diffuse", (1, 1, 1))) != tuple(L.get("specular", (1, 1, 1))):
            raise SystemExit("bench_stream's minimal program has one light colour")
        for name, value in (("light_color", L.get("diffuse", (1, 1, 1))), ("ambient", scene.ambient_light),
                            ("diffuse_color", diffuse), ("specular_color", m.get("specular", (1, 1, 1))),
                            ("shininess", m.get("power", 16.0))):
            prog[name].value = tuple(float(x) for x in value) if isinstance(value, tuple) else float(value)
        prog["projection"].write(raw.program["projection"].read())
        vbo = ctx.buffer(np.ascontiguousarray(mesh.positions, dtype=np.float32).tobytes())
        nbo = ctx.buffer(np.ascontiguousarray(mesh.normals, dtype=np.float32).tobytes())
        ibo = ctx.buffer(np.ascontiguousarray(mesh.indices, dtype=np.int32).tobytes())
        self.program = prog
        self.vao = ctx.vertex_array(prog, [(vbo, "3f", "in_position"), (nbo, "3f", "in_normal")], ibo)
        self._objects = [self.vao, prog, vbo, nbo, ibo]

    def release(self):
        for o in self._objects:
            o.release()
        self._objects.clear()


class RawLoops:
    """Raw moderngl loops over ``views`` with RawScene's program and VAO: sync, pipelined, draw only."""

    def __init__(self, ctx, raw, size, samples, dtype, ring, light_dir):
        import moderngl

        self.ctx, self.raw, self.size, self.light = ctx, raw, size, light_dir
        self.gl_dtype = "f1" if dtype == "u1" else "f4"
        self.np_dtype = np.uint8 if dtype == "u1" else np.float32
        self.samples = samples
        load = ctx.mglo._context.load_opengl_function
        u = ctypes.c_uint
        self.glFlush = ctypes.CFUNCTYPE(None)(int(load("glFlush")))
        self.glBind = ctypes.CFUNCTYPE(None, u, u)(int(load("glBindFramebuffer")))
        self.glReadBuffer = ctypes.CFUNCTYPE(None, u)(int(load("glReadBuffer")))
        i = ctypes.c_int
        self.glReadPixels = ctypes.CFUNCTYPE(None, i, i, i, i, u, u, ctypes.c_void_p)(int(load("glReadPixels")))
        self.gl = gl_functions(ctx)
        self._objects = []
        self.ring = []          # (draw fbo, read fbo)
        for _ in range(ring):
            if samples:
                c = ctx.renderbuffer(size, 4, samples=samples, dtype=self.gl_dtype)
                d = ctx.depth_renderbuffer(size, samples=samples)
                rc, rd = ctx.texture(size, 4, dtype=self.gl_dtype), ctx.depth_texture(size)
                f, rf = ctx.framebuffer([c], d), ctx.framebuffer([rc], rd)
                self._objects += [f, rf, c, d, rc, rd]
            else:
                c, d = ctx.texture(size, 4, dtype=self.gl_dtype), ctx.depth_texture(size)
                f = rf = ctx.framebuffer([c], d)
                self._objects += [f, c, d]
            self.ring.append((f, rf))
        self.depth_test = moderngl.DEPTH_TEST
        self.read_ms = {"sync": [], "pipelined": []}     # wall time of each readback call

    def _draw(self, view, k):
        ctx, raw = self.ctx, self.raw
        for name, data in raw_frame_uniforms(view, light_dir=self.light).items():
            raw.program[name].write(data)
        f, rf = self.ring[k]
        f.use()
        ctx.viewport = (0, 0, *self.size)
        ctx.enable_only(self.depth_test)
        f.clear(*CLEAR, depth=1.0)
        raw.vao.render()
        if self.samples:
            ctx.copy_framebuffer(rf, f)
        return rf

    def _new(self):
        w, h = self.size
        return np.empty((h, w, 4), self.np_dtype)

    def sync(self, views):
        out = []
        for v in views:
            rf = self._draw(v, 0)
            a = self._new()
            t0 = time.perf_counter()
            rf.read_into(a, components=4, dtype=self.gl_dtype)
            self.read_ms["sync"].append((time.perf_counter() - t0) * 1e3)
            out.append(a)
        return out

    def _read_deferred(self, rf, a):
        w, h = self.size
        self.glBind(_GL_READ_FRAMEBUFFER, rf.glo)
        self.glReadBuffer(0x8CE0)
        self.glReadPixels(0, 0, w, h, 0x1908, 0x1401 if self.gl_dtype == "f1" else 0x1406, a.ctypes.data)
        self.glBind(_GL_READ_FRAMEBUFFER, self.ctx.fbo.glo)

    def pipelined(self, views):
        n, out, pending, gl = len(self.ring), [], [], self.gl
        fences = n >= 3                  # as render_stream's "deferred" mode (shadelab/gl/stream.py)
        for i, v in enumerate(views):
            if fences and len(pending) == n - 1:
                gl.glClientWaitSync(pending[0][1], 0, 3_600 * 10**9)   # the frame read after this one
            rf = self._draw(v, i % n)
            self.glFlush()
            pending.append((rf, gl.glFenceSync(0x9117, 0) if fences else None))
            if len(pending) == n:
                a = self._new()
                rf, fence = pending.pop(0)
                t0 = time.perf_counter()
                self._read_deferred(rf, a)
                self.read_ms["pipelined"].append((time.perf_counter() - t0) * 1e3)
                if fence is not None:
                    gl.glDeleteSync(fence)
                out.append(a)
        for rf, fence in pending:
            a = self._new()
            self._read_deferred(rf, a)
            if fence is not None:
                gl.glDeleteSync(fence)
            out.append(a)
        return out

    def draw_only(self, views):
        for v in views:
            self._draw(v, 0)
            self.glFlush()
        self.ctx.finish()

    def release(self):
        for o in self._objects:
            o.release()


def run(args):
    size = args.size
    sc = SCENES["sphere"]
    mesh = sc.make_mesh(SPHERE_LEVEL)
    e = sc.effect("phong")
    cams = [sl.Camera(eye=tuple(eye), fov_y=40.0, near=0.5, far=20.0) for eye in orbit_eyes(args.frames)]
    views = [c.view for c in cams]
    results = {"frames": args.frames, "reps": args.reps, "size": list(size), "samples": args.samples,
               "dtype": args.dtype, "in_flight": args.in_flight, "triangles": int(mesh.n_triangles),
               "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS")}
    with sl.Renderer(size, samples=args.samples, dtype=args.dtype) as r:
        results["machine"] = machine_info(r)
        raw = sc.raw(r.ctx, size, mesh, samples=args.samples, dtype=args.dtype, clear_color=CLEAR)
        rawl = RawLoops(r.ctx, raw, size, args.samples, args.dtype, args.in_flight, sc.dir_light["direction"])
        minimal = MinimalProgram(r.ctx, sc, mesh, raw)
        rawm = RawLoops(r.ctx, minimal, size, args.samples, args.dtype, 1, sc.dir_light["direction"])
        t = r.target
        ring = [RenderTarget(r.context, size, samples=t.samples, dtype=t.dtype, depth_dtype=t.depth_dtype, srgb=t.srgb)
                for _ in range(args.in_flight)]
        gl = gl_functions(r.ctx)
        try:
            # every streamed frame equals render()'s, exactly, before anything is timed
            want = [r.render(mesh, e, camera=c, clear_color=CLEAR).rgba.copy() for c in cams]
            for mode in ("deferred", "pbo"):
                got = [f.rgba for f in r.render_stream(cams, mesh, e, clear_color=CLEAR, in_flight=args.in_flight,
                                                       readback=mode)]
                same = len(got) == len(want) and all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
                if not same:
                    raise SystemExit(f"render_stream(readback={mode!r}) frames differ from render()'s")
            raw_img = rawl.sync(views[:1])[0][::-1]          # raw draws bottom-up
            rp = rawl.pipelined(views)
            if not all(np.array_equal(a, b) for a, b in zip(rp, rawl.sync(views), strict=True)):
                raise SystemExit("raw pipelined frames differ from raw sync frames")
            results["max diff raw vs shadelab"] = float(np.abs(raw_img.astype(np.float64) - want[0]).max())
            min_img = rawm.sync(views[:1])[0][::-1]
            results["max diff minimal vs shadelab"] = float(np.abs(min_img.astype(np.float64) - want[0]).max())
            results["frames identical to render()"] = True

            def loop_render(cs=cams):
                for c in cs:
                    r.render(mesh, e, camera=c, clear_color=CLEAR)

            def loop_stream(mode):
                def fn(cs=cams):
                    for _ in r.render_stream(cs, mesh, e, clear_color=CLEAR, in_flight=args.in_flight, readback=mode):
                        pass
                return fn

            def loop_draw_only(cs=cams):
                for i, c in enumerate(cs):
                    r.render(mesh, e, camera=c, clear_color=CLEAR, read=False, target=ring[i % len(ring)])
                    gl.glFlush()
                r.ctx.finish()

            loops = {
                "render() loop": loop_render,
                "raw sync (minimal program)": lambda: rawm.sync(views),
                "raw sync (shadelab's equation)": lambda: rawl.sync(views),
                "render_stream (deferred)": loop_stream("deferred"),
                "render_stream (pbo)": loop_stream("pbo"),
                "raw pipelined": lambda: rawl.pipelined(views),
                "raw draw only": lambda: rawl.draw_only(views),
                "shadelab draw only": loop_draw_only,
            }
            for v in rawl.read_ms.values():
                v.clear()
            results["load average before"] = os.getloadavg()
            times = interleave(loops, frames=args.reps, warmup=1)
            results["load average after"] = os.getloadavg()
            # a read that waits for the rasteriser takes far longer than the copy itself
            results["raw read call ms (median)"] = {k: float(np.median(v)) for k, v in rawl.read_ms.items()}
        finally:
            for t in ring:
                t.release()
            rawm.release()
            rawl.release()
            minimal.release()
            raw.release()
    fps = {k: args.frames / (float(np.median(v)) / 1e3) for k, v in times.items()}
    results["loop_ms"] = times
    results["fps"] = fps
    results["ratio_to_render_loop"] = {k: v / fps["render() loop"] for k, v in fps.items()}
    results["ratio_to_raw_sync_minimal"] = {k: v / fps["raw sync (minimal program)"] for k, v in fps.items()}
    results["ratio_to_raw_sync"] = {k: v / fps["raw sync (shadelab's equation)"] for k, v in fps.items()}
    base = times["render() loop"]
    results["paired_ratio_to_render_loop"] = {
        k: float(np.median([b / t for b, t in zip(base, v, strict=True)])) for k, v in times.items()}
    return results


def phases(args):
    """CPU ms per phase of a render() frame with LP_NUM_THREADS=0 (run in a child process)."""
    import subprocess

    if os.environ.get("LP_NUM_THREADS") != "0":
        env = dict(os.environ, LP_NUM_THREADS="0")
        cmd = [sys.executable, __file__, "--phases", "--frames", str(args.frames),
               "--size", f"{args.size[0]}x{args.size[1]}",
               "--samples", str(args.samples), "--dtype", args.dtype, "--cores", str(args.cores)]
        return subprocess.run(cmd, env=env, check=True).returncode
    sc = SCENES["sphere"]
    mesh, e = sc.make_mesh(SPHERE_LEVEL), sc.effect("phong")
    cams = [sl.Camera(eye=tuple(eye), fov_y=40.0, near=0.5, far=20.0) for eye in orbit_eyes(args.frames)]
    names = ("Python + GL calls + binning", "rasterise (flush + finish)", "resolve + readback copy")
    load0 = os.getloadavg()[0]
    ms = {k: [] for k in names}
    tt = time.thread_time
    with sl.Renderer(args.size, samples=args.samples, dtype=args.dtype) as r:
        gl = gl_functions(r.ctx)
        out = np.empty((args.size[1], args.size[0], 4), r.target.out_dtype)
        for rep in range(2):
            for c in cams:
                t0 = tt()
                r.render(mesh, e, camera=c, clear_color=CLEAR, read=False)
                t1 = tt()
                gl.glFlush()
                r.ctx.finish()
                t2 = tt()
                r.target.read_into(out)
                t3 = tt()
                if rep:
                    for k, v in zip(names, (t1 - t0, t2 - t1, t3 - t2), strict=True):
                        ms[k].append(v * 1e3)
    med = {k: float(np.median(v)) for k, v in ms.items()}
    b, ra, c = med[names[0]], med[names[1]], med[names[2]]
    n = args.cores
    sync = b + ra / n + c
    best = max(b + c, (b + ra + c) / n)
    idle = 1.0 - (b + ra + c) / (n * sync)
    w, h = args.size
    print(f"CPU time per frame with LP_NUM_THREADS=0 (median of {args.frames}, thread_time), {w}x{h}, "
          f"samples {args.samples}, {args.dtype}, load average {load0:.1f} before, {os.getloadavg()[0]:.1f} after:")
    for k, v in med.items():
        print(f"  {k:30s} {v:7.3f} ms")
    print(f"on a quiet {n}-core machine with {n} raster threads: synchronous loop ~{1e3 / sync:.0f} fps "
          f"({sync:.1f} ms, of which {idle:.0%} of the core time idle), best overlap ~{1e3 / best:.0f} fps "
          f"= {sync / best:.2f}x the synchronous loop")
    return 0


def print_table(res):
    m = res["machine"]
    w, h = res["size"]
    la, lb = res["load average before"], res["load average after"]
    print(f"{res['frames']}-frame orbit, {res['triangles']} triangles, {w}x{h}, samples {res['samples']}, "
          f"{res['dtype']}, in_flight {res['in_flight']}, LP_NUM_THREADS={res['LP_NUM_THREADS'] or 'unset'}; "
          f"{m.get('cpu', '?')}, {m.get('cores', '?')} cores, {m.get('gl_renderer', '?')}; "
          f"medians of {res['reps']} interleaved loops; 1-minute load average {la[0]:.1f} before, "
          f"{lb[0]:.1f} after")
    print("| loop | fps | vs render() loop | paired | vs raw sync (minimal program) "
          "| vs raw sync (shadelab's equation) |")
    print("|---|---:|---:|---:|---:|---:|")
    for k, v in res["fps"].items():
        print(f"| {k} | {v:.1f} | {res['ratio_to_render_loop'][k]:.2f}x | "
              f"{res['paired_ratio_to_render_loop'][k]:.2f}x | {res['ratio_to_raw_sync_minimal'][k]:.2f}x | "
              f"{res['ratio_to_raw_sync'][k]:.2f}x |")
    rc = res["raw read call ms (median)"]
    print(f"raw readback call, median wall time: sync loop (waits for the frame) {rc['sync']:.3f} ms, "
          f"pipelined loop {rc['pipelined']:.3f} ms")
    unit = "uint8 steps" if res["dtype"] == "u1" else "float"
    print(f"every render_stream frame identical to render(): {res['frames identical to render()']}; "
          f"max difference to shadelab's image: minimal program {res['max diff minimal vs shadelab']:g}, "
          f"shadelab's equation {res['max diff raw vs shadelab']:g} ({unit})")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--size", type=_parse_size, default=(512, 512))
    ap.add_argument("--samples", type=int, default=0)
    ap.add_argument("--dtype", default="u1", choices=("u1", "f2", "f4"))
    ap.add_argument("--in-flight", type=int, default=3)
    ap.add_argument("--json", default=None)
    ap.add_argument("--quick", action="store_true", help="20 frames, 2 repetitions, 128x128 (a smoke run)")
    ap.add_argument("--phases", action="store_true", help="CPU time per phase (LP_NUM_THREADS=0) and the ceiling")
    ap.add_argument("--cores", type=int, default=os.cpu_count() or 1, help="cores of the machine --phases predicts")
    ap.add_argument("--threads", default=None, metavar="LIST",
                    help="compare llvmpipe rasteriser thread counts, e.g. default,4,8 (one child process each)")
    ap.add_argument("--child-reps", type=int, default=2, help="with --threads: interleaved repetitions per child")
    ap.add_argument("--child-threads", default=None, help=argparse.SUPPRESS)   # a --threads child
    args = ap.parse_args(argv)
    if args.phases:
        return phases(args)
    if args.child_threads is not None:
        return stream_threads.child(args)
    if args.threads is not None:
        if args.quick:
            args.frames, args.reps, args.size, args.child_reps = 20, 1, (128, 128), 1
        res = stream_threads.sweep(args, str(Path(__file__).resolve()))
        stream_threads.print_sweep(res)
        if args.json:
            write_json(res, args.json)
        return res
    if args.quick:
        args.frames, args.reps, args.size = 20, 2, (128, 128)
    t0 = time.perf_counter()
    res = run(args)
    res["seconds"] = time.perf_counter() - t0
    print_table(res)
    if args.json:
        write_json(res, args.json)
    return res


if __name__ == "__main__":
    main()
