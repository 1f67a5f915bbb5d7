"""Output buffers (``Renderer.render(outputs=...)``): normal, object id and triangle id.

Each is drawn in the colour pass into an integer attachment and held to the float64 reference's
buffer of the same meaning (``ReferenceFrame.normals``, ``draw_id``, ``triangle_id``): ids exactly,
normals within float32 rounding, on interior pixels, for flat, Gouraud and Phong, with and without
4x MSAA (sample 0 on both sides), with culling, mirrored and two-sided draws, unlit draws, blended
draws (the last fragment written) and empty pixels.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
import test_bad_input

import shadelab as sl
from shadelab.effects import TargetFormat
from shadelab.outputs import OUTPUT_NAMES, check_outputs, ids_to_uint16, normal_to_rgb, save_output
from shadelab.reference import interior_mask, render_reference

SIZE = (96, 72)
CAM = sl.Camera(eye=(0.5, 1.2, 3.3))
EXTRA = ("normal", "object_id", "triangle_id")
#: a unit normal's components in float32 against float64: a few float32 ulps of 1
NORMAL_ATOL = 8 * float(np.finfo(np.float32).eps)


def scene(shading: str):
    """Five draws: a culled sphere, a mirrored cube, a two-sided plane seen from behind, an unlit
    vertex-coloured cube and a sphere hidden behind the first one (depth-tested away)."""
    def lit(**kw):
        e = sl.BasicEffect(lighting_enabled=True, shading=shading, **kw)
        e.enable_default_lighting()
        return e

    sphere = lit(diffuse_color=(0.9, 0.5, 0.3), cull="back")
    box = lit(diffuse_color=(0.3, 0.7, 0.9), cull="back")
    box.world = sl.scaling((-0.5, 0.5, 0.5)) @ sl.rotation_y(25.0) @ sl.translation((1.1, 0.5, 0.2))
    sheet = lit(diffuse_color=(0.8, 0.8, 0.2), two_sided=True)
    sheet.world = sl.rotation_x(100.0) @ sl.translation((-1.0, -0.7, 0.6))   # its back faces the camera
    unlit = sl.BasicEffect(vertex_color_enabled=True, shading=shading)
    unlit.world = sl.scaling(0.35) @ sl.translation((-1.1, 0.8, -0.3))
    hidden = lit(diffuse_color=(1.0, 0.0, 1.0))
    hidden.world = sl.scaling(0.4) @ sl.translation((0.0, 0.0, -1.5))
    return [(sl.uv_sphere(8, 16, radius=0.8), sphere), (sl.cube(1.0), box), (sl.plane(1.0, 3), sheet),
            (sl.color_cube(), unlit), (sl.uv_sphere(6, 12), hidden)]


def held_to_reference(f, ref):
    """Assert the GL outputs equal the reference's on interior pixels; returns the mask."""
    m = interior_mask(ref.triangle_id)
    assert m.sum() > 150
    assert np.array_equal(f.triangle_id[m], ref.triangle_id[m])
    assert np.array_equal(f.object_id[m], ref.draw_id[m])
    assert np.abs(f.normal[m].astype(np.float64) - ref.normals[m]).max() <= NORMAL_ATOL
    empty = interior_mask(np.where(ref.triangle_id < 0, 0, -1))          # wholly empty neighbourhoods
    assert empty.sum() > 100
    assert (f.triangle_id[empty] == -1).all() and (f.object_id[empty] == -1).all()
    assert (f.normal[empty] == 0.0).all()
    return m


