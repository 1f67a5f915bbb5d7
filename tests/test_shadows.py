"""Shadow maps: the GPU held to the reference's model of the same algorithm, and the switches around it.

The model (shadelab/reference/shadowmap.py) rasterises each map with the reference's own rasteriser
from the plan's light matrices and looks it up with the same bias, taps and comparison rule; the
GPU must agree with it within 1 LSB of RGBA8 on interior pixels (a 3x3 neighbourhood of one
triangle) that are not shadow knife edges (``ReferenceFrame.shadow_knife``: a depth comparison
within 2e-5 of equality, or a texel coordinate within 2e-3 texel of a boundary where the
neighbour answers differently).  Expected colours of fully shadowed and lit points are written
out here from the lighting equation (docs/LIGHTING.md), not taken from either executor.
"""

from __future__ import annotations

import numpy as np
import pytest
from shadow_checks import held, shadow_effect

import shadelab as s
from shadelab.errors import InvalidArgumentError
from shadelab.reference import interior_mask, render_reference
from shadelab.transforms import rotation_x, translation

pytestmark = pytest.mark.gl

SIZE = (128, 96)
CAMERA = s.Camera(eye=(3.0, 4.0, 6.0), target=(0.0, 0.3, 0.0))


def _effect(world, color, lights=(), spot=(), **kw):
    return shadow_effect(world, color, lights, spot, **kw)


def _scene(lights=(), spot=(), floor_kw=None, sphere_kw=None):
    floor = _effect(rotation_x(-90), (0.8, 0.8, 0.8), lights, spot, **(floor_kw or {}))
    ball = _effect(translation((0.0, 1.0, 0.0)), (0.9, 0.3, 0.2), lights, spot, **(sphere_kw or {}))
    return [(s.plane(6.0, 1), floor), (s.uv_sphere(16, 32, 0.8), ball)]


def _sun(**kw):
    kw = {"cast_shadows": True, "shadow_map_size": 256, "shadow_bias": 0.004, "direction": (-0.4, -1.0, -0.3),
          "specular_color": (0.5, 0.5, 0.5), **kw}
    return s.DirectionalLight(**kw)


def _held(renderer_factory, draws):
    return held(renderer_factory, draws, SIZE, CAMERA)


@pytest.mark.parametrize("filt", ["hard", "pcf", "pcf_poisson"])
def test_directional_shadow_of_a_sphere_on_a_floor_matches_the_map_model(make_renderer, filt):
    light = _sun(shadow_filter=filt, shadow_bias=0.012 if filt != "hard" else 0.004)
    diff, inner, ref, shadowed = _held(make_renderer, _scene([light]))
    assert shadowed.sum() > 50                        # there is a shadow (on the floor)
    assert (shadowed & inner).sum() > 30              # and it is held on interior pixels
    assert inner.sum() > 0.9 * interior_mask(ref.triangle_id).sum()   # knife edges are few
    assert diff[inner].max() <= 1, f"{(diff[inner] > 1).sum()} interior pixels differ by > 1 LSB"


def test_spot_light_shadow_matches_the_map_model(make_renderer):
    spot = s.SpotLight(position=(2.0, 4.0, 1.5), direction=(-2.0, -4.0, -1.5), cutoff=35.0,
                       specular_color=(0.4, 0.4, 0.4), cast_shadows=True, shadow_map_size=256, shadow_bias=0.006,
                       shadow_filter="pcf")
    diff, inner, ref, shadowed = _held(make_renderer, _scene(spot=[spot]))
    assert (shadowed & inner).sum() > 30
    assert diff[inner].max() <= 1


def test_per_vertex_lighting_looks_shadows_up_at_the_vertices(make_renderer):
    draws = _scene([_sun()])
    for _, e in draws:
        e.shading = "gouraud"
    floor = s.plane(6.0, 12)     # vertices dense enough for a shadow to show at them
    draws[0] = (floor, draws[0][1])
    r = make_renderer(SIZE)
    gpu = r.render(draws, camera=CAMERA).rgba.astype(np.int64)
    ref = render_reference(draws, size=SIZE, camera=CAMERA, dtype="u1")
    unshadowed = render_reference(draws, size=SIZE, camera=CAMERA, dtype="u1", shadows="none").to_uint8()
    want = ref.to_uint8().astype(np.int64)
    assert (np.abs(unshadowed.astype(np.int64) - want).max(axis=2) > 8).sum() > 50
    inner = interior_mask(ref.triangle_id)
    assert np.abs(gpu - want).max(axis=2)[inner].max() <= 1


