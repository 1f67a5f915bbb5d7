"""Scene files: the format, validation with key paths, round trips, golden images, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import tomllib
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

import shadelab as sl
from shadelab.cli import main
from shadelab.scene import SceneMesh, Transform, apply_overrides, dumps_toml

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def _scene_dict(**top):
    d = {
        "size": [32, 32],
        "camera": {"eye": [0.0, 0.0, 4.0]},
        "meshes": [
            {"primitive": "uv_sphere", "params": {"stacks": 8, "slices": 16},
             "effect": {"lighting_enabled": True}},
            {"primitive": "cube", "transform": {"translate": [1.0, 0.0, 0.0]},
             "effect": {"default_lighting": True, "specular_power": 4.0}},
        ],
    }
    d.update(top)
    return d


# ----------------------------------------------------------------------------- golden images

@pytest.mark.parametrize("name", ["torus", "lights", "glass", "toys", "pair", "stl_part"])
def test_example_scenes_match_their_golden_images(name, gl_context, image_regression):
    scene = sl.Scene.load(EXAMPLES / f"{name}.toml")
    with sl.Renderer(scene.size, context=gl_context) as r:
        frame = scene.render(r)
    assert frame.rgba.shape == (scene.size[1], scene.size[0], 4)
    image_regression.check(frame, f"example_{name}")


def test_every_example_file_loads_and_round_trips():
    files = sorted(EXAMPLES.glob("*.toml")) + sorted(EXAMPLES.glob("*.json"))
    assert len(files) >= 2
    for f in files:
        s = sl.Scene.load(f)
        d = s.to_dict()
        assert sl.Scene.loads(s.dumps("toml"), "toml", base_dir=f.parent).to_dict() == d, f
        assert sl.Scene.loads(s.dumps("json"), "json", base_dir=f.parent).to_dict() == d, f


# ----------------------------------------------------------------------------- round trips

def _code_scene() -> sl.Scene:
    eff = sl.BasicEffect(diffuse_color=(0.2, 0.5, 0.9), specular_power=7.5, shading="phong",
                         specular_model="phong", local_viewer=False, fog_enabled=True, fog_mode="exp2",
                         fog_density=0.3, fog_color=(0.1, 0.1, 0.1), alpha=0.75)
    eff.lighting_enabled = True
    eff.material.ambient_color = (0.1, 0.0, 0.0)
    eff.ambient_light_color = (0.2, 0.2, 0.2)
    eff.directional_light1.enabled = True
    eff.directional_light1.direction = (1.0, -1.0, 0.0)
    eff.point_lights = [sl.PointLight(position=(0, 2, 2), attenuation=(1, 0.1, 0.01))]
    eff.spot_lights = [sl.SpotLight(position=(0, 3, 0), direction=(0, -1, 0), cutoff=25, inner_cutoff=10, exponent=2)]
    tri = sl.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], colors=[[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]])
    return sl.Scene(
        meshes=[
            SceneMesh(primitive="torus", params={"minor_radius": 0.25}, effect=eff,
                      transform=Transform(rotate=(30, 10, 0), scale=0.8, translate=(0, 0.1, 0))),
            SceneMesh(mesh=tri, effect=sl.BasicEffect(vertex_color_enabled=True),
                      transform=Transform(matrix=sl.translation((0.5, 0.5, 0)))),
        ],
        camera=sl.Camera(eye=(0.5, 1.5, 3.0), fov_y=50, near=0.5, far=20),
        size=(40, 30), samples=0, dtype="f4", hdr=True, background=(0.05, 0.05, 0.1, 1.0))


@pytest.mark.parametrize("fmt", ["toml", "json"])
def test_scene_built_in_code_round_trips_through_its_file_form(fmt, tmp_path, gl_context):
    s = _code_scene()
    path = s.save(tmp_path / f"scene.{fmt}")
    t = sl.Scene.load(path)
    assert t.to_dict() == s.to_dict()
    assert t.to_dict(full=True) == s.to_dict(full=True)
    e0, e1 = s.meshes[0].effect, t.meshes[0].effect
    assert e1.defines() == e0.defines()
    assert e1.spot_lights == e0.spot_lights and e1.material == e0.material
    with sl.Renderer((8, 8), context=gl_context) as r:
        a, b = s.render(r), t.render(r)
    assert a.rgba.dtype == np.float32 and a.rgba.shape == (30, 40, 4)
    assert np.array_equal(a.rgba, b.rgba)
    assert np.isfinite(a.rgba).all() and (a.rgba[..., :3] > 0.2).any()


def test_the_written_toml_is_valid_toml_and_matches_the_json():
    s = _code_scene()
    assert tomllib.loads(s.dumps("toml")) == json.loads(s.dumps("json"))


@settings(max_examples=60, deadline=None)
@given(st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=12),
       st.lists(st.integers(-2**62, 2**62), max_size=4))
def test_the_toml_writer_round_trips_values_exactly(x, text, ints):
    d = {"x": x, "s": text, "i": ints, "t": {"y": [x, -x], "flag": True}, "a": [{"k": 1}, {"k": x}]}
    assert tomllib.loads(dumps_toml(d)) == d


def test_toml_is_written_by_tomli_w_and_read_by_tomllib_or_tomli_on_310():
    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert any(d.replace(" ", "").startswith("tomli-w") for d in deps), deps
    assert any(d.replace(" ", "").startswith("tomli>") and "python_version<'3.11'" in d.replace(" ", "")
               for d in deps), deps                      # requires-python >= 3.10 has no tomllib there
    import shadelab.scene.codec as S  # the module that writes TOML
    assert not hasattr(S, "_toml_value")                 # no hand-written writer left


def test_the_toml_writer_takes_numpy_values_and_leaves_none_keys_out():
    d = {"v": np.array([1.5, -2.0]), "n": np.int64(3), "f": np.float32(0.25), "b": np.bool_(True),
         "skip": None, "t": {"u": (1, 2), "gone": None}}
    assert tomllib.loads(dumps_toml(d)) == {"v": [1.5, -2.0], "n": 3, "f": 0.25, "b": True, "t": {"u": [1, 2]}}
    with pytest.raises(sl.InvalidArgumentError, match="TOML has no null"):
        dumps_toml({"a": [1, None]})
    with pytest.raises(sl.InvalidArgumentError, match="cannot write to TOML"):
        dumps_toml({"a": object()})


def test_transform_order_is_scale_rotate_xyz_translate():
    t = Transform(translate=(1, 2, 3), rotate=(10, 20, 30), scale=(2, 3, 4))
    expect = (sl.scaling((2, 3, 4)) @ sl.rotation_x(10) @ sl.rotation_y(20) @ sl.rotation_z(30)
              @ sl.translation((1, 2, 3)))
    np.testing.assert_allclose(t.world(), expect)
    p = np.array([1.0, 0.0, 0.0, 1.0]) @ Transform(translate=(0, 0, 5), rotate=(0, 90, 0)).world()
    np.testing.assert_allclose(p, [0, 0, 4, 1], atol=1e-12)  # +X turned about +Y to -Z, then moved


def test_default_lighting_is_applied_first_and_explicit_keys_win():
    s = sl.Scene.from_dict(_scene_dict())
    e = s.meshes[1].effect
    ref = sl.BasicEffect()
    ref.enable_default_lighting()
    assert e.lighting_enabled and e.directional_light2 == ref.directional_light2
    assert e.ambient_light_color == ref.ambient_light_color and e.specular_power == 4.0


def test_scene_render_resizes_a_given_renderer_and_restores_its_hdr(gl_context):
    s = sl.Scene.from_dict(_scene_dict(size=[24, 16], dtype="f4", hdr=True))
    with sl.Renderer((64, 64), context=gl_context) as r:
        f = s.render(r)
        assert f.rgba.shape == (16, 24, 4) and f.dtype == "f4" and r.hdr is False
    g = s.render()  # its own renderer
    assert np.array_equal(f.rgba, g.rgba)


def test_a_mesh_file_is_read_through_trimesh_relative_to_the_scene(tmp_path, gl_context):
    import trimesh

    (tmp_path / "meshes").mkdir()
    box = trimesh.creation.box(extents=(1.5, 1.5, 1.5))
    box.export(tmp_path / "meshes" / "box.stl")  # STL: no vertex normals -> computed
    (tmp_path / "s.toml").write_text(
        'size = [32, 32]\n[camera]\neye = [2.0, 2.0, 3.0]\n'
        '[[meshes]]\nfile = "meshes/box.stl"\n[meshes.effect]\ndefault_lighting = true\n')
    s = sl.Scene.load(tmp_path / "s.toml")
    with sl.Renderer((32, 32), context=gl_context) as r:
        f = s.render(r)
    assert (f.rgba[..., :3].max(axis=-1) > 30).sum() > 100
    assert s.to_dict()["meshes"][0]["file"] == "meshes/box.stl"
    s.meshes[0].file = "meshes/nothere.obj"
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.file: no such file"):
        s.render()


def test_an_inline_mesh_needs_indices_and_validates_its_arrays():
    d = _scene_dict(meshes=[{"positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "indices": [[0, 1, 5]]}])
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.indices: "):
        sl.Scene.from_dict(d)
    d["meshes"][0].pop("indices")
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.indices: required with positions"):
        sl.Scene.from_dict(d)


# ----------------------------------------------------------------------------- validation

def _set(d, path, value):
    return apply_overrides(d, {path: value})


BAD = [
    ("meshes[1].effect.specular_power", -1, "meshes[1].effect.specular_power: expected >= 0, got -1"),
    ("meshes[0].effect.specular_powr", 3,
     "meshes[0].effect.specular_powr: unknown key; did you mean 'specular_power'?"),
    ("camra", {}, "camra: unknown key; did you mean 'camera'?"),
    ("camera.fov", 30, "camera.fov: unknown key; did you mean 'fov_y'?"),
    ("camera.target", [0.0, 0.0, 4.0], "camera.target: must differ from eye"),
    ("camera.fov_y", 200, "camera.fov_y: expected degrees in (0, 180), got 200"),
    ("meshes[0].primitive", "uv_spere", "meshes[0].primitive: unknown primitive 'uv_spere'; did you mean 'uv_sphere'?"),
    ("meshes[0].params.stack", 3, "meshes[0].params.stack: unknown key; did you mean 'stacks'?"),
    ("meshes[0].params.stacks", 1, "meshes[0].params.stacks: "),
    ("meshes[0].effect.diffuse_color", [1, 2], "meshes[0].effect.diffuse_color: expected 3 components"),
    ("meshes[0].effect.diffuse_color", "Chartreuse-ish", "meshes[0].effect.diffuse_color: "),
    ("meshes[0].effect.lighting_enabled", 1, "meshes[0].effect.lighting_enabled: expected True or False, got 1"),
    ("meshes[0].effect.shading", "toon", "meshes[0].effect.shading: expected one of 'flat', 'gouraud', 'phong'"),
    ("meshes[0].effect.world", [[1, 0, 0, 0]] * 4,
     "meshes[0].effect.world: is set by the scene; use the mesh's transform"),
    ("meshes[0].effect.spot_lights", [{"cutoff": 120}],
     "meshes[0].effect.spot_lights[0].cutoff: expected degrees in [0, 90] or exactly 180"),
    ("meshes[0].effect.spot_lights", [{"cutof": 20}],
     "meshes[0].effect.spot_lights[0].cutof: unknown key; did you mean 'cutoff'?"),
    ("meshes[0].effect.point_lights", [{"attenuation": [0, 0, 0]}],
     "meshes[0].effect.point_lights[0].attenuation: expected at least one"),
    ("meshes[0].effect.point_lights", {"position": [0, 0, 0]},
     "meshes[0].effect.point_lights: expected a list of tables"),
    ("meshes[0].effect.directional_light1", {"direction": [0, 0, 0]},
     "meshes[0].effect.directional_light1.direction: expected a non-zero vector"),
    ("meshes[1].effect.material", {"specular_power": 2},
     "meshes[1].effect.material.specular_power: also given as meshes[1].effect.specular_power"),
    ("meshes[0].effect.material", {"alpah": 1}, "meshes[0].effect.material.alpah: unknown key; did you mean 'alpha'?"),
    ("meshes[1].transform.matrix", np.eye(4).tolist(),
     "meshes[1].transform.matrix: give either matrix or translate/rotate/scale"),
    ("meshes[0].transform.matrix", [[1, 0, 0]] * 4, "meshes[0].transform.matrix: expected a 4x4 matrix"),
    ("meshes[1].transform.translate", [0, 0], "meshes[1].transform.translate: expected 3 components"),
    ("meshes[0].file", "x.obj", "meshes[0]: expected one of primitive, file or positions, got primitive, file"),
    ("meshes[0].compute_normals", "weighted", "meshes[0].compute_normals: expected one of 'mean', 'area', 'angle'"),
    ("size", [0, 10], "size: expected width >= 1, got 0"),
    ("samples", -1, "samples: expected >= 0, got -1"),
    ("dtype", "u8", "dtype: expected one of 'u1', 'f2', 'f4', got 'u8'"),
    ("background", [1, 2], "background: "),
    ("version", 2, "version: expected 1, got 2"),
    ("version", True, "version: expected 1, got True"),
    ("version", 1.0, "version: expected 1, got 1.0"),
    ("meshes", {"primitive": "cube"}, "meshes: expected a list of tables"),
    ("meshes[0].effect.blend", "add", "meshes[0].effect.blend: expected one of 'opaque', 'alpha', 'premultiplied'"),
    ("meshes[0].effect.cull", "both", "meshes[0].effect.cull: expected one of 'none', 'back', 'front'"),
    ("meshes[0].effect.depth_sort", "pixels", "meshes[0].effect.depth_sort: expected one of 'object', 'triangles'"),
    ("meshes[0].effect.two_sided", "yes", "meshes[0].effect.two_sided: expected True or False"),
    ("meshes[0].effect.back_material", {"difuse_color": [1, 0, 0]},
     "meshes[0].effect.back_material.difuse_color: unknown key; did you mean 'diffuse_color'?"),
    ("meshes[0].effect.back_material", {"alpha": 2}, "meshes[0].effect.back_material.alpha: expected"),
    ("meshes[0].effect.texture_enabled", True, "meshes[0].effect.texture_enabled: true but the effect has no texture"),
    ("meshes[0].effect.texture", {"filter": "linear"},
     "meshes[0].effect.texture.file: expected the path of an image file"),
    ("meshes[0].effect.texture", {"file": "nowhere.png"}, "meshes[0].effect.texture.file: no such file"),
    ("meshes[0].effect.texture", {"file": "x.png", "filtr": "nearest"},
     "meshes[0].effect.texture.filtr: unknown key; did you mean 'filter'?"),
    ("srgb", 1, "srgb: expected True or False, got 1"),
]


@pytest.mark.parametrize("path, value, message", BAD, ids=[b[0] + "=" + repr(b[1])[:20] for b in BAD])
def test_bad_values_fail_naming_the_key_path(path, value, message):
    d = _set(_scene_dict(), path, value)
    with pytest.raises(sl.InvalidArgumentError) as exc:
        sl.Scene.from_dict(d)
    assert str(exc.value).startswith(message), str(exc.value)
    assert "\n" not in str(exc.value)


def test_a_mesh_without_a_source_and_too_many_lights_fail_clearly():
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]: expected one of primitive, file or positions"):
        sl.Scene.from_dict(_scene_dict(meshes=[{"effect": {}}]))
    d = _set(_scene_dict(), "meshes[0].effect.point_lights", [{}] * (sl.MAX_LIGHTS_PER_TYPE + 1))
    with pytest.raises(sl.LimitExceededError, match=r"^meshes\[0\]\.effect: point lights: at most"):
        sl.Scene.from_dict(d)


def test_syntax_errors_name_the_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("size = [32, 32\n")
    with pytest.raises(sl.InvalidArgumentError, match="broken.toml: invalid TOML"):
        sl.Scene.load(p)
    with pytest.raises(sl.InvalidArgumentError, match="expected a .toml or .json file"):
        sl.Scene.load(p.with_suffix(".yaml").write_text("") or p.with_suffix(".yaml"))


# ----------------------------------------------------------------------------- overrides

def test_overrides_set_values_by_key_path():
    s = sl.Scene.from_dict(_scene_dict())
    t = s.with_overrides({"camera.eye[1]": 2.0, "effect.diffuse_color": [1, 0, 0],
                          "meshes[1].transform.rotate[1]": 45, "size": [16, 8]})
    assert t.camera.eye == (0.0, 2.0, 4.0) and t.size == (16, 8)
    assert all(m.effect.diffuse_color == (1.0, 0.0, 0.0) for m in t.meshes)
    assert t.meshes[1].transform.rotate == (0.0, 45.0, 0.0)
    assert s.camera.eye == (0.0, 0.0, 4.0) and s.meshes[0].effect.diffuse_color == (1.0, 1.0, 1.0)  # untouched
    u = s.with_overrides({"meshes[0].effect.default_lighting": True})
    ref = sl.BasicEffect()
    ref.enable_default_lighting()
    assert u.meshes[0].effect.directional_light1 == ref.directional_light1
    with pytest.raises(sl.InvalidArgumentError, match=r"meshes\[5\] is out of range \(length 2\)"):
        s.with_overrides({"meshes[5].effect.alpha": 0.5})
    with pytest.raises(sl.InvalidArgumentError, match="cannot parse"):
        s.with_overrides({"camera..eye": 1})


# ----------------------------------------------------------------------------- CLI

def test_cli_renders_a_scene_file_like_the_api(tmp_path, capsys, gl_context):
    out = tmp_path / "t.png"
    assert main(["render", str(EXAMPLES / "torus.toml"), "-o", str(out), "--size", "48x40"]) == 0
    img = np.asarray(Image.open(out))
    s = sl.Scene.load(EXAMPLES / "torus.toml")
    s.size = (48, 40)
    with sl.Renderer((8, 8), context=gl_context) as r:
        assert np.array_equal(img, s.render(r).rgba)
    npy = tmp_path / "t.npy"
    assert main(["render", str(EXAMPLES / "lights.toml"), "-o", str(npy)]) == 0
    assert np.load(npy).shape == (120, 160, 4)


def test_cli_scene_errors_exit_2_with_one_line(tmp_path, capsys):
    p = tmp_path / "bad.json"
    d = _set(_scene_dict(), "meshes[1].effect.specular_power", -1)
    p.write_text(json.dumps(d))
    assert main(["render", str(p), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "shadelab: error: meshes[1].effect.specular_power: expected >= 0, got -1"
    assert main(["render", str(tmp_path / "missing.toml"), "-o", str(tmp_path / "x.png")]) == 2
    assert "no such file" in capsys.readouterr().err


# ----------------------------------------------------------------------------- review regressions

def test_one_effect_shared_by_two_meshes_draws_each_at_its_own_transform(gl_context):
    e = sl.BasicEffect(diffuse_color=(1.0, 0.0, 0.0))
    meshes = [SceneMesh(primitive="cube", params={"size": 0.5}, effect=e, transform=Transform(translate=(-1, 0, 0))),
              SceneMesh(primitive="cube", params={"size": 0.5}, effect=e, transform=Transform(translate=(1, 0, 0)))]
    s = sl.Scene(meshes=meshes, camera=sl.Camera(eye=(0.0, 0.0, 5.0)), size=(64, 32))
    with sl.Renderer((64, 32), context=gl_context) as r:
        shared = s.render(r).rgba
        separate = sl.Scene.from_dict(s.to_dict()).render(r).rgba
    assert shared[16, :32, 0].max() == 255 and shared[16, 32:, 0].max() == 255  # both cubes drawn
    assert np.array_equal(shared, separate)


def test_load_a_scene_file_that_is_not_utf8_is_an_invalid_argument(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_bytes(b"\xff\xfe\x00size = [1, 2]")
    with pytest.raises(sl.InvalidArgumentError, match=r"bad.toml: .*UTF-8"):
        sl.Scene.load(p)


def test_overrides_index_into_tuples_inside_lists_without_touching_the_input():
    from shadelab.scene import apply_overrides

    d = {"grid": [(0, 1), (2, 3)], "camera": {"eye": (0.0, 0.0, 4.0)}}
    out = apply_overrides(d, {"grid[1][0]": 9, "camera.eye[2]": 5.0})
    assert out["grid"] == [(0, 1), [9, 3]] and out["camera"]["eye"] == [0.0, 0.0, 5.0]
    assert d == {"grid": [(0, 1), (2, 3)], "camera": {"eye": (0.0, 0.0, 4.0)}}  # a deep copy was changed
    with pytest.raises(sl.InvalidArgumentError, match=r"grid\[1\]\[0\]\[0\] indexes something that is not a list"):
        apply_overrides(d, {"grid[1][0][0]": 1})


# ----------------------------------------------------------------------------- BasicEffect parity keys

def _textured_scene_file(tmp_path) -> Path:
    rng = np.random.default_rng(4)
    Image.fromarray(rng.integers(0, 256, (8, 8, 4), dtype=np.uint8)).save(tmp_path / "tex.png")
    (tmp_path / "parity.toml").write_text("""
