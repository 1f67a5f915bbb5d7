"""``shadelab bench``: speed against error, the Pareto frontier and an advisor.

Everything here is measured in ONE process: shadelab renders a configuration
(scene x shading x tessellation x MSAA x resolution x target dtype) and a
hand-written raw moderngl baseline renders the same scene with a per-pixel
shader into an equivalent framebuffer, so every time is also a ratio.

Figures per configuration (see ``docs/BENCHMARKS.md``):

* ``ms``: median / min / max milliseconds per frame *with readback* over
  ``frames`` frames after ``warmup`` frames, shadelab and raw interleaved
  (ABAB) to cancel drift;
* ``first_frame``: context / compile / upload / first draw / read, ms;
* ``memory``: tracemalloc peak of one frame (Python + numpy) and the process'
  peak RSS;
* ``error``: max abs, RMSE, PSNR and the fraction of interior pixels over
  1/255 and 8/255 against the exact surface (``shadelab.reference``) when it
  is available, else ``None`` (or, with ``--proxy-error``, against the finest
  per-pixel float render, labelled as a proxy), plus ``flip`` (FLIP mean on the
  same interior pixels, ``shadelab.compare.flip_mean``) when the optional
  ``flip-evaluator`` package (the ``metrics`` extra) is importable.

On Mesa llvmpipe every time is a CPU time: absolute numbers mean something
only on a GPU; the ratios are what to read.

The heavy optional parts (matplotlib for the plot, tqdm for a progress bar)
are imported lazily; the core needs only numpy and moderngl.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import statistics
import sys
import time
import tracemalloc
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence, cast

import numpy as np

from .formats import U1, pixel_format

__all__ = [
    "main",
    "advise",
    "pareto_front",
    "summarize",
    "interleave",
    "machine_info",
    "RawScene",
    "Scene",
    "SCENES",
    "image_error",
    "flip_available",
    "flip_error",
    "write_json",
    "write_markdown",
    "markdown_table",
    "run_bench",
]

RESOLUTIONS = {"256": (256, 256), "512": (512, 512), "1080p": (1920, 1080)}
SHADINGS = ("flat", "gouraud", "phong")


# ---------------------------------------------------------------------------
# statistics and timing
# ---------------------------------------------------------------------------

def summarize(ms: Sequence[float]) -> dict[str, float]:
    """Median / min / max / n of a list of milliseconds."""
    ms = list(ms)
    if not ms:
        return {"median": float("nan"), "min": float("nan"), "max": float("nan"), "n": 0}
    return {"median": float(statistics.median(ms)), "min": float(min(ms)), "max": float(max(ms)), "n": len(ms)}


def interleave(contenders: dict[str, Callable[[], Any]], frames: int = 30, warmup: int = 5) -> dict[str, list[float]]:
    """Time each callable ``frames`` times, interleaved A B C A B C ..., after ``warmup`` rounds.

    Returns milliseconds per call per contender.  Each call must be
    synchronous (a readback is), so wall time is the frame time.
    """
    for _ in range(warmup):
        for fn in contenders.values():
            fn()
    out: dict[str, list[float]] = {k: [] for k in contenders}
    pc = time.perf_counter
    for _ in range(frames):
        for k, fn in contenders.items():
            t0 = pc()
            fn()
            out[k].append((pc() - t0) * 1e3)
    return out


def machine_info(renderer: Any = None) -> dict[str, Any]:
    """CPU, cores, OS, Python / numpy / moderngl versions and (with a renderer) the GL strings."""
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info: dict[str, Any] = {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    try:
        import moderngl

        info["moderngl"] = moderngl.__version__  # type: ignore[attr-defined]  # not in moderngl's stubs
    except Exception:  # pragma: no cover
        pass
    try:
        from . import __version__

        info["shadelab"] = __version__
    except Exception:  # pragma: no cover
        pass
    if renderer is not None:
        ci = renderer.context.info
        info.update(backend=renderer.context.backend, gl_vendor=ci.vendor, gl_renderer=ci.renderer,
                    gl_version=ci.version, software=getattr(ci, "is_software", None))
    return info


# ---------------------------------------------------------------------------
# the raw moderngl baseline: hand-written GLSL 330, no shadelab involved
# ---------------------------------------------------------------------------

RAW_UNLIT_VS = """#version 330 core
uniform mat4 world_view;
uniform mat4 projection;
uniform vec4 tint;
in vec3 in_position;
in vec4 in_color;
out vec4 v_color;
void main() {
    gl_Position = projection * (world_view * vec4(in_position, 1.0));
    v_color = tint * in_color;
}
"""

RAW_UNLIT_FS = """#version 330 core
in vec4 v_color;
out vec4 f_color;
void main() { f_color = v_color; }
"""

RAW_LIT_VS = """#version 330 core
uniform mat4 world_view;
uniform mat4 projection;
uniform mat3 normal_matrix;
in vec3 in_position;
in vec3 in_normal;
out vec3 v_position;
out vec3 v_normal;
void main() {
    vec4 P = world_view * vec4(in_position, 1.0);
    gl_Position = projection * P;
    v_position = P.xyz;
    v_normal = normal_matrix * in_normal;
}
"""

# Per-pixel Blinn-Phong with a local viewer, in view space; the light set is
# fixed per scene by three constants (a hand-written shader per scene).
RAW_LIT_FS = """#version 330 core
#define HAS_DIR {has_dir}
#define HAS_POINT {has_point}
#define HAS_SPOT {has_spot}
uniform vec3 m_emissive, m_ambient, m_diffuse, m_specular;
uniform float m_power, m_alpha;
uniform vec3 ambient_light;
#if HAS_DIR
uniform vec3 d_dir, d_amb, d_diff, d_spec;
#endif
#if HAS_POINT
uniform vec3 p_pos, p_amb, p_diff, p_spec, p_att;
#endif
#if HAS_SPOT
uniform vec3 s_pos, s_dir, s_amb, s_diff, s_spec, s_att;
uniform float s_cos_cutoff, s_exponent;
#endif
in vec3 v_position;
in vec3 v_normal;
out vec4 f_color;
vec3 light(vec3 N, vec3 L, vec3 V, vec3 la, vec3 ld, vec3 ls) {
    float nl = dot(N, L);
    vec3 c = la * m_ambient + max(nl, 0.0) * ld * m_diffuse;
    if (nl > 0.0) c += pow(max(dot(N, normalize(L + V)), 0.0), m_power) * ls * m_specular;
    return c;
}
void main() {
    vec3 N = normalize(v_normal);
    vec3 V = normalize(-v_position);
    vec3 c = m_emissive + ambient_light * m_ambient;
#if HAS_DIR
    c += light(N, -d_dir, V, d_amb, d_diff, d_spec);
#endif
#if HAS_POINT
    {
        vec3 t = p_pos - v_position; float d = length(t);
        c += light(N, t / d, V, p_amb, p_diff, p_spec) / (p_att.x + p_att.y * d + p_att.z * d * d);
    }
#endif
#if HAS_SPOT
    {
        vec3 t = s_pos - v_position; float d = length(t); vec3 L = t / d;
        float cs = dot(-L, s_dir);
        if (cs >= s_cos_cutoff)
            c += light(N, L, V, s_amb, s_diff, s_spec) * pow(cs, s_exponent)
                 / (s_att.x + s_att.y * d + s_att.z * d * d);
    }
#endif
    f_color = vec4(c, m_alpha);
}
"""


def _raw_fs(has: dict[str, int]) -> str:
    src = RAW_LIT_FS
    for k, v in has.items():
        src = src.replace("{" + k + "}", str(v))
    return src


def _f4(a: Any) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float32).tobytes()


class RawScene:
    """The same scene drawn by hand with moderngl: own FBO, VAO, uniforms uploaded once.

    ``frame()`` = use fbo, viewport, depth test, clear, draw, ``fbo.read_into``
    a reused buffer, ``np.copyto`` flipped into a reused output (the work
    :meth:`shadelab.Renderer.render` does per frame).
    """

    def __init__(self, ctx: Any, size: tuple[int, int], mesh: Any, *, world: Any, view: Any, projection: Any,
                 lit: bool = True, material: dict | None = None, ambient_light=(0.0, 0.0, 0.0),
                 dir_light: dict | None = None, point_light: dict | None = None, spot_light: dict | None = None,
                 tint=(1.0, 1.0, 1.0, 1.0), samples: int = 0, dtype: str = "u1",
                 clear_color=(0.0, 0.0, 0.0, 0.0)) -> None:
        import moderngl

        self.ctx = ctx
        self.size = tuple(size)
        self.clear_color = tuple(clear_color)
        w, h = self.size
        fmt = pixel_format(dtype)
        gl_dtype = fmt.readback_gl_dtype
        self._read_dtype = gl_dtype
        self._objects: list[Any] = []
        if samples:
            c = ctx.renderbuffer(self.size, 4, samples=samples, dtype=gl_dtype)
            d = ctx.depth_renderbuffer(self.size, samples=samples)
            self.fbo = ctx.framebuffer([c], d)
            rc = ctx.texture(self.size, 4, dtype=gl_dtype)
            rd = ctx.depth_texture(self.size)
            self.resolve_fbo = ctx.framebuffer([rc], rd)
            self._objects += [self.fbo, c, d, self.resolve_fbo, rc, rd]
        else:
            c = ctx.texture(self.size, 4, dtype=gl_dtype)
            d = ctx.depth_texture(self.size)
            self.fbo = self.resolve_fbo = ctx.framebuffer([c], d)
            self._objects += [self.fbo, c, d]
        self.samples = samples
        npd = fmt.readback
        self.scratch = np.empty((h, w, 4), dtype=npd)
        self.out = np.empty((h, w, 4), dtype=npd)

        world = np.asarray(world, dtype=np.float64)
        view = np.asarray(view, dtype=np.float64)
        wv = world @ view
        if lit:
            has = {"has_dir": int(dir_light is not None), "has_point": int(point_light is not None),
                   "has_spot": int(spot_light is not None)}
            prog = ctx.program(vertex_shader=RAW_LIT_VS, fragment_shader=_raw_fs(has))
            u = {"world_view": _f4(wv), "projection": _f4(projection),
                 "normal_matrix": _f4(np.linalg.inv(wv[:3, :3]).T)}
            m = material or {}
            diff = m.get("diffuse", (1.0, 1.0, 1.0))
            u.update(m_emissive=_f4(m.get("emissive", (0, 0, 0))), m_ambient=_f4(m.get("ambient") or diff),
                     m_diffuse=_f4(diff), m_specular=_f4(m.get("specular", (1, 1, 1))),
                     m_power=_f4([m.get("power", 16.0)]), m_alpha=_f4([m.get("alpha", 1.0)]),
                     ambient_light=_f4(ambient_light))

            def vdir(v):
                v = np.asarray(v, dtype=np.float64) @ view[:3, :3]
                return v / np.linalg.norm(v)

            def vpos(p):
                return (np.append(np.asarray(p, dtype=np.float64), 1.0) @ view)[:3]

            for pre, L in (("d_", dir_light), ("p_", point_light), ("s_", spot_light)):
                if L is None:
                    continue
                u[pre + "amb"] = _f4(L.get("ambient", (0, 0, 0)))
                u[pre + "diff"] = _f4(L.get("diffuse", (1, 1, 1)))
                u[pre + "spec"] = _f4(L.get("specular", (1, 1, 1)))
                if pre == "d_":
                    u["d_dir"] = _f4(vdir(L["direction"]))
                else:
                    u[pre + "pos"] = _f4(vpos(L["position"]))
                    u[pre + "att"] = _f4(L.get("attenuation", (1, 0, 0)))
                if pre == "s_":
                    u["s_dir"] = _f4(vdir(L["direction"]))
                    u["s_cos_cutoff"] = _f4([math.cos(math.radians(L.get("cutoff", 45.0)))])
                    u["s_exponent"] = _f4([L.get("exponent", 0.0)])
            content = [(ctx.buffer(_f4(mesh.positions)), "3f", "in_position"),
                       (ctx.buffer(_f4(mesh.normals)), "3f", "in_normal")]
        else:
            prog = ctx.program(vertex_shader=RAW_UNLIT_VS, fragment_shader=RAW_UNLIT_FS)
            u = {"world_view": _f4(wv), "projection": _f4(projection), "tint": _f4(tint)}
            colors = mesh.colors if mesh.colors is not None else np.ones((len(mesh.positions), 4))
            if colors.shape[1] == 3:
                colors = np.concatenate([colors, np.ones((len(colors), 1))], axis=1)
            content = [(ctx.buffer(_f4(mesh.positions)), "3f", "in_position"),
                       (ctx.buffer(_f4(colors)), "4f", "in_color")]
        for name, data in u.items():       # uploaded once
            if name in prog:
                prog[name].write(data)
        ibo = ctx.buffer(np.ascontiguousarray(mesh.indices, dtype=np.int32).tobytes())
        self.vao = ctx.vertex_array(prog, content, ibo, mode=moderngl.TRIANGLES)
        self.program = prog
        self._objects += [self.vao, prog, ibo] + [c[0] for c in content]
        self._depth_test = moderngl.DEPTH_TEST

    def frame(self) -> np.ndarray:
        """Draw and read back one frame into ``self.out`` (top row first), which it returns."""
        ctx = self.ctx
        self.fbo.use()
        ctx.viewport = (0, 0, *self.size)
        ctx.enable_only(self._depth_test)
        self.fbo.clear(*self.clear_color, depth=1.0)
        self.vao.render()
        if self.samples:
            ctx.copy_framebuffer(self.resolve_fbo, self.fbo)
        self.resolve_fbo.read_into(self.scratch, components=4, dtype=self._read_dtype)
        np.copyto(self.out, self.scratch[::-1])
        return self.out

    def release(self) -> None:
        """Release every GL object this baseline made."""
        for o in self._objects:
            o.release()
        self._objects.clear()


# ---------------------------------------------------------------------------
# standard scenes
# ---------------------------------------------------------------------------

@dataclass
class Scene:
    """A benchmark scene: geometry per tessellation level, an effect per shading, and its raw twin."""

    name: str
    title: str
    lit: bool
    levels: tuple[Any, ...]                      # argument(s) of make_mesh per level
    make_mesh: Callable[[Any], Any]
    eye: tuple[float, float, float] = (0.0, 0.0, 3.0)
    material: dict = field(default_factory=dict)
    ambient_light: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dir_light: dict | None = None
    point_light: dict | None = None
    spot_light: dict | None = None
    analytic: str | None = None                  # name of the reference's analytic scene, if any
    shadings: tuple[str, ...] = SHADINGS

    def camera(self):
        """The scene's perspective camera (40 degrees, looking at the origin from ``eye``)."""
        from .camera import Camera

        return Camera(eye=self.eye, fov_y=40.0, near=0.5, far=20.0)

    def effect(self, shading: str):
        """A :class:`~shadelab.BasicEffect` with the scene's material and lights, shaded per ``shading``."""
        from .effects import BasicEffect
        from .lights import DirectionalLight, PointLight, SpotLight

        if not self.lit:
            return BasicEffect(vertex_color_enabled=True, shading="flat" if shading == "flat" else "gouraud")
        m = self.material
        e = BasicEffect(lighting_enabled=True, shading=shading)
        e.diffuse_color = m.get("diffuse", (1.0, 1.0, 1.0))
        e.specular_color = m.get("specular", (1.0, 1.0, 1.0))
        e.specular_power = m.get("power", 16.0)
        e.emissive_color = m.get("emissive", (0.0, 0.0, 0.0))
        e.ambient_light_color = self.ambient_light
        if self.dir_light is not None:
            L = self.dir_light
            e.directional_light0 = DirectionalLight(direction=L["direction"], diffuse_color=L.get("diffuse", (1, 1, 1)),
                                                    specular_color=L.get("specular", (1, 1, 1)), enabled=True)
        else:
            e.directional_light0.enabled = False
        if self.point_light is not None:
            L = self.point_light
            e.point_lights = [PointLight(position=L["position"], diffuse_color=L.get("diffuse", (1, 1, 1)),
                                         specular_color=L.get("specular", (1, 1, 1)),
                                         attenuation=L.get("attenuation", (1, 0, 0)))]
        if self.spot_light is not None:
            L = self.spot_light
            e.spot_lights = [SpotLight(position=L["position"], direction=L["direction"],
                                       diffuse_color=L.get("diffuse", (1, 1, 1)),
                                       specular_color=L.get("specular", (1, 1, 1)),
                                       attenuation=L.get("attenuation", (1, 0, 0)), cutoff=L.get("cutoff", 45.0),
                                       exponent=L.get("exponent", 0.0))]
        return e

    def raw(self, ctx: Any, size: tuple[int, int], mesh: Any, samples: int = 0, dtype: str = "u1",
            clear_color=(0.0, 0.0, 0.0, 0.0)) -> RawScene:
        """The hand-written moderngl twin of this scene on ``ctx``, drawing ``mesh``."""
        cam = self.camera()
        return RawScene(ctx, size, mesh, world=np.eye(4), view=cam.view,
                        projection=cam.projection_for(size[0] / size[1]),
                        lit=self.lit, material=self.material, ambient_light=self.ambient_light,
                        dir_light=self.dir_light, point_light=self.point_light, spot_light=self.spot_light,
                        samples=samples, dtype=dtype, clear_color=clear_color)


