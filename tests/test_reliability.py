"""Reliability: soak, several renderers, threads, determinism, a second driver, context failures."""

from __future__ import annotations

import gc
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import shadelab as sl

ROOT = Path(__file__).resolve().parents[1]

# One script renders the hard-case scenes (u1, 32x32) and writes them to argv[1] as .npz; it runs
# in this process (exec) and in subprocesses with other drivers / thread counts.
SCENES = r'''
import sys, numpy as np, shadelab as sl
from shadelab.transforms import scaling, translation

def lit(**kw):
    e = sl.BasicEffect(lighting_enabled=True)
    e.directional_light0.enabled = False
    for k, v in kw.items():
        setattr(e, k, v)
    return e

def scenes():
    out = {}
    cam = sl.Camera(eye=(0, 0, 5), ortho_height=2.5, near=0.1, far=20)
    sphere = sl.uv_sphere(16, 32)
    for model in ("blinn", "phong"):
        for p in (0.0, 1e-3, 1.0, 128.0, 1e4):
            e = lit(shading="phong", specular_model=model, specular_power=p, diffuse_color=(0.3, 0.2, 0.1))
            e.point_lights = [sl.PointLight(position=(-3.0, 0.5, 0.2))]
            out[f"spec_{model}_{p:g}"] = (sphere, e, cam)
    z = sl.plane(2.0, 4)
    z = z.with_normals(np.zeros((z.n_vertices, 3)))
    out["zero_normal"] = (z, lit(shading="gouraud", emissive_color=(0.2, 0.1, 0),
                                 ambient_light_color=(0.3, 0.3, 0.3)), cam)
    e = lit(shading="gouraud", diffuse_color=(1, 1, 1), specular_color=(1, 1, 1))
    e.point_lights = [sl.PointLight(position=(0.0, 0.0, 0.0))]
    out["light_on_vertex"] = (sl.plane(2.0, 2), e, cam)
    for c in (0.0, 5.0, 45.0, 90.0, 180.0):
        e = lit(shading="phong", diffuse_color=(1, 1, 1))
        e.spot_lights = [sl.SpotLight(position=(0, 0, 0.8), direction=(0, 0, -1), cutoff=c)]
        out[f"spot_{c:g}"] = (sl.plane(2.4, 4), e, cam)
    e = lit(shading="phong", diffuse_color=(1, 1, 1))
    e.point_lights = [sl.PointLight(position=(0, 0, 50), diffuse_color=(0.5, 0.5, 0.5)) for _ in range(8)]
    out["many_lights"] = (sl.plane(2.0), e, cam)
    e = lit(shading="flat", diffuse_color=(1, 1, 1))
    e.directional_light0.enabled = True
    e.directional_light0.direction = (-0.3, -0.5, -0.8)
    o = np.array([1e5, -1e5, 1e5])
    out["far_flat"] = (sl.cube(2.0), e,
                       sl.Camera(eye=tuple(o + (3, 2.5, 4.5)), target=tuple(o), ortho_height=4, near=0.1, far=20))
    e.world = translation(o)
    e = lit(shading="gouraud", diffuse_color=(0.7, 0.5, 0.3), specular_color=(1, 1, 1), world=scaling((1, 0.6, 0.8)))
    e.point_lights = [sl.PointLight(position=(2, 1.5, 3))]
    out["ellipsoid"] = (sl.icosphere(3), e, sl.Camera(eye=(0.5, 0.7, 4), fov_y=40))
    # the parity features: premultiplied texels (the division by alpha, 0 where alpha is 0),
    # two-sided lighting, blending with per-triangle sorting (one draw each: scenes are single draws)
    rng = np.random.default_rng(7)
    a = rng.uniform(0.0, 1.0, (4, 4, 1))
    a[0, 0] = 0.0
    texels = np.concatenate([rng.uniform(0.0, 1.0, (4, 4, 3)) * a, a], axis=2).astype(np.float32)
    e = sl.BasicEffect(texture_enabled=True, texture=sl.Texture(texels, filter="nearest", premultiplied=True),
                       blend="premultiplied", alpha=0.8)
    out["premultiplied_texels"] = (sl.plane(2.4), e, cam)
    e = lit(shading="phong", two_sided=True, back_material=sl.Material(diffuse_color=(1.0, 0.4, 0.2)))
    e.directional_light0.enabled = True
    e.directional_light0.direction = (0.2, -0.3, -1.0)
    e.world = sl.rotation_y(110.0)
    out["two_sided_back"] = (sl.plane(2.0, 2), e, cam)
    e = lit(shading="gouraud", diffuse_color=(0.3, 0.6, 1.0), alpha=0.4, blend="alpha", depth_sort="triangles")
    e.directional_light0.enabled = True
    out["depth_sorted_glass"] = (sphere, e, cam)
    return out

def render_all(size=(32, 32)):
    with sl.Renderer(size, backend="egl") as r:
        imgs = {k: r.render(m, e, camera=c).rgba for k, (m, e, c) in scenes().items()}
        imgs["_renderer"] = np.array(r.info.renderer)
    return imgs

if __name__ == "__main__":
    np.savez(sys.argv[1], **render_all())
'''


