"""Model only what the scene needs, down to each term (issue 14 item 2).

Each BasicEffect state is compiled through the renderer and its program introspected: the
active uniforms (moderngl's program members) and the varyings the vertex stage declares
(a transform-feedback link asking for a name succeeds only when the stage has it) are held
to what the state needs.  Expected names are written out by hand from the equation of
docs/LIGHTING.md, not derived from the defines.

Mesa reports every member of a struct uniform as active once the struct is read at all
(``material``, ``dir_lights[i]``), so for struct members "not computed" is checked by
poisoning: the member's uniform is overwritten with NaN in the compiled program and the
frame, drawn into a float32 target, must not change (and does, where the term is computed).
"""

from __future__ import annotations

import moderngl
import numpy as np
import pytest

import shadelab as sl
from shadelab.effects import TargetFormat
from shadelab.gl.glsl import assemble

pytestmark = pytest.mark.gl

VARYINGS = ("v_color", "v_depth", "v_position", "v_normal", "v_texcoord", "v_specular", "v_color_back",
            "v_specular_back")


def bench_scene(**kw):
    """The issue's common scene: white material, shininess 32, ambient 0.1, one white light."""
    kw = {"ambient_light_color": (0.1, 0.1, 0.1), **kw}
    e = sl.BasicEffect(lighting_enabled=True, shading="phong", cull="back", specular_power=32.0, **kw)
    e.directional_light0 = sl.DirectionalLight(direction=(-1, -1, -1), diffuse_color=(1, 1, 1),
                                               specular_color=(1, 1, 1), enabled=True)
    return e


def introspect(r, mesh, e):
    r.render(mesh, e)
    key = e.prepare(TargetFormat()).key
    prog = r.programs.get(key).program
    uniforms = {n for n in prog if isinstance(prog[n], moderngl.Uniform)}
    vs = assemble("basic_effect.vert", key.defines).text
    declared = set()
    for name in VARYINGS:
        try:
            r.ctx.program(vertex_shader=vs, varyings=[name]).release()
            declared.add(name)
        except moderngl.Error:
            pass
    return uniforms, declared


@pytest.fixture
def sphere():
    m = sl.uv_sphere(8, 16)
    return sl.Mesh(m.positions, m.indices, normals=m.normals, colors=np.ones((len(m.positions), 4), np.float32))


def poisoned(r, mesh, e, names):
    """Pixels of a float32 frame that change (or go non-finite) when the uniforms ``names`` are overwritten by NaN."""
    clean = r.render(mesh, e).rgba.copy()
    prog = r.programs.get(e.prepare(TargetFormat("f4")).key).program
    for name in names:
        n = len(prog[name].read()) // 4
        prog[name].write(np.full(n, np.nan, np.float32).tobytes())
    img = r.render(mesh, e).rgba          # the state did not change: nothing is re-uploaded
    for name in names:                    # leave the cached program as the renderer believes it is
        r.programs.get(e.prepare(TargetFormat("f4")).key).last.pop(name, None)
    r.programs.get(e.prepare(TargetFormat("f4")).key).last_state = None
    return int((~np.isfinite(img) | (img != clean)).sum())


@pytest.fixture
def f4(make_renderer):
    return make_renderer((32, 32), dtype="f4")


def test_bench_scene_reads_only_its_terms(renderer, f4, sphere):
    u, v = introspect(renderer, sphere, bench_scene())
    assert {"material.emissive", "material.specular_power", "dir_lights[0].direction",
            "dir_lights[0].diffuse_color", "dir_lights[0].specular_color"} <= u
    # premultiplied: A_global (x) M_a is folded into the constant material.emissive, L (x) M into the
    # light's colours, so the material's colours and the global ambient are not read per pixel
    assert "ambient_light_color" not in u
    assert poisoned(f4, sphere, bench_scene(), ["material.diffuse", "material.ambient", "material.specular"]) == 0
    assert v == {"v_position", "v_normal"}                 # no v_color (no vertex colours), no v_depth (no fog)
    # black per-light ambient: not computed
    assert poisoned(f4, sphere, bench_scene(), ["dir_lights[0].ambient_color"]) == 0
    # the poison does show where a term is computed
    assert poisoned(f4, sphere, bench_scene(), ["dir_lights[0].specular_color"]) > 0
    assert poisoned(f4, sphere, bench_scene(), ["material.emissive"]) > 0      # M_e + A_global (x) M_a
    # black emissive and black global ambient: no constant at all
    assert poisoned(f4, sphere, bench_scene(ambient_light_color=(0, 0, 0)), ["material.emissive"]) == 0
    assert poisoned(f4, sphere, bench_scene(emissive_color=(0.1, 0, 0)), ["material.emissive"]) > 0


def test_infinite_viewer_with_directional_lights_needs_no_position(renderer, sphere):
    u, v = introspect(renderer, sphere, bench_scene(local_viewer=False))
    assert v == {"v_normal"}