@pytest.mark.parametrize("shading", ["gouraud", "flat"])
def test_per_vertex_knife_edges_flag_every_pixel_of_the_triangles_they_colour(make_renderer, shading):
    # The sun straight down on a shelf (a 2 x 2 grid plane at y = 0.25) that casts into its own map, no bias:
    # each of its lookups compares the shelf's depth with itself, equal but for float32 rounding, which the
    # GPU and the model round apart (on llvmpipe: the GPU shadows where the model does not).  Per-vertex
    # lighting looks up at the vertices (flat: each triangle's first), so such a knife edge recolours whole
    # triangles: shadow_knife must flag all their pixels.  The floor casts nothing: its shadow (of the
    # sphere and the shelf) is no knife edge and is held.
    sun = _sun(direction=(0.0, -1.0, 0.0), shadow_bias=0.0, shadow_slope_bias=0.0)
    draws = _scene([sun], floor_kw={"casts_shadow": False})
    draws[0] = (s.plane(6.0, 12), draws[0][1])
    draws.append((s.plane(1.6, 2), _effect(rotation_x(-90) @ translation((-1.6, 0.25, 1.4)), (0.3, 0.7, 0.4), [sun])))
    for _, e in draws:
        e.shading = shading
    size, cam = (160, 120), s.Camera(eye=(1.0, 3.5, 4.5), target=(-0.8, 0.3, 0.6))
    gpu = make_renderer(size).render(draws, camera=cam).rgba.astype(np.int64)
    ref = render_reference(draws, size=size, camera=cam, dtype="u1")
    unshadowed = render_reference(draws, size=size, camera=cam, dtype="u1", shadows="none").to_uint8()
    want = ref.to_uint8().astype(np.int64)
    inner = interior_mask(ref.triangle_id)
    off = inner & (np.abs(gpu - want).max(axis=2) > 1)
    assert (off & (ref.draw_id == 2)).sum() > 100      # the GPU and the model disagree on the shelf ...
    assert not (off & ~ref.shadow_knife).any()         # ... only on knife edges
    shadowed = np.abs(unshadowed.astype(np.int64) - want).max(axis=2) > 8
    assert (inner & ~ref.shadow_knife & shadowed & (ref.draw_id == 0)).sum() > 100   # the floor's shadows, held


def test_a_map_rasterised_texel_by_texel_stores_what_the_whole_map_stores():
    # rasterize_shadow_map(whole=False) (maps above FULL_MAP_LIMIT) against the whole map, every texel
    from shadelab.effects import TargetFormat
    from shadelab.plan import REFERENCE, pair_draws, plan_frame
    from shadelab.reference.drivers import LLVMPIPE
    from shadelab.reference.shadowmap import rasterize_shadow_map

    n = 203
    draws = _scene([_sun(shadow_map_size=n)])
    plan = plan_frame(pair_draws(draws, None, REFERENCE), CAMERA, TargetFormat("u1"), size=SIZE, executor=REFERENCE)
    whole = rasterize_shadow_map(plan.shadows.maps[0], LLVMPIPE, whole=True)
    lazy = rasterize_shadow_map(plan.shadows.maps[0], LLVMPIPE, whole=False)
    assert lazy.depth is None and whole.depth.shape == (n, n)
    d = whole.depth.reshape(-1)
    assert (d < 1.0).sum() > 0.3 * n * n and (d == 1.0).any()          # the floor, the sphere and empty texels
    order = np.random.default_rng(15).permutation(n * n)
    for part in np.array_split(order, 3):                               # asked in three batches, some twice
        ask = np.concatenate([part, part[:50]])
        np.testing.assert_array_equal(lazy.stored(ask), d[ask])
    np.testing.assert_array_equal(lazy.stored(np.arange(n * n)), d)


