"""Scene import (glTF, OBJ+MTL, PLY, STL): node transforms, materials, textures, cameras, bad input."""

from __future__ import annotations

import json
import math
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

import shadelab as sl
from shadelab.scene import SceneMesh, Transform

ROOT = Path(__file__).resolve().parent.parent
ASSETS = ROOT / "examples" / "assets"


def _power(roughness: float) -> float:
    """docs/SCENES.md: specular power 2 / alpha^2 - 2, alpha = roughness^2, clamped to [1, 1024]."""
    return min(max(2.0 / roughness ** 4 - 2.0, 1.0), 1024.0)


def _lit(**kw) -> sl.BasicEffect:
    e = sl.BasicEffect(shading="phong")
    e.enable_default_lighting()
    for k, v in kw.items():
        setattr(e, k, v)
    return e


def _copy_asset(tmp_path: Path, *names: str) -> Path:
    for n in names:
        shutil.copy(ASSETS / n, tmp_path / n)
    return tmp_path / names[0]


def _edit_gltf(path: Path, edit) -> Path:
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    return path


# ----------------------------------------------------------------------------- glTF

def _toys_by_hand(imported: sl.Scene) -> sl.Scene:
    """examples/assets/toys.gltf built by hand: the materials and nodes make_assets.py writes, mapped as documented.

    The geometry is the imported meshes' (what trimesh decoded); effects and transforms are written here.
    """
    geo = {m.name: m.mesh for m in imported.meshes}
    checker = sl.Texture(str(ASSETS / "checker.png"), filter="nearest", mipmaps=True, wrap="repeat", srgb=True)
    floor = _lit(diffuse_color=(0.9, 0.85, 0.8), specular_color=(0.04,) * 3, specular_power=_power(0.75),
                 texture=checker, texture_enabled=True, cull="back")
    paint = _lit(diffuse_color=(0.55, 0.1, 0.07), specular_color=(0.04,) * 3, specular_power=_power(0.5),
                 emissive_color=(0.05, 0.0, 0.0), two_sided=True, cull="none")
    gold_base = np.array([1.0, 0.75, 0.3])
    gold = _lit(diffuse_color=tuple(gold_base * 0.3), specular_color=tuple(0.04 * 0.3 + gold_base * 0.7),
                specular_power=_power(0.35), cull="back")
    return sl.Scene(meshes=[
        SceneMesh(mesh=geo["ball"], effect=gold, transform=Transform(scale=0.45, translate=(0.75, -0.05, 0.2))),
        SceneMesh(mesh=geo["ball_small"], effect=gold.copy(), transform=Transform(scale=0.2,
                                                                                  translate=(0.2, -0.3, 0.9))),
        SceneMesh(mesh=geo["crate"], effect=paint,
                  transform=Transform(rotate=(0, 45, 0), translate=(-0.7, -0.15, 0.1))),
        SceneMesh(mesh=geo["floor"], effect=floor, transform=Transform(rotate=(-90, 0, 0), translate=(0, -0.5, 0))),
    ], camera=imported.camera, size=imported.size, background=(0.05, 0.06, 0.09, 1.0))


def test_gltf_nodes_materials_and_texture_render_as_the_scene_built_by_hand(gl_context):
    with warnings.catch_warnings():
        warnings.simplefilter("error")        # nothing in toys.gltf goes unmapped: no warning
        scene = sl.load_scene(ASSETS / "toys.gltf", size=(96, 72))
    scene.background = (0.05, 0.06, 0.09, 1.0)
    assert [m.name for m in scene.meshes] == ["ball", "ball_small", "crate", "floor"]
    assert scene.meshes[0].mesh is scene.meshes[1].mesh           # two instances of one mesh: one Mesh
    hand = _toys_by_hand(scene)
    for got, want in zip(scene.meshes, hand.meshes, strict=True):
        np.testing.assert_allclose(got.transform.world(), want.transform.world(), atol=1e-15)
    with sl.Renderer((96, 72), context=gl_context) as r:
        a = scene.render(r).rgba
        b = hand.render(r).rgba
        plain = sl.Scene(meshes=[SceneMesh(mesh=m.mesh, effect=_lit(), transform=m.transform) for m in scene.meshes],
                         camera=scene.camera, size=scene.size, background=scene.background).render(r).rgba
    assert np.array_equal(a, b)
    assert not np.array_equal(a, plain)                              # the materials show
    # the geometry is shadelab's primitives as make_assets.py wrote them
    np.testing.assert_array_equal(scene.meshes[2].mesh.positions, sl.cube(0.7).positions)