def _sphere(level):
    from .primitives import uv_sphere

    stacks, slices = level
    return uv_sphere(stacks=stacks, slices=slices)


def _plane(segments):
    from .primitives import plane

    return plane(size=4.0, segments=segments)


def _cube(_level):
    from .primitives import color_cube

    return color_cube()


#: uv-sphere (stacks, slices): 48, 224, 960, 3968, 16128, 65024, 261632, 1046528 triangles
SPHERE_LEVELS = ((4, 8), (8, 16), (16, 32), (32, 64), (64, 128), (128, 256), (256, 512), (512, 1024))
#: plane segments: 8, 128, 2048, 32768, 524288 triangles
PLANE_LEVELS = (2, 8, 32, 128, 512)

SCENES: dict[str, Scene] = {s.name: s for s in (
    Scene("sphere", "lit sphere, one directional light", True, SPHERE_LEVELS, _sphere,
          material={"diffuse": (0.8, 0.3, 0.2), "specular": (0.5, 0.5, 0.5), "power": 16.0},
          ambient_light=(0.1, 0.1, 0.1),
          dir_light={"direction": (-0.5, -0.7, -0.5), "diffuse": (1, 1, 1), "specular": (1, 1, 1)},
          analytic="sphere"),
    Scene("point_spot", "sphere under a point and a spot light", True, SPHERE_LEVELS, _sphere,
          material={"diffuse": (0.3, 0.6, 0.9), "specular": (0.6, 0.6, 0.6), "power": 32.0},
          ambient_light=(0.05, 0.05, 0.05),
          point_light={"position": (2.0, 2.0, 2.0), "diffuse": (1.0, 0.9, 0.8), "specular": (1, 1, 1),
                       "attenuation": (1.0, 0.1, 0.02)},
          spot_light={"position": (-2.0, 1.0, 2.5), "direction": (0.6, -0.3, -0.75), "diffuse": (0.8, 0.8, 1.0),
                      "specular": (1, 1, 1), "attenuation": (1.0, 0.0, 0.01), "cutoff": 30.0, "exponent": 8.0},
          analytic="sphere"),
    Scene("highlight", "high-shininess highlight (p = 256)", True, SPHERE_LEVELS, _sphere,
          material={"diffuse": (0.2, 0.2, 0.25), "specular": (1.0, 1.0, 1.0), "power": 256.0},
          ambient_light=(0.05, 0.05, 0.05),
          dir_light={"direction": (-0.3, -0.4, -1.0), "diffuse": (0.8, 0.8, 0.8), "specular": (1, 1, 1)},
          analytic="sphere"),
    Scene("colorcube", "the colour cube (unlit vertex colours)", False, (None,), _cube, eye=(3.0, 2.5, 4.0),
          shadings=("flat", "gouraud")),
    Scene("plane_point", "plane under a close point light", True, PLANE_LEVELS, _plane, eye=(0.0, -2.5, 2.5),
          material={"diffuse": (0.7, 0.7, 0.7), "specular": (0.8, 0.8, 0.8), "power": 64.0},
          point_light={"position": (0.2, 0.3, 0.35), "diffuse": (1, 1, 1), "specular": (1, 1, 1),
                       "attenuation": (1.0, 0.0, 1.0)},
          analytic="plane"),
)}