def test_a_shadow_map_is_drawn_again_only_when_its_casters_or_light_matrices_change(make_renderer):
    r = make_renderer(SIZE)
    draws = _scene([_sun()])
    first = r.render(draws, camera=CAMERA).rgba.copy()
    assert r.shadow_map_passes == 1
    np.testing.assert_array_equal(r.render(draws, camera=CAMERA).rgba, first)   # the same frame: the map kept
    assert r.shadow_map_passes == 1
    side = s.Camera(eye=(-4.0, 3.0, 5.0), target=(0.0, 0.3, 0.0))   # the camera moves: the light's map does not
    np.testing.assert_array_equal(r.render(draws, camera=side).rgba,
                                  make_renderer(SIZE).render(draws, camera=side).rgba)
    for _, e in draws:
        e.directional_light0.shadow_bias = 0.006                     # a lookup setting: the map is the same
    np.testing.assert_array_equal(r.render(draws, camera=CAMERA).rgba,
                                  make_renderer(SIZE).render(draws, camera=CAMERA).rgba)
    assert r.shadow_map_passes == 1
    draws[1][1].world = translation((0.5, 1.2, 0.0))                 # a caster moves: drawn again
    moved = r.render(draws, camera=CAMERA).rgba.copy()
    assert r.shadow_map_passes == 2 and not np.array_equal(moved, first)
    np.testing.assert_array_equal(moved, make_renderer(SIZE).render(draws, camera=CAMERA).rgba)
    draws[1] = (s.uv_sphere(16, 32, 0.6), draws[1][1])               # another mesh: drawn again
    r.render(draws, camera=CAMERA)
    assert r.shadow_map_passes == 3


def test_casts_shadow_false_and_receives_shadow_false(make_renderer):
    r = make_renderer(SIZE)
    plain = render_reference(_scene([_sun(cast_shadows=False)]), size=SIZE, camera=CAMERA, dtype="u1").to_uint8()
    shadowed = r.render(_scene([_sun()]), camera=CAMERA).rgba.astype(np.int64)
    assert (np.abs(shadowed - plain).max(axis=2) > 8).sum() > 50
    # the ball casts nothing: the floor is lit everywhere (the ball's own shading keeps its self-shadow)
    no_cast = r.render(_scene([_sun()], sphere_kw={"casts_shadow": False}), camera=CAMERA).rgba.astype(np.int64)
    ref = render_reference(_scene([_sun()]), size=SIZE, camera=CAMERA, dtype="u1")
    floor = (ref.draw_id == 0) & interior_mask(ref.triangle_id)
    assert np.abs(no_cast - plain).max(axis=2)[floor].max() <= 1
    # the floor receives nothing: lit everywhere, while the ball still shadows itself
    no_recv = r.render(_scene([_sun()], floor_kw={"receives_shadow": False}), camera=CAMERA).rgba.astype(np.int64)
    assert np.abs(no_recv - plain).max(axis=2)[floor].max() <= 1
    draws = _scene([_sun()], floor_kw={"receives_shadow": False})
    assert "NUM_SHADOW_MAPS" not in draws[0][1].defines() and draws[1][1].defines()["NUM_SHADOW_MAPS"] == 1


