"""Core speed benchmark (issues 2 and 3): shadelab against raw moderngl, same process, same work.

    PYTHONPATH=. python bench/bench_core.py [--frames 30] [--warmup 5] [--sizes 512,1920x1080] [--quick]
    PYTHONPATH=. python bench/bench_core.py --context-check   # only the current-context check's cost
    PYTHONPATH=. python bench/bench_core.py --cold 9 --compare-with ../main   # cold start, this tree vs another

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
of the same bytes), the cold ``shadelab render colorcube`` process, and
(issue 6 item 3 and feature costs):

* batch: ``--batch-frames`` (100) frames of the sphere with an orbiting
  camera, as whole loops interleaved ``--batch-reps`` (3) times: one
  ``render(camera=...)`` per frame with a fresh output array, the same into a
  reused ``out=`` buffer, raw moderngl doing the same loop (per-frame
  world-view, normal-matrix and light-direction uniforms, clear, draw,
  ``read_into`` + flip), and ``read=False`` frames (draw only: with a
  ``ctx.finish()`` per frame, and with one at the end of the loop), so
  readback = reused - draw only (finish per frame);
* features, same 20k sphere, per frame: textured (64x64 checker
  ``shadelab.Texture``) vs untextured, two-sided vs one-sided, blended
  (``blend="alpha"``, alpha 0.5) vs opaque, an sRGB target vs a linear one,
  the mipmapped texture vs the bilinear one, a blended draw with
  ``depth_sort="triangles"`` (a per-frame argsort and index upload) vs by object;
* the current-context check (issue 13 item 1): the driver calls one
  ``render()`` makes to see which GL context is current, timed per call and
  set against a cube frame (``--context-check`` runs only this).

Prints markdown; writes JSON to bench/results/core-<timestamp>.json.
"""

from __future__ import annotations

import argparse
import os
import resource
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
from shadelab.gl.target import RenderTarget  # noqa: E402

CLEAR = (0.0, 0.0, 0.0, 1.0)
SPHERE_LEVEL = (71, 142)   # 2 * 142 * 70 = 19880 triangles


def _count(lo):
    """An argparse type: an integer >= ``lo`` (0 runs printed a table of NaN medians)."""
    def parse(text):
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {lo}, got {text!r}") from None
        if n < lo:
            raise argparse.ArgumentTypeError(f"expected an integer >= {lo}, got {n}")
        return n
    return parse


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


#: The floor of a cold render on this machine: what any Python program pays to import numpy and
#: moderngl, create an EGL context and write a 512x256 PNG with Pillow (no shadelab, no drawing).
FLOOR = """\
import numpy as np, moderngl
from PIL import Image
ctx = moderngl.create_context(standalone=True, backend="egl")
Image.fromarray(np.zeros((256, 512, 4), np.uint8)).save("floor.png")
"""

#: The floor plus what the colour-cube demo asks of GL, written by hand: two trivial programs
#: (vertex colours passed through; the second with flat interpolation), each drawing 12 triangles
#: into its own 256x256 RGBA8 + depth target, read back; the two panels side by side in one PNG.
FLOOR_GL = """\
import numpy as np, moderngl
from PIL import Image
ctx = moderngl.create_context(standalone=True, backend="egl")
VS = "#version 330\\nin vec3 p; in vec3 c; QUAL out vec3 v; uniform mat4 m;\\n" \\
     "void main() { gl_Position = m * vec4(p, 1.0); v = c; }"
FS = "#version 330\\nQUAL in vec3 v; out vec4 f; void main() { f = vec4(v, 1.0); }"
panels = []
for k, qual in enumerate(("", "flat")):
    prog = ctx.program(vertex_shader=VS.replace("QUAL", qual), fragment_shader=FS.replace("QUAL", qual))
    prog["m"].write(np.diag([0.5, 0.5, 0.5, 1.0]).astype("f4").tobytes())
    vbo = ctx.buffer(np.random.default_rng(k).uniform(-1, 1, (36, 6)).astype("f4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 3f", "p", "c")])
    fbo = ctx.framebuffer([ctx.texture((256, 256), 4)], ctx.depth_texture((256, 256)))
    fbo.use()
    ctx.enable(moderngl.DEPTH_TEST)
    fbo.clear(0.1, 0.1, 0.12, 1.0)
    vao.render()
    panels.append(np.frombuffer(fbo.read(components=4), np.uint8).reshape(256, 256, 4)[::-1])
Image.fromarray(np.concatenate(panels, axis=1)).save("floor.png")
"""


