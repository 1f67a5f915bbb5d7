"""Lights that pack themselves (issue 11 item 3): one registry, per-light packing, premultiplied products.

The registry (``shadelab.lights.LIGHT_TYPES``) is what BasicEffect, the reference, the shader
(the generated ``chunks/lights/all.glsl``) and the scene files read; each light's view-space
record is made once per frame and light state; lit one-sided variants upload the light x
material products multiplied in float64 (issue 14 item 3).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

import shadelab as s
from shadelab.gl.resources import read_shader_file
from shadelab.lights import LIGHT_TYPES

ROOT = Path(__file__).resolve().parent.parent


def f4(*v) -> bytes:
    return np.asarray(v, dtype=np.float32).tobytes()


def test_generated_chunk_includes_every_registered_type():
    src = read_shader_file("chunks/lights/all.glsl")
    for cls in LIGHT_TYPES.values():
        assert f'#include "{cls.glsl_chunk}"' in src
        assert f"#if {cls.count_define} > 0\n    {cls.glsl_function}(acc, P, N, V, m);" in src
    assert list(LIGHT_TYPES) == ["directional", "point", "spot", "hemisphere"]


def test_one_view_record_per_frame_for_a_light_shared_by_two_draws():
    lamp = s.PointLight(position=(1.0, 2.0, 3.0))
    a, b = (s.BasicEffect(lighting_enabled=True, diffuse_color=c) for c in ((1, 0, 0), (0, 1, 0)))
    for e in (a, b):
        e.point_lights = [lamp]
    view = s.Camera(eye=(0.0, 1.0, 4.0)).view
    ra = a.prepare(view=view).lighting.point_lights[0]
    rb = b.prepare(view=view).lighting.point_lights[0]
    assert ra is rb                                   # placed once, not once per draw
    lamp.position = (1.0, 2.0, 2.0)                   # a change of the light: placed again
    rc = a.prepare(view=view).lighting.point_lights[0]
    assert rc is not ra and np.allclose(rc.position, np.append([1.0, 2.0, 2.0], 1.0) @ view[:, :3])


def test_light_colours_are_uploaded_times_the_material_in_float64():
    e = s.BasicEffect(lighting_enabled=True, diffuse_color=(0.5, 0.25, 1.0), specular_color=(0.2, 0.4, 0.8),
                      emissive_color=(0.01, 0.02, 0.03), ambient_light_color=(0.1, 0.2, 0.4))
    e.directional_light0.diffuse_color = (0.3, 0.6, 0.9)
    e.directional_light0.specular_color = (1.0, 0.5, 0.25)
    e.directional_light0.ambient_color = (0.2, 0.2, 0.2)
    u = e.prepare().uniforms
    # by hand: L (x) M, and M_e + A_global (x) M_a with M_a = M_d (no ambient colour of its own)
    assert u["dir_lights[0].diffuse_color"] == f4(0.15, 0.15, 0.9)
    assert u["dir_lights[0].specular_color"] == f4(0.2, 0.2, 0.2)
    assert u["dir_lights[0].ambient_color"] == f4(0.1, 0.05, 0.2)
    assert u["material.emissive"] == f4(0.01 + 0.05, 0.02 + 0.05, 0.03 + 0.4)
    assert "ambient_light_color" not in u and "material.diffuse" not in u
    d = e.defines()
    assert d["EMISSIVE"] == 1 and d["GLOBAL_AMBIENT"] == 0


def test_two_sided_keeps_the_unmultiplied_colours():
    e = s.BasicEffect(lighting_enabled=True, diffuse_color=(0.5, 0.25, 1.0), two_sided=True,
                      ambient_light_color=(0.1, 0.2, 0.4))
    e.directional_light0.diffuse_color = (0.3, 0.6, 0.9)
    u = e.prepare().uniforms
    assert u["dir_lights[0].diffuse_color"] == f4(0.3, 0.6, 0.9)
    assert u["material.diffuse"] == f4(0.5, 0.25, 1.0) and u["ambient_light_color"] == f4(0.1, 0.2, 0.4)
    assert e.defines()["GLOBAL_AMBIENT"] == 1


def test_a_vertex_colour_that_replaces_the_ambient_keeps_the_global_ambient_apart():
    e = s.BasicEffect(lighting_enabled=True, vertex_color_enabled=True, diffuse_color=(0.5, 0.25, 1.0),
                      emissive_color=(0.01, 0.02, 0.03), ambient_light_color=(0.1, 0.2, 0.4))
    d = e.defines()
    assert d["VERTEX_COLOR_ENABLED"] == 1 and d["GLOBAL_AMBIENT"] == 1
    u = e.prepare().uniforms
    assert u["material.emissive"] == f4(0.01, 0.02, 0.03)             # the vertex colour does not multiply M_e
    assert u["ambient_light_color"] == f4(0.05, 0.05, 0.4)            # A_global (x) M_a; the shader x vertex colour


def test_vertex_coloured_premultiplied_draw_matches_the_reference(make_renderer):
    from shadelab.reference import interior_mask, render_reference

    r = make_renderer((64, 64), dtype="f4")
    m = s.uv_sphere(10, 20)
    rng = np.random.default_rng(7)
    m = s.Mesh(m.positions, m.indices, normals=m.normals,
               colors=np.c_[rng.uniform(0.2, 1.0, (len(m.positions), 3)), rng.uniform(0.5, 1.0, len(m.positions))])
    cam = s.Camera(eye=(0.3, 0.8, 3.0))
    for shading in ("flat", "gouraud", "phong"):
        e = s.BasicEffect(lighting_enabled=True, vertex_color_enabled=True, shading=shading,
                          diffuse_color=(0.7, 0.5, 0.9), emissive_color=(0.05, 0.0, 0.02),
                          ambient_light_color=(0.2, 0.1, 0.3), specular_power=9.0)
        e.directional_light0.ambient_color = (0.1, 0.2, 0.1)
        e.directional_light0.specular_color = (0.6, 0.6, 0.6)
        # not the default (0, -1, 0): the sphere's equator vertices would sit on the terminator
        # (N.L = 6e-17), a knife edge of the specular gate between float32 and float64
        e.directional_light0.direction = (0.3, -1.0, -0.5)
        f = r.render(m, e, camera=cam, with_depth=True)
        ref = render_reference(m, e, (64, 64), camera=cam, dtype="f4")
        inner = interior_mask(ref.fragment_ids()) & ref.coverage & (np.asarray(f.depth) < 1.0)
        assert inner.sum() > 100
        diff = np.abs(f.rgba.astype(np.float64) - ref.rgba)[inner]
        assert (diff <= 2e-5 * np.abs(ref.rgba[inner]) + 1e-6).all(), (shading, diff.max())


def test_the_view_records_load_with_the_first_use_and_stay_reexported_by_lights():
    """shadelab.lights re-exports shadelab.light_views' names, which load on first use (an unlit draw needs none)."""
    code = ("import sys, shadelab.lights as L\n"
            "assert 'shadelab.light_views' not in sys.modules\n"
            "assert {'LightingState', 'ViewSpotLight', 'view_direction', 'view_position'} <= set(dir(L))\n"
            "from shadelab.lights import LightingState, ViewHemisphereLight, ViewSpotLight, view_direction\n"
            "import shadelab.light_views as V\n"
            "assert (LightingState, ViewSpotLight, view_direction) == (V.LightingState, V.ViewSpotLight, "
            "V.view_direction)\n"
            "assert L.ViewHemisphereLight is V.ViewHemisphereLight is ViewHemisphereLight\n"
            "try:\n"
            "    L.ViewNoSuchLight\n"
            "except AttributeError as exc:\n"
            "    print(exc)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT,
                         env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "module 'shadelab.lights' has no attribute 'ViewNoSuchLight'"