def test_gltf_camera_is_the_camera_node():
    cam = sl.load_scene(ASSETS / "toys.gltf").camera
    np.testing.assert_allclose(cam.eye, (0.0, 1.2, 3.4))
    down = math.radians(20.0)      # the node's rotation: -20 degrees about X
    d = np.subtract(cam.target, cam.eye)
    np.testing.assert_allclose(d / np.linalg.norm(d), (0.0, -math.sin(down), -math.cos(down)), atol=1e-12)
    assert cam.fov_y == pytest.approx(math.degrees(0.7)) and (cam.near, cam.far) == (0.5, 20.0)


def test_gltf_camera_aspect_ratio_sets_the_default_size(tmp_path, gl_context):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")
    assert sl.load_scene(path).size == (256, 256)                     # no aspectRatio: square
    _edit_gltf(path, lambda d: d["cameras"][0]["perspective"].update(aspectRatio=16 / 9))
    scene = sl.load_scene(path)
    assert scene.size == (455, 256)                                    # round(256 * 16 / 9)
    assert sl.load_scene(path, size=(64, 64)).size == (64, 64)         # a size given wins
    # the vertical field of view stays the file's: a 2:1 image holds the square one in its middle 256 columns
    _edit_gltf(path, lambda d: d["cameras"][0]["perspective"].update(aspectRatio=2.0))
    scene = sl.load_scene(path)
    wide = scene.render().rgba
    square = sl.Scene(meshes=scene.meshes, camera=scene.camera, size=(256, 256), lights=scene.lights).render().rgba
    assert wide.shape == (256, 512, 4)
    diff = np.abs(wide[:, 128:384].astype(int) - square.astype(int)).max(axis=2)
    assert (diff > 1).mean() < 0.002 and np.abs(wide[:, :128].astype(int) - wide[0, 0]).max() > 0


def test_a_scene_file_importing_a_gltf_without_a_size_takes_load_scenes_size(tmp_path):
    """No ``size`` in the scene file: the imported file's camera sizes the target, as load_scene does.

    An explicit ``size`` always wins; a ``[camera]`` table (the file's camera, and so its aspect, not
    used) keeps the scene file's default 256 x 256.
    """
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")
    _edit_gltf(path, lambda d: d["cameras"][0]["perspective"].update(aspectRatio=1.5))
    assert sl.load_scene(path).size == (384, 256)
    scene = sl.Scene.loads('version = 1\nimport = "toys.gltf"\n', base_dir=tmp_path)
    assert scene.size == (384, 256)
    assert sl.Scene.loads(scene.dumps(), base_dir=tmp_path).size == (384, 256)      # written out: kept
    assert sl.Scene.loads('import = "toys.gltf"\nsize = [96, 72]\n', base_dir=tmp_path).size == (96, 72)
    own_camera = 'import = "toys.gltf"\n[camera]\neye = [0.0, 1.0, 4.0]\n'
    assert sl.Scene.loads(own_camera, base_dir=tmp_path).size == (256, 256)
    ortho = {"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": 2.0, "znear": 0.5, "zfar": 9.0}}
    _edit_gltf(path, lambda d: d["cameras"].__setitem__(0, ortho))
    assert sl.Scene.loads('import = "toys.gltf"\n', base_dir=tmp_path).size == (128, 256)


def test_gltf_orthographic_camera_aspect_is_xmag_over_ymag(tmp_path):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")
    _edit_gltf(path, lambda d: d["cameras"].__setitem__(0, {
        "type": "orthographic", "orthographic": {"xmag": -3.0, "ymag": 1.5, "znear": 0.5, "zfar": 20.0}}))
    scene = sl.load_scene(path)
    assert scene.size == (512, 256) and scene.camera.ortho_height == 3.0