def test_shadow_only_darkens_diffuse_and_specular_of_its_light(make_renderer):
    # Light 0 straight down casts; light 1 (also straight down) does not.  On the floor N.L = 1, so a
    # shadowed point keeps M_e + A (x) M_a + L_a,0 (x) M_a + L_d,1 (x) M_d and a lit one adds L_d,0 (x) M_d
    # (M_a = M_d = 0.5: no ambient colour given).
    sun = s.DirectionalLight(direction=(0.0, -1.0, 0.0), diffuse_color=(0.5, 0.4, 0.3), ambient_color=(0.2, 0.1, 0.0),
                             cast_shadows=True, shadow_map_size=128)
    fill = s.DirectionalLight(direction=(0.0, -1.0, 0.0), diffuse_color=(0.1, 0.1, 0.1))
    floor = _effect(rotation_x(-90), (0.5, 0.5, 0.5), [sun, fill], emissive_color=(0.05, 0.1, 0.0))
    floor.ambient_light_color = (0.1, 0.1, 0.1)
    ball = _effect(translation((0.0, 1.5, 0.0)), (1.0, 1.0, 1.0), [sun, fill])
    side = s.Camera(eye=(4.0, 2.5, 0.0), target=(0.0, 0.0, 0.0))
    draws = [(s.plane(6.0, 1), floor), (s.uv_sphere(16, 32, 1.0), ball)]
    r = make_renderer((64, 64), dtype="f4")
    px = r.render(draws, camera=side).rgba[..., :3].astype(np.float64)
    ref = render_reference(draws, size=(64, 64), camera=side, dtype="f4")
    dark = np.array([0.05, 0.1, 0.0]) + 0.5 * np.array([0.1, 0.1, 0.1]) + 0.5 * np.array([0.2, 0.1, 0.0]) + 0.05
    lit = dark + 0.5 * np.array([0.5, 0.4, 0.3])
    on_floor = (ref.draw_id == 0) & interior_mask(ref.triangle_id) & ~ref.shadow_knife
    is_dark = on_floor & (np.abs(ref.rgba[..., :3] - dark).max(axis=2) < 1e-9)
    is_lit = on_floor & (np.abs(ref.rgba[..., :3] - lit).max(axis=2) < 1e-9)
    assert is_dark.sum() > 30 and is_lit.sum() > 30
    assert (is_dark | is_lit).sum() == on_floor.sum()     # hard shadows: every floor pixel one or the other
    np.testing.assert_allclose(px[is_dark], np.broadcast_to(dark, px[is_dark].shape), atol=1e-5)
    np.testing.assert_allclose(px[is_lit], np.broadcast_to(lit, px[is_lit].shape), atol=1e-5)


def test_a_frame_without_shadow_casting_lights_compiles_todays_variant(make_renderer):
    # The defines of this lit Phong effect before shadows existed (main at 164602f), written out.
    e = s.BasicEffect(lighting_enabled=True, shading="phong", ambient_light_color=(0.1, 0.1, 0.1))
    e.directional_light0.specular_color = (0.5, 0.5, 0.5)
    e.spot_lights = [s.SpotLight(position=(0, 3, 0), direction=(0, -1, 0), cutoff=30.0)]
    before = {
        "CLAMP_VERTEX_COLOR": "0", "DIR_AMBIENT_MASK": "0", "DIR_SPECULAR_MASK": "1", "EMISSIVE": "1",
        "FLAT_SHADING": "0", "FOG_MODE": "0", "GLOBAL_AMBIENT": "0", "HALF_FLOAT_OUTPUT": "0",
        "LIGHTING_ENABLED": "1", "LOCAL_VIEWER": "1", "NUM_DIR_LIGHTS": "1", "NUM_POINT_LIGHTS": "0",
        "NUM_SPOT_LIGHTS": "1", "PER_PIXEL_LIGHTING": "1", "POINT_AMBIENT_MASK": "0", "POINT_ATTENUATION_MASK": "0",
        "POINT_SPECULAR_MASK": "0", "PREMULTIPLY_ALPHA": "0", "SPECULAR_BLINN": "1", "SPECULAR_ENABLED": "1",
        "SPOT_AMBIENT_MASK": "0", "SPOT_ATTENUATION_MASK": "0", "SPOT_CONE_MASK": "1", "SPOT_SPECULAR_MASK": "1",
        "SRGB_OUTPUT": "0", "TEXTURE_ENABLED": "0", "TEXTURE_PREMULTIPLIED": "0", "TWO_SIDED": "0",
        "VERTEX_COLOR_ENABLED": "0",
    }
    assert dict(e.variant.defines) == before
    r = make_renderer((32, 32))
    plan = r.plan(s.uv_sphere(8, 16), e, camera=s.Camera(eye=(0, 0, 3)))
    assert plan.shadows is None
    r.render(s.uv_sphere(8, 16), e, camera=s.Camera(eye=(0, 0, 3)))
    assert [k.effect for k in r.programs.keys()] == ["basic_effect"]
    e.directional_light0.cast_shadows = True          # now it does
    assert dict(e.variant.defines)["NUM_SHADOW_MAPS"] == "1"
    r.render(s.uv_sphere(8, 16), e, camera=s.Camera(eye=(0, 0, 3)))
    assert sorted(k.effect for k in r.programs.keys()) == ["basic_effect", "basic_effect", "shadow_depth"]


