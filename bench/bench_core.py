"""Core speed benchmark (issues 2 and 3): shadelab against raw moderngl, same process, same work.

    PYTHONPATH=. python bench/bench_core.py [--frames 30] [--warmup 5] [--sizes 512,1920x1080] [--quick]

Contenders are interleaved frame by frame (A B A B ...) after a warm-up;
each frame includes the readback into numpy with the vertical flip, so it
is synchronous and wall time is frame time.

* cube:   the colour cube, unlit vertex colours (BasicEffect(vertex_color_enabled=True)).
* sphere: a ~20k-triangle uv sphere, one directional light, per-pixel Blinn-Phong.

"raw" is hand-written GLSL 330 (bench: shadelab.bench.RawScene): its own
FBO (RGBA8 texture + depth texture, like shadelab's RenderTarget), a VAO,
uniforms uploaded once, ``fbo.read_into`` a reused buffer and ``np.copyto``
flipped into a reused output.  "raw+sl shader" runs that same raw loop with
shadelab's compiled program and VAO: shadelab/raw+sl = Python overhead,
raw+sl/raw = shader cost.

Also: the specialised variant vs an everything-enabled variant of the same
image, per-vertex vs per-pixel, dirty-flag uploads vs uploading everything
each frame, reused vs fresh readback buffers (and readback vs a numpy memcpy
of the same bytes), and the cold ``shadelab render colorcube`` process.

Prints markdown; writes JSON to bench/results/core-<timestamp>.json.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import shadelab as sl  # noqa: E402
from shadelab.bench import SCENES, RawScene, interleave, machine_info, summarize, write_json  # noqa: E402
from shadelab.effects import TargetFormat  # noqa: E402

CLEAR = (0.0, 0.0, 0.0, 1.0)
SPHERE_LEVEL = (71, 142)   # 2 * 142 * 70 = 19880 triangles


def _parse_sizes(text):
    out = []
    for t in text.split(","):
        w, _, h = t.lower().partition("x")
        out.append((int(w), int(h or w)))
    return out


# ---------------------------------------------------------------------------
# scenes
# ---------------------------------------------------------------------------

def cube_setup(r, size):
    mesh = sl.color_cube()
    cam = sl.Camera(eye=(3.0, 2.5, 4.0), fov_y=40.0, near=0.5, far=20.0)
    e = sl.BasicEffect(vertex_color_enabled=True)
    e.view, e.projection = cam.view, cam.projection_for(size[0] / size[1])
    raw = RawScene(r.ctx, size, mesh, world=np.eye(4), view=cam.view, projection=cam.projection_for(size[0] / size[1]),
                   lit=False, clear_color=CLEAR)
    return mesh, e, raw


def sphere_setup(r, size, shading="phong"):
    sc = SCENES["sphere"]
    mesh = sc.make_mesh(SPHERE_LEVEL)
    cam = sc.camera()
    e = sc.effect(shading)
    e.view, e.projection = cam.view, cam.projection_for(size[0] / size[1])
    raw = sc.raw(r.ctx, size, mesh, clear_color=CLEAR)
    return mesh, e, raw


def maximal_effect(base: sl.BasicEffect, mesh: sl.Mesh):
    """The same image through the everything-enabled variant.

    All 3 directional slots (two with zero colour), MAX_LIGHTS_PER_TYPE point and
    spot lights of zero colour, linear fog beginning beyond the far plane,
    vertex colours (all white) on, specular on.  Returns (effect, mesh with colours).
    """
    e = sl.BasicEffect(lighting_enabled=True, shading=base.shading)
    e.diffuse_color, e.specular_color = base.diffuse_color, base.specular_color
    e.specular_power, e.emissive_color = base.specular_power, base.emissive_color
    e.ambient_light_color = base.ambient_light_color
    l0 = base.directional_light0
    e.directional_light0 = sl.DirectionalLight(direction=l0.direction, diffuse_color=l0.diffuse_color,
                                               specular_color=l0.specular_color, enabled=True)
    for lt in (e.directional_light1, e.directional_light2):
        lt.enabled = True
        lt.diffuse_color = lt.specular_color = lt.ambient_color = (0.0, 0.0, 0.0)
    zero = dict(diffuse_color=(0, 0, 0), specular_color=(0, 0, 0), ambient_color=(0, 0, 0))
    e.point_lights = [sl.PointLight(position=(1.0, 2.0, 3.0), **zero) for _ in range(sl.MAX_LIGHTS_PER_TYPE)]
    e.spot_lights = [sl.SpotLight(position=(1.0, 2.0, 3.0), direction=(0, 0, -1), cutoff=30.0, exponent=2.0, **zero)
                     for _ in range(sl.MAX_LIGHTS_PER_TYPE)]
    e.fog_enabled = True
    e.fog_start, e.fog_end = 1e4, 2e4
    e.vertex_color_enabled = True
    e.view, e.projection = base.view, base.projection
    colored = sl.Mesh(mesh.positions, mesh.indices, normals=mesh.normals,
                      colors=np.ones((len(mesh.positions), 4), dtype=np.float32))
    return e, colored


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------

def raw_loop_with_sl_program(r, mesh, effect, size):
    """The raw loop (own FBO, reused buffers) driving shadelab's compiled program and VAO."""
    p = effect.prepare(TargetFormat(r.target.dtype, r.hdr), 330)
    r.render(mesh, effect, clear_color=CLEAR, read=False)   # compiles, uploads uniforms and buffers
    entry = r.programs.get(p.key)
    vao = r._gpu_mesh(mesh, p.flat).vao(entry, p.attributes)
    ctx = r.ctx
    w, h = size
    color, depth = ctx.texture(size, 4), ctx.depth_texture(size)
    fbo = ctx.framebuffer([color], depth)
    scratch = np.empty((h, w, 4), np.uint8)
    out = np.empty((h, w, 4), np.uint8)
    import moderngl

    def frame():
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        ctx.enable_only(moderngl.DEPTH_TEST)
        fbo.clear(*CLEAR, depth=1.0)
        vao.render()
        fbo.read_into(scratch, components=4, dtype="f1")
        np.copyto(out, scratch[::-1])
        return out

    return frame, [fbo, color, depth]


