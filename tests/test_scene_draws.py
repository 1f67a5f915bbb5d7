"""What ``Scene.draws()`` carries into a frame: the scene's lights and camera, and each mesh's object id.

* ``renderer.render(scene.draws())`` and ``render_reference(scene.draws(), size=...)`` are the frame
  ``scene.render()`` draws (lit by the scene lights, seen by the scene camera), bit for bit, and the
  GPU is held to the reference there on interior pixels; a call's own ``lights=`` / ``camera=`` win,
  ``lights=[]`` draws without; sliced or extended lists keep what each pair carries; draws of two
  scenes with other lights in one frame need the call to say which.
* ``SceneMesh.id`` / ``id`` in ``[[meshes]]`` is what the ``object_id`` output records (shared ids
  allowed), on the GPU and in the reference (``ReferenceFrame.object_id``), every pixel equal; bad
  ids are refused naming the key, before any GL call; ids round-trip through the file form.
"""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest

import shadelab as sl
from shadelab.plan import SceneDraw
from shadelab.reference import interior_mask, render_reference
from shadelab.scene import SceneMesh, Transform

pytestmark = pytest.mark.gl

SIZE = (80, 60)


def lit(**kw) -> sl.BasicEffect:
    """A Phong effect lit by the scene's lights alone (its own light 0 off)."""
    e = sl.BasicEffect(lighting_enabled=True, shading="phong", **kw)
    e.directional_light0.enabled = False
    return e


def scene(ids=(None, None, None)) -> sl.Scene:
    return sl.Scene(
        meshes=[SceneMesh(primitive="uv_sphere", params={"radius": 0.7}, effect=lit(diffuse_color=(0.9, 0.5, 0.3)),
                          id=ids[0]),
                SceneMesh(primitive="cube", effect=lit(diffuse_color=(0.3, 0.7, 0.9)), id=ids[1],
                          transform=Transform(translate=(1.3, 0.0, -0.6), rotate=(0, 30, 0))),
                SceneMesh(primitive="cube", effect=lit(diffuse_color=(0.8, 0.8, 0.2)), id=ids[2],
                          transform=Transform(translate=(-1.3, 0.2, -0.3), scale=0.6))],
        camera=sl.Camera(eye=(0.4, 1.0, 4.0)), size=SIZE, background=(0.0, 0.0, 0.1, 1.0),
        lights=[sl.PointLight(position=(2.0, 3.0, 3.0), diffuse_color=(0.9, 0.8, 0.7)),
                sl.DirectionalLight(direction=(0.5, -0.3, -1.0), diffuse_color=(0.2, 0.3, 0.5))])


@pytest.fixture
def renderer(gl_context):
    r = sl.Renderer(SIZE, context=gl_context)
    yield r
    r.release()


# ----------------------------------------------------------------------------- lights and camera

def test_the_draws_of_a_scene_render_lit_by_its_lights_and_seen_by_its_camera(renderer):
    s = scene()
    want = s.render(renderer).rgba
    np.testing.assert_array_equal(renderer.render(s.draws(), clear_color=s.background).rgba, want)
    unlit = renderer.render(s.draws(), clear_color=s.background, lights=[]).rgba   # lights=[]: without
    assert np.abs(unlit.astype(int) - want.astype(int)).max() > 60
    assert (unlit[..., :3] <= 26).all()          # the effects' own lights are off: only the clear colour's blue
    other = sl.Camera(eye=(0.0, 3.0, 3.0))        # a call's own camera wins
    np.testing.assert_array_equal(renderer.render(s.draws(), camera=other, clear_color=s.background).rgba,
                                  renderer.render(s.draws(), camera=other, lights=s.lights,
                                                  clear_color=s.background).rgba)