def test_equal_lights_of_different_effects_share_one_map():
    draws = _scene([_sun()])
    assert draws[0][1].directional_light0 is draws[1][1].directional_light0
    copies = _scene([_sun()])
    copies[1][1].directional_light0 = copies[0][1].directional_light0.copy()
    for d in (draws, copies):
        plan = s.plan.plan_frame(d, CAMERA, s.effects.TargetFormat(), size=SIZE)
        assert len(plan.shadows.maps) == 1 and len(plan.shadows.maps[0].casters) == 2


@pytest.mark.parametrize("kw, message", [
    ({"shadow_map_size": 0}, "DirectionalLight.shadow_map_size: expected a positive int up to 32768, got 0"),
    ({"shadow_map_size": 1.5}, "DirectionalLight.shadow_map_size: expected a positive int (texels), got 1.5"),
    ({"shadow_map_size": "512"}, "DirectionalLight.shadow_map_size: expected a positive int (texels), got '512'"),
    ({"shadow_map_size": True}, "DirectionalLight.shadow_map_size: expected a positive int (texels), got True"),
    ({"shadow_bias": -0.001}, "DirectionalLight.shadow_bias"),
    ({"shadow_slope_bias": -1.0}, "DirectionalLight.shadow_slope_bias"),
    ({"normal_offset": float("nan")}, "DirectionalLight.normal_offset"),
    ({"shadow_filter": "pfc"}, "DirectionalLight.shadow_filter: unknown filter 'pfc'; did you mean 'pcf'?"),
    ({"shadow_filter": "soft"}, "DirectionalLight.shadow_filter: expected one of 'hard', 'pcf', 'pcf_poisson'"),
    ({"shadow_pcf_size": 4}, "DirectionalLight.shadow_pcf_size: expected an odd int in [1, 15] (texels), got 4"),
    ({"cast_shadows": 1}, "DirectionalLight.cast_shadows: expected True or False, got 1"),
    ({"shadow_bounds": ((1, 0, 0), (0, 1, 1))}, "DirectionalLight.shadow_bounds: expected lo <= hi on every axis"),
])
def test_bad_shadow_settings_are_refused_naming_the_argument(kw, message):
    with pytest.raises(InvalidArgumentError) as exc:
        s.DirectionalLight(**kw)
    assert message in str(exc.value)


def test_bad_spot_shadow_settings():
    with pytest.raises(InvalidArgumentError, match=r"SpotLight.cast_shadows: .*cutoff < 90 .*got cutoff=90"):
        s.SpotLight(cutoff=90.0, cast_shadows=True)
    spot = s.SpotLight(cutoff=30.0, cast_shadows=True)
    with pytest.raises(InvalidArgumentError, match=r"SpotLight.cast_shadows"):
        spot.cutoff = 180.0
    assert spot.cutoff == 30.0                          # refused, nothing changed
    with pytest.raises(InvalidArgumentError, match=r"SpotLight.shadow_range: expected \(near, far\) with 0 < near"):
        s.SpotLight(shadow_range=(2.0, 1.0))
    e = s.BasicEffect(lighting_enabled=True)
    e.point_lights = [s.SpotLight(cast_shadows=True)]
    with pytest.raises(InvalidArgumentError, match="shines as a point light and its spot shadow map does not apply; "
                                                   r"put it in spot_lights \(or use a PointLight\)"):
        e.defines()


