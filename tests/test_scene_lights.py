"""Scene lights: ``Scene.lights`` / ``[[lights]]`` / ``render(..., lights=[...])`` light every lit draw.

What is held here (docs/LIGHTING.md, "Scene lights"):

* a scene file with top-level ``[[lights]]`` renders bit-identical to the same lights repeated in
  every lit mesh's effect, on the GPU and in the reference, with the same shader variants;
* the GPU against the float64 reference on interior pixels, with scene lights on top of an
  effect's own; render_analytic takes them too;
* limits (8 per type: the frame's alone, and the effect's and the frame's together) and bad
  entries fail with the argument named, before any GL call;
* one light shared by two draws is placed and packed once per frame;
* unlit effects stay unlit; a frame without scene lights draws what it drew before.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import test_bad_input
from PIL import Image

import shadelab as sl
from shadelab.effects import TargetFormat
from shadelab.plan import plan_frame
from shadelab.reference import interior_mask, render_analytic, render_reference
from shadelab.reference.analytic import analytic_sphere

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
CAM = sl.Camera(eye=(0.0, 0.5, 4.0), target=(0.0, 0.0, 0.0), fov_y=45.0)


def _per_mesh(d: dict) -> dict:
    """A scene dict with its top-level lights moved into every lit mesh's effect ``lights`` (by hand)."""
    d = copy.deepcopy(d)
    lights = d.pop("lights")
    for m in d["meshes"]:
        eff = m.setdefault("effect", {})
        if eff.get("lighting_enabled"):
            eff["lights"] = [*eff.get("lights", []), *copy.deepcopy(lights)]
    return d


def _lit(**kw):
    e = sl.BasicEffect(lighting_enabled=True, **kw)
    e.directional_light0.enabled = False
    return e


class NoGL(test_bad_input.NoGL):
    """No program compiled, no mesh uploaded, no GL error, the target's pixels untouched."""

    def __enter__(self):
        super().__enter__()
        self.pixels = self.r.target.read_rgba().copy()
        return self

    def __exit__(self, *exc):
        super().__exit__(*exc)
        assert np.array_equal(self.r.target.read_rgba(), self.pixels)
        return False


# ----------------------------------------------------------------------------- the same as per mesh

def test_scene_file_lights_render_bit_identical_to_the_lights_repeated_per_mesh(gl_context):
    scene = sl.Scene.load(EXAMPLES / "lights.toml")
    assert [type(x).__name__ for x in scene.lights] == ["PointLight", "SpotLight", "HemisphereLight"]
    d = scene.to_dict()
    per_mesh = sl.Scene.from_dict(_per_mesh(d), base_dir=EXAMPLES)
    assert per_mesh.lights == [] and len(per_mesh.meshes[0].effect.lights) == 3
    dark = sl.Scene.from_dict({k: v for k, v in d.items() if k != "lights"}, base_dir=EXAMPLES)
    with sl.Renderer(scene.size, context=gl_context) as r:
        a, b, c = scene.render(r), per_mesh.render(r), dark.render(r)
    assert np.array_equal(a.rgba, b.rgba)
    assert a.variants == b.variants                 # the same variants (counts, masks, switches)
    assert (a.rgba != c.rgba).any(axis=-1).sum() > 1000   # the scene lights do light the floor and ball
    # the reference agrees with itself the same way (the same plan: the same lights in the same slots)
    ra = render_reference(scene.draws(), size=(80, 60), camera=scene.camera, lights=scene.lights, dtype="u1")
    rb = render_reference(per_mesh.draws(), size=(80, 60), camera=per_mesh.camera, dtype="u1")
    assert np.array_equal(ra.rgba, rb.rgba) and ra.coverage.sum() > 2000


def test_the_lights_example_keeps_its_golden_image_against_the_per_mesh_file(gl_context):
    # examples/lights.toml as it was before [[lights]] (every light in every lit effect), written out here
    old = sl.Scene.load(EXAMPLES / "lights.toml").to_dict()
    with sl.Renderer((160, 120), context=gl_context) as r:
        new = sl.Scene.load(EXAMPLES / "lights.toml").render(r).rgba
        before = sl.Scene.from_dict(_per_mesh(old), base_dir=EXAMPLES).render(r).rgba
    golden = np.asarray(Image.open(ROOT / "tests" / "baseline_images" / "test_scenes" / "example_lights.png"))
    assert np.array_equal(new, golden) and np.array_equal(before, golden)