def test_render_reference_of_the_draws_is_the_scene_render_and_holds_the_gpu_to_it(renderer):
    s = scene()
    gpu = s.render(renderer).rgba
    ref = render_reference(s.draws(), size=s.size, clear_color=s.background, dtype="u1")
    by_hand = render_reference(s.draws(), size=s.size, camera=s.camera, lights=s.lights,
                               clear_color=s.background, dtype="u1")
    np.testing.assert_array_equal(ref.rgba, by_hand.rgba)
    dark = render_reference(s.draws(), size=s.size, lights=[], clear_color=s.background, dtype="u1")
    assert np.abs(ref.rgba - dark.rgba).max() > 0.25
    inner = interior_mask(ref.draw_id) & ref.coverage
    assert inner.sum() > 500
    assert np.abs(gpu.astype(int) - ref.to_uint8().astype(int))[inner].max() <= 1


def test_sliced_and_extended_draws_keep_the_scene_lights(renderer):
    s = scene()
    draws = s.draws()
    assert all(isinstance(d, SceneDraw) and len(d) == 2 for d in draws)
    part = renderer.render(draws[1:], clear_color=s.background).rgba
    np.testing.assert_array_equal(part, renderer.render(list(draws[1:]), camera=s.camera, lights=s.lights,
                                                        clear_color=s.background).rgba)
    floor = sl.BasicEffect(diffuse_color=(0.5, 0.5, 0.5))    # unlit: the scene lights do not change it
    floor.world = sl.translation((0.0, -1.0, 0.0))
    more = renderer.render([*draws, (sl.plane(4.0), floor)], clear_color=s.background).rgba
    np.testing.assert_array_equal(more, renderer.render([*draws, (sl.plane(4.0), floor)], camera=s.camera,
                                                        lights=s.lights, clear_color=s.background).rgba)
    copy = pickle.loads(pickle.dumps(draws[0]))               # render_many's workers get pickled draws
    assert isinstance(copy, SceneDraw) and copy.object_id == 0 and len(copy.lights) == 2


def test_draws_of_scenes_with_other_lights_in_one_frame_need_the_call_to_say(renderer):
    a, b = scene(), scene()
    mixed = a.draws()[:1] + b.draws()[1:]
    with pytest.raises(sl.InvalidArgumentError, match=r"lights: draws\[0\] and draws\[1\] come from scenes "
                                                      r"with other lights"):
        renderer.render(mixed)
    with pytest.raises(sl.InvalidArgumentError, match=r"camera: draws\[0\] and draws\[1\] come from scenes"):
        render_reference(mixed, size=SIZE, lights=a.lights)
    renderer.render(mixed, camera=a.camera, lights=a.lights)   # said: drawn


# ----------------------------------------------------------------------------- object ids

def test_the_object_id_output_records_each_scene_mesh_id_on_the_gpu_and_in_the_reference(renderer):
    s = scene(ids=(7, 1000000, 7))                # the two cubes share nothing; sphere and small cube share 7
    f = s.render(renderer, outputs=("rgba", "object_id"))
    ref = render_reference(s.draws(), size=s.size, clear_color=s.background, dtype="u1")
    assert set(np.unique(f.object_id)) == {-1, 7, 1000000}
    np.testing.assert_array_equal(f.object_id, ref.object_id)              # every pixel, edges included
    np.testing.assert_array_equal(ref.object_id, np.array([7, 1000000, 7, -1])[ref.draw_id])
    np.testing.assert_array_equal(f.rgba, s.render(renderer).rgba)          # the colour is not changed by ids
    plain = scene().render(renderer, outputs=("object_id",)).object_id      # no ids: the index in meshes
    assert set(np.unique(plain)) == {-1, 0, 1, 2}
    np.testing.assert_array_equal(np.where(f.object_id < 0, -1, ref.draw_id), plain)


def test_object_ids_in_a_scene_file_round_trip_and_reach_the_output(renderer, tmp_path):
    d = scene(ids=(3, None, 0)).to_dict()
    assert [m.get("id") for m in d["meshes"]] == [3, None, 0]
    path = tmp_path / "ids.toml"
    scene(ids=(3, None, 0)).save(path)
    loaded = sl.Scene.load(path)
    assert [m.id for m in loaded.meshes] == [3, None, 0]
    ids = loaded.render(renderer, outputs=("object_id",)).object_id
    assert set(np.unique(ids)) == {-1, 0, 1, 3}                             # the middle mesh: its index, 1


