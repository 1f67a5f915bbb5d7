"""HemisphereLight (issue 11 item 3): the light type added through the registry alone.

colour += mix(ground, sky, 0.5 + 0.5 N.up) (x) M_a, ``up`` placed in view space like a
direction.  Held to the float64 reference on interior pixels (flat / Gouraud / Phong, vertex
colours, two-sided), elided from the variant where it cannot show, and read from scene files.
"""

from __future__ import annotations

import numpy as np
import pytest

import shadelab as s
from shadelab.errors import InvalidArgumentError
from shadelab.lights import LIGHT_TYPES, HemisphereLight, light_type
from shadelab.reference import ShadeMaterial, interior_mask, render_reference, shade, to_uint8

SIZE = (64, 64)
CAM = s.Camera(eye=(0.4, 1.2, 2.8), target=(0.0, 0.0, 0.0))
SPHERE = s.uv_sphere(12, 24)
SKY, GROUND = (0.9, 0.6, 0.2), (0.1, 0.3, 0.8)


def hemi_effect(shading: str, **kw) -> s.BasicEffect:
    e = s.BasicEffect(lighting_enabled=True, shading=shading, diffuse_color=(0.8, 0.7, 0.6), specular_power=12.0,
                      **kw)
    e.directional_light0.direction = (0.4, -1.0, -0.5)
    e.directional_light0.diffuse_color = (0.4, 0.4, 0.4)
    e.directional_light0.specular_color = (0.5, 0.5, 0.5)
    e.lights = [HemisphereLight(sky_color=SKY, ground_color=GROUND, up=(0.3, 1.0, 0.2))]
    return e


def compare(frame, ref, dtype: str, label: str) -> int:
    """Interior pixels (one triangle in the 3x3 neighbourhood, covered by both) within float32
    rounding (f4: 2e-5 relative + 1e-6; u1: 1 LSB); returns their number."""
    gpu_cov = np.asarray(frame.depth) < 1.0
    interior = interior_mask(ref.fragment_ids()) & ref.coverage & gpu_cov
    assert interior.sum() >= 200, label
    if dtype == "u1":
        diff = np.abs(frame.rgba.astype(np.int64) - to_uint8(ref.rgba).astype(np.int64))
        assert diff[interior].max() <= 1, f"{label}: {diff[interior].max()} LSB"
    else:
        diff = np.abs(frame.rgba.astype(np.float64) - ref.rgba)
        tol = 2e-5 * np.abs(ref.rgba) + 1e-6
        assert (diff[interior] <= tol[interior]).all(), f"{label}: {diff[interior].max():.3g}"
    return int(interior.sum())


def test_registered_with_its_chunk_and_type_name():
    assert LIGHT_TYPES["hemisphere"] is HemisphereLight
    assert light_type("hemisphere") is HemisphereLight
    src = s.gl.glsl.assemble("basic_effect.frag", {"LIGHTING_ENABLED": 1, "PER_PIXEL_LIGHTING": 1,
                                                "NUM_HEMISPHERE_LIGHTS": 1}).text
    assert "uniform HemisphereLight hemisphere_lights[NUM_HEMISPHERE_LIGHTS];" in src
    with pytest.raises(InvalidArgumentError, match=r"type: expected one of \['directional', 'hemisphere'"):
        light_type("rectangle")


def test_reference_term_by_hand():
    # M_a = (0.5, 0.5, 0.5); up = +Y in view space (identity view)
    e = s.BasicEffect(lighting_enabled=True, diffuse_color=(0.5, 0.5, 0.5))
    e.directional_light0.enabled = False
    e.lights = [HemisphereLight(sky_color=(1.0, 0.0, 0.0), ground_color=(0.0, 0.0, 1.0))]
    state = e.view_lighting()
    half = np.full(3, 0.5)
    m = ShadeMaterial(np.zeros(3), half, half, np.ones(3), 16.0, 1.0)
    N = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    got = shade(np.zeros_like(N) + [0.0, 0.0, -2.0], N, m, state)
    want = [[0.5, 0.0, 0.0], [0.0, 0.0, 0.5], [0.25, 0.0, 0.25], [0.25, 0.0, 0.25]]
    assert np.allclose(got, want, rtol=0, atol=1e-15)