def test_shadows_on_an_unlit_effect_and_oversized_maps_are_refused_before_any_gl_call(make_renderer):
    r = make_renderer((32, 32))
    unlit = s.BasicEffect(lighting_enabled=False)
    unlit.directional_light0.cast_shadows = True
    with pytest.raises(InvalidArgumentError, match=r"draws\[0\] effect: directional_light0.cast_shadows is True but "
                                                   r"lighting_enabled is False"):
        r.render(s.uv_sphere(8, 16), unlit, camera=CAMERA)
    big = _scene([_sun(shadow_map_size=r.info.max_texture_size * 2)])
    with pytest.raises(InvalidArgumentError, match=rf"DirectionalLight.shadow_map_size: expected at most this "
                                                   rf"context's GL_MAX_TEXTURE_SIZE={r.info.max_texture_size}"):
        r.render(big, camera=CAMERA)
    assert len(r.programs) == 0                        # refused before anything was compiled or drawn
    with pytest.raises(InvalidArgumentError, match="shadows: expected one of"):
        render_reference(big, size=(8, 8), camera=CAMERA, shadows="exactt")


def test_scene_file_keys(tmp_path):
    text = """
[camera]
eye = [3.0, 4.0, 6.0]
target = [0.0, 0.3, 0.0]

[[meshes]]
primitive = "plane"
params = {size = 6.0}
casts_shadow = false
transform = {rotate = [-90.0, 0.0, 0.0]}
[meshes.effect]
lighting_enabled = true
shading = "phong"
[meshes.effect.directional_light0]
direction = [-0.4, -1.0, -0.3]
cast_shadows = true
shadow_map_size = 256
shadow_filter = "pcf"
shadow_pcf_size = 5
"""
    p = tmp_path / "scene.toml"
    p.write_text(text)
    scene = s.Scene.load(p)
    m = scene.meshes[0]
    light = m.effect.directional_light0
    assert (light.cast_shadows, light.shadow_map_size, light.shadow_filter, light.shadow_pcf_size) == \
        (True, 256, "pcf", 5)
    assert m.effect.casts_shadow is False and m.effect.receives_shadow is True
    d = m.to_dict()
    assert d["casts_shadow"] is False and "receives_shadow" not in d
    assert d["effect"]["directional_light0"]["shadow_filter"] == "pcf"
    bad = text.replace('shadow_filter = "pcf"', 'shadow_filter = "pcff"')
    p.write_text(bad)
    with pytest.raises(InvalidArgumentError, match=r"meshes\[0\].effect.directional_light0.shadow_filter.*"
                                                   r"did you mean 'pcf'"):
        s.Scene.load(p)
    p.write_text(text.replace("casts_shadow = false", "casts_shadow = 0"))
    with pytest.raises(InvalidArgumentError, match=r"meshes\[0\].casts_shadow"):
        s.Scene.load(p)


def test_four_maps_in_one_effect_each_slot_reads_its_own(make_renderer):
    # Two directional and two spot lights, each casting, with different filters, on a textured
    # surface with specular (separate specular): slot k of the draw must read map k.
    suns = [_sun(direction=(-0.4, -1.0, -0.3), diffuse_color=(0.4, 0.1, 0.1)),
            _sun(direction=(0.5, -1.0, 0.2), diffuse_color=(0.1, 0.4, 0.1), shadow_filter="pcf", shadow_bias=0.012)]
    spots = [s.SpotLight(position=pos, direction=(-pos[0], -pos[1], -pos[2]), cutoff=40.0, diffuse_color=c,
                         specular_color=(0.2, 0.2, 0.2), cast_shadows=True, shadow_map_size=128, shadow_bias=0.006,
                         shadow_filter=f)
             for pos, c, f in (((2.0, 4.0, 1.5), (0.1, 0.1, 0.4), "hard"), ((-2.5, 3.5, 1.0), (0.3, 0.3, 0.0),
                                                                           "pcf_poisson"))]
    draws = _scene(suns, spots)
    tex = s.Texture(np.full((4, 4, 4), 200, dtype=np.uint8))
    for _, e in draws:
        e.texture_enabled, e.texture = True, tex
    assert draws[0][1].defines()["NUM_SHADOW_MAPS"] == 4
    diff, inner, ref, shadowed = _held(make_renderer, draws)
    plan = s.plan.plan_frame(draws, CAMERA, s.effects.TargetFormat(), size=SIZE)
    assert len(plan.shadows.maps) == 4 and plan.shadows.receivers[0].maps == (0, 1, 2, 3)
    assert (shadowed & inner).sum() > 30
    assert diff[inner].max() <= 1


