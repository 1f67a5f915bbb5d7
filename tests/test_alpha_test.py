"""The alpha test (``BasicEffect.alpha_cutoff``): GPU against the float64 reference, the ``==`` rule,
the variant it adds (and does not add), the scene-file key and bad input.

The rule (``shadelab/alpha_test.py``): a fragment whose alpha after the texture and the vertex
colour (before fog, clamps and blending) is below the cutoff is discarded; equal is kept.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import shadelab as s
from shadelab.effects import all_variant_defines
from shadelab.errors import InvalidArgumentError
from shadelab.gl.glsl import ProgramKey, assemble
from shadelab.gl.renderer import ProgramCache
from shadelab.reference import interior_mask, render_reference, texel_knife_edges, to_uint8

SIZE = (64, 64)
VIEW = s.look_at((0, 0, 5), (0, 0, 0))
ORTHO = s.orthographic(-1, 1, -1, 1, 0.1, 10)
CAM = s.Camera(eye=(0.5, -1.7, 2.1), target=(0.0, 0.1, 0.0))


def ring_texture(filt: str = "linear") -> s.Texture:
    """16x16 texels: alpha grows with the distance from the centre (a round hole below ~0.5)."""
    yy, xx = np.mgrid[0:16, 0:16]
    img = np.zeros((16, 16, 4), np.uint8)
    img[..., 0], img[..., 1], img[..., 2] = 200, (xx * 16).astype(np.uint8), 90
    img[..., 3] = np.clip(np.hypot(xx - 7.5, yy - 7.5) * 30, 0, 255).astype(np.uint8)
    return s.Texture(img, filter=filt)


def cutout_scene(shading: str, cutoff, blend: str = "opaque"):
    """A lit, textured cut-out plane in front of an opaque blue plane."""
    front = s.plane(2.0, 4)
    back = s.plane(3.0, 2).transformed(s.translation((0, 0, -0.5)))
    e = s.BasicEffect(texture_enabled=True, texture=ring_texture(), alpha_cutoff=cutoff, shading=shading,
                      blend=blend)
    e.enable_default_lighting()
    eb = s.BasicEffect(diffuse_color=(0.2, 0.3, 0.9))
    return [(front, e), (back, eb)]


def unit_quad(alpha: float = 1.0) -> s.Mesh:
    return s.Mesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]],
                  normals=[[0, 0, 1]] * 4, texcoords=[[0, 0], [1, 0], [1, 1], [0, 1]],
                  colors=[[1, 1, 1, alpha]] * 4)


# ----------------------------------------------------------------------------- GPU against the reference

@pytest.mark.gl
@pytest.mark.parametrize("samples", [0, 4])
@pytest.mark.parametrize("dtype", ["u1", "f4"])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_a_textured_cutout_matches_the_reference_on_interior_pixels(make_renderer, shading, dtype, samples):
    r = make_renderer(SIZE, dtype=dtype, samples=samples)
    draws = cutout_scene(shading, 0.5)
    f = r.render(draws, camera=CAM, with_depth=True)
    ref = render_reference(draws, None, SIZE, camera=CAM, dtype=dtype, samples=samples)
    # the hole is there: the back plane shows through the front one (its fragments were discarded,
    # so they wrote no depth either), in the reference and on the GPU
    full = render_reference(cutout_scene(shading, None), None, SIZE, camera=CAM, dtype=dtype)
    hole = (full.draw_id == 0) & (ref.draw_id == 1)
    assert hole.sum() > 300
    gpu_depth = np.asarray(f.depth, dtype=np.float64)
    # (MSAA: the depth read back is a sample's, off the centre by ~1e-4)
    assert np.abs(gpu_depth[hole] - ref.depth[hole]).max() < (1e-3 if samples else 1e-6)
    assert np.all(ref.depth[hole] > full.depth[hole] + 5e-3)
    inner = interior_mask(ref.triangle_id) & ref.coverage
    if samples:
        inner &= ref.coverage_fraction == 1.0
    inner &= ~texel_knife_edges(ref, draws) & ~ref.alpha_knife
    assert (inner & (ref.draw_id == 0)).sum() > 300 and (inner & hole).sum() > 100
    if dtype == "u1":
        diff = np.abs(f.rgba.astype(np.int64) - to_uint8(ref.rgba).astype(np.int64)).max(axis=-1)
        assert diff[inner].max() <= 1
    else:
        diff = np.abs(f.rgba.astype(np.float64) - ref.rgba).max(axis=-1)
        assert diff[inner].max() <= 2e-5 * np.abs(ref.rgba).max() + 1e-6
    if not samples:   # coverage (the pixel centre's) agrees but for a few pixels at the edges
        assert ((gpu_depth < 1.0) != ref.coverage).sum() <= 2


@pytest.mark.gl
def test_a_blended_cutout_matches_the_reference(make_renderer):
    # blend "alpha" with a cutoff: the kept fragments blend, the discarded ones leave the target alone
    r = make_renderer(SIZE, dtype="f4")
    draws = cutout_scene("phong", 0.6, blend="alpha")
    f = r.render(draws, camera=CAM)
    ref = render_reference(draws, None, SIZE, camera=CAM, dtype="f4")
    inner = interior_mask(ref.fragment_ids()) & ref.coverage & ~texel_knife_edges(ref, draws) & ~ref.alpha_knife
    assert inner.sum() > 500
    diff = np.abs(f.rgba.astype(np.float64) - ref.rgba).max(axis=-1)
    assert diff[inner].max() <= 2e-5 * np.abs(ref.rgba).max() + 1e-6
    blended_once = (ref.layers >= 0).sum(axis=-1) == 2
    blended_none = (ref.layers >= 0).sum(axis=-1) == 1
    assert (inner & blended_once).sum() > 100 and (inner & blended_none & (ref.draw_id == 1)).sum() > 100


# ----------------------------------------------------------------------------- the == rule

def _drawn(r, mesh, e) -> tuple[int, int]:
    """(GPU, reference) pixels drawn, from the depth buffers."""
    f = r.render(mesh, e, with_depth=True)
    ref = render_reference(mesh, e, SIZE, dtype="f4")
    return int((np.asarray(f.depth) < 1.0).sum()), int(ref.coverage.sum())


@pytest.mark.gl
@pytest.mark.parametrize("filt", ["nearest", "linear"])
@pytest.mark.parametrize("code", [1, 64, 128, 254, 255])
def test_a_texel_alpha_equal_to_the_cutoff_is_kept(make_renderer, code, filt):
    r = make_renderer(SIZE, dtype="f4")
    tex = s.Texture(np.full((4, 4, 4), code, np.uint8), filter=filt)
    e = s.BasicEffect(view=VIEW, projection=ORTHO, texture_enabled=True, texture=tex, alpha_cutoff=code / 255)
    assert _drawn(r, unit_quad(), e) == (SIZE[0] * SIZE[1],) * 2
    if code < 255:
        e.alpha_cutoff = (code + 0.5) / 255
        assert _drawn(r, unit_quad(), e) == (0, 0)


@pytest.mark.gl
@pytest.mark.parametrize("where", ["material", "material_lit_gouraud", "material_lit_phong", "vertex"])
@pytest.mark.parametrize("a", [0.1, 0.3, 0.5, 0.7, 1.0])
def test_a_material_or_vertex_alpha_equal_to_the_cutoff_is_kept(make_renderer, a, where):
    r = make_renderer(SIZE, dtype="f4")
    kw = {"vertex": {"vertex_color_enabled": True}, "material": {"alpha": a},
          "material_lit_gouraud": {"alpha": a, "lighting_enabled": True},
          "material_lit_phong": {"alpha": a, "lighting_enabled": True, "shading": "phong"}}[where]
    e = s.BasicEffect(view=VIEW, projection=ORTHO, alpha_cutoff=a, **kw)
    mesh = unit_quad(a)
    assert _drawn(r, mesh, e) == (SIZE[0] * SIZE[1],) * 2
    # a cutoff 2**-20 above the alpha (8 float32 steps at 1; inside ALPHA_KNIFE): nothing is drawn
    if a < 1.0:
        e.alpha_cutoff = a + 2.0 ** -20
        assert _drawn(r, mesh, e) == (0, 0)


@pytest.mark.gl
def test_cutoff_0_keeps_alpha_0_and_the_kept_alpha_is_not_changed(make_renderer):
    r = make_renderer(SIZE, dtype="f4")
    e = s.BasicEffect(view=VIEW, projection=ORTHO, alpha=0.0, alpha_cutoff=0.0)
    assert _drawn(r, unit_quad(), e) == (SIZE[0] * SIZE[1],) * 2
    e.alpha, e.alpha_cutoff = 0.75, 0.5
    f = r.render(unit_quad(), e)
    assert np.all(f.rgba[..., 3] == np.float32(0.75))      # the test does not make kept fragments opaque
    e.alpha, e.alpha_cutoff = 0.999, 1.0
    assert _drawn(r, unit_quad(), e) == (0, 0)


# ----------------------------------------------------------------------------- the variant

def test_without_a_cutoff_the_defines_and_program_key_are_as_before():
    for e in (s.BasicEffect(), s.BasicEffect(lighting_enabled=True, shading="phong"),
              s.BasicEffect(texture_enabled=True, texture=ring_texture())):
        before = e.variant
        assert "ALPHA_TEST" not in e.defines(), "no alpha-test define without a cutoff"
        assert "alpha_cutoff" not in e.prepare().uniforms
        e.alpha_cutoff = 0.5
        assert e.defines()["ALPHA_TEST"] == 1 and e.variant != before
        assert e.prepare().uniforms["alpha_cutoff"] == np.float32(0.5).tobytes()
        e.alpha_cutoff = None
        assert e.variant == before and "alpha_cutoff" not in e.prepare().uniforms
    # the covering list (the programs compiled before the alpha test) has no alpha-test define either
    assert all("ALPHA_TEST" not in d for d in all_variant_defines())


def test_the_shaders_read_alpha_test():
    text = assemble("basic_effect.frag", {"ALPHA_TEST": 1}).text
    assert "if (c.a < alpha_cutoff) discard;" in text and "#if ALPHA_TEST" in text


@pytest.mark.gl
def test_alpha_test_variants_compile(gl_context):
    # every 11th entry of the covering list (11 is coprime with its periods of 13 and 17) with ALPHA_TEST
    keys = [ProgramKey.make("basic_effect", {**d, "ALPHA_TEST": 1}) for d in all_variant_defines()[::11]]
    cache = ProgramCache(gl_context.ctx)
    for key in keys:
        cache.compile(key).release()
    assert cache.compiles == len(keys) > 250


# ----------------------------------------------------------------------------- scene files and bad input

def test_the_scene_file_key_round_trips():
    text = """