def test_up_is_a_direction_in_view_space():
    e = s.BasicEffect(lighting_enabled=True)
    e.lights = [HemisphereLight(up=(0.0, 2.0, 0.0))]
    # a camera rolled 90 degrees (its up is world +X): world +Y points to view -X
    view = s.Camera(eye=(0.0, 0.0, 3.0), up=(1.0, 0.0, 0.0)).view
    rec = e.view_lighting(view=view).lights[-1]
    assert np.allclose(rec.up, [-1.0, 0.0, 0.0], rtol=0, atol=1e-15)


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_held_to_the_reference(make_renderer, shading, dtype):
    r = make_renderer(SIZE, dtype=dtype)
    e = hemi_effect(shading)
    assert e.defines()["NUM_HEMISPHERE_LIGHTS"] == 1
    f = r.render(SPHERE, e, camera=CAM, with_depth=True)
    ref = render_reference(SPHERE, e, SIZE, camera=CAM, dtype=dtype)
    compare(f, ref, dtype, f"hemisphere/{shading}/{dtype}")
    # and the term shows: without it the image is darker where the sky colour faces
    plain = hemi_effect(shading)
    plain.lights = []
    ref0 = render_reference(SPHERE, plain, SIZE, camera=CAM, dtype=dtype)
    assert (ref.rgba[..., 0] - ref0.rgba[..., 0])[ref.coverage].max() > 0.2


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
@pytest.mark.parametrize("vc", [1, 2])
def test_vertex_colours_replace_the_ambient_as_for_the_other_terms(make_renderer, shading, vc):
    r = make_renderer(SIZE, dtype="f4")
    rng = np.random.default_rng(3)
    m = s.Mesh(SPHERE.positions, SPHERE.indices, normals=SPHERE.normals,
               colors=np.c_[rng.uniform(0.2, 1.0, (len(SPHERE.positions), 3)), np.ones(len(SPHERE.positions))])
    e = hemi_effect(shading, vertex_color_enabled=True, ambient_light_color=(0.1, 0.1, 0.1))
    if vc == 2:
        e.ambient_color = (0.3, 0.9, 0.5)   # the material's own M_a: kept
    assert e.defines()["VERTEX_COLOR_ENABLED"] == vc
    f = r.render(m, e, camera=CAM, with_depth=True)
    compare(f, render_reference(m, e, SIZE, camera=CAM, dtype="f4"), "f4", f"hemisphere/vc{vc}/{shading}")


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_two_sided_back_faces_use_minus_n_and_the_back_material(make_renderer, shading):
    sphere = s.uv_sphere(8, 16)
    keep = ~np.all(sphere.positions[sphere.indices][:, :, 1] > 0.35, axis=1)   # open bowl: its inside shows
    bowl = s.Mesh(sphere.positions, sphere.indices[keep], normals=sphere.normals)
    cam = s.Camera(eye=(0.4, 1.5, 2.6), target=(0.0, -0.1, 0.0))
    r = make_renderer(SIZE, dtype="f4")
    e = hemi_effect(shading, two_sided=True, back_material=s.Material(diffuse_color=(0.2, 0.9, 0.3),
                                                                      ambient_color=(0.7, 0.2, 0.9)))
    f = r.render(bowl, e, camera=cam, with_depth=True)
    compare(f, render_reference(bowl, e, SIZE, camera=cam, dtype="f4"), "f4", f"hemisphere/two_sided/{shading}")