def test_shadow_variants_compile(gl_context):
    # One variant of each shading / texture / specular / two-sided / local-viewer / light-type combination
    # of the covering list with one shadow map (the filters in turn), and every fourth with four maps.
    from shadelab.effects import all_variant_defines
    from shadelab.gl.glsl import ProgramKey
    from shadelab.gl.renderer import ProgramCache

    seen, bases = set(), []
    for d in all_variant_defines():
        if not d["LIGHTING_ENABLED"] or not (d["NUM_DIR_LIGHTS"] or d["NUM_SPOT_LIGHTS"]):
            continue
        k = tuple(d[n] for n in ("PER_PIXEL_LIGHTING", "FLAT_SHADING", "TEXTURE_ENABLED", "SPECULAR_ENABLED",
                                 "TWO_SIDED", "LOCAL_VIEWER")) + (d["NUM_SPOT_LIGHTS"] > 0,)
        if k not in seen:
            seen.add(k)
            bases.append(d)
    keys = []
    for i, d in enumerate(bases):
        kind = "DIR" if d["NUM_DIR_LIGHTS"] else "SPOT"
        for f in (i % 3,):   # each filter over a third of the bases
            keys.append(ProgramKey.make("basic_effect", {**d, "NUM_SHADOW_MAPS": 1, "DIR_SHADOW_MASK": 0,
                                                         "DIR_SHADOW_SLOTS": 0, "SPOT_SHADOW_MASK": 0,
                                                         "SPOT_SHADOW_SLOTS": 0, f"{kind}_SHADOW_MASK": 1,
                                                         "SHADOW_FILTER_0": f, "SHADOW_KERNEL_0": 3}))
        if d["NUM_DIR_LIGHTS"] and i % 4 == 0:
            four = {**d, "NUM_DIR_LIGHTS": max(2, d["NUM_DIR_LIGHTS"]), "NUM_SPOT_LIGHTS": max(2, d["NUM_SPOT_LIGHTS"]),
                    "NUM_SHADOW_MAPS": 4, "DIR_SHADOW_MASK": 3, "DIR_SHADOW_SLOTS": 1 << 3, "SPOT_SHADOW_MASK": 3,
                    "SPOT_SHADOW_SLOTS": 2 | (3 << 3)}
            four.update({f"SHADOW_FILTER_{k}": k % 3 for k in range(4)})
            four.update({f"SHADOW_KERNEL_{k}": 2 * k + 1 for k in range(4)})
            keys.append(ProgramKey.make("basic_effect", four))
    assert len(bases) > 20 and len(keys) > len(bases)
    cache = ProgramCache(gl_context.ctx)
    for key in keys:
        cache.compile(key).release()
    assert cache.compiles == len(keys)


def test_a_scene_light_casts_like_an_effect_light(make_renderer):
    # lights=[...] of the frame (shadelab.frame_lights): the draws' effects hold no light of their own
    sun = _sun()
    draws = _scene([])
    r = make_renderer(SIZE)
    gpu = r.render(draws, camera=CAMERA, lights=[sun]).rgba.astype(np.int64)
    ref = render_reference(draws, size=SIZE, camera=CAMERA, dtype="u1", lights=[sun])
    unshadowed = render_reference(draws, size=SIZE, camera=CAMERA, dtype="u1", lights=[sun], shadows="none")
    want = ref.to_uint8().astype(np.int64)
    inner = interior_mask(ref.triangle_id) & ~ref.shadow_knife
    assert ((np.abs(unshadowed.to_uint8().astype(np.int64) - want).max(axis=2) > 8) & inner).sum() > 30
    assert np.abs(gpu - want).max(axis=2)[inner].max() <= 1