def n_triangles(scene: Scene, level: Any) -> int:
    if scene.make_mesh is _sphere:
        return 2 * level[1] * (level[0] - 1)
    if scene.make_mesh is _plane:
        return 2 * level * level
    return 12


# ---------------------------------------------------------------------------
# error figures
# ---------------------------------------------------------------------------

def _interior(mask: np.ndarray, margin: int = 2) -> np.ndarray:
    """Pixels of ``mask`` whose (2 margin + 1)^2 neighbourhood is all inside (edges excluded)."""
    m = mask.copy()
    for _ in range(margin):
        e = m.copy()
        e[1:, :] &= m[:-1, :]
        e[:-1, :] &= m[1:, :]
        e[:, 1:] &= m[:, :-1]
        e[:, :-1] &= m[:, 1:]
        e[0, :] = e[-1, :] = False
        e[:, 0] = e[:, -1] = False
        m = e
    return m


def _interior_mask(ref: np.ndarray, mask: np.ndarray | None) -> np.ndarray | None:
    """The interior of ``mask`` (default: where ``ref`` alpha > 0.5), or None when it is empty."""
    if mask is None:
        alpha = ref[..., 3].astype(np.float64) / (255.0 if ref.dtype == np.uint8 else 1.0)
        mask = alpha > 0.5
    inner = _interior(np.asarray(mask, dtype=bool))
    return inner if inner.any() else None