def _run(code, env=None, args=(), timeout=120):
    full = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    full.update(env or {})
    return subprocess.run([sys.executable, "-c", code, *args], env=full, capture_output=True, text=True,
                          timeout=timeout)


def _render_scenes_in_subprocess(tmp_path, name, env):
    out = tmp_path / f"{name}.npz"
    p = _run(SCENES, env, (str(out),))
    if p.returncode != 0:
        pytest.fail(f"{name} subprocess failed ({p.returncode}):\n{p.stderr[-3000:]}")
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def scenes_here():
    ns: dict = {"__name__": "scenes"}
    exec(SCENES, ns)
    return ns


def _rss_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2 ** 20


# ----------------------------------------------------------------------------- soak
_GL_IS = ("glIsBuffer", "glIsTexture", "glIsFramebuffer", "glIsRenderbuffer", "glIsVertexArray",
          "glIsProgram", "glIsShader")


def gl_name_bound(context: sl.Context) -> int:
    """A GL name above every one in use (at least 4096).

    Mesa hands out new names above the largest so far, per kind, so after a long session (the
    suite's shared context makes thousands of objects) they pass any fixed bound: one fresh object
    of each probed kind bounds them (vertex arrays and shaders are not probed)."""
    context.ensure_current()
    ctx = context.ctx
    probes = [ctx.buffer(reserve=4), ctx.texture((1, 1), 4), ctx.renderbuffer((1, 1))]
    probes.append(ctx.framebuffer([probes[1]]))
    probes.append(ctx.program(vertex_shader="#version 330\nvoid main() { gl_Position = vec4(0.0); }"))
    top = max(p.glo for p in probes)
    for p in reversed(probes):
        p.release()
    return max(top + 64, 4096)


def live_gl_names(context: sl.Context, upto: int = 4096) -> dict[str, int]:
    """How many names 1..upto the driver says are live objects, per kind (glIs* on the raw context).

    Independent of moderngl's and shadelab's bookkeeping: what GL itself still holds.  Pass
    ``upto=gl_name_bound(context)``, taken when counting (names above it do not exist yet)."""
    import ctypes

    context.ensure_current()
    load = context.ctx.mglo._context.load_opengl_function
    out = {}
    for name in _GL_IS:
        fn = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(int(load(name)))
        out[name[4:]] = sum(1 for i in range(1, upto + 1) if fn(i))
    return out