def _allocation_spy(monkeypatch):
    """Record each allocation of a texture's storage: moderngl's depth_texture (a DEPTH_COMPONENT24 image of
    its size) and shadelab's raw glTexImage2D calls (internal format, width, height)."""
    import moderngl

    from shadelab.gl import rawgl

    made: list[tuple] = []
    real_fn, real_depth = rawgl.GLFunctions._fn, moderngl.Context.depth_texture

    def fn(self, name):
        f = real_fn(self, name)
        if name != "glTexImage2D":
            return f
        return lambda *a: (made.append(("glTexImage2D", a[2], (a[3], a[4]))), f(*a))[1]

    def depth_texture(self, size, *a, **kw):
        made.append(("depth_texture", 0x81A6, tuple(size)))     # GL_DEPTH_COMPONENT24
        return real_depth(self, size, *a, **kw)

    monkeypatch.setattr(rawgl.GLFunctions, "_fn", fn)
    monkeypatch.setattr(moderngl.Context, "depth_texture", depth_texture)
    return made


@pytest.mark.parametrize("single", [True, False], ids=["gl43", "older-gl"])
def test_a_map_texture_is_allocated_once_as_depth32f_and_deleted_on_release(make_renderer, gl_context, monkeypatch,
                                                                            single):
    # A sun (256), a spot (128) and a point light's cube (6 x 64 by 64): each map's texture is
    # GL_DEPTH_COMPONENT32F as GL reports it (glGetTexLevelParameteriv), its storage specified ONCE (GL 4.3+:
    # one glTexImage2D; moderngl's depth_texture, which allocates a DEPTH_COMPONENT24 image first, is not
    # called for it), its name deleted by the renderer's release; the older-GL path (moderngl's texture
    # re-specified: two allocations) draws the same image.
    import ctypes

    from shadelab.gl.rawgl import GL_DEPTH_COMPONENT32F, gl_functions

    spot = s.SpotLight(position=(2.0, 4.0, 1.5), direction=(-2.0, -4.0, -1.5), cutoff=35.0, cast_shadows=True,
                       shadow_map_size=128, shadow_bias=0.006)
    bulb = s.PointLight(position=(0.0, 2.5, 0.5), cast_shadows=True, shadow_map_size=64, shadow_range=(0.1, 8.0))
    draws = _scene([_sun()], [spot])
    for _, e in draws:
        e.point_lights = [bulb]
    want = make_renderer(SIZE).render(draws, camera=CAMERA).rgba.copy()      # before the spy: today's path
    r = make_renderer(SIZE)
    r.render([], camera=CAMERA)                                               # the target exists before the spy
    made = _allocation_spy(monkeypatch)
    if not single:
        monkeypatch.setattr(r.ctx, "version_code", 330)   # (moderngl reads it for GL 4.3 features)
    got = r.render(draws, camera=CAMERA).rgba
    maps = r._shadow_maps
    assert maps.single_allocation is single
    sizes = [(256, 256), (128, 128), (384, 64)]
    assert [m.texels for m in r.plan(draws, camera=CAMERA).shadows.maps] == sizes
    per_map = {wh: [a for a in made if a[2] == wh] for wh in sizes}
    if single:
        assert all(a == [("glTexImage2D", GL_DEPTH_COMPONENT32F, wh)] for wh, a in per_map.items()), made
    else:
        assert all(a == [("depth_texture", 0x81A6, wh), ("glTexImage2D", GL_DEPTH_COMPONENT32F, wh)]
                   for wh, a in per_map.items()), made
    gl = gl_functions(r.ctx)
    names = [t.glo for t in maps.textures]
    assert [gl.texture_internal_format(n) for n in names] == [GL_DEPTH_COMPONENT32F] * 3
    np.testing.assert_array_equal(got, want)
    assert r.shadow_map_passes == 3
    r.release()
    is_texture = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(int(r.ctx.mglo._context.load_opengl_function(
        "glIsTexture")))
    gl_context.ensure_current()
    assert [is_texture(n) for n in names] == [0, 0, 0]