def test_python_api_scene_lights_equal_effect_lights_on_gpu_reference_and_analytic(renderer):
    p = sl.PointLight(position=(1.5, 1.0, 2.0), diffuse_color=(1.0, 0.6, 0.3), attenuation=(0.5, 0.1, 0.05))
    s = sl.SpotLight(position=(-1.0, 2.0, 2.0), direction=(0.4, -0.6, -0.7), cutoff=35.0, inner_cutoff=25.0,
                     diffuse_color=(0.3, 0.5, 1.0))
    mesh = sl.uv_sphere(16, 32)
    own = _lit(prefer_per_pixel_lighting=True)
    own.point_lights, own.spot_lights = [p], [s]
    plain = _lit(prefer_per_pixel_lighting=True)
    a = renderer.render(mesh, own, camera=CAM).rgba
    b = renderer.render(mesh, plain, camera=CAM, lights=[p, s]).rgba
    assert np.array_equal(a, b) and a[..., :3].max() > 100
    assert not plain.point_lights and not plain.spot_lights      # the effect is not changed
    ra = render_reference(mesh, own, (64, 64), camera=CAM)
    rb = render_reference(mesh, plain, (64, 64), camera=CAM, lights=[p, s])
    assert np.array_equal(ra.rgba, rb.rgba)
    xa = render_analytic(analytic_sphere(), own, (32, 32), camera=CAM)
    xb = render_analytic(analytic_sphere(), plain, (32, 32), camera=CAM, lights=[p, s])
    assert np.array_equal(xa.rgba, xb.rgba) and xa.rgba[..., :3].max() > 0.3


# ----------------------------------------------------------------------------- GPU against the reference

@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_gpu_matches_the_reference_on_interior_pixels_with_scene_lights(make_renderer, shading):
    r = make_renderer((96, 72), dtype="f4")
    floor = sl.plane(size=4.0, segments=8)
    ball = sl.uv_sphere(16, 32, radius=0.7)
    e1 = sl.BasicEffect(lighting_enabled=True, shading=shading, diffuse_color=(0.6, 0.6, 0.6),
                        specular_power=24.0, world=sl.rotation_x(-90.0) @ sl.translation((0, -0.7, 0)))
    e1.enable_default_lighting()           # XNA's three directional lights, then the frame's
    e2 = sl.BasicEffect(lighting_enabled=True, shading=shading, diffuse_color=(0.8, 0.7, 0.5),
                        world=sl.translation((0.3, 0.0, 0.0)))
    e2.point_lights = [sl.PointLight(position=(0.0, 2.0, 1.0), diffuse_color=(0.2, 0.2, 0.4))]
    lights = [sl.DirectionalLight(direction=(1.0, -1.0, -0.5), diffuse_color=(0.4, 0.3, 0.2),
                                  specular_color=(0.5, 0.5, 0.5)),
              sl.PointLight(position=(-1.5, 1.5, 1.5), diffuse_color=(1.0, 0.5, 0.3), attenuation=(0.3, 0.0, 0.25)),
              sl.SpotLight(position=(1.5, 3.0, 0.5), direction=(-0.3, -1.0, -0.1), cutoff=30.0, inner_cutoff=20.0),
              sl.HemisphereLight(sky_color=(0.1, 0.15, 0.25), ground_color=(0.1, 0.07, 0.03))]
    draws = [(floor, e1), (ball, e2)]
    frame = r.render(draws, camera=CAM, lights=lights, with_depth=True)
    ref = render_reference(draws, size=(96, 72), camera=CAM, lights=lights, dtype="f4")
    assert dict(frame.variants[0].defines)["NUM_DIR_LIGHTS"] == "4"    # 3 of XNA's + 1 of the frame's
    # interior: the 3x3 neighbourhood is one draw (smooth shading is continuous across its triangles)
    interior = interior_mask(ref.draw_id + 1) & ref.coverage & (np.asarray(frame.depth) < 1.0)
    assert interior.sum() > 2000
    got = frame.rgba.astype(np.float64)[interior]
    want = ref.rgba[interior]
    tol = (2e-5 + 1e-7 * 24.0) * np.abs(want) + 1e-6
    assert (np.abs(got - want) <= tol).all(), np.abs(got - want).max()


