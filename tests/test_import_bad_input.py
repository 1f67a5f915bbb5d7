"""Malformed glTF documents: every bad field is an InvalidArgumentError naming the file and the item.

Each case edits one field of examples/assets/toys.gltf (camera, node transform, KHR_lights_punctual,
material extension, extension lists) to a value of the wrong type or range; before these checks each
raised a bare TypeError / ValueError / KeyError / IndexError / AttributeError from deep inside the
importer, or an error naming a Camera / light argument but not the file (docs/HARD_CASES.md,
"Malformed glTF fields").
"""

from __future__ import annotations

import json
import math
import re
import shutil
import warnings
from pathlib import Path

import pytest

import shadelab as sl

ASSETS = Path(__file__).resolve().parent.parent / "examples" / "assets"


def _toys(tmp_path: Path, edit) -> Path:
    for n in ("toys.gltf", "toys.bin", "checker.png"):
        shutil.copy(ASSETS / n, tmp_path / n)
    path = tmp_path / "toys.gltf"
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    return path


def _persp(**kw):
    return lambda d: d["cameras"][0]["perspective"].update(kw)


def _drop_yfov(d):
    del d["cameras"][0]["perspective"]["yfov"]


def _ortho(**kw):
    o = {"xmag": 1.0, "ymag": 1.0, "znear": 0.1, "zfar": 10.0, **kw}
    o = {k: v for k, v in o.items() if v is not None}
    return lambda d: d["cameras"].__setitem__(0, {"type": "orthographic", "orthographic": o})


def _node(i, **kw):
    return lambda d: d["nodes"][i].update(kw)


def _light(light, ref=0, node_ext=None):
    def edit(d):
        d.setdefault("extensions", {})["KHR_lights_punctual"] = {"lights": light if isinstance(light, dict)
                                                                  and "lights" in light else [light]}
        if isinstance(light, dict) and "lights" in light:
            d["extensions"]["KHR_lights_punctual"] = light
        ext = {"light": ref} if node_ext is None else node_ext
        d["nodes"].append({"name": "lamp", "translation": [0.0, 2.0, 0.0], "extensions": {"KHR_lights_punctual": ext}})
        d["scenes"][0]["nodes"].append(len(d["nodes"]) - 1)
    return edit


def _floor_matrix(d):
    for k in ("translation", "rotation", "scale"):
        del d["nodes"][0][k]
    d["nodes"][0]["matrix"] = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 1, 2, 3, 1]   # column-major: translation (1, 2, 3)


def _strength(value):
    return lambda d: d["materials"][1].update(extensions={"KHR_materials_emissive_strength": value})


CASES = [
    # cameras: every field of the wrong type, missing or out of range
    ("yfov string", _persp(yfov="wide"), "cameras[0].perspective.yfov"),
    ("yfov null", _persp(yfov=None), "cameras[0].perspective.yfov"),
    ("yfov missing", _drop_yfov, "cameras[0].perspective.yfov"),
    ("yfov nan", _persp(yfov=math.nan), "cameras[0].perspective.yfov"),
    ("yfov pi", _persp(yfov=4.0), "cameras[0].perspective.yfov"),
    ("yfov bool", _persp(yfov=True), "cameras[0].perspective.yfov"),
    ("znear string", _persp(znear="x"), "cameras[0].perspective.znear"),
    ("znear zero", _persp(znear=0), "cameras[0].perspective.znear"),
    ("zfar string", _persp(zfar="x"), "cameras[0].perspective.zfar"),
    ("zfar nan", _persp(zfar=math.nan), "cameras[0].perspective.zfar"),
    ("zfar before znear", _persp(zfar=0.1), "cameras[0]"),
    ("ortho zfar missing", _ortho(zfar=None), "cameras[0].orthographic.zfar"),
    ("ortho znear string", _ortho(znear="a"), "cameras[0].orthographic.znear"),
    ("ortho znear negative", _ortho(znear=-1.0), "cameras[0].orthographic.znear"),
    ("camera node zero scale", _node(4, scale=[0.0, 0.0, 0.0]), "node 'camera'"),
    ("camera node flat z", _node(4, scale=[1.0, 1.0, 0.0]), "node 'camera'"),
    ("camera node nan", _node(4, translation=[math.nan, 0.0, 0.0]), "node 'camera'"),
    ("camera node far away", _node(4, translation=[1e300, 0.0, 0.0]), "node 'camera'"),
    # node transforms that are not what glTF says they are
    ("matrix of 3", _node(0, matrix=[1, 0, 0]), "node 'floor': matrix"),
    ("matrix of strings", _node(0, matrix=["a"] * 16), "node 'floor': matrix"),
    ("translation of 2", _node(0, translation=[1, 2]), "node 'floor': translation"),
    ("rotation of 3", _node(0, rotation=[0, 0, 1]), "node 'floor': rotation"),
    ("scale string", _node(0, scale="big"), "node 'floor': scale"),
    # KHR_lights_punctual
    ("intensity string", _light({"type": "point", "intensity": "x"}), "light 'lights[0]': intensity"),
    ("intensity nan", _light({"type": "point", "intensity": math.nan}), "light 'lights[0]': intensity"),
    ("intensity negative", _light({"type": "point", "intensity": -1.0}), "light 'lights[0]': intensity"),
    ("color of 2", _light({"type": "point", "color": [1, 1]}), "light 'lights[0]': color"),
    ("color a name", _light({"type": "point", "color": "white"}), "light 'lights[0]': color"),
    ("color nan", _light({"type": "point", "color": [math.nan, 1, 1]}), "light 'lights[0]': color"),
    ("color too bright", _light({"type": "point", "intensity": 1e12}), "light 'lights[0]'"),
    ("spot not an object", _light({"type": "spot", "spot": "x"}), "light 'lights[0]': spot"),
    ("outer cone string", _light({"type": "spot", "spot": {"outerConeAngle": "x"}}), "spot.outerConeAngle"),
    ("light not an object", _light(5), "lights[0]"),
    ("lights not a list", _light({"lights": 3}), "KHR_lights_punctual"),
    ("node extension not an object", _light({"type": "point"}, node_ext=3), "node 'lamp'"),
    # material extension, extension lists
    ("emissive strength string", _strength({"emissiveStrength": "x"}),
     "node 'crate' material 'paint': KHR_materials_emissive_strength.emissiveStrength"),
    ("emissive strength not an object", _strength(2.0),
     "node 'crate' material 'paint': KHR_materials_emissive_strength"),
    ("extensionsUsed not a list", lambda d: d.update(extensionsUsed=5), "extensionsUsed"),
    ("extensionsRequired a string", lambda d: d.update(extensionsRequired="KHR_draco_mesh_compression"),
     "extensionsRequired"),
]