size = [16, 16]
[[meshes]]
primitive = "cube"
effect = { alpha_cutoff = 0.25 }
[[meshes]]
primitive = "cube"
"""
    scene = s.Scene.loads(text)
    assert scene.meshes[0].effect.alpha_cutoff == 0.25 and scene.meshes[1].effect.alpha_cutoff is None
    again = s.Scene.loads(scene.dumps())
    assert again.meshes[0].effect.alpha_cutoff == 0.25 and again.meshes[1].effect.alpha_cutoff is None
    assert "alpha_cutoff" not in scene.dumps().split("[[meshes]]")[2]


@pytest.mark.parametrize("value, message", [
    (math.nan, "expected a finite number, got nan"),
    (math.inf, "expected a finite number, got inf"),
    (-0.01, "expected >= 0, got -0.01"),
    (1.5, "expected <= 1, got 1.5"),
    (True, "bools are not numbers"),
    (np.bool_(False), "bools are not numbers"),
    ("0.5", "strings are never numbers"),
    ([0.5], "expected a number"),
])
def test_bad_cutoffs_are_refused_naming_the_argument(value, message):
    e = s.BasicEffect(alpha_cutoff=0.5)
    with pytest.raises(InvalidArgumentError, match="alpha_cutoff") as exc:
        e.alpha_cutoff = value
    assert message in str(exc.value)
    assert e.alpha_cutoff == 0.5                          # the old value is kept
    with pytest.raises(InvalidArgumentError, match="alpha_cutoff"):
        s.BasicEffect(alpha_cutoff=value)


def test_a_bad_cutoff_in_a_scene_file_names_the_key_path():
    with pytest.raises(InvalidArgumentError, match=r"meshes\[0\]\.effect\.alpha_cutoff.*strings are never numbers"):
        s.Scene.loads('[[meshes]]\nprimitive = "cube"\neffect = { alpha_cutoff = "0.5" }\n')
    with pytest.raises(InvalidArgumentError, match=r"meshes\[0\]\.effect\.alpha_cutoff.*expected <= 1"):
        s.Scene.loads('[[meshes]]\nprimitive = "cube"\neffect = { alpha_cutoff = 2 }\n')


@pytest.mark.gl
def test_verify_passes_an_alpha_cutout_scene_and_says_how_many_knife_edges_it_left_out(tmp_path, capsys):
    from PIL import Image

    from shadelab.cli import main

    yy, xx = np.mgrid[0:16, 0:16]
    img = np.zeros((16, 16, 4), np.uint8)
    img[..., :3] = 180
    img[..., 3] = np.clip(np.hypot(xx - 7.5, yy - 7.5) * 30, 0, 255).astype(np.uint8)
    img[2:4, 2:4, 3] = 153                                  # 153 / 255 == 0.6: exactly the cutoff
    Image.fromarray(img).save(tmp_path / "ring.png")
    (tmp_path / "cutout.toml").write_text("""