size = [48, 40]
srgb = true
background = [0.2, 0.2, 0.3, 1.0]
[camera]
eye = [0.4, 0.8, 3.0]
[[meshes]]
primitive = "plane"
transform = { rotate = [-60, 0, 0] }
[meshes.effect]
texture_enabled = true
texture = { file = "tex.png", filter = "nearest", wrap = ["clamp", "mirror"], mipmaps = true }
two_sided = true
lighting_enabled = true
default_lighting = true
back_material = { diffuse_color = [1.0, 0.3, 0.2] }
[[meshes]]
primitive = "uv_sphere"
params = { radius = 0.5 }
[meshes.effect]
alpha = 0.5
blend = "premultiplied"
depth_sort = "triangles"
cull = "none"
""")
    return tmp_path / "parity.toml"


def test_textures_faces_blending_and_srgb_in_a_scene_file(tmp_path, gl_context):
    s = sl.Scene.load(_textured_scene_file(tmp_path))
    e0, e1 = s.meshes[0].effect, s.meshes[1].effect
    assert s.srgb and e0.texture.path == str(tmp_path / "tex.png") and e0.texture.filter == "nearest"
    assert e0.texture.wrap == ("clamp", "mirror") and e0.texture.mipmaps and e0.two_sided
    assert e0.back_material.diffuse_color == (1.0, 0.3, 0.2)
    assert (e1.blend, e1.depth_sort, e1.cull) == ("premultiplied", "triangles", "none")
    # the same scene through the API
    tex = sl.Texture(tmp_path / "tex.png", filter="nearest", wrap=("clamp", "mirror"), mipmaps=True)
    a = sl.BasicEffect(texture_enabled=True, texture=tex, two_sided=True, lighting_enabled=True,
                       back_material=sl.Material(diffuse_color=(1.0, 0.3, 0.2)))
    a.enable_default_lighting()
    a.world = sl.rotation_x(-60)
    b = sl.BasicEffect(alpha=0.5, blend="premultiplied", depth_sort="triangles")
    with sl.Renderer((48, 40), context=gl_context, srgb=True) as r:
        want = r.render([(sl.plane(), a), (sl.uv_sphere(radius=0.5), b)], camera=sl.Camera(eye=(0.4, 0.8, 3.0)),
                        clear_color=(0.2, 0.2, 0.3, 1.0)).rgba
    with sl.Renderer((8, 8), context=gl_context) as r:
        got = s.render(r).rgba
        assert r.target.srgb                                     # resized into an sRGB target
    assert np.array_equal(got, want)
    # round trip: the texture file is written relative to the scene
    d = s.to_dict()
    assert d["srgb"] is True and d["meshes"][0]["effect"]["texture"] == {
        "file": "tex.png", "filter": "nearest", "mipmaps": True, "wrap": ["clamp", "mirror"]}
    again = sl.Scene.load(s.save(tmp_path / "again.toml"))
    assert again.to_dict() == d
    assert again.meshes[0].effect.texture is e0.texture           # one Texture per file and sampler


def test_an_in_memory_texture_overrides_but_has_no_file_form(gl_context):
    tex = sl.Texture(np.full((2, 2, 4), 200, np.uint8))
    s = sl.Scene(meshes=[SceneMesh(primitive="plane", effect=sl.BasicEffect(texture_enabled=True, texture=tex))],
                 camera=sl.Camera(eye=(0, 0, 3)), size=(16, 16))
    t = s.with_overrides({"camera.eye": [0, 0, 2.5]})
    assert t.meshes[0].effect.texture is tex and t.camera.eye == (0.0, 0.0, 2.5)
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.effect\.texture: a texture made from an array"):
        s.to_dict()


def test_render_many_renders_a_textured_scene_file_in_its_workers(tmp_path, gl_context):
    path = _textured_scene_file(tmp_path)
    s = sl.Scene.load(path)
    with sl.Renderer((8, 8), context=gl_context) as r:
        want = s.render(r).rgba
    results = list(sl.render_many([s, (s, {"background": [0.2, 0.2, 0.3, 1.0]})], workers=1))
    assert all(res.error is None for res in results), [res.error for res in results]
    assert all(np.array_equal(res.frame.rgba, want) for res in results)
    assert not np.array_equal(want[0, 0], want[20, 24])            # not a blank frame


def test_the_glass_example_matches_the_reference(gl_context):
    # mipmapped texture, two-sided lighting, a depth-sorted blended sphere: the float64 reference
    from shadelab.reference import interior_mask, render_reference, to_uint8
    from shadelab.testing.compare import neighborhood_compare

    scene = sl.Scene.load(EXAMPLES / "glass.toml")
    with sl.Renderer(scene.size, context=gl_context) as r:
        got = scene.render(r).rgba
    ref = render_reference(scene.draws(), size=scene.size, camera=scene.camera, clear_color=scene.background,
                           dtype=scene.dtype)
    want = to_uint8(ref.rgba)
    inner = interior_mask(ref.fragment_ids()) & ref.coverage
    assert inner.sum() > 0.5 * ref.coverage.sum()
    assert np.abs(got.astype(int) - want.astype(int))[inner].max() <= 1
    assert neighborhood_compare(got, want, threshold=2 / 255).passed


def test_cli_renders_an_srgb_textured_scene_file_like_the_api(tmp_path, capsys, gl_context):
    path = _textured_scene_file(tmp_path)
    out = tmp_path / "p.png"
    assert main(["render", str(path), "-o", str(out)]) == 0
    with sl.Renderer((8, 8), context=gl_context) as r:
        want = sl.Scene.load(path).render(r).rgba
    assert np.array_equal(np.asarray(Image.open(out)), want)


def test_texture_sampler_keys_can_be_overridden_and_keep_the_pixels(tmp_path):
    s = sl.Scene.load(_textured_scene_file(tmp_path))
    tex = s.meshes[0].effect.texture
    t = s.with_overrides({"meshes[0].effect.texture.filter": "linear", "meshes[0].effect.texture.mipmaps": False})
    got = t.meshes[0].effect.texture
    assert (got.filter, got.mipmaps, got.wrap) == ("linear", False, ("clamp", "mirror"))
    assert got.data is tex.data and got.path == tex.path              # the same pixels, resampled
    assert s.with_overrides({"camera.eye[0]": 0.5}).meshes[0].effect.texture is tex   # untouched: the same object
    p = s.with_overrides({"meshes[0].effect.texture.premultiplied": True}).meshes[0].effect.texture
    assert p.premultiplied and p.data is tex.data and p.path == tex.path   # still saveable: it has its file
    assert s.with_overrides({"meshes[0].effect.texture.premultiplied": True}).meshes[0].effect.texture is p
    f = s.with_overrides({"meshes[0].effect.texture.file": "tex.png"}).meshes[0].effect.texture
    assert f.path == tex.path and f.filter == tex.filter                    # a file override reads that file
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.effect\.texture\.filter: expected one of"):
        s.with_overrides({"meshes[0].effect.texture.filter": "cubic"})


def test_saving_elsewhere_rewrites_texture_and_mesh_paths_relative_to_the_new_file(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    s0 = sl.Scene.load(_textured_scene_file(src))
    s0.meshes.append(SceneMesh(file="box.obj"))                   # relative to the scene's folder (src)
    d = s0.to_dict()
    assert d["meshes"][2]["file"] == "box.obj" and d["meshes"][0]["effect"]["texture"]["file"] == "tex.png"
    out = tmp_path / "elsewhere" / "deep"
    out.mkdir(parents=True)
    saved = sl.Scene.load(s0.save(out / "copy.toml"))
    assert saved.meshes[0].effect.texture.path == str((src / "tex.png").resolve())
    e = saved.to_dict()
    assert e["meshes"][0]["effect"]["texture"] == {**d["meshes"][0]["effect"]["texture"], "file": "../../src/tex.png"}
    assert e["meshes"][2]["file"] == "../../src/box.obj"
    assert (out / "../../src/box.obj").resolve() == (src / "box.obj").resolve()


def test_a_texture_file_that_is_a_folder_is_named_as_such(tmp_path):
    (tmp_path / "tex.png").mkdir()
    d = _set(_scene_dict(), "meshes[0].effect.texture", {"file": "tex.png"})
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.effect\.texture\.file: not a file: "):
        sl.Scene.from_dict(d, base_dir=tmp_path)


# ----------------------------------------------------------------------------- issue 13, items 7 and 9
def test_a_zero_scale_names_the_transform_key_path():
    d = {"meshes": [{"primitive": "cube", "transform": {"scale": 0}}]}
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.transform\.scale: expected non-zero factors"):
        sl.Scene.from_dict(d)
    d["meshes"][0]["transform"]["scale"] = [1, 0, 1]
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.transform\.scale: expected non-zero factors"):
        sl.Scene.from_dict(d)


def test_a_zero_scale_override_names_the_transform_key_path():
    scene = sl.Scene.from_dict({"meshes": [{"primitive": "cube", "effect": {"default_lighting": True}}]})
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[0\]\.transform\.scale: expected non-zero"):
        scene.with_overrides({"transform.scale": 0.0})


def test_an_override_indexing_a_misspelt_key_gets_a_did_you_mean():
    scene = sl.Scene.from_dict({"meshes": [{"primitive": "cube"}]})
    with pytest.raises(sl.InvalidArgumentError,
                       match=r"^overrides\['camera\.eyes\[0\]'\]: camera\.eyes: unknown key; did you mean 'eye'\?$"):
        scene.with_overrides({"camera.eyes[0]": 1.0})


def test_a_bytes_like_colour_in_a_scene_warns_naming_its_key_path():
    d = {"meshes": [{"primitive": "cube", "effect": {"lighting_enabled": True, "diffuse_color": [255, 128, 0],
                                                      "point_lights": [{"diffuse_color": [0, 200, 0]}]}}]}
    with pytest.warns(UserWarning) as rec:
        sl.Scene.from_dict(d)
    msgs = sorted(str(w.message).split(":")[0] for w in rec)
    assert msgs == ["meshes[0].effect.diffuse_color", "meshes[0].effect.point_lights[0].diffuse_color"]