def test_live_gl_names_sees_objects_come_and_go(gl_context):
    # the counter itself can fail: a buffer and a texture show up, and go on release
    bound = gl_name_bound(gl_context)    # names pass 4096 late in the suite: a fixed bound saw none of them
    base = live_gl_names(gl_context, bound)
    buf, tex = gl_context.ctx.buffer(reserve=64), gl_context.ctx.texture((4, 4), 4)
    assert max(buf.glo, tex.glo) < bound
    more = live_gl_names(gl_context, bound)
    assert more["Buffer"] == base["Buffer"] + 1 and more["Texture"] == base["Texture"] + 1
    buf.release()
    tex.release()
    assert live_gl_names(gl_context, bound) == base

def test_soak_10000_renders_no_growth(make_renderer, gl_context):
    r = make_renderer((16, 16))
    e = sl.BasicEffect(lighting_enabled=True, shading="phong")
    e.enable_default_lighting()
    cam = sl.Camera(eye=(0, 0, 4))
    out = np.empty((16, 16, 4), np.uint8)

    def cycle(i):
        if i % 50 == 0:                  # a new target and a new mesh, dropped without release()
            tgt = sl.RenderTarget(gl_context, (16, 16), dtype="f4" if i % 100 else "u1")
            r.render(sl.uv_sphere(6, 12), e, camera=cam, target=tgt)
            tgt.release()
        elif i % 7 == 0:
            m = sl.plane(1.5, 2)
            r.render(m, e, camera=cam, read=False)
            r.forget(m)
        else:
            r.render(mesh, e, camera=cam, read=False)
            r.target.read_into(out)

    mesh = sl.uv_sphere(8, 16)
    for i in range(300):                 # warm up: programs compiled, allocator pools filled
        cycle(i)
    gc.collect()
    gl_context.gc()                      # measure both ends with moderngl's release queue drained
    base_rss, base = _rss_mb(), (len(r.programs), r.n_cached_meshes, len(gl_context.ctx._objects))
    base_names = live_gl_names(gl_context, gl_name_bound(gl_context))
    for i in range(10_000):
        cycle(i)
    gc.collect()
    gl_context.gc()
    assert (len(r.programs), r.n_cached_meshes, len(gl_context.ctx._objects)) == base
    # what the driver holds, not just our bookkeeping
    assert live_gl_names(gl_context, gl_name_bound(gl_context)) == base_names
    grown = _rss_mb() - base_rss
    assert grown < 10.0, f"RSS grew {grown:.1f} MB over 10,000 renders"
    assert gl_context.ctx.error == "GL_NO_ERROR"


# ----------------------------------------------------------------------------- several renderers
def test_two_renderers_alternating_give_their_solo_images(make_renderer):
    a = make_renderer((24, 24))
    b = make_renderer((32, 16), dtype="f4", hdr=True)
    ea = sl.BasicEffect(lighting_enabled=True, shading="gouraud", diffuse_color=(0.9, 0.3, 0.1))
    eb = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.1, 0.4, 0.9))
    eb.point_lights = [sl.PointLight(position=(1, 2, 3), diffuse_color=(3.0, 3.0, 3.0))]  # HDR on purpose
    ma, mb = sl.uv_sphere(12, 24), sl.torus()
    ca, cb = sl.Camera(eye=(0, 1, 4)), sl.Camera(eye=(2, 2, 5))
    solo_a = a.render(ma, ea, camera=ca).rgba
    solo_b = b.render(mb, eb, camera=cb).rgba
    assert solo_a.dtype == np.uint8 and solo_b.dtype == np.float32 and solo_b.max() > 1.0
    for _ in range(5):
        np.testing.assert_array_equal(b.render(mb, eb, camera=cb).rgba, solo_b)
        np.testing.assert_array_equal(a.render(ma, ea, camera=ca).rgba, solo_a)


THREAD = r'''
import threading, numpy as np, shadelab as sl
r = sl.Renderer((16, 16), backend="egl")
e = sl.BasicEffect(diffuse_color=(1, 0, 0))
want = r.render(sl.plane(), e).rgba
out = {}
def run():
    try:
        out["img"] = r.render(sl.plane(), e).rgba
    except sl.ShadelabError as ex:
        out["err"] = str(ex)
    except Exception as ex:
        out["other"] = f"{type(ex).__name__}: {ex}"
t = threading.Thread(target=run); t.start(); t.join()
if "img" in out:
    print("WORKS" if np.array_equal(out["img"], want) else "WRONG")
elif "err" in out:
    print("CLEAR", out["err"])
else:
    print("UNCLEAR", out["other"])
print("main-after", np.array_equal(r.render(sl.plane(), e).rgba, want))
'''


