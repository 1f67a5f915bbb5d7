"""Point-light shadows: a cube of six faces, the GPU held to the reference's model of the same cube.

The model (shadelab/reference/shadowcube.py) rasterises each face with the reference's own rasteriser
from the plan's per-face matrices and looks the cube up with the same face rule, texel addressing,
clamp, bias, taps and comparison; the GPU must agree with it within 1 LSB of RGBA8 on interior pixels
(a 3x3 neighbourhood of one triangle) that are not shadow knife edges (``ReferenceFrame.shadow_knife``,
face ties included).  Closed forms (the face rule's table, the shadow cone of a sphere) are written
out here, not taken from either executor.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shadow_checks import held, shadow_effect

import shadelab as s
from shadelab.effects import TargetFormat
from shadelab.errors import InvalidArgumentError, LimitExceededError
from shadelab.plan import plan_frame
from shadelab.reference import analytic_plane, analytic_sphere, interior_mask, render_analytic, render_reference
from shadelab.shadow_cube import CUBE_FACES, cube_face, face_coordinates
from shadelab.transforms import translation

pytestmark = pytest.mark.gl

SIZE = (128, 96)
CAM = s.Camera(eye=(0.5, -5.0, 4.5), target=(0.0, 0.0, 0.4), up=(0.0, 0.0, 1.0), fov_y=45.0, near=0.5, far=40.0)
LIGHT_AT = (0.3, 0.2, 2.2)


def _point(**kw):
    kw = {"position": LIGHT_AT, "diffuse_color": (1.0, 1.0, 1.0), "specular_color": (0.4, 0.4, 0.4),
          "cast_shadows": True, "shadow_map_size": 128, "shadow_bias": 0.002, "shadow_slope_bias": 0.001,
          "shadow_range": (0.2, 6.0), **kw}
    return s.PointLight(**kw)


def _effect(world, color, point=None, dirs=(), spots=(), **kw):
    return shadow_effect(world, color, dirs, spots, [] if point is None else [point], **kw)


def _scene(point=None, dirs=(), spots=()):
    """A floor, a floating sphere and a cube standing on the floor: all around the light."""
    return [(s.plane(8.0, 1), _effect(np.eye(4), (0.8, 0.8, 0.8), point, dirs, spots)),
            (s.uv_sphere(16, 32, 0.45), _effect(translation((-0.4, 0.5, 1.2)), (0.9, 0.3, 0.2), point, dirs, spots)),
            (s.cube(0.7), _effect(translation((1.0, -0.5, 0.35)), (0.3, 0.6, 0.9), point, dirs, spots))]


def _held(make_renderer, draws, size=SIZE, cam=CAM):
    return held(make_renderer, draws, size, cam)


def test_the_face_rule_and_table():
    # ties go to the earlier axis (X before Y before Z); q_a >= 0 (also -0.0) picks the + face
    q = np.array([[1, 1, 0], [0, 1, 1], [1, 0, 1], [1, 1, 1], [-1, 1, 0], [0, -1, -1], [0, 0, -2], [-0.0, 0, 0],
                  [0.2, -3, 1]], dtype=np.float64)
    np.testing.assert_array_equal(cube_face(q), [0, 2, 0, 0, 1, 3, 5, 0, 3])
    table = {0: "-z -y x", 1: "z -y -x", 2: "x z y", 3: "x -z -y", 4: "x -y z", 5: "-x -y -z"}   # sc tc ma
    p = np.array([[0.3, -0.7, 1.9]])
    for f, row in table.items():
        got = [float(v[0]) for v in face_coordinates(p, np.array([f]))]
        want = [(-1 if t[0] == "-" else 1) * float(p[0, "xyz".index(t[-1])]) for t in row.split()]
        assert got == want, f
        assert np.isclose(np.linalg.det(CUBE_FACES[f][:3, :3]), 1.0)          # a rotation
        np.testing.assert_allclose(p @ CUBE_FACES[f][:3, :3], [[want[0], want[1], -want[2]]])


@pytest.mark.parametrize("filt", ["hard", "pcf", "pcf_poisson"])
def test_point_light_shadows_match_the_cube_model(make_renderer, filt):
    point = _point(shadow_filter=filt, shadow_bias=0.004 if filt != "hard" else 0.002)
    diff, inner, ref, shadowed = _held(make_renderer, _scene(point))
    assert (shadowed & inner).sum() > 100                 # the sphere's and the cube's shadows, held
    assert inner.sum() > 0.9 * interior_mask(ref.triangle_id).sum()
    assert diff[inner].max() <= 1, f"{(diff[inner] > 1).sum()} interior pixels differ by > 1 LSB"


def test_the_cube_covers_every_direction_and_matches_the_exact_shadow(make_renderer):
    # The light in the middle of a box room open to the camera: shadows fall on the floor (-Z face) and on the
    # walls (the side faces).  The map at 512 agrees with the exact shadow on all but a few percent.
    point = _point(position=(0.0, 0.0, 1.2), shadow_map_size=512, shadow_bias=0.001, shadow_range=(0.1, 4.0))
    draws = _scene(point)
    wall = s.Mesh(positions=[[-2.5, 0, 0], [2.5, 0, 0], [2.5, 0, 3], [-2.5, 0, 3]], indices=[[0, 1, 2], [0, 2, 3]],
                  normals=[[0, -1, 0]] * 4)
    draws.append((wall, _effect(translation((0.0, 2.5, 0.0)), (0.7, 0.7, 0.6), point)))
    diff, inner, ref, shadowed = _held(make_renderer, draws)
    assert diff[inner].max() <= 1
    exact = render_reference(draws, size=SIZE, camera=CAM, dtype="u1", shadows="exact").to_uint8().astype(np.int64)
    none = render_reference(draws, size=SIZE, camera=CAM, dtype="u1", shadows="none").to_uint8().astype(np.int64)
    truth = (none - exact).max(axis=2) > 8
    on_wall = (ref.draw_id == 3) & inner
    assert (truth & on_wall).sum() > 30                   # the sphere's shadow reaches the wall (a side face)
    assert (shadowed != truth)[inner].mean() < 0.03


def test_shadow_only_darkens_diffuse_and_specular_of_its_light(make_renderer):
    # A point light with an ambient colour: a fully shadowed floor point keeps M_e + A (x) M_a + L_a (x) M_a
    # (M_a = M_d, no attenuation), a lit one adds N.L L_d (x) M_d + the specular.
    point = _point(ambient_color=(0.2, 0.1, 0.0), specular_color=(0.0, 0.0, 0.0), shadow_range=(0.2, 5.0))
    draws = _scene(point)
    draws[0][1].emissive_color = (0.05, 0.1, 0.0)
    r = make_renderer((96, 96), dtype="f4")
    px = r.render(draws, camera=CAM).rgba[..., :3].astype(np.float64)
    ref = render_reference(draws, size=(96, 96), camera=CAM, dtype="f4")
    dark = np.array([0.05, 0.1, 0.0]) + 0.8 * 0.15 + 0.8 * np.array([0.2, 0.1, 0.0])
    on_floor = (ref.draw_id == 0) & interior_mask(ref.triangle_id) & ~ref.shadow_knife
    is_dark = on_floor & (np.abs(ref.rgba[..., :3] - dark).max(axis=2) < 1e-9)
    assert is_dark.sum() > 50
    np.testing.assert_allclose(px[is_dark], np.broadcast_to(dark, px[is_dark].shape), atol=1e-5)
    lit = on_floor & ~is_dark
    assert (ref.rgba[..., 0][lit] > dark[0] + 0.05).all()


def test_a_frame_without_a_shadow_casting_point_light_compiles_todays_variant(make_renderer):
    # The defines of this lit Phong effect with a point light (which casts nothing) and a shadow-casting
    # directional light, as main compiled them before point lights cast shadows, written out.
    e = s.BasicEffect(lighting_enabled=True, shading="phong", ambient_light_color=(0.1, 0.1, 0.1))
    e.directional_light0.cast_shadows = True
    e.point_lights = [s.PointLight(position=(0, 3, 0))]
    before = {
        "CLAMP_VERTEX_COLOR": "0", "DIR_AMBIENT_MASK": "0", "DIR_SHADOW_MASK": "1", "DIR_SHADOW_SLOTS": "0",
        "DIR_SPECULAR_MASK": "0", "EMISSIVE": "1", "FLAT_SHADING": "0", "FOG_MODE": "0", "GLOBAL_AMBIENT": "0",
        "HALF_FLOAT_OUTPUT": "0", "LIGHTING_ENABLED": "1", "LOCAL_VIEWER": "1", "NUM_DIR_LIGHTS": "1",
        "NUM_POINT_LIGHTS": "1", "NUM_SHADOW_MAPS": "1", "NUM_SPOT_LIGHTS": "0", "PER_PIXEL_LIGHTING": "1",
        "POINT_AMBIENT_MASK": "0", "POINT_ATTENUATION_MASK": "0", "POINT_SPECULAR_MASK": "1",
        "PREMULTIPLY_ALPHA": "0", "SHADOW_FILTER_0": "0", "SHADOW_KERNEL_0": "3", "SPECULAR_BLINN": "1",
        "SPECULAR_ENABLED": "1", "SPOT_AMBIENT_MASK": "0", "SPOT_ATTENUATION_MASK": "0", "SPOT_CONE_MASK": "0",
        "SPOT_SHADOW_MASK": "0", "SPOT_SHADOW_SLOTS": "0", "SPOT_SPECULAR_MASK": "0", "SRGB_OUTPUT": "0",
        "TEXTURE_ENABLED": "0", "TEXTURE_PREMULTIPLIED": "0", "TWO_SIDED": "0", "VERTEX_COLOR_ENABLED": "0",
    }
    assert dict(e.variant.defines) == before
    plain = s.BasicEffect(lighting_enabled=True, shading="phong")
    plain.point_lights = [s.PointLight(position=(0, 3, 0))]
    r = make_renderer((32, 32))
    assert r.plan(s.uv_sphere(8, 16), plain, camera=s.Camera(eye=(0, 0, 3))).shadows is None
    e.directional_light0.cast_shadows = False
    e.point_lights[0].cast_shadows = True                     # now the point light casts: a cube slot
    d = e.defines()
    assert (d["NUM_SHADOW_MAPS"], d["POINT_SHADOW_MASK"], d["POINT_SHADOW_SLOTS"]) == (1, 1, 0)
    r.render(s.uv_sphere(8, 16), e, camera=s.Camera(eye=(0, 0, 3)))
    assert sorted(k.effect for k in r.programs.keys()) == ["basic_effect", "shadow_depth"]


def test_a_cube_counts_as_one_map(make_renderer):
    # Two directional lights, a spot light and a point light, each casting: four maps, slot order dir, spot,
    # point; the cube is slot 3 and reads its own map.  A fifth caster is refused.
    suns = [s.DirectionalLight(direction=(-0.4, -0.3, -1.0), diffuse_color=(0.3, 0.1, 0.1), cast_shadows=True,
                               shadow_map_size=128, shadow_bias=0.004),
            s.DirectionalLight(direction=(0.5, 0.2, -1.0), diffuse_color=(0.1, 0.3, 0.1), cast_shadows=True,
                               shadow_map_size=128, shadow_bias=0.004, shadow_filter="pcf")]
    spot = s.SpotLight(position=(2.0, 1.5, 3.0), direction=(-2.0, -1.5, -3.0), cutoff=40.0,
                       diffuse_color=(0.1, 0.1, 0.3), cast_shadows=True, shadow_map_size=128, shadow_bias=0.006)
    point = _point(diffuse_color=(0.4, 0.4, 0.2), shadow_filter="pcf_poisson", shadow_bias=0.004)
    draws = _scene(point, suns, [spot])
    d = draws[0][1].defines()
    assert d["NUM_SHADOW_MAPS"] == 4 and d["POINT_SHADOW_SLOTS"] == 3 and d["SPOT_SHADOW_SLOTS"] == 2
    plan = plan_frame(draws, CAM, TargetFormat(), size=SIZE)
    assert [m.kind for m in plan.shadows.maps] == ["directional", "directional", "spot", "point"]
    diff, inner, ref, shadowed = _held(make_renderer, draws)
    assert (shadowed & inner).sum() > 30
    assert diff[inner].max() <= 1
    draws[0][1].point_lights = [point, _point(position=(-1.0, 0.0, 2.0))]
    with pytest.raises(LimitExceededError, match="at most MAX_SHADOW_MAPS=4 shadow-casting lights per effect, got 5"):
        draws[0][1].defines()


def test_exact_point_light_shadows_in_the_reference_and_the_analytic_renderer():
    # An exact sphere (centre C, radius R) under a point light at S shadows the floor inside the cone of
    # half-angle asin(R / |C - S|) around S -> C: ambient only there, the unshadowed value elsewhere.
    S, C, R = np.array(LIGHT_AT), np.array([-0.2, 0.1, 1.1]), 0.5
    point = _point(specular_color=(0.0, 0.0, 0.0))
    pairs = [(analytic_plane((0, 0, 0), (0, 0, 1), (6, 6)), _effect(np.eye(4), (0.8, 0.8, 0.8), point)),
             (analytic_sphere(C, R), _effect(np.eye(4), (0.9, 0.3, 0.2), point))]
    ex = render_analytic(pairs, size=(96, 96), camera=CAM)
    no = render_analytic(pairs, size=(96, 96), camera=CAM, shadows="none")
    P = ex.position.reshape(-1, 3)
    W = (np.concatenate([P, np.ones((len(P), 1))], axis=1) @ np.linalg.inv(CAM.view))[:, :3]
    a, b = W - S, C - S
    cosang = (a @ b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b))
    cos_half = math.cos(math.asin(R / np.linalg.norm(b)))
    floor = ex.draw_id.reshape(-1) == 0
    inside, outside = floor & (cosang > cos_half + 1e-6), floor & (cosang < cos_half - 1e-6)
    assert inside.sum() > 50
    np.testing.assert_allclose(ex.rgba.reshape(-1, 4)[inside, 0], 0.15 * 0.8, atol=1e-12)
    np.testing.assert_array_equal(ex.rgba.reshape(-1, 4)[outside], no.rgba.reshape(-1, 4)[outside])
    # the meshes' exact shadow reaches the point light too (it was unreachable while PointLight refused to cast)
    draws = _scene(point)
    exact = render_reference(draws, size=(64, 48), camera=CAM, shadows="exact")
    none = render_reference(draws, size=(64, 48), camera=CAM, shadows="none")
    assert ((exact.rgba[..., 0] < none.rgba[..., 0] - 0.05) & (exact.draw_id == 0)).sum() > 30


@pytest.mark.parametrize("kw, message", [
    ({"shadow_range": (0.0, 1.0)}, "PointLight.shadow_range: expected (near, far) with 0 < near < far, got [0.0, 1.0]"),
    ({"shadow_range": (2.0, 1.0)}, "PointLight.shadow_range: expected (near, far) with 0 < near < far, got [2.0, 1.0]"),
    ({"shadow_range": (0.1, float("inf"))}, "PointLight.shadow_range[1]"),
    ({"shadow_range": ("0.1", 1.0)}, "PointLight.shadow_range[0]"),
    ({"shadow_range": 5.0}, "PointLight.shadow_range: expected None or (near, far)"),
    ({"shadow_map_size": 0}, "PointLight.shadow_map_size: expected a positive int up to 32768, got 0"),
    ({"shadow_map_size": 2.0}, "PointLight.shadow_map_size: expected a positive int (texels), got 2.0"),
    ({"shadow_bias": -1e-3}, "PointLight.shadow_bias"),
    ({"normal_offset": float("nan")}, "PointLight.normal_offset"),
    ({"shadow_filter": "pfc"}, "PointLight.shadow_filter: unknown filter 'pfc'; did you mean 'pcf'?"),
    ({"shadow_pcf_size": 2}, "PointLight.shadow_pcf_size: expected an odd int in [1, 15] (texels), got 2"),
    ({"cast_shadows": "yes"}, "PointLight.cast_shadows: expected True or False"),
])
def test_bad_point_shadow_settings_are_refused_naming_the_argument(kw, message):
    with pytest.raises(InvalidArgumentError) as exc:
        s.PointLight(**kw)
    assert message in str(exc.value)
    light = s.PointLight(cast_shadows=True, shadow_range=(0.5, 2.0))
    with pytest.raises(InvalidArgumentError):
        for k, v in kw.items():
            setattr(light, k, v)
    assert (light.cast_shadows, light.shadow_range, light.version) == (True, (0.5, 2.0), 0)   # nothing changed


def test_a_cube_larger_than_the_context_and_misplaced_lights_are_refused_before_any_gl_call(make_renderer):
    r = make_renderer((32, 32))
    n = r.info.max_texture_size // 6 + 1                 # fits a 2D map, not six faces side by side
    with pytest.raises(InvalidArgumentError, match=rf"PointLight.shadow_map_size: expected at most this context's "
                                                   rf"GL_MAX_TEXTURE_SIZE={r.info.max_texture_size} / 6 .*got {n}"):
        r.render(_scene(_point(shadow_map_size=n)), camera=CAM)
    unlit = s.BasicEffect(lighting_enabled=False)
    unlit.point_lights = [_point()]
    with pytest.raises(InvalidArgumentError, match=r"draws\[0\] effect: point_lights\[0\].cast_shadows is True but "
                                                   r"lighting_enabled is False"):
        r.render(s.uv_sphere(8, 16), unlit, camera=CAM)
    e = s.BasicEffect(lighting_enabled=True)
    e.point_lights = [s.SpotLight(cutoff=30.0, cast_shadows=True)]    # shines as a point light: its map is a spot's
    with pytest.raises(InvalidArgumentError, match=r"point lights: SpotLight.cast_shadows is True, but a light in this "
                                                   r"list shines as a point light .*put it in spot_lights"):
        e.defines()
    assert len(r.programs) == 0                           # nothing compiled, nothing drawn


def test_scene_file_keys(tmp_path):
    text = """