def ratio(a, b):
    return a["median"] / b["median"]


def compare(name, contenders, frames, warmup, rows, results, base=None):
    times = interleave(contenders, frames=frames, warmup=warmup)
    stats = {k: summarize(v) for k, v in times.items()}
    base = base or list(contenders)[-1]
    results[name] = {"ms": stats, "ratio_to": base,
                     "ratios": {k: ratio(s, stats[base]) for k, s in stats.items()}}
    for k, s in stats.items():
        rows.append(f"| {name} | {k} | {s['median']:.3f} | {s['min']:.3f} | {s['max']:.3f} | "
                    f"{ratio(s, stats[base]):.3f} (vs {base}) |")
    return stats


def cold_cli(n=5):
    py = sys.executable
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for label, cmd in (("python -c pass", [py, "-c", "pass"]),
                           ("import shadelab", [py, "-c", "import shadelab"]),
                           ("shadelab render colorcube", [py, "-m", "shadelab", "render", "colorcube", "-o", f"{d}/x.png"])):
            ts = []
            for _ in range(n):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True, env=env, cwd=d, stdout=subprocess.DEVNULL)
                ts.append((time.perf_counter() - t0) * 1e3)
            out[label] = summarize(ts)
    return out


def attribute_upload(r, rows, n):
    """First-use cost of a 262k-triangle sphere's buffers: only what the phong variant reads vs all attributes.

    Uses the renderer's private _GpuMesh; "all" also uploads texcoords and white vertex colours
    (the VAO still binds only what the program declares).
    """
    from shadelab.renderer import _GpuMesh

    sc = SCENES["sphere"]
    base = sc.make_mesh((256, 512))
    mesh = sl.Mesh(base.positions, base.indices, normals=base.normals, texcoords=base.texcoords,
                   colors=np.ones((len(base.positions), 4), np.float32))
    e = sc.effect("phong")
    p = e.prepare(TargetFormat(r.target.dtype, r.hdr), 330)
    entry = r.programs.get(p.key)
    out = {}
    for label, attrs in (("needed " + "+".join(p.attributes), p.attributes),
                         ("all position+normal+color+texcoord", ("position", "normal", "color", "texcoord"))):
        ts = []
        for _ in range(n):
            t0 = time.perf_counter()
            gm = _GpuMesh(r.ctx, mesh)
            for a in attrs:
                gm._buffer(a)
            gm.vao(entry, p.attributes)
            r.ctx.finish()
            ts.append((time.perf_counter() - t0) * 1e3)
            gm.release()
        out[label] = summarize(ts)
    base_ms = list(out.values())[0]["median"]
    for k, s in out.items():
        rows.append(f"| attribute upload, 262k tris | {k} | {s['median']:.3f} | {s['min']:.3f} | {s['max']:.3f} | "
                    f"{s['median'] / base_ms:.3f} (vs needed) |")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--sizes", type=_parse_sizes, default=[(512, 512), (1920, 1080)])
    ap.add_argument("--quick", action="store_true", help="10 frames, 512x512 only, 3 CLI runs")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    args = ap.parse_args(argv)
    if args.quick:
        args.frames, args.sizes = 10, [(512, 512)]
    F, W = args.frames, args.warmup
    rows = ["| comparison | contender | median ms | min | max | ratio |", "|---|---|---|---|---|---|"]
    res: dict = {"frames": F, "warmup": W}
    with sl.Renderer(size=args.sizes[0]) as r:
        res["machine"] = machine_info(r)
        for size in args.sizes:
            r.resize(size)
            tag = f"{size[0]}x{size[1]}"
            # (a) unlit colour cube
            mesh, e, raw = cube_setup(r, size)
            slr, objs = raw_loop_with_sl_program(r, mesh, e, size)
            compare(f"cube {tag}", {"shadelab": lambda: r.render(mesh, e, clear_color=CLEAR),
                                    "raw+sl shader": slr, "raw": raw.frame}, F, W, rows, res)
            raw.release()
            [o.release() for o in objs]
            # (b) 20k-triangle sphere, one directional light, per-pixel Blinn-Phong
            mesh, e, raw = sphere_setup(r, size)
            slr, objs = raw_loop_with_sl_program(r, mesh, e, size)
            a = r.render(mesh, e, clear_color=CLEAR).rgba
            b = raw.frame().copy()
            res[f"sphere {tag} max diff vs raw (1/255)"] = int(np.abs(a.astype(int) - b.astype(int)).max())
            compare(f"sphere phong {tag}", {"shadelab": lambda: r.render(mesh, e, clear_color=CLEAR),
                                            "raw+sl shader": slr, "raw": raw.frame}, F, W, rows, res)
            raw.release()
            [o.release() for o in objs]
            # specialised vs everything-enabled, same image
            emax, cmesh = maximal_effect(e, mesh)
            a = r.render(mesh, e, clear_color=CLEAR).rgba
            fmax = r.render(cmesh, emax, clear_color=CLEAR)
            res[f"maximal {tag} variant"] = str(fmax.variants[0])
            res[f"maximal {tag} max diff (1/255)"] = int(np.abs(a.astype(int) - fmax.rgba.astype(int)).max())
            compare(f"variant {tag}", {"everything enabled": lambda: r.render(cmesh, emax, clear_color=CLEAR),
                                       "specialised": lambda: r.render(mesh, e, clear_color=CLEAR)}, F, W, rows, res)
            # per-vertex vs per-pixel
            _, eg, raw = sphere_setup(r, size, "gouraud")
            raw.release()
            compare(f"shading {tag}", {"per-pixel (phong)": lambda: r.render(mesh, e, clear_color=CLEAR),
                                       "per-vertex (gouraud)": lambda: r.render(mesh, eg, clear_color=CLEAR)},
                    F, W, rows, res)

            # dirty flags vs upload-everything
            def forced():
                for entry in r.programs._programs.values():
                    entry.last.clear()
                    entry.last_state = None
                r.render(mesh, e, clear_color=CLEAR)

            compare(f"uniforms {tag}", {"upload everything": forced,
                                        "dirty flags": lambda: r.render(mesh, e, clear_color=CLEAR)}, F, W, rows, res)
            # the upload step alone with the everything-enabled variant (138 uniforms): a frame of
            # that variant is pixel-bound on llvmpipe, so time Renderer._upload itself
            small = SCENES["sphere"].make_mesh((4, 8))
            esmall, csmall = maximal_effect(e, small)
            r.render(csmall, esmall, clear_color=CLEAR, read=False)
            pmax = esmall.prepare(TargetFormat(r.target.dtype, r.hdr), 330)
            emax_entry = r.programs.get(pmax.key)
            res["maximal variant uniforms"] = len(pmax.uniforms)

            def forced_upload():
                emax_entry.last.clear()
                emax_entry.last_state = None
                r._upload(emax_entry, esmall.prepare(TargetFormat(r.target.dtype, r.hdr), 330))

            compare(f"uniform upload only, maximal variant {tag}",
                    {"upload everything": forced_upload,
                     "dirty flags": lambda: r._upload(emax_entry, esmall.prepare(TargetFormat(r.target.dtype, r.hdr), 330))},
                    F, W, rows, res)
            # camera= per frame (recomputes view/projection) vs preset matrices
            cam = SCENES["sphere"].camera()
            compare(f"camera arg {tag}", {"camera= each frame": lambda: r.render(mesh, e, camera=cam, clear_color=CLEAR),
                                          "preset view/projection": lambda: r.render(mesh, e, clear_color=CLEAR)},
                    F, W, rows, res)
            # readback: fresh vs reused buffer vs memcpy of the same bytes
            r.render(mesh, e, clear_color=CLEAR, read=False)
            tgt = r.target
            out = np.empty((size[1], size[0], 4), np.uint8)
            src = np.empty_like(out)
            src[:] = 7
            # "no flip": a straight read into the output, what a y-flipped projection would allow
            compare(f"readback {tag}", {"read_rgba (fresh array)": tgt.read_rgba,
                                        "read_into (reused)": lambda: tgt.read_into(out),
                                        "fbo.read_into, no flip": lambda: tgt.resolve_fbo.read_into(out, components=4, dtype="f1"),
                                        "numpy memcpy same bytes": lambda: np.copyto(out, src)},
                    F, W, rows, res, base="read_into (reused)")
        # attributes: upload + VAO of what the variant reads vs every attribute the mesh has
        res["attribute_upload"] = attribute_upload(r, rows, 3 if args.quick else 7)
        res["cold_cli"] = cold_cli(3 if args.quick else 5)
    m = res["machine"]
    print(f"Machine: {m['cpu']}, {m['cores']} cores; {m.get('gl_renderer')}; {m.get('gl_version')}; "
          f"Python {m['python']}, numpy {m['numpy']}, moderngl {m.get('moderngl')}; {F} frames after {W} warm-up\n")
    print("\n".join(rows))
    print("\n| cold process | median ms | min | max |\n|---|---|---|---|")
    for k, s in res["cold_cli"].items():
        print(f"| {k} | {s['median']:.0f} | {s['min']:.0f} | {s['max']:.0f} |")
    print()
    for k, v in res.items():
        if "max diff" in k or ("variant" in k and not isinstance(v, dict)):
            print(f"* {k}: {v}")
    print("\nTargets: shadelab/raw <= 1.05 per frame; cold CLI < 400 ms; memcpy/readback >= 0.8.")
    path = write_json(res, Path(args.out) / f"core-{time.strftime('%Y%m%d-%H%M%S')}.json")
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