def test_call_from_another_thread_works_or_raises_clearly():
    p = _run(THREAD)
    assert p.returncode == 0, p.stderr[-2000:]          # never a crash
    first, after = p.stdout.strip().splitlines()[-2:]
    assert after == "main-after True"
    assert first == "WORKS" or (first.startswith("CLEAR") and "thread" in first), first


# ----------------------------------------------------------------------------- determinism
def test_bit_identical_in_process_and_across_thread_counts(scenes_here, tmp_path):
    runs = [scenes_here["render_all"]() for _ in range(3)]
    for other in runs[1:]:
        for k in runs[0]:
            np.testing.assert_array_equal(other[k], runs[0][k], err_msg=k)
    for n in ("1", "4"):
        sub = _render_scenes_in_subprocess(tmp_path, f"lp{n}", {"LP_NUM_THREADS": n})
        assert set(sub) == set(runs[0])
        for k in runs[0]:
            np.testing.assert_array_equal(sub[k], runs[0][k], err_msg=f"LP_NUM_THREADS={n}: {k}")


def test_llvmpipe_and_softpipe_agree_within_2_lsb(scenes_here, tmp_path):
    here = scenes_here["render_all"]()
    soft = _render_scenes_in_subprocess(tmp_path, "softpipe", {"GALLIUM_DRIVER": "softpipe"})
    if "softpipe" not in str(soft["_renderer"]):
        pytest.skip(f"softpipe not available: got {soft['_renderer']}")
    assert "llvmpipe" in str(here["_renderer"])
    bad = {}
    for k in here:
        if k == "_renderer":
            continue
        d = np.abs(here[k].astype(int) - soft[k].astype(int))
        # coverage of edge pixels may differ between rasterisers; colour must not
        both = (here[k][..., 3] > 0) & (soft[k][..., 3] > 0)
        if d[both].max(initial=0) > 2 or np.mean(d.max(axis=-1) > 2) > 0.01:
            bad[k] = int(d[both].max(initial=0))
    assert not bad, f"llvmpipe vs softpipe differ by > 2 LSB in {bad}"


# ----------------------------------------------------------------------------- context failures
def test_missing_egl_library_is_context_unavailable(monkeypatch):
    monkeypatch.setenv("SHADELAB_EGL_LIBRARY", "/nonexistent/libEGL.so.1")
    with pytest.raises(sl.ContextUnavailable, match=r"(?s)/nonexistent/libEGL.so.1.*Fix:"):
        sl.create_context(backend="egl")


def test_missing_osmesa_is_context_unavailable(monkeypatch):
    monkeypatch.setenv("SHADELAB_OSMESA_LIBRARY", "/nonexistent/libOSMesa.so.8")
    with pytest.raises(sl.ContextUnavailable,
                       match=r"(?s)/nonexistent/libOSMesa.so.8.*(Fix|fix|install|backend='egl')"):
        sl.create_context(backend="osmesa")


def test_missing_device_index_is_context_unavailable():
    with pytest.raises(sl.ContextUnavailable, match=r"device index 99 does not exist.*Fix"):
        sl.create_context(backend="egl", device_index=99)


def test_cli_exits_2_with_one_line():
    p = _run("import runpy; runpy.run_module('shadelab', run_name='__main__')",
             {"SHADELAB_EGL_LIBRARY": "/nonexistent"}, ("info", "--backend", "egl"))
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    lines = [ln for ln in (p.stdout + p.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in lines[0], lines
    assert "/nonexistent" in lines[0] and "Fix" in lines[0]