@pytest.mark.parametrize("samples", [0, 4])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_outputs_match_the_reference_on_interior_pixels(make_renderer, shading, samples):
    pairs = scene(shading)
    r = make_renderer(SIZE, samples=samples)
    f = r.render(pairs, camera=CAM, outputs=("rgba", "depth", *EXTRA))
    ref = render_reference(pairs, size=SIZE, camera=CAM, dtype="u1", samples=samples)
    m = held_to_reference(f, ref)
    # the depth too, on every pixel: with MSAA llvmpipe's depth resolve keeps sample 0, as the reference
    assert np.abs(f.depth.astype(np.float64) - ref.depth).max() <= 1e-6
    assert f.normal.dtype == np.float32 and f.normal.shape == (SIZE[1], SIZE[0], 3)
    assert f.object_id.dtype == np.int32 and f.triangle_id.dtype == np.int32
    # every draw but the hidden one shows, each with its own ids; the culled back faces never do
    assert set(np.unique(f.object_id[m])) == {0, 1, 2, 3}
    sphere = pairs[0][0]
    shown = np.unique(f.triangle_id[f.object_id == 0])
    centres = sphere.positions[sphere.indices].mean(axis=1) @ CAM.view[:3, :3] + CAM.view[3, :3]
    normals = np.asarray(sphere.face_normals(True)) @ CAM.view[:3, :3]
    assert (np.einsum("ij,ij->i", normals[shown], -centres[shown]) > 0).all()   # front faces only
    # unlit draws have no shading normal; the two-sided sheet shows its back: normals towards the eye
    assert (f.normal[m & (f.object_id == 3)] == 0.0).all()
    sheet = m & (f.object_id == 2)
    assert sheet.sum() > 20 and (f.normal[sheet][:, 2] > 0.0).all() == (shading == "phong")
    # ids on every pixel, edges included: coverage is modelled exactly (llvmpipe's snapping, sample points)
    assert np.array_equal(f.triangle_id, ref.triangle_id) and np.array_equal(f.object_id, ref.draw_id)
    # the outputs do not change the colour
    plain = r.render(pairs, camera=CAM)
    assert np.array_equal(plain.rgba, f.rgba)


@pytest.mark.parametrize("samples", [0, 4])
def test_blended_draws_record_the_last_fragment_written(make_renderer, samples):
    floor = sl.plane(3.0, 2)
    e_floor = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.6, 0.6, 0.5))
    e_floor.world = sl.rotation_x(-70.0) @ sl.translation((0.0, -0.6, -0.5))
    glass = sl.uv_sphere(8, 16, radius=0.7)
    e_glass = sl.BasicEffect(lighting_enabled=True, shading="gouraud", alpha=0.45, blend="alpha", two_sided=True,
                             depth_sort="triangles")
    e_glass.world = sl.translation((-0.2, 0.1, 0.0))
    pane = sl.plane(1.2)
    e_pane = sl.BasicEffect(diffuse_color=(1.0, 0.9, 0.8), alpha=0.8, blend="premultiplied")
    e_pane.world = sl.rotation_y(20.0) @ sl.translation((0.35, -0.2, 0.9))
    pairs = [(pane, e_pane), (glass, e_glass), (floor, e_floor)]
    cam = sl.Camera(eye=(0.2, 0.3, 3.4))
    r = make_renderer(SIZE, samples=samples)
    f = r.render(pairs, camera=cam, outputs=EXTRA)
    ref = render_reference(pairs, size=SIZE, camera=cam, dtype="u1", samples=samples)
    m = held_to_reference(f, ref)   # interior to the last triangle written: its fragment is what is recorded
    assert f.rgba.size == 0                                     # no "rgba": the colour is not read back
    # where the pane covers the glass sphere and the floor, the pane (drawn last) is what is recorded
    assert (f.object_id[m] == 0).sum() > 50 and (f.object_id[m] == 1).sum() > 20
    # the sphere's triangles are drawn back to front: ids in the mesh's own numbering, not the sorted one
    glass_ids = f.triangle_id[m & (f.object_id == 1)] - pane.n_triangles
    assert glass_ids.min() >= 0 and glass_ids.max() < glass.n_triangles


def test_a_frame_without_outputs_compiles_exactly_todays_programs(make_renderer):
    pairs = scene("phong")
    r = make_renderer(SIZE, samples=4)
    r.render(pairs, camera=CAM, with_depth=True)
    plain = set(r.programs.keys())
    assert plain == {e.prepare(TargetFormat("u1")).key for _, e in pairs}
    assert not any(k.startswith("OUTPUT") for key in plain for k, _ in key.defines)
    assert r.target.extras == {}                                  # no extra attachments either
    r.render(pairs, camera=CAM, outputs=("normal", "triangle_id"))
    with_outputs = set(r.programs.keys()) - plain
    assert {k.effect for k in with_outputs} == {"basic_effect", "output_resolve"}
    assert all(("OUTPUT_NORMAL", "1") in k.defines and ("OUTPUT_TRIANGLE_ID", "2") in k.defines
               and not any(n == "OUTPUT_OBJECT_ID" for n, _ in k.defines) for k in with_outputs
               if k.effect == "basic_effect")
    compiles = r.programs.compiles
    again = r.render(pairs, camera=CAM)
    assert r.programs.compiles == compiles and set(again.variants) <= plain