def test_verify_passes_on_the_scene_lights_example(capsys):
    from shadelab.cli import main

    assert main(["verify", str(EXAMPLES / "lights.toml"), "--size", "64x48", "--threshold", "1/255"]) == 0
    assert "PASS" in capsys.readouterr().out


# ----------------------------------------------------------------------------- how they combine

def test_an_unlit_effect_stays_unlit_under_scene_lights(renderer):
    cube = sl.color_cube()
    e = sl.BasicEffect(vertex_color_enabled=True, world=sl.rotation_y(30.0))
    bright = [sl.DirectionalLight(diffuse_color=(5.0, 5.0, 5.0)), sl.HemisphereLight(sky_color=(3.0, 3.0, 3.0))]
    a = renderer.render(cube, e, camera=CAM).rgba
    frame = renderer.render(cube, e, camera=CAM, lights=bright)
    assert np.array_equal(a, frame.rgba) and dict(frame.variants[0].defines)["LIGHTING_ENABLED"] == "0"


def test_default_lighting_and_scene_lights_share_the_eight_directional_slots(renderer):
    e = sl.BasicEffect()
    e.enable_default_lighting()
    five = [sl.DirectionalLight(direction=(0.1 * i, -1.0, 0.0)) for i in range(5)]
    p = plan_frame([(sl.cube(), e)], CAM, TargetFormat(), size=(64, 64), lights=five)
    assert p.draws[0].prepared.defines["NUM_DIR_LIGHTS"] == 8
    assert p.draws[0].prepared.lighting.dir_lights[3].diffuse_color.tolist() == [1.0, 1.0, 1.0]  # after XNA's 3
    renderer.render(sl.cube(), sl.BasicEffect(), camera=CAM)
    with NoGL(renderer), pytest.raises(sl.LimitExceededError,
                                       match=r"^draws\[0\] lights: the effect's 3 enabled directional lights and "
                                             r"the frame's 6 make 9, more than MAX_LIGHTS_PER_TYPE=8 per draw$"):
        renderer.render(sl.cube(), e, camera=CAM, lights=[*five, sl.DirectionalLight()])


def test_more_scene_lights_of_a_type_than_the_limit_fail_naming_lights_before_any_gl_call(renderer):
    renderer.render(sl.cube(), sl.BasicEffect(), camera=CAM)
    nine = [sl.PointLight(position=(i, 1.0, 1.0)) for i in range(9)]
    with NoGL(renderer), pytest.raises(sl.LimitExceededError,
                                       match=r"^lights: at most MAX_LIGHTS_PER_TYPE=8 enabled point lights per "
                                             r"frame, got 9$"):
        renderer.render(sl.cube(), _lit(), camera=CAM, lights=nine)
    nine[8].enabled = False           # a disabled light does not count
    renderer.render(sl.cube(), _lit(), camera=CAM, lights=nine)
    with pytest.raises(sl.LimitExceededError, match=r"^lights: at most MAX_LIGHTS_PER_TYPE=8 enabled spot"):
        render_reference(sl.cube(), _lit(), (8, 8), lights=[sl.SpotLight() for _ in range(9)])
    nine[8].enabled = True
    with pytest.raises(sl.LimitExceededError, match=r"^lights: at most"):
        sl.Scene(meshes=[], lights=nine)


@pytest.mark.parametrize("lights,match", [
    ("sun", r"^lights: expected a list of shadelab lights \(one of DirectionalLight, PointLight, SpotLight, "
            r"HemisphereLight\), got str$"),
    ([sl.PointLight(), "sun"], r"^lights\[1\]: expected a light of a registered type \['directional', "
                               r"'hemisphere', 'point', 'spot'\] \(DirectionalLight, PointLight, \.\.\.\), got str$"),
    ([sl.Material()], r"^lights\[0\]: expected a light of a registered type .* got Material$"),
])
def test_bad_scene_light_arguments_are_named_before_any_gl_call(renderer, lights, match):
    renderer.render(sl.cube(), sl.BasicEffect(), camera=CAM)
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError, match=match):
        renderer.render(sl.cube(), _lit(), camera=CAM, lights=lights)