def _git_label(tree: Path) -> str:
    """``tree`` and its commit (``git rev-parse --short HEAD``; only the path when it is not a checkout)."""
    try:
        head = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return str(tree)
    dirty = ""
    if head.returncode == 0:
        st = subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True, timeout=10)
        dirty = "+changes" if st.stdout.strip() else ""
    return f"{tree} @ {head.stdout.strip()}{dirty}" if head.returncode == 0 else str(tree)


def cold_commands(py: str, trees: dict[str, Path], out_dir: str) -> dict[str, tuple[list[str], dict[str, str]]]:
    """The cold processes, label -> (argv, environment): the floor rows once, the shadelab rows per tree.

    ``trees`` maps a tag (``""`` for this checkout, ``" [base]"`` for ``--compare-with``) to the tree put
    first on ``PYTHONPATH``; ``PYTHONDONTWRITEBYTECODE`` and ``PYTHONPYCACHEPREFIX`` are passed on as this
    process has them (cached ``.pyc`` or not: each tree's files have their own cache entries).
    """
    base_env = {"PATH": "/usr/bin:/bin"}
    for k in ("PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX"):
        if k in os.environ:
            base_env[k] = os.environ[k]
    first = next(iter(trees.values()))
    env0 = dict(base_env, PYTHONPATH=str(first))
    cmds: dict[str, tuple[list[str], dict[str, str]]] = {
        "python -c pass": ([py, "-c", "pass"], env0),
        FLOOR_LABEL: ([py, "-c", FLOOR], env0),
        FLOOR_GL_LABEL: ([py, "-c", FLOOR_GL], env0)}
    for k, (tag, tree) in enumerate(trees.items()):
        env = dict(base_env, PYTHONPATH=str(tree))
        cmds[f"import shadelab{tag}"] = ([py, "-c", "import shadelab"], env)
        cmds[f"{RENDER_LABEL}{tag}"] = ([py, "-m", "shadelab", "render", "colorcube", "-o", f"{out_dir}/x{k}.png"], env)
    return cmds


FLOOR_LABEL = "floor: numpy + moderngl + EGL context + PNG"
FLOOR_GL_LABEL = "floor + 2 programs drawn"
RENDER_LABEL = "shadelab render colorcube"


def cold_excess(wall: dict[str, list[float]], tags: list[str]) -> dict[str, list[float]]:
    """The derived rows of :func:`cold_cli`, run by run (each run's processes ran in one round).

    Per tree: the render minus each floor; with two trees, this tree's render and import minus the other's.
    """
    out: dict[str, list[float]] = {}

    def minus(a: list[float], b: list[float]) -> list[float]:
        return [x - y for x, y in zip(a, b, strict=True)]

    for tag in tags:
        out[f"{RENDER_LABEL}{tag} - floor"] = minus(wall[f"{RENDER_LABEL}{tag}"], wall[FLOOR_LABEL])
        out[f"{RENDER_LABEL}{tag} - ({FLOOR_GL_LABEL})"] = minus(wall[f"{RENDER_LABEL}{tag}"], wall[FLOOR_GL_LABEL])
    if len(tags) == 2:
        a, b = tags
        for what in ("import shadelab", RENDER_LABEL):
            out[f"{what}{a} - {what}{b}"] = minus(wall[f"{what}{a}"], wall[f"{what}{b}"])
    return out