def image_error(img: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None) -> dict[str, float] | None:
    """Error of ``img`` against ``ref`` (RGB in [0,1]; uint8 is divided by 255) on interior pixels.

    ``mask`` (H, W) bool selects the surface; default: where ``ref`` alpha > 0.5.
    Returns max_abs, rmse, psnr (dB, against a peak of 1), frac_over_1 (of 1/255)
    and frac_over_8 (of 8/255), per-pixel error = max over RGB, and n_pixels.
    """
    inner = _interior_mask(ref, mask)
    if inner is None:
        return None
    a = img[..., :3].astype(np.float64) / (255.0 if img.dtype == np.uint8 else 1.0)
    b = ref[..., :3].astype(np.float64) / (255.0 if ref.dtype == np.uint8 else 1.0)
    d = np.abs(np.clip(a, 0, 1) - np.clip(b, 0, 1))[inner]
    per_px = d.max(axis=1)
    rmse = float(np.sqrt(np.mean(d * d)))
    return {
        "max_abs": float(d.max()),
        "rmse": rmse,
        "psnr": float("inf") if rmse == 0 else float(20 * math.log10(1.0 / rmse)),
        "frac_over_1": float(np.mean(per_px > 1 / 255 + 1e-12)),
        "frac_over_8": float(np.mean(per_px > 8 / 255 + 1e-12)),
        "n_pixels": int(inner.sum()),
    }


def flip_available() -> bool:
    """Whether FLIP mean can be computed: the optional ``flip-evaluator`` package is importable."""
    try:
        import flip_evaluator  # noqa: F401
    except Exception:
        return False
    return True


FLIP_MISSING_NOTE = ("FLIP mean not computed: the flip-evaluator package is not installed "
                     "(pip install 'shadelab[metrics]'); no flip column")


def flip_error(img: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None) -> float | None:
    """FLIP mean of ``img`` against ``ref`` over the interior pixels :func:`image_error` uses.

    FLIP itself is evaluated on the whole image (it is a spatial metric) and its
    per-pixel map averaged over the interior mask.  LDR: values clipped to
    [0, 1] and read as sRGB-encoded, as a viewer shows the bytes
    (:func:`shadelab.compare.flip_mean` defaults).  Returns None when nothing
    is covered; raises ImportError without ``flip-evaluator``.
    """
    from .compare import flip_mean

    inner = _interior_mask(ref, mask)
    if inner is None:
        return None
    return float(flip_mean(ref[..., :3], img[..., :3], inner))