def test_a_scene_light_beyond_float32_in_view_space_is_named_before_any_gl_call(renderer):
    renderer.render(sl.cube(), sl.BasicEffect(), camera=CAM)
    far = sl.PointLight(position=(3.3e38, 3.3e38, -3.3e38))
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError,
                                       match=r"^lights\[1\]\.position: in view space \(position @ view\) it lies "
                                             r"beyond the float32 range"):
        renderer.render(sl.cube(), _lit(), camera=sl.Camera(eye=(0.0, 0.0, 3e38)), lights=[sl.PointLight(), far])


def test_one_light_object_twice_or_in_the_effect_too_is_refused(renderer):
    p = sl.PointLight()
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError,
                                       match=r"^lights\[1\]: the same light object as lights\[0\]"):
        renderer.render(sl.cube(), _lit(), camera=CAM, lights=[p, p])
    e = _lit()
    e.point_lights = [p]
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError,
                                       match=r"^draws\[0\] lights: lights\[0\] is also one of the effect's own "
                                             r"point lights \(it would shine twice\)"):
        renderer.render(sl.cube(), e, camera=CAM, lights=[p])


def test_an_effect_without_scene_lights_is_refused_in_a_frame_with_some(renderer):
    hl = sl.DiffuseEffect()
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError,
                                       match=r"^draws\[1\] effect: DiffuseEffect takes no scene lights and this "
                                             r"frame has 1 \(lights=\)"):
        renderer.render([(sl.cube(), _lit()), (sl.cube(), hl)], camera=CAM, lights=[sl.PointLight()])
    renderer.render([(sl.cube(), _lit()), (sl.cube(), hl)], camera=CAM, lights=[])    # none: drawn as before


# ----------------------------------------------------------------------------- packed once

def _count(monkeypatch, cls, name):
    calls = []
    orig = getattr(cls, name)

    def wrapped(*a, **k):
        calls.append(a)
        return orig(*a, **k)

    monkeypatch.setattr(cls, name, wrapped)
    return calls


def test_a_scene_light_shared_by_two_meshes_is_placed_and_packed_once_per_frame(renderer, monkeypatch):
    packs = _count(monkeypatch, sl.PointLight, "pack_view")
    places = _count(monkeypatch, sl.PointLight, "_place")
    p = sl.PointLight(position=(0.0, 2.0, 2.0))
    e1, e2 = _lit(diffuse_color=(1.0, 0.0, 0.0)), _lit(diffuse_color=(0.0, 1.0, 0.0))
    draws = [(sl.cube(), e1), (sl.uv_sphere(8, 16), e2)]
    plan = renderer.plan(draws, camera=CAM, lights=[p])
    assert (len(packs), len(places)) == (1, 1)
    r1, r2 = (d.prepared.lighting.point_lights[0] for d in plan.given)
    assert r1 is r2                                                    # one view-space record
    u1, u2 = (d.prepared.uniforms for d in plan.given)
    assert u1["point_lights[0].position"] == u2["point_lights[0].position"]
    assert u1["point_lights[0].diffuse_color"] != u2["point_lights[0].diffuse_color"]  # premultiplied per material
    renderer.render(draws, camera=sl.Camera(eye=(1.0, 1.0, 4.0)), lights=[p])   # a new view: once more
    assert (len(packs), len(places)) == (2, 2)
    # the same light held by each effect instead is packed once per draw (what scene lights save)
    del packs[:], places[:]
    f1, f2 = _lit(), _lit()
    f1.point_lights, f2.point_lights = [p], [p]
    renderer.plan([(sl.cube(), f1), (sl.cube(), f2)], camera=sl.Camera(eye=(2.0, 1.0, 4.0)))
    assert (len(packs), len(places)) == (2, 1)