@pytest.mark.parametrize("bad, given", [(-1, "-1"), (2**31, "2147483648"), (True, "True"), (1.0, "1.0"),
                                        ("3", "'3'"), (np.int64(-5), "-5")])
def test_a_bad_object_id_is_refused_naming_the_key(bad, given, renderer):
    said = r": expected an integer 0 \.\. 2147483647 \(the object_id output's.*\), got " + re.escape(given) + "$"
    with pytest.raises(sl.InvalidArgumentError, match="^id" + said):
        SceneMesh(primitive="cube", id=bad)
    d = scene().to_dict()
    d["meshes"][1]["id"] = bad
    compiles = renderer.programs.compiles
    with pytest.raises(sl.InvalidArgumentError, match=r"^meshes\[1\]\.id" + said):
        sl.Scene.from_dict(d)
    assert renderer.programs.compiles == compiles
    assert SceneMesh(primitive="cube", id=np.int32(2**31 - 1)).id == 2**31 - 1   # the largest fits


# ----------------------------------------------------------------------------- outputs in scene files

def test_a_scene_files_outputs_key_is_what_render_and_the_cli_read_back(renderer, tmp_path, capsys):
    from shadelab.cli import main

    s = scene(ids=(5, None, 9))
    d = s.to_dict()
    assert "outputs" not in d                                  # written only when set
    d["outputs"] = ["object_id", "rgba", "depth"]
    path = tmp_path / "out.toml"
    sl.Scene.from_dict(d).save(path)
    loaded = sl.Scene.load(path)
    assert loaded.outputs == ("rgba", "depth", "object_id") and loaded.to_dict()["outputs"] == list(loaded.outputs)
    f = loaded.render(renderer)
    want = renderer.render(loaded.draws(), clear_color=loaded.background, outputs=("rgba", "depth", "object_id"))
    np.testing.assert_array_equal(f.rgba, want.rgba)
    np.testing.assert_array_equal(f.depth, want.depth)
    np.testing.assert_array_equal(f.object_id, want.object_id)
    assert set(np.unique(f.object_id)) == {-1, 1, 5, 9}
    assert loaded.render(renderer, outputs=("rgba",)).rgba.shape == (SIZE[1], SIZE[0], 4)   # the call's win
    png = tmp_path / "img.png"
    assert main(["render", str(path), "-o", str(png)]) == 0
    printed = [p.rsplit("/", 1)[-1] for p in capsys.readouterr().out.split()]
    assert printed == ["img.png", "img.depth.png", "img.object_id.png"]
    d["outputs"] = ["object_id"]                               # the CLI writes the colour to -o all the same
    sl.Scene.from_dict(d).save(path)
    assert main(["render", str(path), "-o", str(png)]) == 0
    assert [p.rsplit("/", 1)[-1] for p in capsys.readouterr().out.split()] == ["img.png", "img.object_id.png"]
    assert main(["render", str(path), "-o", str(png), "--outputs", "normal"]) == 0   # --outputs wins
    assert [p.rsplit("/", 1)[-1] for p in capsys.readouterr().out.split()] == ["img.png", "img.normal.png",
                                                                                "img.normal.npy"]


@pytest.mark.parametrize("bad, match", [
    (["normals"], r"^outputs\[0\]: unknown output 'normals' \(did you mean 'normal'\?\)"),
    (["rgba", "rgba"], r"^outputs\[1\]: 'rgba' is given twice"),
    (3, r"^outputs: expected a sequence of names from rgba, .*got int"),
])
def test_bad_outputs_in_a_scene_file_are_refused_on_load(bad, match, tmp_path):
    d = scene().to_dict()
    d["outputs"] = bad
    with pytest.raises(sl.InvalidArgumentError, match=match):
        sl.Scene.from_dict(d)
    with pytest.raises(sl.InvalidArgumentError, match=match):
        sl.Scene(meshes=[SceneMesh(primitive="cube")], outputs=bad)