def test_outputs_are_cleared_every_frame_and_follow_the_draws(make_renderer):
    r = make_renderer(SIZE)
    pairs = scene("gouraud")
    f1 = r.render(pairs, camera=CAM, outputs=EXTRA)
    f2 = r.render(pairs[1:2], camera=CAM, outputs=EXTRA)          # only the mirrored cube, now draw 0
    ref = render_reference(pairs[1:2], size=SIZE, camera=CAM, dtype="u1")
    assert np.array_equal(f2.triangle_id, ref.triangle_id) and np.array_equal(f2.object_id, ref.draw_id)
    assert (f1.object_id == 0).sum() > 0 and not np.array_equal(f1.object_id, f2.object_id)
    assert (f2.normal[f2.object_id < 0] == 0.0).all()


def test_depth_as_an_output_is_with_depth(make_renderer):
    r = make_renderer(SIZE)
    pairs = scene("flat")
    a = r.render(pairs, camera=CAM, outputs=["rgba", "depth"])
    b = r.render(pairs, camera=CAM, with_depth=True)
    assert np.array_equal(a.depth, b.depth) and np.array_equal(a.rgba, b.rgba)
    with pytest.raises(sl.ShadelabError, match=r"Frame.normal: render with outputs=\(\.\.\., 'normal'\)"):
        _ = b.normal
    with pytest.raises(sl.ShadelabError, match="Frame.triangle_id"):
        _ = b.triangle_id


def test_float_target_and_reversed_z(make_renderer):
    pairs = scene("phong")
    cam = sl.Camera(eye=(0.5, 1.2, 3.3), reversed_z=True)
    r = make_renderer(SIZE, dtype="f4", reversed_z=True)
    f = r.render(pairs, camera=cam, outputs=EXTRA)
    ref = render_reference(pairs, size=SIZE, camera=cam, dtype="f4")
    held_to_reference(f, ref)


class NoGL(test_bad_input.NoGL):
    """Asserts that a block compiled nothing, uploaded nothing and made no output buffers."""

    def __exit__(self, *exc):
        super().__exit__(*exc)
        assert self.r.target.extras == {}
        return False


@pytest.mark.parametrize("outputs,match", [
    (("rgba", "normals"), r"outputs\[1\]: unknown output 'normals' \(did you mean 'normal'\?\); expected some of "
                          r"rgba, depth, normal, object_id, triangle_id"),
    (("object_id", "objectid"), r"did you mean 'object_id'"),
    (("normal", "normal"), r"outputs\[1\]: 'normal' is given twice"),
    (("rgba", 3), r"outputs\[1\]: expected a name from rgba, .*got int"),
    (3, r"outputs: expected a sequence of names from rgba, .*got int"),
    ({"normal"}, r"outputs: expected a sequence .*got set"),
])
def test_bad_outputs_are_refused_before_any_gl_call(renderer, outputs, match):
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError, match=match):
        renderer.render(scene("flat"), camera=CAM, outputs=outputs)


def test_an_effect_without_output_buffers_is_refused_before_any_gl_call(renderer):
    e = sl.AmbientEffect()
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError,
                                       match=r"draws\[1\] effect: AmbientEffect draws no output buffers"):
        renderer.render([(sl.cube(), sl.BasicEffect()), (sl.cube(), e)], outputs=("object_id",))
    assert renderer.render(sl.cube(), e, outputs=("rgba", "depth")).depth.shape == (64, 64)   # the buffers it has