def test_a_changed_scene_light_or_camera_is_drawn_in_the_next_frame(renderer):
    p = sl.PointLight(position=(0.0, 2.0, 2.0), diffuse_color=(1.0, 0.0, 0.0))
    e = _lit(prefer_per_pixel_lighting=True)
    m = sl.uv_sphere(12, 24)
    a = renderer.render(m, e, camera=CAM, lights=[p]).rgba.copy()
    p.diffuse_color = (0.0, 0.0, 1.0)
    b = renderer.render(m, e, camera=CAM, lights=[p]).rgba.copy()
    fresh = _lit(prefer_per_pixel_lighting=True)
    fresh.point_lights = [sl.PointLight(position=(0.0, 2.0, 2.0), diffuse_color=(0.0, 0.0, 1.0))]
    assert not np.array_equal(a, b) and np.array_equal(b, renderer.render(m, fresh, camera=CAM).rgba)
    p.enabled = False
    assert np.array_equal(renderer.render(m, e, camera=CAM, lights=[p]).rgba, renderer.render(m, e, camera=CAM).rgba)
    p.enabled = True
    cam2 = sl.Camera(eye=(3.0, 0.0, 3.0))
    assert np.array_equal(renderer.render(m, e, camera=cam2, lights=[p]).rgba,
                          renderer.render(m, fresh, camera=cam2).rgba)


# ----------------------------------------------------------------------------- no scene lights: as before

def test_without_scene_lights_the_plan_is_what_it_was(renderer):
    scene = sl.Scene.load(EXAMPLES / "torus.toml")
    draws = scene.draws()
    fmt = TargetFormat()
    bare = plan_frame(draws, scene.camera, fmt, size=scene.size)
    for lights in (None, []):
        p = plan_frame(draws, scene.camera, fmt, size=scene.size, lights=lights)
        for x, y in zip(bare.given, p.given, strict=True):
            assert x.prepared.key == y.prepared.key and x.prepared.uniforms == y.prepared.uniforms
    # the variant of a lit effect with its default light is spelled as it always was
    key = sl.BasicEffect(lighting_enabled=True).variant
    assert dict(key.defines)["NUM_DIR_LIGHTS"] == "1" and "NUM_HEMISPHERE_LIGHTS" not in dict(key.defines)
    assert dict(plan_frame([(sl.cube(), sl.BasicEffect(lighting_enabled=True))], None, fmt, size=(8, 8),
                           lights=[]).given[0].prepared.key.defines) == dict(key.defines)


# ----------------------------------------------------------------------------- scene files

def _scene_dict(**extra):
    return {"size": [32, 24], "camera": {"eye": [0, 0, 4]}, **extra,
            "meshes": [{"primitive": "cube", "transform": {"rotate": [30.0, 40.0, 0.0]},
                        "effect": {"lighting_enabled": True, "specular_color": [0.0, 0.0, 0.0],
                                   "directional_light0": {"enabled": False}}}]}


@pytest.mark.parametrize("lights,match", [
    ({"type": "point"}, r"^lights: expected a list of tables \(\[\[lights\]\]\), got dict$"),
    ([{"position": [0, 1, 0]}], r"^lights\[0\]: expected a table with a 'type' \(one of \['directional', "
                                r"'hemisphere', 'point', 'spot'\]\)"),
    ([{"type": "point"}, {"type": "sun"}], r"^lights\[1\]\.type: expected one of \['directional', 'hemisphere', "
                                           r"'point', 'spot'\], got 'sun'$"),
    ([{"type": "spot", "cutoff": 120}], r"^lights\[0\]\.cutoff: expected degrees in \[0, 90\] or exactly 180, "
                                        r"got 120$"),
    ([{"type": "point", "posiiton": [0, 1, 0]}], r"^lights\[0\]\.posiiton: unknown key; did you mean 'position'\?$"),
    ([{"type": "directional", "direction": [0, 0, 0]}], r"^lights\[0\]\.direction: "),
    ([{"type": "point", "attenuation": [0, 0, 0]}], r"^lights\[0\]\.attenuation: expected at least one"),
    ([{"type": "hemisphere", "sky_color": "blue?"}], r"^lights\[0\]\.sky_color: "),
    ([{"type": "point"}] * 9, r"^lights: at most MAX_LIGHTS_PER_TYPE=8 enabled point lights per frame, got 9$"),
])
def test_bad_lights_entries_are_named_by_key_path(lights, match):
    with pytest.raises(sl.InvalidArgumentError, match=match):
        sl.Scene.from_dict(_scene_dict(lights=lights))


