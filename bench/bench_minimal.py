"""shadelab against the moderngl program a user writes for the same scene (issue 14).

    PYTHONPATH=. python bench/bench_minimal.py            # the full table (a few minutes on llvmpipe)
    PYTHONPATH=. python bench/bench_minimal.py --quick    # smoke test, ~10 s: 1k sphere, 512x512, tiny frame
    make bench-minimal                                    # the full table through the Makefile's venv

The common scene other renderers are measured on: a UV sphere of radius 1 with
smooth normals (1k / 20k / 300k triangles), one white directional light
travelling along -(1,1,1)/sqrt(3), ambient 0.1, a white diffuse and white
specular material of shininess 32, the camera at (0,0,3) looking at the origin
with a vertical field of view of 45 degrees, the model rotated 0.01 rad about
+Y EVERY frame, a black background, back faces culled, 512x512 and 1920x1080,
each frame read back into numpy; and the same with 4x MSAA.  Plus the tiny
frame (32x32, 960 triangles, world AND camera moving every frame), where the
frame is Python.

Contenders, all on ONE context (the Renderer's), interleaved frame by frame
(A B C A B C ...) after a warm-up, medians:

* ``shadelab``: ``Renderer.render(mesh, effect, camera=cam)`` after
  ``effect.world = ...``; the frame's ``rgba`` is the numpy image;
* ``minimal``: the hand-written moderngl program of the kind a user writes
  for this scene (plain ``normalize`` / ``pow``, only the terms the scene
  uses: ambient + diffuse + gated Blinn-Phong specular), per frame the
  model-view and normal matrices computed in numpy (plus look-at and
  perspective in the tiny case) and written, clear, draw, and
  ``np.frombuffer(fbo.read(), ...)[::-1]`` (MSAA: ``ctx.copy_framebuffer``
  into a single-sample framebuffer first);
* ``shadelab's equation, hand-written``: the same loop with the older
  baseline's fragment shader (``shadelab.bench.RAW_LIT_FS``: emissive, global
  and per-light ambient, no guards), the second row that ``bench_core.py`` and
  ``shadelab bench`` compare against.

Before anything is timed, the images of the three contenders at the same
frame state are compared (:func:`check_images`): within 1/255 on every pixel
without MSAA but for rasteriser ties on the silhouette (a pixel centre exactly
on a silhouette edge: a handful at 300k triangles, counted); with MSAA on interior pixels only
(shadelab negates clip-space y, which mirrors the sample pattern, so silhouette pixels may legitimately
differ).  The same check runs again after the timed frames.  A mismatch stops
the bench with :class:`ImageMismatch`.

Prints a markdown table; writes JSON to bench/results/minimal-<timestamp>.json.
Every time on llvmpipe is a CPU time; the ratios are what to read.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import moderngl  # noqa: E402

import shadelab as sl  # noqa: E402
from shadelab.bench import machine_info, summarize, write_json  # noqa: E402
from shadelab.bench.raw import raw_lit_fragment_shader  # noqa: E402

#: sphere name -> (stacks, slices): 2 * slices * (stacks - 1) triangles
SPHERES = {"1k": (17, 32), "20k": (71, 142), "300k": (274, 548)}   # 1024, 19880, 299208
SIZES = ((512, 512), (1920, 1080))
TINY = {"size": (32, 32), "sphere": (16, 32)}                       # 960 triangles
LIGHT_DIR = tuple(-1.0 / math.sqrt(3.0) for _ in range(3))           # the way the light travels
AMBIENT = 0.1
SHININESS = 32.0
EYE = (0.0, 0.0, 3.0)
FOV_Y, NEAR, FAR = 45.0, 0.1, 100.0
STEP = 0.01                                                          # rad about +Y per frame
TINY_ORBIT = 0.02                                                    # rad of camera orbit per frame (tiny case)
CLEAR = (0.0, 0.0, 0.0, 1.0)
TOLERANCE = 1                                                        # in 1/255


class ImageMismatch(AssertionError):
    """The contenders do not draw the same image: the bench times nothing."""


# ---------------------------------------------------------------------------
# the shader a user writes for this scene
# ---------------------------------------------------------------------------

MINIMAL_VS = """#version 330 core
uniform mat4 model_view;
uniform mat4 projection;
uniform mat3 normal_matrix;
in vec3 in_position;
in vec3 in_normal;
out vec3 v_position;
out vec3 v_normal;
void main() {
    vec4 p = model_view * vec4(in_position, 1.0);
    gl_Position = projection * p;
    v_position = p.xyz;
    v_normal = normal_matrix * in_normal;
}
"""

MINIMAL_FS = """#version 330 core
uniform vec3 light_dir;        // view space, the way the light travels
uniform vec3 light_color;
uniform vec3 ambient;
uniform vec3 diffuse_color;
uniform vec3 specular_color;
uniform float shininess;
in vec3 v_position;
in vec3 v_normal;
out vec4 f_color;
void main() {
    vec3 N = normalize(v_normal);
    vec3 L = -light_dir;
    vec3 V = normalize(-v_position);
    vec3 H = normalize(L + V);
    float diff = max(dot(N, L), 0.0);
    float spec = diff > 0.0 ? pow(max(dot(N, H), 0.0), shininess) : 0.0;
    vec3 c = ambient * diffuse_color + diff * light_color * diffuse_color + spec * light_color * specular_color;
    f_color = vec4(c, 1.0);
}
"""


def rotation_y(angle: float) -> np.ndarray:
    """Row-vector rotation about +Y (p' = p @ R), as shadelab.rotation_y but in radians."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, -s, 0.0], [0.0, 1.0, 0.0, 0.0], [s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def user_look_at(eye, target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """The look-at a user writes in numpy (row-vector, right-handed)."""
    eye, target, up = np.asarray(eye, float), np.asarray(target, float), np.asarray(up, float)
    f = target - eye
    f = f / np.linalg.norm(f)
    s = np.cross(f, up)
    s = s / np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = s, u, -f
    m[3, :3] = -eye @ m[:3, :3]
    return m


def user_perspective(fov_y: float, aspect: float, near: float, far: float) -> np.ndarray:
    """The perspective a user writes in numpy (row-vector, OpenGL clip space)."""
    f = 1.0 / math.tan(math.radians(fov_y) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = -1.0
    m[3, 2] = 2.0 * far * near / (near - far)
    return m


def tiny_eye(i: int) -> tuple[float, float, float]:
    """The tiny case's camera in frame ``i``: an orbit of radius 3 at height 0.5."""
    a = i * TINY_ORBIT
    r = math.sqrt(9.0 - 0.25)
    return (r * math.sin(a), 0.5, r * math.cos(a))


class HandWritten:
    """The scene drawn by a hand-written moderngl program on ``ctx``; ``frame()`` draws the next frame.

    ``flavour``: ``"minimal"`` (:data:`MINIMAL_FS`) or ``"equivalent"``
    (shadelab's equation, :data:`shadelab.bench.RAW_LIT_FS`).  ``moving_camera``:
    the tiny case (look-at and perspective computed per frame).
    """

    def __init__(self, ctx: moderngl.Context, size: tuple[int, int], mesh: sl.Mesh, *, samples: int = 0,
                 flavour: str = "minimal", moving_camera: bool = False, shininess: float = SHININESS) -> None:
        self.ctx, self.size, self.samples, self.moving_camera = ctx, tuple(size), samples, moving_camera
        w, h = self.size
        self._objects: list[Any] = []
        keep = self._objects.append
        if samples:
            c = ctx.renderbuffer(self.size, 4, samples=samples)
            d = ctx.depth_renderbuffer(self.size, samples=samples)
            rc = ctx.texture(self.size, 4)
            self.fbo = ctx.framebuffer([c], d)
            self.resolve = ctx.framebuffer([rc])
            for o in (self.fbo, self.resolve, c, d, rc):
                keep(o)
        else:
            c = ctx.texture(self.size, 4)
            d = ctx.depth_texture(self.size)
            self.fbo = self.resolve = ctx.framebuffer([c], d)
            for o in (self.fbo, c, d):
                keep(o)
        if flavour == "minimal":
            prog = ctx.program(vertex_shader=MINIMAL_VS, fragment_shader=MINIMAL_FS)
            for name, value in (("light_color", (1.0, 1.0, 1.0)), ("ambient", (AMBIENT,) * 3),
                                ("diffuse_color", (1.0, 1.0, 1.0)), ("specular_color", (1.0, 1.0, 1.0)),
                                ("shininess", shininess)):
                prog[name].value = value
            self._names = ("model_view", "projection", "normal_matrix", "light_dir")
        elif flavour == "equivalent":
            src = raw_lit_fragment_shader({"has_dir": 1, "has_point": 0, "has_spot": 0})
            vs = MINIMAL_VS.replace("model_view", "world_view")
            prog = ctx.program(vertex_shader=vs, fragment_shader=src)
            for name, value in (("m_emissive", (0.0, 0.0, 0.0)), ("m_ambient", (1.0, 1.0, 1.0)),
                                ("m_diffuse", (1.0, 1.0, 1.0)), ("m_specular", (1.0, 1.0, 1.0)),
                                ("m_power", shininess), ("m_alpha", 1.0), ("ambient_light", (AMBIENT,) * 3),
                                ("d_amb", (0.0, 0.0, 0.0)), ("d_diff", (1.0, 1.0, 1.0)), ("d_spec", (1.0, 1.0, 1.0))):
                if name in prog:
                    prog[name].value = value
            self._names = ("world_view", "projection", "normal_matrix", "d_dir")
        else:
            raise ValueError(f"flavour: expected 'minimal' or 'equivalent', got {flavour!r}")
        self.program = prog
        self._u = [prog[n] for n in self._names]
        vbo = ctx.buffer(np.ascontiguousarray(mesh.positions, dtype=np.float32).tobytes())
        nbo = ctx.buffer(np.ascontiguousarray(mesh.normals, dtype=np.float32).tobytes())
        ibo = ctx.buffer(np.ascontiguousarray(mesh.indices, dtype=np.int32).tobytes())
        self.vao = ctx.vertex_array(prog, [(vbo, "3f", "in_position"), (nbo, "3f", "in_normal")], ibo)
        for o in (self.vao, prog, vbo, nbo, ibo):
            keep(o)
        self.view = user_look_at(EYE)
        self.projection = user_perspective(FOV_Y, w / h, NEAR, FAR)
        if not moving_camera:
            self._u[1].write(self.projection.astype("f4").tobytes())
        self.i = 0

    def frame(self) -> np.ndarray:
        """Draw frame ``self.i`` (then advance) and return it as a (H, W, 4) uint8 array, top row first."""
        ctx = self.ctx
        i = self.i
        self.i += 1
        model = rotation_y(i * STEP)
        if self.moving_camera:
            w, h = self.size
            view = user_look_at(tiny_eye(i))
            proj = user_perspective(FOV_Y, w / h, NEAR, FAR)
            self._u[1].write(proj.astype("f4").tobytes())
        else:
            view = self.view
        mv = model @ view
        u_mv, _, u_nm, u_l = self._u
        u_mv.write(mv.astype("f4").tobytes())
        u_nm.write(np.linalg.inv(mv[:3, :3]).T.astype("f4").tobytes())
        ld = np.asarray(LIGHT_DIR) @ view[:3, :3]
        u_l.write((ld / np.linalg.norm(ld)).astype("f4").tobytes())
        self.fbo.use()
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        ctx.cull_face = "back"
        self.fbo.clear(*CLEAR, depth=1.0)
        self.vao.render()
        if self.samples:
            ctx.copy_framebuffer(self.resolve, self.fbo)
        w, h = self.size
        return np.frombuffer(self.resolve.read(components=4), dtype=np.uint8).reshape(h, w, 4)[::-1]

    def release(self) -> None:
        if self._objects and self.ctx.fbo in (self.fbo, self.resolve):
            # moderngl rebinds ctx.fbo after every read: leave it on framebuffer 0, not a deleted one
            self.ctx.detect_framebuffer(0).use()
        for o in self._objects:
            o.release()
        self._objects.clear()


class Shadelab:
    """The same scene through ``shadelab.Renderer.render``; ``frame()`` draws the next frame."""

    def __init__(self, renderer: sl.Renderer, mesh: sl.Mesh, *, moving_camera: bool = False) -> None:
        self.r, self.mesh, self.moving_camera = renderer, mesh, moving_camera
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", cull="back")
        e.diffuse_color = (1.0, 1.0, 1.0)
        e.specular_color = (1.0, 1.0, 1.0)
        e.specular_power = SHININESS
        e.ambient_light_color = (AMBIENT,) * 3
        e.directional_light0 = sl.DirectionalLight(direction=LIGHT_DIR, diffuse_color=(1.0, 1.0, 1.0),
                                                   specular_color=(1.0, 1.0, 1.0), enabled=True)
        self.effect = e
        self.camera = sl.Camera(eye=EYE, fov_y=FOV_Y, near=NEAR, far=FAR)
        self.i = 0

    def frame(self) -> np.ndarray:
        i = self.i
        self.i += 1
        self.effect.world = rotation_y(i * STEP)
        cam = sl.Camera(eye=tiny_eye(i), fov_y=FOV_Y, near=NEAR, far=FAR) if self.moving_camera else self.camera
        return self.r.render(self.mesh, self.effect, camera=cam, clear_color=CLEAR).rgba


# ---------------------------------------------------------------------------
# the image check
# ---------------------------------------------------------------------------

def _erode(mask: np.ndarray, radius: int) -> np.ndarray:
    """Pixels whose (2 radius + 1)^2 neighbourhood is all in ``mask`` (outside the image counts as out)."""
    m = mask.copy()
    h, w = mask.shape
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            shifted = np.zeros_like(mask)
            ys, yd = (slice(dy, h), slice(0, h - dy)) if dy >= 0 else (slice(0, h + dy), slice(-dy, h))
            xs, xd = (slice(dx, w), slice(0, w - dx)) if dx >= 0 else (slice(0, w + dx), slice(-dx, w))
            shifted[yd, xd] = mask[ys, xs]
            m &= shifted
    return m


def _covered(img: np.ndarray) -> np.ndarray:
    return img[..., :3].max(axis=-1) > 0          # the background is black; the lit sphere never is (ambient)


def interior_mask(a: np.ndarray, b: np.ndarray, radius: int = 2) -> np.ndarray:
    """Pixels covered in both images (any channel of rgb > 0 on the black background) whose
    (2 radius + 1)^2 neighbourhood is covered too: the silhouette and its neighbours are left out."""
    return _erode(_covered(a) & _covered(b), radius)


def silhouette_ties(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pixels covered in one image and background in the other, next to background in both: a pixel
    centre exactly on a silhouette edge, which the rasteriser's fill rule gives to one side.  shadelab
    negates clip-space y, which mirrors the fill rule, so such ties may fall the other way."""
    ca, cb = _covered(a), _covered(b)
    near_outside = ~_erode(ca | cb, 1)
    return (ca ^ cb) & near_outside


def check_images(a: np.ndarray, b: np.ndarray, *, interior: bool = False, tolerance: int = TOLERANCE,
                 label: str = "images") -> dict[str, Any]:
    """Hold two uint8 (H, W, 4) images to each other within ``tolerance``/255 on every pixel
    (``interior``: on :func:`interior_mask` pixels only) but rasteriser ties on the silhouette
    (:func:`silhouette_ties`: at most 1e-4 of the covered pixels + 4, counted in the result).

    Returns max difference, pixels checked and pixels differing at all; raises
    :class:`ImageMismatch` when a checked pixel differs by more than ``tolerance``.
    """
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != np.uint8 or b.dtype != np.uint8:
        raise ImageMismatch(f"{label}: expected two uint8 images of one shape, got {a.dtype}{a.shape} "
                            f"and {b.dtype}{b.shape}")
    diff = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=-1)
    ties = silhouette_ties(a, b) if not interior else np.zeros(diff.shape, bool)   # MSAA: the silhouette is out
    if ties.sum() > 1e-4 * max(int((_covered(a) | _covered(b)).sum()), 1) + 4:
        raise ImageMismatch(f"{label}: {int(ties.sum())} pixels on the silhouette are covered in one image only: "
                            "more than rasteriser ties (1e-4 of the covered pixels, + 4)")
    mask = interior_mask(a, b) if interior else ~ties
    if interior and mask.sum() < 0.05 * mask.size:
        raise ImageMismatch(f"{label}: only {int(mask.sum())} interior pixels: the images do not show the scene")
    checked = diff[mask]
    worst = int(checked.max()) if checked.size else 0
    over = int((checked > tolerance).sum())
    res = {"max_diff": worst, "checked": int(checked.size), "differing": int((checked > 0).sum()),
           "over_tolerance": over, "interior": bool(interior), "silhouette_ties": int(ties.sum())}
    if over:
        ys, xs = np.nonzero(mask & (diff > tolerance))
        raise ImageMismatch(f"{label}: {over} of {checked.size} {'interior ' if interior else ''}pixels differ by "
                            f"more than {tolerance}/255 (worst {worst}/255, first at row {ys[0]}, column {xs[0]})")
    return res


def check_contenders(contenders: dict[str, Callable[[], np.ndarray]], reference: str, *, interior: bool,
                     label: str) -> dict[str, dict[str, Any]]:
    """Draw one frame with each contender (they advance together) and hold each to ``reference``."""
    images = {k: np.array(fn()) for k, fn in contenders.items()}
    ref = images[reference]
    covered = float((ref[..., :3].max(axis=-1) > 0).mean())
    if covered < 0.05:
        raise ImageMismatch(f"{label}: {reference} covers {covered:.1%} of the frame: it does not show the scene")
    return {k: check_images(images[k], images[reference], interior=interior, label=f"{label}: {k} vs {reference}")
            for k in images if k != reference}


# ---------------------------------------------------------------------------
# one case
# ---------------------------------------------------------------------------

def interleave(contenders: dict[str, Callable[[], Any]], frames: int = 30,
               warmup: int = 5) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Call each contender ``frames`` times, interleaved A B C A B C ..., after ``warmup`` rounds.

    Returns (wall ms, process CPU ms) per call per contender.  The CPU time counts every
    thread of the process (llvmpipe's rasteriser threads too) and is far less disturbed by
    other load on a shared machine than the wall time; each call is synchronous (a readback).
    """
    for _ in range(warmup):
        for fn in contenders.values():
            fn()
    wall: dict[str, list[float]] = {k: [] for k in contenders}
    cpu: dict[str, list[float]] = {k: [] for k in contenders}
    pc, pt = time.perf_counter, time.process_time
    for _ in range(frames):
        for k, fn in contenders.items():
            t0, c0 = pc(), pt()
            fn()
            c1, t1 = pt(), pc()
            wall[k].append((t1 - t0) * 1e3)
            cpu[k].append((c1 - c0) * 1e3)
    return wall, cpu


SHADELAB, MINIMAL, EQUIVALENT = "shadelab", "minimal", "shadelab's equation, hand-written"


def run_case(renderer: sl.Renderer, mesh: sl.Mesh, *, frames: int, warmup: int, moving_camera: bool = False,
             label: str = "") -> dict[str, Any]:
    """Check the images, then time the three contenders interleaved on ``renderer``'s context."""
    size, samples = renderer.size, renderer.target.samples
    sl_c = Shadelab(renderer, mesh, moving_camera=moving_camera)
    raws = {MINIMAL: HandWritten(renderer.ctx, size, mesh, samples=samples, moving_camera=moving_camera),
            EQUIVALENT: HandWritten(renderer.ctx, size, mesh, samples=samples, moving_camera=moving_camera,
                                    flavour="equivalent")}
    contenders: dict[str, Callable[[], np.ndarray]] = {SHADELAB: sl_c.frame, **{k: v.frame for k, v in raws.items()}}
    try:
        before = check_contenders(contenders, MINIMAL, interior=bool(samples), label=f"{label} before timing")
        compiles = renderer.programs.compiles
        times, cpu = interleave(contenders, frames=frames, warmup=warmup)
        new_compiles = renderer.programs.compiles - compiles
        after = check_contenders(contenders, MINIMAL, interior=bool(samples), label=f"{label} after timing")
    finally:
        for v in raws.values():
            v.release()
    stats = {k: summarize(v) for k, v in times.items()}
    cstats = {k: summarize(v) for k, v in cpu.items()}
    base = stats[MINIMAL]["median"]
    cbase = cstats[MINIMAL]["median"]
    return {"label": label, "size": list(size), "samples": samples, "triangles": mesh.n_triangles,
            "moving_camera": moving_camera, "ms": stats, "cpu_ms": cstats,
            "ratios": {k: s["median"] / base for k, s in stats.items()},
            "cpu_ratios": {k: s["median"] / cbase if cbase > 0 else float("nan") for k, s in cstats.items()},
            "over_minimal_us": (stats[SHADELAB]["median"] - base) * 1e3,
            "check_before": before, "check_after": after,
            "compiles_during_timing": new_compiles, "program_cache_hits": frames + warmup,
            "variant": str(sl_c.effect.variant)}


def run(spheres=("1k", "20k", "300k"), sizes=SIZES, samples=(0, 4), frames=30, warmup=5, tiny=True,
        tiny_frames=300, context=None, progress=print) -> dict[str, Any]:
    """Every case; returns the results dict (``cases`` in table order)."""
    meshes = {name: sl.uv_sphere(*SPHERES[name]) for name in spheres}
    results: dict[str, Any] = {"cases": [], "frames": frames, "warmup": warmup, "tiny_frames": tiny_frames}
    for size in sizes:
        for s in samples:
            r = sl.Renderer(tuple(size), samples=s, context=context)
            try:
                if "machine" not in results:
                    results["machine"] = machine_info(r)
                for name in spheres:
                    label = f"{name} sphere {size[0]}x{size[1]}{' MSAA 4x' if s else ''}"
                    t0 = time.perf_counter()
                    res = run_case(r, meshes[name], frames=frames, warmup=warmup, label=label)
                    res["sphere"] = name
                    results["cases"].append(res)
                    progress(f"  {label}: {format_ratios(res)} ({time.perf_counter() - t0:.0f} s)")
            finally:
                r.release()
    if tiny:
        r = sl.Renderer(TINY["size"], context=context)
        try:
            if "machine" not in results:
                results["machine"] = machine_info(r)
            label = "tiny 32x32, 960 tris, world + camera moving"
            res = run_case(r, sl.uv_sphere(*TINY["sphere"]), frames=tiny_frames, warmup=max(warmup, 20),
                           moving_camera=True, label=label)
            res["sphere"] = "960"
            results["cases"].append(res)
            progress(f"  {label}: {format_ratios(res)}")
        finally:
            r.release()
    return results


def format_ratios(res: dict[str, Any]) -> str:
    ms = res["ms"]
    return (f"shadelab {ms[SHADELAB]['median']:.3f} ms / minimal {ms[MINIMAL]['median']:.3f} ms = "
            f"{res['ratios'][SHADELAB]:.2f}x (CPU {res['cpu_ratios'][SHADELAB]:.2f}x); "
            f"equivalent {res['ratios'][EQUIVALENT]:.2f}x (CPU {res['cpu_ratios'][EQUIVALENT]:.2f}x); "
            f"max diff {max(c['max_diff'] for c in res['check_before'].values())}/255")


def markdown(results: dict[str, Any]) -> str:
    lines = ["| case | shadelab ms | minimal ms | shadelab / minimal (wall; CPU) "
             "| shadelab's equation, hand-written / minimal (wall; CPU) "
             "| shadelab - minimal (wall) | max diff (pixels checked) |",
             "|---|---|---|---|---|---|---|"]
    for c in results["cases"]:
        ms = c["ms"]
        chk = c["check_before"][SHADELAB]
        lines.append(f"| {c['label']} | {ms[SHADELAB]['median']:.3f} | {ms[MINIMAL]['median']:.3f} | "
                     f"**{c['ratios'][SHADELAB]:.2f}x**; {c['cpu_ratios'][SHADELAB]:.2f}x | "
                     f"{c['ratios'][EQUIVALENT]:.2f}x; {c['cpu_ratios'][EQUIVALENT]:.2f}x | "
                     f"{c['over_minimal_us']:+.0f} us | {chk['max_diff']}/255 ({chk['checked']}"
                     f"{' interior' if chk['interior'] else ''}) |")
    return "\n".join(lines)


def _parse_sizes(text: str) -> list[tuple[int, int]]:
    out = []
    for t in text.split(","):
        w, _, h = t.lower().partition("x")
        out.append((int(w), int(h or w)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke test: 1k sphere, 512x512, 5 frames, tiny 50 frames")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--tiny-frames", type=int, default=300)
    ap.add_argument("--spheres", default="1k,20k,300k", help=f"any of {', '.join(SPHERES)}")
    ap.add_argument("--sizes", default="512,1920x1080")
    ap.add_argument("--samples", default="0,4")
    ap.add_argument("--no-tiny", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results"))
    a = ap.parse_args(argv)
    spheres = [s for s in a.spheres.split(",") if s]
    for s in spheres:
        if s not in SPHERES:
            ap.error(f"--spheres: expected names from {', '.join(SPHERES)}, got {s!r}")
    kw = dict(spheres=spheres, sizes=_parse_sizes(a.sizes), samples=[int(s) for s in a.samples.split(",")],
              frames=a.frames, warmup=a.warmup, tiny=not a.no_tiny, tiny_frames=a.tiny_frames)
    if a.quick:
        kw.update(spheres=["1k"], sizes=[(512, 512)], frames=5, warmup=2, tiny_frames=50)
    t0 = time.perf_counter()
    res = run(**kw)
    res["seconds"] = time.perf_counter() - t0
    res["command"] = " ".join(["bench/bench_minimal.py", *(argv if argv is not None else sys.argv[1:])])
    print(markdown(res))
    m = res["machine"]
    print(f"\n{m.get('cpu')}, {m.get('cores')} cores; {m.get('gl_renderer')}; {res['seconds']:.0f} s; "
          f"compiles during timing: {sum(c['compiles_during_timing'] for c in res['cases'])}")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"minimal-{time.strftime('%Y%m%d-%H%M%S')}.json"
    write_json(res, path)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