@pytest.mark.parametrize("readback", ["deferred", "pbo"])
def test_render_stream_frames_with_outputs_equal_render_with_outputs(make_renderer, readback):
    r = make_renderer(SIZE)
    draws = scene("phong")
    cams = [sl.Camera(eye=(0.5 + 0.3 * k, 1.2, 3.3)) for k in range(4)]
    jobs = [{"camera": cams[0]},                                              # the default outputs
            {"camera": cams[1], "outputs": ("object_id", "triangle_id")},     # no colour: empty, as render()'s
            {"camera": cams[2], "outputs": ("rgba", "normal"), "with_depth": True},
            {"camera": cams[3], "outputs": None}]                              # the colour alone
    frames = list(r.render_stream(jobs, draws, outputs=("rgba", "depth", "object_id"), readback=readback))
    wants = [("rgba", "depth", "object_id"), ("object_id", "triangle_id"), ("rgba", "depth", "normal"), None]
    for k, (f, names) in enumerate(zip(frames, wants, strict=True)):
        g = r.render(draws, camera=cams[k], outputs=names)
        np.testing.assert_array_equal(f.rgba, g.rgba)
        for name in ("depth", "normal", "object_id", "triangle_id"):
            if names is not None and name in names:
                np.testing.assert_array_equal(getattr(f, name), getattr(g, name))
            else:
                with pytest.raises(sl.ShadelabError):
                    getattr(f, name)
    assert frames[1].rgba.shape == (0, 0, 4) and set(np.unique(frames[0].object_id)) == {-1, 0, 1, 2, 3}
    with pytest.raises(sl.InvalidArgumentError, match=r"jobs\[0\]: outputs\[0\]: unknown output 'normals'"):
        next(iter(r.render_stream([{"outputs": ("normals",)}], draws)))
    with pytest.raises(sl.InvalidArgumentError, match=r"^outputs: expected a sequence"):
        r.render_stream([cams[0]], draws, outputs=3)


def test_check_outputs_orders_and_adds_depth():
    assert check_outputs(None) == ("rgba",)
    assert check_outputs(None, with_depth=True) == ("rgba", "depth")
    assert check_outputs(["triangle_id", "rgba", "normal"], with_depth=True) == ("rgba", "depth", "normal",
                                                                                "triangle_id")
    assert check_outputs("normal") == ("normal",)
    assert OUTPUT_NAMES == ("rgba", "depth", "normal", "object_id", "triangle_id")


def test_files_of_the_outputs(tmp_path):
    n = np.zeros((2, 3, 3), dtype=np.float32)
    n[0, 0] = (0.0, 0.0, 1.0)
    n[1, 2] = (-1.0, 0.0, 0.0)
    rgb = normal_to_rgb(n)
    assert rgb[0, 0].tolist() == [128, 128, 255] and rgb[1, 2].tolist() == [0, 128, 128]
    assert rgb[0, 1].tolist() == [0, 0, 0]                       # no normal: black
    ids = np.array([[-1, 0], [7, 65534]], dtype=np.int32)
    assert ids_to_uint16(ids).tolist() == [[0, 1], [8, 65535]]
    with pytest.raises(sl.InvalidArgumentError, match="triangle_id: ids up to 65535 do not fit a 16-bit PNG"):
        save_output("triangle_id", np.array([[65535]]), tmp_path / "t.png")
    written = save_output("normal", n, tmp_path / "n.png")
    assert [p.name for p in written] == ["n.png", "n.npy"]
    assert np.array_equal(np.load(tmp_path / "n.npy"), n)
    from PIL import Image

    save_output("object_id", ids, tmp_path / "o.png")
    back = np.asarray(Image.open(tmp_path / "o.png"))
    assert back.tolist() == [[0, 1], [8, 65535]]
    with pytest.raises(sl.InvalidArgumentError, match=r"object_id: expected a \.png or \.npy file"):
        save_output("object_id", ids, tmp_path / "o.jpg")


EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"