def _reference_image(scene: Scene, size: tuple[int, int]) -> tuple[np.ndarray | None, str]:
    """The exact surface from ``shadelab.reference.render_analytic`` (float64 RGBA, alpha = coverage).

    Or (None, why not).
    """
    if scene.analytic is None:
        return None, "no analytic form (unlit scene)"
    try:
        from . import reference  # type: ignore[attr-defined]

        surfaces = {"sphere": lambda: reference.analytic_sphere((0.0, 0.0, 0.0), 1.0),
                    "plane": lambda: reference.analytic_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (2.0, 2.0))}
        surf = surfaces[scene.analytic]()
        out = reference.render_analytic(surf, scene.effect("phong"), cast("tuple[int, int]", tuple(size)),
                                        camera=scene.camera(), clear_color=(0.0, 0.0, 0.0, 0.0), dtype="f4")
    except Exception as exc:
        msg = str(exc).splitlines()[0] if str(exc) else ""
        return None, f"shadelab.reference unavailable or failed ({type(exc).__name__}: {msg})"
    rgba = np.array(out.rgba, dtype=np.float64)
    rgba[..., 3] = np.asarray(out.coverage, dtype=np.float64)
    return rgba, "exact surface: shadelab.reference.render_analytic (float64 ray cast), interior pixels"


# ---------------------------------------------------------------------------
# Pareto frontier and advisor
# ---------------------------------------------------------------------------

def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points not dominated in (time, error), both minimised, sorted by time.

    A point is on the frontier if no other point is at least as fast and at
    least as accurate and strictly better in one; of exact duplicates the
    first is kept.  Points with a NaN/None coordinate are ignored.
    """
    ok = [i for i, (t, e) in enumerate(points)
          if t is not None and e is not None and not (math.isnan(t) or math.isnan(e))]
    ok.sort(key=lambda i: (points[i][0], points[i][1], i))
    front: list[int] = []
    best = math.inf
    for i in ok:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def _err(rec: dict, metric: str) -> float | None:
    err = rec.get("error")
    if not err:
        return None
    v = err.get(metric)
    return None if v is None else float(v)


def advise(results: Any, max_error: float, metric: str = "rmse") -> list[dict[str, Any]]:
    """The fastest measured configuration with ``error[metric] <= max_error``, per scene and size.

    ``results`` is the JSON dict of :func:`run_bench` (or its ``"configs"``
    list).  Each answer also names the naive per-pixel baseline at that
    budget: Phong shading, no MSAA, an RGBA8 target at the same size and the
    coarsest tessellation that meets the budget, and the speed-up
    ``baseline_ms / advised_ms``.  A scene/size with no configuration under
    the budget gets ``config: None``.
    """
    configs = results["configs"] if isinstance(results, dict) else list(results)
    groups: dict[tuple[str, tuple[int, int]], list[dict]] = {}
    for rec in configs:
        groups.setdefault((rec["scene"], tuple(rec["size"])), []).append(rec)
    out = []
    for (scene, size), recs in groups.items():
        ok = [r for r in recs if _err(r, metric) is not None and cast(float, _err(r, metric)) <= max_error]
        ans: dict[str, Any] = {"scene": scene, "size": list(size), "metric": metric, "max_error": max_error,
                               "config": None, "baseline": None, "speedup": None}
        if not any(_err(r, metric) is not None for r in recs):
            ans["note"] = "no error figures for this scene"
        if ok:
            best = min(ok, key=lambda r: (r["ms"]["median"], _err(r, metric)))
            ans["config"] = best
            naive = [r for r in ok if r["shading"] == "phong" and r["samples"] == 0 and pixel_format(r["dtype"]) is U1]
            if naive:
                base = min(naive, key=lambda r: (r["triangles"], r["ms"]["median"]))
                ans["baseline"] = base
                ans["speedup"] = base["ms"]["median"] / best["ms"]["median"]
            else:
                ans["note"] = "no per-pixel (phong, samples 0, u1) configuration meets the budget"
        out.append(ans)
    return out


def _config_label(r: dict) -> str:
    w, h = r["size"]
    return f"{r['shading']} {r['triangles']} tris, {w}x{h}, msaa {r['samples']}, {r['dtype']}"


def format_advice(answers: list[dict]) -> str:
    lines = []
    for a in answers:
        w, h = a["size"]
        head = f"{a['scene']} @ {w}x{h}, {a['metric']} <= {a['max_error']:.5g}:"
        if a["config"] is None:
            lines.append(f"{head} nothing measured meets the budget" + (f" ({a['note']})" if a.get("note") else ""))
            continue
        c = a["config"]
        s = f"{head} {_config_label(c)} at {c['ms']['median']:.2f} ms"
        if a["speedup"] is not None:
            b = a["baseline"]
            s += f"; {a['speedup']:.2f}x faster than per-pixel at {b['triangles']} tris ({b['ms']['median']:.2f} ms)"
        elif a.get("note"):
            s += f" ({a['note']})"
        lines.append(s)
    return "\n".join(lines)


def parse_fraction(text: str) -> float:
    """``"1/255"`` or ``"0.004"`` -> float."""
    try:
        return float(Fraction(text.strip()))
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"expected a number or a fraction such as 1/255, got {text!r}") from None


# ---------------------------------------------------------------------------
# writers
# ---------------------------------------------------------------------------

def _fmt(v: Any, spec: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return format(v, spec)


def markdown_table(configs: Sequence[dict]) -> str:
    """One row per configuration: ms (median/min/max), ratio to raw, first frame, error."""
    has_err = any(c.get("error") for c in configs)
    has_flip = any((c.get("error") or {}).get("flip") is not None for c in configs)
    head = ["scene", "shading", "tris", "size", "msaa", "dtype", "median ms", "min", "max", "raw ms", "ratio",
            "first frame ms"]
    if has_err:
        head += ["max abs", "RMSE", "PSNR", ">1/255", ">8/255"]
    if has_flip:
        head += ["flip"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in configs:
        w, h = c["size"]
        raw = c.get("raw_ms") or {}
        ff = c.get("first_frame") or {}
        row = [c["scene"], c["shading"], str(c["triangles"]), f"{w}x{h}", str(c["samples"]), c["dtype"],
               _fmt(c["ms"]["median"], ".2f"), _fmt(c["ms"]["min"], ".2f"), _fmt(c["ms"]["max"], ".2f"),
               _fmt(raw.get("median"), ".2f"), _fmt(c.get("ratio"), ".3f"), _fmt(ff.get("total"), ".1f")]
        if has_err:
            e = c.get("error") or {}
            row += [_fmt(e.get("max_abs"), ".4f"), _fmt(e.get("rmse"), ".5f"), _fmt(e.get("psnr"), ".1f"),
                    _fmt(e.get("frac_over_1"), ".3f"), _fmt(e.get("frac_over_8"), ".3f")]
        if has_flip:
            row += [_fmt((c.get("error") or {}).get("flip"), ".4f")]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def _jsonable(o: Any) -> Any:
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, (np.floating, float)):
        f = float(o)
        return None if math.isnan(f) else (str(f) if math.isinf(f) else f)
    if isinstance(o, np.integer):
        return int(o)
    return o


def write_json(results: dict, path: str | Path) -> Path:
    """Write ``results`` as JSON (NaN -> null, inf -> "inf"); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(results), indent=1, allow_nan=False) + "\n")
    return path