@pytest.mark.parametrize(("edit", "item"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_a_bad_gltf_field_is_refused_naming_the_file_and_the_item(tmp_path, edit, item):
    path = _toys(tmp_path, edit)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(sl.InvalidArgumentError) as info:
            sl.load_scene(path)
    msg = str(info.value)
    # the file first; a material's items in the material's documented form (docs/SCENES.md, "Bad input")
    assert msg.startswith("node 'crate' material 'paint': " if "material" in item else "toys.gltf: "), msg
    assert re.search(re.escape(item), msg), msg
    assert "\n" not in msg


@pytest.mark.parametrize(("path", "kw", "match"), [
    (5, {}, r"^path: expected a file path \(str or os\.PathLike\), got int$"),
    (None, {}, r"^path: expected a file path \(str or os\.PathLike\), got NoneType$"),
    (b"toys.gltf", {}, r"^path: expected a file path \(str or os\.PathLike\), got bytes$"),
    ("toys.gltf", dict(size=(0, 5)), r"^size: expected width >= 1, got 0$"),
    ("toys.gltf", dict(size=5), r"^size: expected \(width, height\), got 5$"),
])
def test_load_scene_refuses_a_bad_path_or_size_before_reading_the_file(tmp_path, monkeypatch, path, kw, match):
    from shadelab.scene import importer

    def read(*a, **k):
        raise AssertionError("the file was read")

    monkeypatch.setattr(importer, "_Importer", read)
    monkeypatch.chdir(ASSETS)
    with pytest.raises(sl.InvalidArgumentError, match=match):
        sl.load_scene(path, **kw)


def test_the_fields_checked_keep_their_values_when_good(tmp_path):
    """The checks refuse only bad values: the same edits with good values import as glTF says."""
    edits = [_persp(yfov=0.9, znear=0.25, zfar=30.0), _floor_matrix,
             _light({"type": "spot", "color": [1.0, 0.5, 0.25], "intensity": 2.0,
                     "spot": {"outerConeAngle": 0.5, "innerConeAngle": 0.25}}),
             _strength({"emissiveStrength": 4.0})]

    def edit(d):
        for e in edits:
            e(d)
        d["extensionsUsed"] = ["KHR_lights_punctual", "KHR_materials_emissive_strength"]

    scene = sl.load_scene(_toys(tmp_path, edit))
    cam = scene.camera
    assert cam.fov_y == pytest.approx(math.degrees(0.9)) and (cam.near, cam.far) == (0.25, 30.0)
    (spot,) = scene.lights
    assert spot.diffuse_color == (2.0, 1.0, 0.5)
    assert (spot.cutoff, spot.inner_cutoff) == (pytest.approx(math.degrees(0.5)), pytest.approx(math.degrees(0.25)))
    floor = next(m for m in scene.meshes if m.name == "floor")
    assert floor.transform.world().tolist() == [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [1, 2, 3, 1]]
    crate = next(m for m in scene.meshes if m.name == "crate")
    assert crate.effect.emissive_color == (0.2, 0.0, 0.0)