def test_each_term_appears_when_its_inputs_do(renderer, f4, sphere):
    e = bench_scene()
    e.directional_light0.ambient_color = (0.1, 0.1, 0.1)
    assert poisoned(f4, sphere, e, ["dir_lights[0].ambient_color"]) > 0
    e = bench_scene(ambient_light_color=(0, 0, 0))
    assert "ambient_light_color" not in introspect(renderer, sphere, e)[0]
    assert poisoned(f4, sphere, e, ["material.ambient"]) == 0
    e = bench_scene(ambient_color=(0, 0, 0))             # a material with no ambient colour
    assert "ambient_light_color" not in introspect(renderer, sphere, e)[0]


def test_specular_per_light(f4, sphere):
    e = bench_scene()
    e.directional_light0.specular_color = (0, 0, 0)
    e.directional_light1 = sl.DirectionalLight(direction=(1, -1, -1), diffuse_color=(0.5, 0.5, 0.5),
                                               specular_color=(1, 1, 1), enabled=True)
    assert poisoned(f4, sphere, e, ["dir_lights[0].specular_color"]) == 0
    assert poisoned(f4, sphere, e, ["dir_lights[1].specular_color"]) > 0
    e.directional_light1.specular_color = (0, 0, 0)
    assert poisoned(f4, sphere, e, ["material.specular", "material.specular_power"]) == 0
    e = bench_scene(specular_color=(0, 0, 0))
    assert poisoned(f4, sphere, e, ["dir_lights[0].specular_color"]) == 0


def test_two_sided_back_material_specular_is_not_dropped(renderer, sphere):
    # the front material has no specular, the back one has: the back faces still need the term
    e = bench_scene(specular_color=(0, 0, 0), two_sided=True)
    e.back_material = sl.Material(diffuse_color=(1, 1, 1), specular_color=(1, 1, 1), specular_power=8.0)
    assert e.defines()["SPECULAR_ENABLED"] == 1
    u = introspect(renderer, sphere, e)[0]
    assert {"back_material.specular", "dir_lights[0].specular_color"} <= u
    # and the back faces show it: lit from behind, the inside of the culled-off sphere has a highlight
    e.cull = "none"
    e.directional_light0.direction = (0, 0, -1)
    e.back_material.diffuse_color = (0, 0, 0)
    e.ambient_light_color = (0, 0, 0)
    hemi = sl.Mesh(sphere.positions, sphere.indices, normals=sphere.normals)
    img = renderer.render(hemi, e, camera=sl.Camera(eye=(0, 0, 0.5), fov_y=90.0, near=0.05)).rgba
    assert img[..., :3].max() > 100                     # specular off the back material


def test_attenuation_and_spot_cone(f4, sphere):
    e = bench_scene()
    e.directional_light0.enabled = False
    e.point_lights = [sl.PointLight(position=(1, 2, 3)), sl.PointLight(position=(-1, 2, 3), attenuation=(1, 0.1, 0))]
    assert poisoned(f4, sphere, e, ["point_lights[0].attenuation"]) == 0
    assert poisoned(f4, sphere, e, ["point_lights[1].attenuation"]) > 0
    e.point_lights = []
    e.spot_lights = [sl.SpotLight(position=(0, 0, 3), direction=(0, 0, -1), cutoff=180.0)]
    assert poisoned(f4, sphere, e, ["spot_lights[0].cos_cutoff", "spot_lights[0].direction",
                                    "spot_lights[0].exponent", "spot_lights[0].attenuation"]) == 0
    e.spot_lights[0].cutoff = 60.0
    assert poisoned(f4, sphere, e, ["spot_lights[0].exponent"]) > 0


@pytest.mark.parametrize("state, want", [
    (dict(shading="gouraud"), {"v_color"}),
    (dict(shading="gouraud", fog_enabled=True), {"v_color", "v_depth"}),
    (dict(shading="phong", vertex_color_enabled=True), {"v_color", "v_position", "v_normal"}),
    (dict(lighting_enabled=False), set()),
    (dict(lighting_enabled=False, vertex_color_enabled=True), {"v_color"}),
    (dict(lighting_enabled=False, fog_enabled=True), {"v_depth"}),
])
def test_varyings_follow_the_state(renderer, sphere, state, want):
    e = bench_scene()
    for k, val in state.items():
        setattr(e, k, val)
    assert introspect(renderer, sphere, e)[1] == want


def test_unlit_without_vertex_colours_reads_the_material(renderer):
    quad = sl.Mesh(np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32),
                   np.array([[0, 1, 2], [0, 2, 3]], np.int32))
    e = sl.BasicEffect(diffuse_color=(0.2, 0.4, 0.6), emissive_color=(0.2, 0.0, 0.0), alpha=1.0)
    img = renderer.render(quad, e).rgba
    assert (img[32, 32] == [102, 102, 153, 255]).all()     # (diffuse + emissive) * 255, XNA's unlit fold


def test_a_moving_world_compiles_nothing(renderer, sphere):
    e = bench_scene()
    renderer.render(sphere, e)
    n = renderer.programs.compiles
    for i in range(5):
        e.world = sl.rotation_y(10.0 * i)
        renderer.render(sphere, e)
    assert renderer.programs.compiles == n