def write_markdown(results: dict, path: str | Path) -> Path:
    """Machine header, the configuration table and (if present) the advice, as markdown."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    m = results.get("machine", {})
    text = ["# shadelab bench", "",
            f"Machine: {m.get('cpu', '?')}, {m.get('cores', '?')} cores; GL_RENDERER {m.get('gl_renderer', '?')}; "
            f"{m.get('gl_version', '')}; moderngl {m.get('moderngl', '?')}, numpy {m.get('numpy', '?')}, "
            f"Python {m.get('python', '?')}.", ""]
    if m.get("software"):
        text += ["Software renderer: these are CPU times; only the ratios transfer to a GPU.", ""]
    if results.get("error_source"):
        text += [f"Error figures: {results['error_source']}.", ""]
    text += [markdown_table(results.get("configs", [])), ""]
    if results.get("advice"):
        text += ["## Advice", "", "```", format_advice(results["advice"]), "```", ""]
    if results.get("notes"):
        text += ["## Notes", ""] + [f"* {n}" for n in results["notes"]] + [""]
    path.write_text("\n".join(text))
    return path


def write_plot(results: dict, path: str | Path, metric: str = "rmse") -> str | None:
    """PNG of error vs ms per frame, one panel per scene, Pareto frontier marked.

    Returns None on success, else a note saying why no plot was written.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except Exception:
        return "matplotlib is not installed (pip install shadelab[plot]): no plot written"
    configs = [c for c in results.get("configs", []) if _err(c, metric) is not None]
    scenes = sorted({c["scene"] for c in configs})
    if not scenes:
        return "no error figures: no plot written"
    fig, axes = plt.subplots(1, len(scenes), figsize=(5 * len(scenes), 4), squeeze=False)
    marker = {"flat": "s", "gouraud": "^", "phong": "o"}
    for ax, scene in zip(axes[0], scenes, strict=True):
        cs = [c for c in configs if c["scene"] == scene]
        pts = [(c["ms"]["median"], _err(c, metric)) for c in cs]
        for sh in SHADINGS:
            sel = [p for c, p in zip(cs, pts, strict=True) if c["shading"] == sh]
            if sel:
                ax.scatter(*zip(*sel, strict=True), marker=marker[sh], label=sh, alpha=0.6)
        # configs holds only records with an error figure, so no None in pts
        front = [pts[i] for i in pareto_front(cast("list[tuple[float, float]]", pts))]
        if front:
            ax.step(*zip(*front, strict=True), where="post", color="k", lw=1.5, label="Pareto frontier")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ms per frame (with readback)")
        ax.set_ylabel(metric)
        ax.set_title(scene)
        ax.legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return None


# ---------------------------------------------------------------------------
# the sweep
# ---------------------------------------------------------------------------

def _progress(total: int, enabled: bool = True):
    try:
        if not enabled:
            raise ImportError
        from tqdm import tqdm  # lazily: optional

        return tqdm(total=total, unit="cfg", file=sys.stderr)
    except ImportError:
        class _Plain:
            def __init__(self) -> None:
                self.n = 0

            def update(self, k: int = 1) -> None:
                self.n += k
                if enabled:
                    print(f"[{self.n}/{total}] {getattr(self, 'desc', '')}", file=sys.stderr, flush=True)

            def set_description(self, d: str) -> None:
                self.desc = d

            def close(self) -> None:
                pass

        return _Plain()


def _first_frame(r: Any, mesh: Any, effect: Any, clear) -> dict[str, float | None]:
    """Compile / upload / first draw / read of one configuration, ms (compile 0 when cached)."""
    from .effects import TargetFormat

    pc = time.perf_counter
    out: dict[str, float | None] = {}
    tgt = r.target
    p = effect.prepare(TargetFormat(tgt.dtype, r.hdr), 330)
    cached = p.key in r.programs
    t0 = pc()
    entry = r.programs.get(p.key)
    out["compile"] = (pc() - t0) * 1e3
    out["compile_cached"] = cached
    t0 = pc()
    try:  # private API: fall back to lumping upload into the first draw
        rec = r._meshes.get(id(mesh))
        out["upload_cached"] = bool(rec is not None and rec[0]() is mesh and (not p.flat or rec[2] is not None))
        gm = r._gpu_mesh(mesh, p.flat)
        gm.vao(entry, p.attributes)
        r.ctx.finish()
        out["upload"] = (pc() - t0) * 1e3
    except Exception:
        out["upload"] = None
    t0 = pc()
    r.render(mesh, effect, clear_color=clear, read=False)
    r.ctx.finish()
    out["first_draw"] = (pc() - t0) * 1e3
    t0 = pc()
    tgt.read_rgba()
    out["read"] = (pc() - t0) * 1e3
    out["total"] = sum(v for k, v in out.items() if not k.endswith("_cached") and v is not None)
    return out


