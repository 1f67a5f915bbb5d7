"""The raw moderngl baselines of ``shadelab bench``.

Hand-written GLSL 330 and a moderngl program per scene, no shadelab involved, rendering the same
scene into an equivalent framebuffer.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..formats import pixel_format

__all__ = ["RawScene", "raw_lit_fragment_shader"]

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


def raw_lit_fragment_shader(has: dict[str, int]) -> str:
    """The hand-written lit fragment shader (``RAW_LIT_FS``) with its light switches filled in.

    Parameters
    ----------
    has : dict of str to int
        ``{"has_dir": 0 or 1, "has_point": 0 or 1, "has_spot": 0 or 1}``: which of the one
        directional, point and spot light the shader computes (each ``{name}`` in the source
        replaced by its value).

    Returns
    -------
    str
        The GLSL source.
    """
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

    Parameters
    ----------
    ctx : moderngl.Context
        The context to draw with (current).
    size : (int, int)
        Width and height of the framebuffer.
    mesh : shadelab.Mesh
        Its positions, normals (lit) or colours (unlit) and indices are uploaded once.
    world, view, projection : array_like
        4x4 row-vector matrices (shadelab's convention), fixed for every frame.
    lit : bool, optional
        ``RAW_LIT_FS`` (Phong per pixel, :func:`raw_lit_fragment_shader`) or the unlit vertex-colour shader.
    material : dict, optional
        ``emissive``, ``ambient`` (default: the diffuse), ``diffuse``, ``specular``, ``power``, ``alpha``.
    ambient_light : (float, float, float), optional
        The global ambient light.
    dir_light, point_light, spot_light : dict, optional
        At most one light of each type: ``ambient``, ``diffuse``, ``specular``; ``direction`` (directional,
        spot), ``position`` and ``attenuation`` (point, spot), ``cutoff`` in degrees and ``exponent`` (spot).
    tint : (float, float, float, float), optional
        The unlit shader's colour multiplier.
    samples : int, optional
        MSAA samples (0: none; resolved before the read).
    dtype : {"u1", "f2", "f4"}, optional
        The colour format.
    clear_color : (float, float, float, float), optional
        The clear colour of every frame.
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
            prog = ctx.program(vertex_shader=RAW_LIT_VS, fragment_shader=raw_lit_fragment_shader(has))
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
        """Draw and read back one frame into ``self.out`` (top row first), which it returns.

        Returns
        -------
        numpy.ndarray
            ``self.out``, (H, W, 4).
        """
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