def test_scene_lights_round_trip_and_take_overrides(tmp_path, gl_context):
    d = _scene_dict(lights=[{"type": "point", "position": [0.0, 2.0, 2.0], "diffuse_color": [1.0, 0.0, 0.0]},
                            {"type": "hemisphere", "sky_color": [0.0, 0.2, 0.0]}])
    s = sl.Scene.from_dict(d)
    out = s.to_dict()
    assert out["lights"] == [{"type": "point", "position": [0.0, 2.0, 2.0], "diffuse_color": [1.0, 0.0, 0.0]},
                             {"type": "hemisphere", "sky_color": [0.0, 0.2, 0.0]}]
    for name in ("s.toml", "s.json"):
        back = sl.Scene.load(s.save(tmp_path / name))
        assert back.to_dict() == out
    assert json.loads(s.dumps("json"))["lights"][1]["type"] == "hemisphere"
    assert "lights" not in sl.Scene.from_dict(_scene_dict()).to_dict(full=True)   # no [[lights]]: none written
    blue = s.with_overrides({"lights[0].diffuse_color": [0.0, 0.0, 1.0], "lights[1].enabled": False})
    assert blue.lights[0].diffuse_color == (0.0, 0.0, 1.0) and not blue.lights[1].enabled
    assert s.lights[0].diffuse_color == (1.0, 0.0, 0.0)                      # the scene itself is unchanged
    with pytest.raises(sl.InvalidArgumentError, match=r"lights\[0\]\.cutoff: unknown key"):
        s.with_overrides({"lights[0].cutoff": 30.0})
    with sl.Renderer((32, 24), context=gl_context) as r:
        red, bl = s.render(r).rgba, blue.render(r).rgba
    lit = red[..., 3] > 0
    assert red[lit][:, 0].max() > 50 and red[lit][:, 2].max() == 0
    assert bl[lit][:, 2].max() > 50 and bl[lit][:, 0].max() == 0 and bl[lit][:, 1].max() == 0
    c = s.copy()
    assert c.lights[0] is not s.lights[0] and c.lights[0] == s.lights[0]


# ----------------------------------------------------------------------------- render_stream

def test_render_stream_takes_scene_lights_per_stream_and_per_job(renderer):
    p = sl.PointLight(position=(0.0, 2.0, 2.0), diffuse_color=(1.0, 0.3, 0.1))
    q = sl.SpotLight(position=(1.0, 2.0, 2.0), direction=(-0.3, -0.6, -0.7), diffuse_color=(0.2, 0.4, 1.0))
    m, e = sl.uv_sphere(12, 24), _lit(prefer_per_pixel_lighting=True)
    cams = [sl.Camera(eye=(x, 0.5, 4.0)) for x in (-1.0, 0.0, 1.0)]
    want = [renderer.render(m, e, camera=c, lights=[p]).rgba for c in cams]
    want.append(renderer.render(m, e, camera=cams[0], lights=[q]).rgba)
    jobs = [*cams, {"camera": cams[0], "lights": [q]}]
    got = [f.rgba for f in renderer.render_stream(jobs, m, e, lights=[p])]
    assert all(np.array_equal(a, b) for a, b in zip(want, got, strict=True))
    assert not np.array_equal(want[0], want[1]) and not np.array_equal(want[0], want[3])
    with pytest.raises(sl.InvalidArgumentError, match=r"^jobs\[1\]: lights\[0\]: expected a light"):
        renderer.render_stream([cams[0], {"lights": ["sun"]}], m, e)
    with pytest.raises(sl.InvalidArgumentError, match=r"^lights: expected a list of shadelab lights"):
        renderer.render_stream(cams, m, e, lights=p)