def cold_cli(n=5, compare_with: str | Path | None = None):
    """Cold processes, the commands interleaved (A B C ... C B A ...), ``n`` runs each: medians in ms.

    The floor rows are the baseline of the cold render: ``floor`` (:data:`FLOOR`) is what a Python
    program pays before any shadelab code, ``floor + 2 programs drawn`` (:data:`FLOOR_GL`) adds what the
    demo asks of GL, by hand.  ``shadelab render colorcube - floor`` is shadelab's own cost.  With
    ``compare_with`` (another checkout, e.g. the previous main) its ``import shadelab`` and render rows
    run in the same rounds, with ``PYTHONPATH`` on that tree, and the paired differences are added.
    Returns ``{"wall": {label: stats}, "cpu": {label: stats}, "trees": {tag: description}}``: wall time of
    each process and its CPU time (user + system of the child, llvmpipe's threads included).
    """
    py = sys.executable
    trees = {"": ROOT}
    if compare_with is not None:
        other = Path(compare_with).resolve()
        if other == ROOT:
            raise SystemExit(f"--compare-with: {other} is this checkout")
        trees = {" [this]": ROOT, " [base]": other}
    with tempfile.TemporaryDirectory() as d:
        cmds = cold_commands(py, trees, d)
        for tag, tree in trees.items():   # each tree's rows really import that tree
            argv, env = cmds[f"import shadelab{tag}"]
            where = subprocess.run([py, "-c", "import shadelab; print(shadelab.__file__)"], env=env, cwd=d,
                                   check=True, capture_output=True, text=True).stdout.strip()
            if not Path(where).resolve().is_relative_to(tree):
                raise SystemExit(f"PYTHONPATH={tree} imports shadelab from {where}")
        for argv, env in cmds.values():   # once each first: the page cache, the .pyc files
            subprocess.run(argv, check=True, env=env, cwd=d, stdout=subprocess.DEVNULL)
        wall: dict[str, list[float]] = {k: [] for k in cmds}
        cpu: dict[str, list[float]] = {k: [] for k in cmds}
        order = list(cmds.items())
        for k in range(n):   # A B C ... then ... C B A: no row always follows the same one
            for label, (argv, env) in (order if k % 2 == 0 else order[::-1]):
                r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run(argv, check=True, env=env, cwd=d, stdout=subprocess.DEVNULL)
                wall[label].append((time.perf_counter() - t0) * 1e3)
                r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu[label].append((r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime) * 1e3)
    tags = list(trees)
    wall.update(cold_excess(wall, tags))
    cpu.update(cold_excess(cpu, tags))
    return {"wall": {k: summarize(v) for k, v in wall.items()}, "cpu": {k: summarize(v) for k, v in cpu.items()},
            "trees": {tag or " (this checkout)": _git_label(tree) for tag, tree in trees.items()}}


def _print_cold(cold: dict) -> None:
    for tag, where in cold["trees"].items():
        print(f"*{tag}: {where}")
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        print("* PYTHONDONTWRITEBYTECODE is set: every process compiles shadelab from source (not a cold start "
              "of an installed package; unset it and set PYTHONPYCACHEPREFIX)")
    print("\n| cold process (interleaved) | wall median ms | min | max | CPU median ms |\n|---|---|---|---|---|")
    for k, s in cold["wall"].items():
        print(f"| {k} | {s['median']:.0f} | {s['min']:.0f} | {s['max']:.0f} | {cold['cpu'][k]['median']:.0f} |")


def attribute_upload(r, rows, n):
    """First-use cost of a 262k-triangle sphere's buffers: only what the phong variant reads vs all attributes.

    Uses the private shadelab.gl.uploads.GpuMesh; "all" also uploads texcoords and white vertex colours
    (the VAO still binds only what the program declares).
    """
    from shadelab.gl.uploads import GpuMesh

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
            gm = GpuMesh(r.ctx, mesh)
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