[camera]
eye = [0.5, -5.0, 4.5]
target = [0.0, 0.0, 0.4]
up = [0.0, 0.0, 1.0]

[[meshes]]
primitive = "plane"
params = {size = 6.0}
[meshes.effect]
lighting_enabled = true
shading = "phong"
[[meshes.effect.point_lights]]
position = [0.3, 0.2, 2.2]
cast_shadows = true
shadow_map_size = 256
shadow_range = [0.1, 5.0]
shadow_filter = "pcf"
normal_offset = 0.01
"""
    p = tmp_path / "scene.toml"
    p.write_text(text)
    light = s.Scene.load(p).meshes[0].effect.point_lights[0]
    assert (light.cast_shadows, light.shadow_map_size, light.shadow_range, light.shadow_filter,
            light.normal_offset) == (True, 256, (0.1, 5.0), "pcf", 0.01)
    d = s.Scene.load(p).meshes[0].to_dict()["effect"]["point_lights"][0]
    assert d["shadow_range"] == [0.1, 5.0] and d["cast_shadows"] is True and "shadow_bias" not in d
    p.write_text(text.replace("shadow_range = [0.1, 5.0]", "shadow_range = [5.0, 0.1]"))
    with pytest.raises(InvalidArgumentError, match=r"meshes\[0\].effect.point_lights\[0\].shadow_range: expected"):
        s.Scene.load(p)


def test_point_shadow_variants_compile(gl_context):
    # Each shading / texture / specular / two-sided / local-viewer combination of the covering list with one
    # cube (the filters in turn), and every third with a directional map and a cube in slots 0 and 1.
    from shadelab.effects import all_variant_defines
    from shadelab.gl.glsl import ProgramKey
    from shadelab.gl.renderer import ProgramCache

    seen, keys = set(), []
    for d in all_variant_defines():
        if not d["LIGHTING_ENABLED"] or not d["NUM_POINT_LIGHTS"]:
            continue
        k = tuple(d[n] for n in ("PER_PIXEL_LIGHTING", "FLAT_SHADING", "TEXTURE_ENABLED", "SPECULAR_ENABLED",
                                 "TWO_SIDED", "LOCAL_VIEWER"))
        if k in seen:
            continue
        seen.add(k)
        base = {**d, "NUM_SHADOW_MAPS": 1, "DIR_SHADOW_MASK": 0, "DIR_SHADOW_SLOTS": 0, "SPOT_SHADOW_MASK": 0,
                "SPOT_SHADOW_SLOTS": 0, "POINT_SHADOW_MASK": 1, "POINT_SHADOW_SLOTS": 0,
                "SHADOW_FILTER_0": len(keys) % 3, "SHADOW_KERNEL_0": 3}
        keys.append(ProgramKey.make("basic_effect", base))
        if len(seen) % 3 == 0:
            two = {**base, "NUM_DIR_LIGHTS": max(1, d["NUM_DIR_LIGHTS"]), "NUM_SHADOW_MAPS": 2, "DIR_SHADOW_MASK": 1,
                   "POINT_SHADOW_SLOTS": 1, "SHADOW_FILTER_1": 1, "SHADOW_KERNEL_1": 5}
            keys.append(ProgramKey.make("basic_effect", two))
    assert len(seen) > 10 and len(keys) > len(seen)
    cache = ProgramCache(gl_context.ctx)
    for key in keys:
        cache.compile(key).release()
    assert cache.compiles == len(keys)


def test_cube_lookup_on_a_forced_face_nudged_and_at_a_face_edge():
    # A hand-filled 8-texel cube in light space (to_light the identity, no bias, no normal offset): the +X face
    # (face 0) holds depth 0 in its texel columns 0..3 and 1 in 4..7, every other face 1 (nothing drawn).  On
    # the +X face sc = -z, ma = x: u = (-z / 2 * 0.5 + 0.5) * 8 at x = 2 is 4 exactly at z = 0 (column 4: lit;
    # nudged by -2e-3 texel, column 3: shadowed) and 3 at z = 0.5 (column 3: shadowed).
    from types import SimpleNamespace

    from shadelab.reference.shadowcube import CubeVisibility, cube_knife, cube_visibility
    from shadelab.reference.shadowmap import ReferenceShadowMap

    n, near, far = 8, 0.1, 10.0
    proj = np.zeros((4, 4))
    proj[2, 2], proj[3, 2] = (far + near) / (near - far), 2.0 * far * near / (near - far)
    plan = SimpleNamespace(size=n, projection=proj, bias=0.0, slope_bias=0.0, normal_offset=0.0, filter="hard",
                           kernel=1)
    depth = np.ones((n, 6 * n))
    depth[:, :4] = 0.0                                    # face 0, columns 0..3
    sm = ReferenceShadowMap(plan, depth, None)
    vis = CubeVisibility(sm, np.eye(4))
    P = np.array([[2.0, 0.0, 0.0], [2.0, 0.0, 0.5], [2.0, 1.99999, 0.5], [2.0, 1.5, 0.5], [0.0, 3.0, 0.5]])
    N = -P / np.linalg.norm(P, axis=1)[:, None]
    # the last point's major axis is +Y (face 2): lit
    np.testing.assert_array_equal(vis(P, N, N), [1.0, 0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(vis.probe(P, N, N, (-2e-3, 0.0, 0.0)), [0.0, 0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(vis.probe(P, N, N, (2e-3, 0.0, -2.0)), [1.0, 1.0, 1.0, 1.0, 1.0])
    # the same points looked up on the +Y face (face 2): lit (nothing drawn there; y = 0: ma = 0, lit by rule)
    np.testing.assert_array_equal(cube_visibility(sm, np.eye(4), P, N, N, face=[2] * 5), [1.0] * 5)
    # a face-edge knife edge: |y| within 2 * 2e-3 / 8 of |x| (1.99999 vs 2) where the +Y face answers otherwise
    np.testing.assert_array_equal(cube_knife(sm, np.eye(4), P, N, N, 2e-3), [False, False, True, False, False])