def test_cli_writes_the_output_buffers_beside_the_image(tmp_path, capsys):
    from PIL import Image

    from shadelab.cli import main

    out = tmp_path / "lights.png"
    assert main(["render", str(EXAMPLES / "lights.toml"), "-o", str(out),
                 "--outputs", "normal,object_id,triangle_id,depth"]) == 0
    printed = capsys.readouterr().out.split()
    names = ["lights.png", "lights.depth.png", "lights.normal.png", "lights.normal.npy", "lights.object_id.png",
             "lights.triangle_id.png"]
    assert [os.path.basename(p) for p in printed] == names
    scene = sl.Scene.load(EXAMPLES / "lights.toml")
    draws = scene.draws()
    ref = render_reference(draws, size=scene.size, camera=scene.camera, dtype=scene.dtype)
    m = interior_mask(ref.triangle_id)
    obj = np.asarray(Image.open(tmp_path / "lights.object_id.png")).astype(np.int64) - 1
    tri = np.asarray(Image.open(tmp_path / "lights.triangle_id.png")).astype(np.int64) - 1
    assert m.sum() > 500 and set(np.unique(obj)) == {-1, *range(len(draws))}
    assert np.array_equal(obj[m], ref.draw_id[m]) and np.array_equal(tri[m], ref.triangle_id[m])
    assert (obj[ref.triangle_id < 0] == -1).all()
    normal = np.load(tmp_path / "lights.normal.npy")
    assert np.abs(normal[m] - ref.normals[m]).max() <= NORMAL_ATOL
    picture = np.asarray(Image.open(tmp_path / "lights.normal.png"))
    assert picture.shape == (120, 160, 3) and np.array_equal(picture, normal_to_rgb(normal))
    depth = np.asarray(Image.open(tmp_path / "lights.depth.png")).astype(np.float64) / 65535.0
    assert np.abs(depth[m] - ref.depth[m]).max() <= 1.0 / 65535.0


def test_cli_writes_npy_buffers_for_an_npy_image(tmp_path, capsys):
    from shadelab.cli import main

    out = tmp_path / "torus.npy"
    assert main(["render", str(EXAMPLES / "torus.toml"), "-o", str(out), "--size", "32x24",
                 "--outputs", "triangle_id"]) == 0
    tri = np.load(tmp_path / "torus.triangle_id.npy")
    assert tri.dtype == np.int32 and tri.shape == (24, 32) and tri.max() >= 0 and tri.min() == -1


@pytest.mark.parametrize("args,needle", [
    (["--outputs", "normal,objectid"], "--outputs[1]: unknown output 'objectid' (did you mean 'object_id'?)"),
    (["--outputs", "normal,,depth"], "--outputs: expected names separated by commas"),
    (["--outputs", "normal,normal"], "--outputs[1]: 'normal' is given twice"),
])
def test_cli_refuses_bad_output_names_before_rendering(tmp_path, capsys, args, needle):
    from shadelab.cli import main

    out = tmp_path / "x.png"
    assert main(["render", str(EXAMPLES / "torus.toml"), "-o", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert needle in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []                       # nothing written
    assert main(["render", "colorcube", "-o", str(out), "--outputs", "normal"]) == 2
    assert "--outputs: only a scene file (.toml/.json) renders output buffers" in capsys.readouterr().err


def test_the_output_switches_compile_with_every_kind_of_variant(gl_context):
    # #if rot: one variant of each combination of the switches the outputs meet in the shaders, with
    # every extra output, and each output alone on the shading modes; and the MSAA resolve of each set
    from shadelab.effects import all_variant_defines
    from shadelab.errors import ShaderCompileError
    from shadelab.gl.glsl import ProgramKey
    from shadelab.gl.outputs import resolve_key
    from shadelab.gl.programs import ProgramCache
    from shadelab.outputs import output_defines

    kinds = ("LIGHTING_ENABLED", "FLAT_SHADING", "PER_PIXEL_LIGHTING", "TWO_SIDED", "TEXTURE_ENABLED",
             "SPECULAR_ENABLED", "VERTEX_COLOR_ENABLED")
    one_of_each = {tuple(d[k] for k in kinds): d for d in all_variant_defines()}
    keys = [ProgramKey.make("basic_effect", {**d, **output_defines(EXTRA)}) for d in one_of_each.values()]
    modes = {tuple(d[k] for k in kinds[:4]): d for d in one_of_each.values()}
    keys += [ProgramKey.make("basic_effect", {**d, **output_defines((name,))})
             for d in modes.values() for name in EXTRA]
    sets = [s for n in (1, 2, 3) for s in __import__("itertools").combinations(EXTRA, n)]
    keys += [resolve_key(s) for s in sets]
    assert len(one_of_each) >= 50 and len(modes) >= 8 and len(sets) == 7
    cache = ProgramCache(gl_context.ctx)
    failures = []
    for key in keys:
        try:
            cache.compile(key).release()
        except ShaderCompileError as exc:
            failures.append(str(exc)[:1500])
    assert not failures, f"{len(failures)} of {len(keys)} failed; first:\n" + "\n".join(failures[:2])