size = [64, 64]
[camera]
eye = [0.5, -1.7, 2.1]
[[meshes]]
primitive = "plane"
params = { size = 2.0, segments = 4 }
[meshes.effect]
default_lighting = true
texture_enabled = true
texture = { file = "ring.png", filter = "nearest" }
alpha_cutoff = 0.6
[[meshes]]
primitive = "plane"
params = { size = 3.0, segments = 2 }
transform = { translate = [0.0, 0.0, -0.5] }
""")
    assert main(["verify", str(tmp_path / "cutout.toml")]) == 0
    out = capsys.readouterr().out
    assert "alpha-test knife-edge pixels" in out and out.strip().endswith("PASS")


def test_a_gltf_mask_material_maps_to_the_alpha_test():
    from shadelab.scene.materials import gltf_effect

    unmapped: set[str] = set()
    material = {"alphaMode": "MASK", "alphaCutoff": 0.3, "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.8]}}
    # the importer's own switch (shadelab/scene/importer.py): MASK maps where BasicEffect has alpha_cutoff
    e = gltf_effect(material, "node 'n' material 'm'", texture=None, shading="phong", lights="rig",
                    not_mapped=unmapped, alpha_cutoff=hasattr(s.BasicEffect, "alpha_cutoff"))
    assert e.alpha_cutoff == 0.3 and e.alpha == 0.8 and e.blend == "opaque" and not unmapped