def test_gouraud_clamps_per_vertex_like_the_other_terms(make_renderer):
    r = make_renderer(SIZE, dtype="f4")
    e = hemi_effect("gouraud")
    e.lights[0].sky_color = (3.0, 3.0, 3.0)             # beyond 1 at the vertices: clamped there (no hdr)
    f = r.render(SPHERE, e, camera=CAM, with_depth=True)
    ref = render_reference(SPHERE, e, SIZE, camera=CAM, dtype="f4")
    rgb = ref.rgba[ref.coverage][:, :3]
    assert rgb.max() <= 1.0 + 1e-12 and (rgb > 1.0 - 1e-12).sum() > 100    # clamped at the vertices
    compare(f, ref, "f4", "hemisphere/clamped")


def test_no_hemisphere_light_is_exactly_todays_variant():
    e = hemi_effect("phong")
    e.lights = []
    d = e.defines()
    assert "NUM_HEMISPHERE_LIGHTS" not in d
    for light in (HemisphereLight(enabled=False), HemisphereLight(sky_color=(0, 0, 0), ground_color=(0, 0, 0))):
        e.lights = [light]
        assert e.defines() == d, light          # a disabled or black hemisphere light costs nothing
    e.lights = [HemisphereLight()]
    e.diffuse_color = (0, 0, 0)                 # M_a (folded to M_d) black: the term is zero
    assert "NUM_HEMISPHERE_LIGHTS" not in e.defines()


def test_uniforms_premultiplied_by_the_ambient_in_float64(renderer):
    e = hemi_effect("phong", ambient_color=(0.5, 0.25, 1.0))
    u = e.prepare().uniforms
    assert u["hemisphere_lights[0].sky_color"] == np.float32([0.45, 0.15, 0.2]).tobytes()
    assert u["hemisphere_lights[0].ground_color"] == np.float32([0.05, 0.075, 0.8]).tobytes()
    names = {m for m in renderer.programs.get(renderer.render(SPHERE, e, camera=CAM).variants[0]).members}
    assert {"hemisphere_lights[0].up", "hemisphere_lights[0].sky_color", "hemisphere_lights[0].ground_color"} <= names


def test_bad_values_name_the_argument():
    with pytest.raises(InvalidArgumentError, match=r"HemisphereLight\.up"):
        HemisphereLight(up=(0.0, 0.0, 0.0))
    with pytest.raises(InvalidArgumentError, match=r"HemisphereLight\.sky_color"):
        HemisphereLight(sky_color=(1.0, float("nan"), 0.0))
    e = s.BasicEffect(lighting_enabled=True)
    e.lights = ["sky"]
    with pytest.raises(InvalidArgumentError, match=r"lights\[0\]: expected a light of a registered type"):
        e.prepare()


def test_scene_file_entry(tmp_path):
    text = """
version = 1
size = [32, 32]
[camera]
eye = [0.0, 0.5, 3.0]
[[meshes]]
primitive = "uv_sphere"
[meshes.effect]
lighting_enabled = true
[[meshes.effect.lights]]
type = "hemisphere"
sky_color = [0.9, 0.6, 0.2]
ground_color = [0.1, 0.3, 0.8]
up = [0.0, 1.0, 0.0]
"""
    p = tmp_path / "hemi.toml"
    p.write_text(text)
    scene = s.Scene.load(p)
    e = scene.meshes[0].effect
    assert type(e.lights[0]) is HemisphereLight and e.lights[0].ground_color == (0.1, 0.3, 0.8)
    out = s.scene.codec.effect_to_dict(e)
    assert out["lights"] == [{"type": "hemisphere", "sky_color": [0.9, 0.6, 0.2], "ground_color": [0.1, 0.3, 0.8]}]
    bad = text.replace('type = "hemisphere"', 'type = "sky"')
    p.write_text(bad)
    with pytest.raises(InvalidArgumentError, match=r"lights\[0\]\.type: expected one of"):
        s.Scene.load(p)