def run_bench(scenes: Sequence[str] = tuple(SCENES),
              sizes: Sequence[tuple[int, int]] = ((256, 256), (512, 512), (1920, 1080)),
              shadings: Sequence[str] = SHADINGS, levels: Sequence[int] | None = None,
              samples: Sequence[int] = (0, 4), dtypes: Sequence[str] = ("u1", "f4"), frames: int = 30,
              warmup: int = 5, raw: bool = True, proxy_error: bool = False, progress: bool = True,
              backend: str = "auto", context: Any = None, flip: bool | None = None) -> dict[str, Any]:
    """Measure every configuration; returns the results dict (see the module docstring).

    ``flip``: add FLIP mean (``error["flip"]``) to the error figures; None (default)
    = when ``flip-evaluator`` is importable, False = never (a note says so either way).

    ``levels``: indices into each scene's tessellation levels (None: all).
    ``context``: an existing :class:`shadelab.Context` to share (else one is created, timed and released).
    """
    from .camera import Camera  # noqa: F401  (import cost outside the timings)
    from .renderer import Renderer

    for s in scenes:
        if s not in SCENES:
            raise ValueError(f"scene: expected one of {', '.join(SCENES)}, got {s!r}")
    have_flip = flip_available() if flip is None or flip else False
    if flip and not have_flip:
        raise ImportError("flip=True needs the flip-evaluator package (pip install 'shadelab[metrics]')")
    pc = time.perf_counter
    t0 = pc()
    r = Renderer(size=cast("tuple[int, int]", tuple(sizes[0])), backend=backend, context=context)
    context_ms = (pc() - t0) * 1e3
    results: dict[str, Any] = {"machine": machine_info(r), "context_ms": context_ms, "frames": frames,
                               "warmup": warmup, "configs": [], "notes": []}
    results["flip"] = have_flip
    if not have_flip:
        results["notes"].append(FLIP_MISSING_NOTE if flip is None else "FLIP mean not computed (--no-flip)")
    clear = (0.0, 0.0, 0.0, 0.0)
    plan = []
    for sname in scenes:
        sc = SCENES[sname]
        lv = list(range(len(sc.levels))) if levels is None else [i for i in levels if i < len(sc.levels)] or [0]
        for size in sizes:
            for ns in samples:
                for dt in dtypes:
                    for li in lv:
                        for sh in shadings:
                            if sh in sc.shadings:
                                plan.append((sname, cast("tuple[int, int]", tuple(size)), ns, dt, li, sh))
    bar = _progress(len(plan), progress)
    # keys: (scene, size) for the exact surface, (scene, size, "proxy") for the proxy reference
    refs: dict[tuple[str, tuple[int, int]] | tuple[str, tuple[int, int], str], tuple[np.ndarray | None, str]] = {}
    sources = set()
    meshes: dict[tuple[str, int], Any] = {}
    raws: dict[tuple, RawScene] = {}
    try:
        for sname, size, ns, dt, li, sh in plan:
            sc = SCENES[sname]
            bar.set_description(f"{sname} {sh} L{li} {size[0]}x{size[1]} s{ns} {dt}")
            r.resize(size, samples=ns, dtype=dt)
            mkey = (sname, li)
            if mkey not in meshes:
                meshes.clear()
                for rs in raws.values():
                    rs.release()
                raws.clear()
                meshes[mkey] = sc.make_mesh(sc.levels[li])
            mesh = meshes[mkey]
            cam = sc.camera()
            effect = sc.effect(sh)
            effect.view = cam.view
            effect.projection = cam.projection_for(size[0] / size[1])
            ff = _first_frame(r, mesh, effect, clear)
            ff["context"] = context_ms

            def sl_frame(effect=effect, mesh=mesh):
                r.render(mesh, effect, clear_color=clear)

            contenders: dict[str, Callable[[], Any]] = {"shadelab": sl_frame}
            rkey = (sname, li, size, ns, dt)
            if raw:
                if rkey not in raws:
                    raws[rkey] = sc.raw(r.ctx, size, mesh, samples=ns, dtype=dt, clear_color=clear)
                contenders["raw"] = raws[rkey].frame
            times = interleave(contenders, frames=frames, warmup=warmup)
            tracemalloc.start()
            frame = r.render(mesh, effect, clear_color=clear)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            rec: dict[str, Any] = {
                "scene": sname, "shading": sh, "level": li, "triangles": n_triangles(sc, sc.levels[li]),
                "size": list(size), "samples": ns, "dtype": dt,
                "variant": str(frame.variants[0]) if frame.variants else None,
                "ms": summarize(times["shadelab"]), "first_frame": ff,
                "memory": {"tracemalloc_peak_bytes": peak,
                           "rss_peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss},
                "error": None,
            }
            if raw:
                rec["raw_ms"] = summarize(times["raw"])
                rec["ratio"] = rec["ms"]["median"] / rec["raw_ms"]["median"]
            # error against the exact surface
            if (sname, size) not in refs:
                refs[(sname, size)] = _reference_image(sc, size)
            ref, src = refs[(sname, size)]
            if ref is not None:
                rec["error"] = image_error(frame.rgba, ref)
                if have_flip and rec["error"] is not None:
                    rec["error"]["flip"] = flip_error(frame.rgba, ref)
                rec["error_source"] = src
            elif proxy_error and sc.lit:
                pkey = (sname, size, "proxy")
                if pkey not in refs:
                    refs[pkey] = (_proxy_reference(r, sc, size), "proxy: finest per-pixel f4 render, 4x MSAA")
                    r.resize(size, samples=ns, dtype=dt)
                pref, psrc = refs[pkey]  # _proxy_reference always returns an image
                rec["error"] = image_error(frame.rgba, cast(np.ndarray, pref))
                if have_flip and rec["error"] is not None:
                    rec["error"]["flip"] = flip_error(frame.rgba, cast(np.ndarray, pref))
                rec["error_source"] = src = psrc
            sources.add(src)
            results["configs"].append(rec)
            bar.update(1)
    finally:
        bar.close()
        for rs in raws.values():
            rs.release()
        r.release()
    results["error_source"] = "; ".join(sorted(sources))
    if not any(c["error"] for c in results["configs"]):
        results["notes"].append("no error figures: " + results["error_source"])
    return results


def _proxy_reference(r: Any, sc: Scene, size: tuple[int, int]) -> np.ndarray:
    """A stand-in for the exact surface: the finest level, per-pixel, float target, 4x MSAA."""
    r.resize(size, samples=4, dtype="f4")
    mesh = sc.make_mesh(sc.levels[-1])
    cam = sc.camera()
    e = sc.effect("phong")
    return r.render(mesh, e, camera=cam, clear_color=(0, 0, 0, 0)).rgba.copy()


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------

def _sizes(text: str) -> list[tuple[int, int]]:
    out = []
    for tok in text.split(","):
        tok = tok.strip().lower()
        if tok in RESOLUTIONS:
            out.append(RESOLUTIONS[tok])
            continue
        try:
            if "x" in tok:
                w, h = (int(v) for v in tok.split("x"))
            else:
                w = h = int(tok)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected sizes such as 256,512,1920x1080, got {tok!r}") from None
        if w <= 0 or h <= 0:
            raise argparse.ArgumentTypeError(f"expected positive sizes, got {tok!r}")
        out.append((w, h))
    return out


def _csv(choices: Iterable[str] | None = None):
    def parse(text: str) -> list[str]:
        items = [t.strip() for t in text.split(",") if t.strip()]
        if choices is not None:
            bad = [t for t in items if t not in choices]
            if bad:
                raise argparse.ArgumentTypeError(f"expected a comma list of {', '.join(choices)}, got {', '.join(bad)}")
        return items
    return parse


def _ints(text: str) -> list[int]:
    try:
        return [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a comma list of integers, got {text!r}") from None


def _parser() -> argparse.ArgumentParser:
    from .cli import _Parser

    p = _Parser(prog="shadelab bench", description="Speed against error for the standard scenes.")
    p.add_argument("--scenes", type=_csv(SCENES), default=None, help=f"comma list of {', '.join(SCENES)} (default all)")
    p.add_argument("--sizes", type=_sizes, default=None, help="comma list: 256, 512, 1920x1080 (default all three)")
    p.add_argument("--shading", type=_csv(SHADINGS), default=None, help="comma list of flat, gouraud, phong")
    p.add_argument("--levels", type=_ints, default=None, help="tessellation level indices (default all)")
    p.add_argument("--samples", type=_ints, default=None, help="MSAA sample counts (default 0,4)")
    p.add_argument("--dtypes", type=_csv(("u1", "f4")), default=None, help="target dtypes (default u1,f4)")
    p.add_argument("--frames", type=int, default=30, help="timed frames per configuration (default 30)")
    p.add_argument("--warmup", type=int, default=5, help="warm-up frames (default 5)")
    p.add_argument("--quick", action="store_true", help="a small subset (under a minute)")
    p.add_argument("--out", default=None, help="folder for bench.json, bench.md and bench.png")
    p.add_argument("--advise", action="store_true", help="print the fastest configuration under --max-error")
    p.add_argument("--max-error", type=parse_fraction, default=1 / 255, help="error budget, e.g. 1/255 (default)")
    p.add_argument("--metric", default="rmse", choices=("rmse", "max_abs", "flip"),
                   help="error figure the budget applies to (flip needs flip-evaluator)")
    p.add_argument("--no-flip", action="store_true", help="skip FLIP mean even when flip-evaluator is installed")
    p.add_argument("--proxy-error", action="store_true",
                   help="without shadelab.reference, measure error against the finest per-pixel f4 render (a proxy)")
    p.add_argument("--no-raw", action="store_true", help="skip the raw moderngl baseline")
    p.add_argument("--no-progress", action="store_true", help="no progress output")
    p.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``shadelab bench``; returns the exit code (2 on bad arguments or no context)."""
    args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.frames < 1 or args.warmup < 0:
        print("shadelab: error: --frames must be >= 1 and --warmup >= 0", file=sys.stderr)
        return 2
    if args.quick:
        scenes = args.scenes or ["sphere", "colorcube"]
        sizes = args.sizes or [(256, 256)]
        levels = args.levels if args.levels is not None else [0, 2, 4]
        samples = args.samples or [0]
        dtypes = args.dtypes or ["u1"]
    else:
        scenes = args.scenes or list(SCENES)
        sizes = args.sizes or list(RESOLUTIONS.values())
        levels = args.levels
        samples = args.samples if args.samples is not None else [0, 4]
        dtypes = args.dtypes or ["u1", "f4"]
    if args.metric == "flip" and (args.no_flip or not flip_available()):
        print("shadelab: error: --metric flip needs the flip-evaluator package (pip install 'shadelab[metrics]') "
              "and no --no-flip", file=sys.stderr)
        return 2
    from .errors import ShadelabError

    try:
        results = run_bench(scenes, sizes, args.shading or SHADINGS, levels, samples, dtypes, frames=args.frames,
                            warmup=args.warmup, raw=not args.no_raw, proxy_error=args.proxy_error,
                            progress=not args.no_progress, backend=args.backend,
                            flip=False if args.no_flip else None)
    except ShadelabError as exc:
        print(f"shadelab: error: {(str(exc).splitlines() or [type(exc).__name__])[0]}", file=sys.stderr)
        return 2
    results["argv"] = list(sys.argv[1:] if argv is None else argv)
    if args.advise:
        results["advice"] = advise(results, args.max_error, args.metric)
    print(markdown_table(results["configs"]))
    for n in results["notes"]:
        print(f"note: {n}")
    if args.advise:
        print()
        print(format_advice(results["advice"]))
    if args.out:
        out = Path(args.out)
        write_json(results, out / "bench.json")
        write_markdown(results, out / "bench.md")
        note = write_plot(results, out / "bench.png", args.metric)
        if note:
            print(f"note: {note}")
        print(f"wrote {out / 'bench.json'} and {out / 'bench.md'}" + ("" if note else f" and {out / 'bench.png'}"))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