def current_context_check(r, rows, results, n=20000, frames=30):
    """Per-frame cost of asking the driver which GL context is current (issue 13 item 1).

    Counts the calls one ``render()`` makes to the check (``Context._current_state``: eglGetCurrentContext,
    plus OSMesaGetCurrentContext per libOSMesa loaded; ``gl.current.foreign_egl``: eglGetCurrentContext),
    times each in a loop of ``n``, and sets their sum against the median cube frame.
    """
    import shadelab.gl.context as slc
    import shadelab.gl.current as slcur  # foreign_egl lives here since the gl/ reshape (keeps_foreign_context)

    mesh, e, _raw = cube_setup(r, r.size)
    _raw.release()
    r.render(mesh, e, clear_color=CLEAR)
    calls = {"_current_state": 0, "_foreign_egl": 0}
    orig_state, orig_foreign = slc.Context._current_state, slcur.foreign_egl

    def counted_state(self):
        calls["_current_state"] += 1
        return orig_state(self)

    def counted_foreign():
        calls["_foreign_egl"] += 1
        return orig_foreign()

    slc.Context._current_state, slcur.foreign_egl = counted_state, counted_foreign
    try:
        r.render(mesh, e, clear_color=CLEAR)
    finally:
        slc.Context._current_state, slcur.foreign_egl = orig_state, orig_foreign
    context = r.context
    per_call = {}
    for name, fn in (("_current_state", lambda: context._current_state()), ("_foreign_egl", slcur.foreign_egl)):
        best = float("inf")
        for _ in range(5):  # best of 5 loops of n: the call's cost without the machine's noise
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            best = min(best, (time.perf_counter() - t0) / n * 1e6)
        per_call[name] = best
    check_us = sum(per_call[k] * calls[k] for k in calls)
    frame = summarize(interleave({"cube": lambda: r.render(mesh, e, clear_color=CLEAR)},
                                 frames=frames, warmup=3)["cube"])
    share = check_us / (frame["median"] * 1e3)
    w, h = r.size
    results["current_context_check"] = {"calls_per_frame": calls, "us_per_call": per_call,
                                        "us_per_frame": check_us, "cube_frame_ms": frame, "share": share}
    rows.append(f"| current-context check {w}x{h} | per frame ({calls['_current_state']} state + "
                f"{calls['_foreign_egl']} foreign probes) | {check_us / 1e3:.4f} | | | "
                f"{share:.5f} (vs cube frame {frame['median']:.3f} ms) |")
    return results["current_context_check"]


# ---------------------------------------------------------------------------
# batching many frames of one scene (issue 6 item 3)
# ---------------------------------------------------------------------------

def orbit_eyes(n, radius=3.0, height=0.5):
    """``n`` eye positions on a circle around the Y axis (angle 2 pi i / n), all at ``radius`` from the origin."""
    t = 2.0 * np.pi * np.arange(n) / max(n, 1)
    r = np.sqrt(max(radius * radius - height * height, 0.0))
    return np.stack([r * np.sin(t), np.full(n, height), r * np.cos(t)], axis=1)


def raw_frame_uniforms(view, world=None, light_dir=None):
    """What the raw loop uploads when the camera moves: world_view, normal_matrix, d_dir (view space), float32 bytes."""
    view = np.asarray(view, dtype=np.float64)
    wv = view if world is None else np.asarray(world, dtype=np.float64) @ view
    u = {"world_view": np.ascontiguousarray(wv, np.float32).tobytes(),
         "normal_matrix": np.ascontiguousarray(np.linalg.inv(wv[:3, :3]).T, np.float32).tobytes()}
    if light_dir is not None:
        d = np.asarray(light_dir, dtype=np.float64) @ view[:3, :3]
        u["d_dir"] = (d / np.linalg.norm(d)).astype(np.float32).tobytes()
    return u


def per_frame_ms(loop_ms, n):
    """Loop totals (ms) -> summarize() of ms per frame."""
    return summarize([t / n for t in loop_ms])