@pytest.mark.parametrize(("camera", "item"), [
    ({"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.5, "aspectRatio": 0}},
     "cameras[0].perspective.aspectRatio"),
    ({"type": "orthographic", "orthographic": {"xmag": 0.0, "ymag": 1.0, "znear": 0.5, "zfar": 9.0}},
     "cameras[0].orthographic.xmag"),
    ({"type": "orthographic", "orthographic": {"xmag": 1.0, "ymag": -1.0, "znear": 0.5, "zfar": 9.0}},
     "cameras[0].orthographic.ymag"),
])
def test_gltf_camera_bad_aspect_is_refused_naming_the_item(tmp_path, camera, item):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")
    _edit_gltf(path, lambda d: d["cameras"].__setitem__(0, camera))
    with pytest.raises(sl.InvalidArgumentError, match=re.escape(item)):
        sl.load_scene(path)


def test_glb_with_an_embedded_texture_imports_like_the_gltf(tmp_path, gl_context):
    src = trimesh.load(ASSETS / "toys.gltf", force="scene", process=False)
    glb = tmp_path / "toys.glb"
    glb.write_bytes(trimesh.exchange.gltf.export_glb(src))
    scene = sl.load_scene(glb)
    floor = [m for m in scene.meshes if m.effect.texture is not None]
    assert len(floor) == 1 and floor[0].effect.texture.path is None    # the image came from the GLB chunk
    want = np.asarray(sl.Texture(str(ASSETS / "checker.png")).data)
    assert np.array_equal(floor[0].effect.texture.data, want)


def test_unmapped_material_items_warn_once_naming_the_file(tmp_path):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")

    def edit(doc):
        doc["materials"][0]["normalTexture"] = {"index": 0}
        doc["materials"][1]["occlusionTexture"] = {"index": 0}
        doc["materials"][2]["normalTexture"] = {"index": 0}
    _edit_gltf(path, edit)
    with pytest.warns(UserWarning) as rec:
        sl.load_scene(path)
    msgs = [str(w.message) for w in rec if "not mapped" in str(w.message)]
    assert len(msgs) == 1
    assert msgs[0].startswith("toys.gltf: not mapped") and "normalTexture" in msgs[0] and "occlusionTexture" in msgs[0]


def test_alpha_blend_maps_to_straight_alpha_and_opaque_ignores_alpha(tmp_path):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")

    def edit(doc):
        doc["materials"][1]["alphaMode"] = "BLEND"
        doc["materials"][1]["pbrMetallicRoughness"]["baseColorFactor"][3] = 0.4
        doc["materials"][2]["pbrMetallicRoughness"]["baseColorFactor"][3] = 0.4    # OPAQUE: alpha ignored
    _edit_gltf(path, edit)
    by = {m.name: m.effect for m in sl.load_scene(path).meshes}
    assert (by["crate"].blend, by["crate"].alpha) == ("alpha", 0.4)
    assert (by["ball"].blend, by["ball"].alpha) == ("opaque", 1.0)


def test_metallic_roughness_approximation_rows():
    from shadelab.scene.materials import metallic_roughness

    d, s, p = metallic_roughness((0.5, 0.25, 1.0), 0.0, 1.0)
    assert d == (0.5, 0.25, 1.0) and s == (0.04, 0.04, 0.04) and p == 1.0       # rough dielectric
    d, s, p = metallic_roughness((0.5, 0.25, 1.0), 1.0, 0.5)
    assert d == (0.0, 0.0, 0.0) and s == (0.5, 0.25, 1.0) and p == 30.0        # metal: 2 / 0.0625 - 2
    assert metallic_roughness((1, 1, 1), 0.0, 0.0)[2] == 1024.0                   # a mirror: clamped


# ----------------------------------------------------------------------------- OBJ + MTL

def test_obj_mtl_two_materials_render_as_the_scene_built_by_hand(gl_context):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = sl.load_scene(ASSETS / "pair.obj", size=(96, 64))
    assert [m.name for m in scene.meshes] == ["brick", "glaze"]
    bricks = sl.Texture(str(ASSETS / "bricks.png"), mipmaps=True, srgb=True)
    brick = _lit(diffuse_color=(0.9, 0.8, 0.75), ambient_color=(0.2, 0.15, 0.1), specular_color=(0.1, 0.1, 0.1),
                 specular_power=8.0, texture=bricks, texture_enabled=True)
    glaze = _lit(diffuse_color=(0.1, 0.35, 0.8), ambient_color=(0.05, 0.1, 0.2), specular_color=(0.9, 0.9, 0.9),
                 specular_power=64.0, emissive_color=(0.02, 0.02, 0.05))
    hand = sl.Scene(meshes=[SceneMesh(mesh=scene.meshes[0].mesh, effect=brick),
                            SceneMesh(mesh=scene.meshes[1].mesh, effect=glaze)],
                    camera=scene.camera, size=scene.size)
    with sl.Renderer((96, 64), context=gl_context) as r:
        a = scene.render(r).rgba
        b = hand.render(r).rgba
    assert np.array_equal(a, b)
    assert len({tuple(a[y, x]) for y, x in [(32, 24), (32, 70)]}) == 2


def test_framing_camera_rule_for_a_file_without_a_camera(tmp_path):
    path = tmp_path / "box.stl"
    trimesh.creation.box(extents=(2.0, 2.0, 2.0)).apply_translation((1.0, 0.0, 0.0)).export(path)
    scene = sl.load_scene(path)
    assert len(scene.meshes) == 1 and len(scene.meshes[0].mesh.indices) == 12
    r = math.sqrt(3.0)                                   # half the diagonal of the 2 x 2 x 2 box
    d = r / math.sin(math.radians(22.5))
    v = np.array([0.0, 0.5, 1.0]) / math.sqrt(1.25)
    np.testing.assert_allclose(scene.camera.eye, np.array([1.0, 0.0, 0.0]) + d * v)
    np.testing.assert_allclose(scene.camera.target, (1.0, 0.0, 0.0))
    assert scene.camera.near == pytest.approx((d - r) / 2) and scene.camera.far == pytest.approx(2 * (d + r))


def test_ply_vertex_colours_are_used(tmp_path):
    path = tmp_path / "c.ply"
    tm = trimesh.creation.icosphere(1)
    tm.visual.vertex_colors = np.tile([255, 0, 0, 255], (len(tm.vertices), 1))
    tm.export(path)
    (m,) = sl.load_scene(path).meshes
    assert m.effect.vertex_color_enabled and m.mesh.has_colors
    np.testing.assert_array_equal(m.mesh.colors[0], (1.0, 0.0, 0.0, 1.0))


# ----------------------------------------------------------------------------- scene files

def test_a_scene_file_imports_and_writes_import_again(tmp_path):
    scene = sl.Scene.load(ROOT / "examples" / "toys.toml")
    assert [m.name for m in scene.meshes] == ["ball", "ball_small", "crate", "floor"]
    assert scene.camera.eye == (0.0, 1.2, 3.4)                       # the file's camera
    d = scene.to_dict()
    assert d["import"] == "assets/toys.gltf" and d["meshes"] == []
    changed = scene.with_overrides({"meshes[2].effect.diffuse_color": [0.0, 1.0, 0.0]})
    assert changed.meshes[2].effect.diffuse_color == (0.0, 1.0, 0.0)
    assert scene.meshes[2].effect.diffuse_color == (0.55, 0.1, 0.07)
    out = changed.to_dict()                              # a changed import is written in full
    assert "import" not in out and len(out["meshes"]) == 4
    assert out["meshes"][2]["effect"]["diffuse_color"] == [0.0, 1.0, 0.0]
    saved = changed.save(tmp_path / "s.toml")
    again = sl.Scene.load(saved)
    assert again.meshes[2].effect.diffuse_color == (0.0, 1.0, 0.0) and again.meshes[3].effect.texture is not None


def test_a_scene_file_camera_table_wins_over_the_files(tmp_path):
    text = (ROOT / "examples" / "pair.toml").read_text() + "\n[camera]\neye = [0.0, 0.0, 6.0]\n"
    scene = sl.Scene.loads(text, base_dir=ROOT / "examples")
    assert scene.camera.eye == (0.0, 0.0, 6.0) and len(scene.meshes) == 2


def test_gpu_matches_the_reference_on_the_imported_examples(capsys):
    from shadelab.testing.verify import verify_scene

    for name in ("toys", "pair"):
        assert verify_scene(str(ROOT / "examples" / f"{name}.toml")) == 0, name
        assert "PASS" in capsys.readouterr().out


# ----------------------------------------------------------------------------- bad input

def test_a_file_trimesh_cannot_read(tmp_path):
    p = tmp_path / "broken.ply"
    p.write_bytes(b"garbage\x00\x01")
    with pytest.raises(sl.InvalidArgumentError, match=r"^broken\.ply: trimesh cannot read it: ValueError"):
        sl.load_scene(p)


def test_a_missing_texture_names_node_material_and_file(tmp_path):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin")          # no checker.png
    with pytest.raises(sl.InvalidArgumentError,
                       match=r"^node 'floor' material 'checker': baseColorTexture 'checker\.png' "
                             r"not found next to toys\.gltf$"):
        sl.load_scene(path)


def test_a_missing_map_kd_names_node_material_and_file(tmp_path):
    path = _copy_asset(tmp_path, "pair.obj", "pair.mtl")
    with pytest.raises(sl.InvalidArgumentError,
                       match=r"^node 'brick' material 'brick': map_Kd 'bricks\.png' not found next to pair\.obj$"):
        sl.load_scene(path)


def test_a_texture_pillow_cannot_decode(tmp_path):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin")
    (tmp_path / "checker.png").write_bytes(b"not a png")
    with pytest.raises(sl.InvalidArgumentError,
                       match=r"^node 'floor' material 'checker': baseColorTexture 'checker\.png': "
                             r"Pillow cannot decode it"):
        sl.load_scene(path)


def test_an_unsupported_required_extension(tmp_path):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")
    _edit_gltf(path, lambda doc: doc.update(extensionsRequired=["KHR_draco_mesh_compression"],
                                            extensionsUsed=["KHR_draco_mesh_compression"]))
    with pytest.raises(sl.InvalidArgumentError,
                       match=r"^toys\.gltf: extensionsRequired names 'KHR_draco_mesh_compression', which shadelab "
                             r"does not support"):
        sl.load_scene(path)


def test_a_node_with_a_singular_transform(tmp_path):
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")
    _edit_gltf(path, lambda doc: doc["nodes"][2].update(scale=[0.45, 0.0, 0.45]))
    with pytest.raises(sl.InvalidArgumentError,
                       match=r"^toys\.gltf: node 'ball': singular transform \(determinant 0\)"):
        sl.load_scene(path)


def test_a_scene_file_import_error_names_the_key(tmp_path):
    (tmp_path / "s.toml").write_text('import = "missing.gltf"\n')
    with pytest.raises(sl.InvalidArgumentError, match=r"^import: path: no such file: .*missing\.gltf"):
        sl.Scene.load(tmp_path / "s.toml")


# ----------------------------------------------------------------------------- KHR_lights_punctual

_KHR = "KHR_lights_punctual"
#: sun: -Z of the node is (0, -0.6, -0.8); lamp: -Z is (0, -1, 0) (exact column-major matrices)
_LIGHTS = [
    {"name": "sun", "type": "directional", "color": [1.0, 0.9, 0.8], "intensity": 0.8},
    {"name": "bulb", "type": "point", "color": [0.2, 0.4, 1.0], "intensity": 3.0},
    {"name": "lamp", "type": "spot", "intensity": 6.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
]
_LIGHT_NODES = [
    {"name": "sun", "matrix": [1, 0, 0, 0, 0, 0.8, -0.6, 0, 0, 0.6, 0.8, 0, 0, 3, 3, 1],
     "extensions": {_KHR: {"light": 0}}},
    {"name": "bulb", "translation": [1.0, 1.0, 1.0], "extensions": {_KHR: {"light": 1}}},
    {"name": "lamp", "matrix": [1, 0, 0, 0, 0, 0, -1, 0, 0, 1, 0, 0, -0.7, 1.5, 0.1, 1],
     "extensions": {_KHR: {"light": 2}}},
]


def _toys_with_lights(tmp_path: Path, lights=_LIGHTS, nodes=_LIGHT_NODES) -> Path:
    path = _copy_asset(tmp_path, "toys.gltf", "toys.bin", "checker.png")

    def edit(doc):
        doc["extensionsUsed"] = [_KHR]
        doc["extensions"] = {_KHR: {"lights": lights}}
        for n in nodes:
            doc["nodes"].append(n)
            doc["scenes"][0]["nodes"].append(len(doc["nodes"]) - 1)
    return _edit_gltf(path, edit)


def test_khr_lights_punctual_become_scene_lights_as_built_by_hand(tmp_path, gl_context):
    scene = sl.load_scene(_toys_with_lights(tmp_path), size=(96, 72))
    scene.background = (0.05, 0.06, 0.09, 1.0)
    sun = sl.DirectionalLight(direction=(0.0, -0.6, -0.8), diffuse_color=(1.0 * 0.8, 0.9 * 0.8, 0.8 * 0.8),
                              specular_color=(1.0 * 0.8, 0.9 * 0.8, 0.8 * 0.8), enabled=True)
    bulb = sl.PointLight(position=(1.0, 1.0, 1.0), diffuse_color=(0.2 * 3.0, 0.4 * 3.0, 3.0),
                         specular_color=(0.2 * 3.0, 0.4 * 3.0, 3.0), attenuation=(0.0, 0.0, 1.0))
    lamp = sl.SpotLight(position=(-0.7, 1.5, 0.1), direction=(0.0, -1.0, 0.0), diffuse_color=(6.0,) * 3,
                        specular_color=(6.0,) * 3, attenuation=(0.0, 0.0, 1.0), cutoff=math.degrees(0.5),
                        inner_cutoff=math.degrees(0.2), exponent=0.0)
    got = scene.lights
    assert [type(x) for x in got] == [sl.DirectionalLight, sl.PointLight, sl.SpotLight]
    for a, b in zip(got, (sun, bulb, lamp), strict=True):
        for k in type(b)._fields:
            assert getattr(a, k) == getattr(b, k), (type(b).__name__, k)
    hand = _toys_by_hand(scene)
    for m in hand.meshes:               # lit by the file's lights alone: no rig, no ambient
        e = m.effect
        for light in e.directional_lights:
            light.enabled = False
        e.ambient_light_color = (0.0, 0.0, 0.0)
    hand.lights = [sun, bulb, lamp]
    for m in scene.meshes:
        assert m.effect.lighting_enabled and not any(x.enabled for x in m.effect.directional_lights)
    with sl.Renderer((96, 72), context=gl_context) as r:
        a = scene.render(r).rgba
        b = hand.render(r).rgba
        rig = _toys_by_hand(scene).render(r).rgba
    assert np.array_equal(a, b)
    assert not np.array_equal(a, rig)


def test_imported_lights_are_held_to_the_reference_and_written_again(tmp_path, capsys):
    from shadelab.testing.verify import verify_scene

    _toys_with_lights(tmp_path)
    (tmp_path / "s.toml").write_text('import = "toys.gltf"\nsize = [96, 72]\n')
    assert verify_scene(str(tmp_path / "s.toml")) == 0
    assert "PASS" in capsys.readouterr().out
    scene = sl.Scene.load(tmp_path / "s.toml")
    assert len(scene.lights) == 3 and "lights" not in scene.to_dict()     # read from the file again
    scene.lights[1].diffuse_color = (1.0, 0.0, 0.0)
    assert scene.to_dict()["lights"][1]["diffuse_color"] == [1.0, 0.0, 0.0]    # a changed light: written out


def test_more_lights_than_the_limit(tmp_path):
    lights = [{"type": "point"} for _ in range(9)]
    nodes = [{"name": f"p{i}", "translation": [0.0, 2.0, float(i)], "extensions": {_KHR: {"light": i}}}
             for i in range(9)]
    with pytest.raises(sl.LimitExceededError,
                       match=r"^toys\.gltf: 9 point lights in KHR_lights_punctual; at most MAX_LIGHTS_PER_TYPE=8"):
        sl.load_scene(_toys_with_lights(tmp_path, lights, nodes))