def batch_ratios(stats, base="render(out=) reused", draw="read=False, finish per frame"):
    """Ratios of a batch comparison: every contender / ``base``, and the readback share of ``base``.

    ``stats``: contender -> summarize() dict of ms per frame.  ``readback_ms``
    is ``base - draw`` medians (what the readback adds per frame), ``readback_share``
    that over ``base``; both None without a ``draw`` contender.
    """
    b = stats[base]["median"]
    out = {"ratio_to": base, "ratios": {k: s["median"] / b for k, s in stats.items()},
           "readback_ms": None, "readback_share": None}
    if draw in stats:
        rb = b - stats[draw]["median"]
        out["readback_ms"] = rb
        out["readback_share"] = rb / b
    return out


def batch_frames(r, size, n, reps, rows, results):
    """``n`` frames of the 20k sphere with an orbiting camera: whole loops, interleaved ``reps`` times."""
    sc = SCENES["sphere"]
    mesh = sc.make_mesh(SPHERE_LEVEL)
    e = sc.effect("phong")
    cams = [sl.Camera(eye=tuple(eye), fov_y=40.0, near=0.5, far=20.0) for eye in orbit_eyes(n)]
    raw = sc.raw(r.ctx, size, mesh, clear_color=CLEAR)
    prog = raw.program
    light = sc.dir_light["direction"]
    views = [c.view for c in cams]
    buf = np.empty((size[1], size[0], 4), r.target.out_dtype)
    ctx = r.ctx

    def fresh(cs=cams):
        for c in cs:
            r.render(mesh, e, camera=c, clear_color=CLEAR)

    def reused(cs=cams):
        for c in cs:
            r.render(mesh, e, camera=c, clear_color=CLEAR, out=buf)

    def raw_loop(vs=views):
        for v in vs:
            for name, data in raw_frame_uniforms(v, light_dir=light).items():
                prog[name].write(data)
            raw.frame()

    def draw_sync(cs=cams):
        for c in cs:
            r.render(mesh, e, camera=c, clear_color=CLEAR, read=False)
            ctx.finish()

    def draw_async(cs=cams):
        for c in cs:
            r.render(mesh, e, camera=c, clear_color=CLEAR, read=False)
        ctx.finish()

    loops = {"render() fresh array": fresh, "render(out=) reused": reused, "raw moderngl": raw_loop,
             "read=False, finish per frame": draw_sync, "read=False, one finish": draw_async}
    for fn in loops.values():          # warm-up: compile, upload, a few frames each
        fn(cams[:5]) if fn is not raw_loop else fn(views[:5])
    a = r.render(mesh, e, camera=cams[0], clear_color=CLEAR).rgba.copy()
    raw_loop(views[:1])
    res_diff = int(np.abs(a.astype(int) - raw.out.astype(int)).max())
    times = interleave(loops, frames=reps, warmup=0)
    raw.release()
    stats = {k: per_frame_ms(v, n) for k, v in times.items()}
    tag = f"{size[0]}x{size[1]}"
    rat = batch_ratios(stats)
    results[f"batch {tag}"] = {"frames": n, "reps": reps, "ms_per_frame": stats, **rat,
                               "max diff vs raw (1/255)": res_diff}
    for k, s in stats.items():
        rows.append(f"| batch {n} frames {tag} (ms/frame) | {k} | {s['median']:.3f} | {s['min']:.3f} | "
                    f"{s['max']:.3f} | {rat['ratios'][k]:.3f} (vs {rat['ratio_to']}) |")
    return results[f"batch {tag}"]


# ---------------------------------------------------------------------------
# feature costs: texture, two-sided, blending, sRGB target
# ---------------------------------------------------------------------------

def checker(n=64, squares=8):
    """An (n, n, 4) uint8 checkerboard of ``squares`` x ``squares`` cells, white and mid grey, alpha 255."""
    i = (np.arange(n) * squares // n)
    on = (i[:, None] + i[None, :]) % 2 == 0
    img = np.empty((n, n, 4), np.uint8)
    img[..., :3] = np.where(on[..., None], 255, 96)
    img[..., 3] = 255
    return img


def feature_costs(r, size, frames, warmup, rows, results):
    """Per-frame cost of each optional feature on the 20k sphere, against the same frame without it."""
    sc = SCENES["sphere"]
    mesh = sc.make_mesh(SPHERE_LEVEL)
    cam = sc.camera()
    proj = cam.projection_for(size[0] / size[1])

    def effect(**kw):
        e = sc.effect("phong")
        e.view, e.projection = cam.view, proj
        for k, v in kw.items():
            setattr(e, k, v)
        return e

    base = effect()
    # its own effect for the sRGB target: BasicEffect keeps a frame's variant when only the
    # matrices change, and that kept variant ignores a change of target format (a bug: the same
    # effect drawn into a linear target and then an sRGB one raises "cannot encode sRGB output")
    srgb_base = effect()
    tex = sl.Texture(checker())
    textured = effect(texture=tex, texture_enabled=True)
    two = effect(two_sided=True)
    blended = effect(blend="alpha", alpha=0.5)
    mipmapped = effect(texture=tex.with_sampler(mipmaps=True), texture_enabled=True)
    sorted_ = effect(blend="alpha", alpha=0.5, depth_sort="triangles")
    tag = f"{size[0]}x{size[1]}"
    srgb_t = RenderTarget(r.context, size, srgb=True)
    try:
        for name, a, b in (
                ("textured", ("textured (64x64 checker)", lambda: r.render(mesh, textured, clear_color=CLEAR)),
                 ("untextured", lambda: r.render(mesh, base, clear_color=CLEAR))),
                ("two-sided", ("two-sided", lambda: r.render(mesh, two, clear_color=CLEAR)),
                 ("one-sided", lambda: r.render(mesh, base, clear_color=CLEAR))),
                ("blended", ("blend='alpha', alpha 0.5", lambda: r.render(mesh, blended, clear_color=CLEAR)),
                 ("opaque", lambda: r.render(mesh, base, clear_color=CLEAR))),
                ("srgb target", ("sRGB target", lambda: r.render(mesh, srgb_base, clear_color=CLEAR, target=srgb_t)),
                 ("linear target", lambda: r.render(mesh, base, clear_color=CLEAR))),
                ("mipmapped", ("textured, mipmapped (trilinear)", lambda: r.render(mesh, mipmapped, clear_color=CLEAR)),
                 ("textured, bilinear", lambda: r.render(mesh, textured, clear_color=CLEAR))),
                ("depth-sorted",
                 ("blended, depth_sort='triangles'", lambda: r.render(mesh, sorted_, clear_color=CLEAR)),
                 ("blended, depth_sort='object'", lambda: r.render(mesh, blended, clear_color=CLEAR)))):
            compare(f"feature {name} {tag}", dict((a, b)), frames, warmup, rows, results)
    finally:
        srgb_t.release()
    results[f"texture uploads {tag}"] = r.texture_uploads


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=_count(1), default=30)
    ap.add_argument("--warmup", type=_count(0), default=5)
    ap.add_argument("--sizes", type=_parse_sizes, default=[(512, 512), (1920, 1080)])
    ap.add_argument("--quick", action="store_true", help="10 frames, 512x512 only, 3 CLI runs")
    ap.add_argument("--batch-frames", type=_count(1), default=100, help="frames per batch loop (default 100)")
    ap.add_argument("--batch-reps", type=_count(1), default=3,
                    help="interleaved repetitions of each batch loop (default 3)")
    ap.add_argument("--batch-sizes", type=_parse_sizes, default=[(256, 256), (512, 512)],
                    help="sizes of the batch comparison (default 256,512)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    ap.add_argument("--context-check", action="store_true",
                    help="only the per-frame cost of the current-context check (cube, 512x512), then exit")
    ap.add_argument("--cold", type=_count(1), metavar="N", default=None,
                    help="only the cold processes (the render, its floor rows, interleaved), N runs each, then exit")
    ap.add_argument("--compare-with", default=None, metavar="TREE",
                    help="with --cold: also run the import and render rows of another checkout (PYTHONPATH=TREE), "
                         "in the same rounds, e.g. the previous main")
    args = ap.parse_args(argv)
    if args.compare_with is not None:
        if args.cold is None:
            ap.error("--compare-with: only with --cold N (it adds another checkout's cold rows)")
        if not (Path(args.compare_with) / "shadelab" / "__init__.py").is_file():
            ap.error(f"--compare-with: expected a shadelab checkout (a folder holding shadelab/__init__.py), "
                     f"got {args.compare_with!r}")
    if args.cold is not None:
        print(f"Machine: {machine_info().get('cpu', '?')}, {os.cpu_count()} cores; load {os.getloadavg()[0]:.2f}")
        _print_cold(cold_cli(args.cold, args.compare_with))
        print(f"load after: {os.getloadavg()[0]:.2f}")
        return 0
    if args.context_check:
        with sl.Renderer(size=(512, 512)) as r:
            m = machine_info(r)
            rows = []
            c = current_context_check(r, rows, {})
        print(f"Machine: {m['cpu']}, {m['cores']} cores; {m.get('gl_renderer')}; Python {m['python']}\n")
        print(f"current-context check: {c['us_per_frame']:.2f} us per frame "
              f"({c['calls_per_frame']['_current_state']} x {c['us_per_call']['_current_state']:.2f} us state + "
              f"{c['calls_per_frame']['_foreign_egl']} x {c['us_per_call']['_foreign_egl']:.2f} us foreign probe), "
              f"{100 * c['share']:.3f} % of a {c['cube_frame_ms']['median']:.3f} ms cube frame at 512x512")
        return 0
    if args.quick:
        args.frames, args.sizes = 10, [(512, 512)]
        args.batch_frames, args.batch_reps, args.batch_sizes = 30, 2, [(512, 512)]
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
                     "dirty flags": lambda: r._upload(emax_entry,
                                                      esmall.prepare(TargetFormat(r.target.dtype, r.hdr), 330))},
                    F, W, rows, res)
            # camera= per frame (recomputes view/projection) vs preset matrices
            cam = SCENES["sphere"].camera()
            compare(f"camera arg {tag}",
                    {"camera= each frame": lambda: r.render(mesh, e, camera=cam, clear_color=CLEAR),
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
                                        "fbo.read_into, no flip":
                                            lambda: tgt.resolve_fbo.read_into(out, components=4, dtype="f1"),
                                        "numpy memcpy same bytes": lambda: np.copyto(out, src)},
                    F, W, rows, res, base="read_into (reused)")
            # optional features against the same frame without them
            feature_costs(r, size, F, W, rows, res)
        # batching many frames of one scene (issue 6 item 3)
        for size in args.batch_sizes:
            r.resize(size)
            batch_frames(r, size, args.batch_frames, args.batch_reps, rows, res)
        # attributes: upload + VAO of what the variant reads vs every attribute the mesh has
        res["attribute_upload"] = attribute_upload(r, rows, 3 if args.quick else 7)
        r.resize(args.sizes[0])
        current_context_check(r, rows, res, frames=F)
        res["cold_cli"] = cold_cli(3 if args.quick else 5)
    m = res["machine"]
    print(f"Machine: {m['cpu']}, {m['cores']} cores; {m.get('gl_renderer')}; {m.get('gl_version')}; "
          f"Python {m['python']}, numpy {m['numpy']}, moderngl {m.get('moderngl')}; {F} frames after {W} warm-up\n")
    print("\n".join(rows))
    _print_cold(res["cold_cli"])
    print()
    for k, v in res.items():
        if "max diff" in k or ("variant" in k and not isinstance(v, dict)):
            print(f"* {k}: {v}")
        if k.startswith("batch "):
            print(f"* {k}: readback {v['readback_ms']:.3f} ms/frame = {100 * v['readback_share']:.1f} %"
                  " of a reused-buffer "
                  f"frame; max diff shadelab vs raw at frame 0 (1/255): {v['max diff vs raw (1/255)']}")
    print("\nTargets: shadelab/raw <= 1.05 per frame; cold CLI < 400 ms; memcpy/readback >= 0.8.")
    path = write_json(res, Path(args.out) / f"core-{time.strftime('%Y%m%d-%H%M%S')}.json")
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
