"""Shadow hard cases (docs/HARD_CASES.md, the shadow rows): each with its defined behaviour.

Three images per scene: the GPU, the reference's model of the same shadow map (``shadows="map"``,
the default) and the EXACT shadow (``shadows="exact"``: float64 rays to the light).  The GPU is
held to the model within 1 LSB of RGBA8 on interior pixels that are not shadow knife edges
(``ReferenceFrame.shadow_knife``); what the algorithm gets wrong (acne, peter-panning, a far plane)
is stated against the exact shadow, with closed forms written out here from the geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shadow_checks import dark as _dark
from shadow_checks import frames, held_to_model, shadow_effect
from shadow_checks import world_positions as _world

import shadelab as s
from shadelab.effects import TargetFormat
from shadelab.errors import InvalidArgumentError
from shadelab.plan import REFERENCE, pair_draws, plan_frame
from shadelab.reference import interior_mask
from shadelab.transforms import translation

pytestmark = pytest.mark.gl

SIZE = (96, 96)
AMB = 0.15


def _effect(world, color=(0.8, 0.8, 0.8), sun=None, spot=None, **kw):
    return shadow_effect(world, color, () if sun is None else [sun], () if spot is None else [spot], ambient=AMB,
                         specular_color=(0, 0, 0), **kw)


def _cam(eye, target):
    return s.Camera(eye=eye, target=target, up=(0.0, 0.0, 1.0), fov_y=45.0, near=0.5, far=50.0)


def _sun(direction, **kw):
    kw = {"cast_shadows": True, "shadow_map_size": 512, "shadow_bias": 0.002, "shadow_slope_bias": 0.0, **kw}
    return s.DirectionalLight(direction=direction, diffuse_color=(1, 1, 1), specular_color=(0, 0, 0), **kw)


def _frames(r, draws, cam, size=SIZE, samples=0):
    return frames(r, draws, cam, size, samples)


def _held_to_model(gpu, model):
    """held_to_model, as the number of pixels held."""
    return int(held_to_model(gpu, model).sum())


# ----------------------------------------------------------------------------- acne at a grazing light

def test_acne_on_a_plane_lit_85_degrees_from_its_normal(make_renderer):
    """No bias: acne covers much of the floor (GPU and model alike, the truth has none); slope bias cures it."""
    e = math.radians(85.0)
    cam = _cam((0.0, -6.0, 5.0), (0.0, 0.0, 0.0))
    r = make_renderer(SIZE)

    def floor(**kw):
        sun = _sun((math.sin(e), 0.0, -math.cos(e)), **kw)
        return [(s.plane(8.0, 1), _effect(np.eye(4), sun=sun))]

    gpu, model, exact, none = _frames(r, floor(shadow_bias=0.0, shadow_slope_bias=0.0), cam)
    assert _held_to_model(gpu, model) > 1000
    on_floor = exact.draw_id == 0
    np.testing.assert_array_equal(exact.rgba, none.rgba)            # truth: a lone plane never shadows itself
    acne = _dark(gpu, none) & on_floor
    assert acne.sum() > 0.2 * on_floor.sum()
    gpu, model, exact, none = _frames(r, floor(shadow_bias=0.0, shadow_slope_bias=0.0005), cam)
    _held_to_model(gpu, model)
    assert (_dark(gpu, none) & on_floor).sum() == 0


# ----------------------------------------------------------------------------- peter-panning at contact

def _light_depth_range(draws, cam):
    plan = plan_frame(pair_draws(draws, None, REFERENCE), cam, TargetFormat("u1"), size=SIZE, executor=REFERENCE)
    proj = plan.shadows.maps[0].projection
    return 2.0 / abs(proj[2, 2]), plan.shadows.maps[0]


def _wall():
    """A zero-thickness wall standing on the floor at x = 0.5: y in [-0.5, 0.5], z in [0, 1], facing +x."""
    return s.Mesh(positions=[[0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [0.5, 0.5, 1.0], [0.5, -0.5, 1.0]],
                  indices=[[0, 1, 2], [0, 2, 3]], normals=[[1.0, 0.0, 0.0]] * 4)


@pytest.mark.parametrize("caster, bias", [("wall", 0.0005), ("wall", 0.004), ("wall", 0.012),
                                          ("cube", 0.004), ("cube", 0.2), ("cube", 0.5)])
def test_peter_panning_gap_at_contact(make_renderer, caster, bias):
    """The lit gap at the foot of a caster standing on the floor, measured against its closed form.

    The light travels along +x at elevation e = 45 degrees; the map stores the depth of the FIRST
    surface towards the light (no culling).  A floor point s behind the foot x = 0.5 is drawn lit
    while its distance t to that surface along the ray is under bias * D (D: the light's depth
    range, world units per unit of window depth).  A zero-thickness wall: t = s / cos(e), so the
    gap is bias * D * cos(e) wide (held within 1.5 texels plus 1 pixel).  A solid unit cube: the
    first surface is its top face, t = 1 / sin(e) for every s < 1, so there is no gap at all while
    bias * D < 1 / sin(e), and the whole shadow strip is lit beyond that (bias 0.5, D ~ 4.3).
    """
    el = math.radians(45.0)
    sun = _sun((math.cos(el), 0.0, -math.sin(el)), shadow_bias=bias, shadow_map_size=1024)
    mesh, world = (_wall(), np.eye(4)) if caster == "wall" else (s.cube(1.0), translation((0.0, 0.0, 0.5)))
    draws = [(s.plane(6.0, 1), _effect(np.eye(4), sun=sun)), (mesh, _effect(world, (0.9, 0.6, 0.3), sun=sun))]
    cam = _cam((3.0, -1.5, 2.5), (0.9, 0.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    _held_to_model(gpu, model)
    W = _world(exact, cam)
    strip = (exact.draw_id == 0) & (np.abs(W[..., 1]) < 0.4) & (W[..., 0] > 0.5) & (W[..., 0] < 1.4)
    truly_dark = _dark(exact.to_uint8(), none) & strip
    assert truly_dark.sum() > 0.9 * strip.sum() > 50                 # the exact shadow reaches the foot
    lit = strip & ~_dark(gpu, none)
    gap = float((W[..., 0][lit] - 0.5).max()) if lit.any() else 0.0
    D, m = _light_depth_range(draws, cam)
    texel = 2.0 / abs(m.projection[0, 0]) / m.size
    pixel = float(np.median(np.abs(np.diff(W[..., 0], axis=1))[strip[:, 1:] & strip[:, :-1]]))
    if caster == "wall":
        want = bias * D * math.cos(el)
        assert abs(gap - want) <= 1.5 * texel + pixel, (gap, want, texel, pixel)
    elif bias * D < 1.0 / math.sin(el):
        assert not lit.any()
    else:
        assert lit.sum() > 0.9 * strip.sum()


# ----------------------------------------------------------------------------- frusta

def test_caster_outside_the_view_frustum_but_inside_the_lights(make_renderer):
    """A sphere behind the camera still shadows the floor in view: the light's frustum fits every caster."""
    sun = _sun((0.0, 0.6, -0.8))
    draws = [(s.plane(12.0, 1), _effect(np.eye(4), sun=sun)),
             (s.uv_sphere(12, 24, 0.6), _effect(translation((0.0, -3.5, 6.0)), (0.9, 0.3, 0.2), sun=sun))]
    cam = _cam((0.0, -3.0, 3.0), (0.0, 2.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    assert not (exact.draw_id == 1).any()                            # the sphere is not in view
    _held_to_model(gpu, model)
    truth = _dark(exact.to_uint8(), none)
    assert truth.sum() > 100                                         # its shadow is
    inner = interior_mask(exact.triangle_id)
    assert ((_dark(gpu, none) != truth) & inner).sum() < 0.02 * truth.sum() + 10


def test_receiver_beyond_the_shadow_maps_far_plane_is_lit(make_renderer):
    """A spot map with shadow_range (0.5, 4): floor points deeper than 4 along the spot axis are lit, not black."""
    axis = np.array([1.0, 0.0, -0.25]) / math.hypot(1.0, 0.25)
    spot = s.SpotLight(position=(-1.0, 0.0, 1.0), direction=tuple(axis), cutoff=40.0, cast_shadows=True,
                       shadow_map_size=256, shadow_range=(0.5, 4.0), shadow_bias=0.002, shadow_slope_bias=0.0,
                       diffuse_color=(1, 1, 1), specular_color=(0, 0, 0))
    draws = [(s.plane(16.0, 1), _effect(np.eye(4), spot=spot)),
             (_wall_at(1.5), _effect(np.eye(4), (0.2, 0.8, 0.2), spot=spot))]
    cam = _cam((2.0, -7.0, 5.0), (3.0, 0.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    _held_to_model(gpu, model)
    W = _world(exact, cam)
    depth = (W - [-1.0, 0.0, 1.0]) @ axis
    floor = exact.draw_id == 0
    beyond = floor & (depth > 4.05)
    truth = _dark(exact.to_uint8(), none)
    assert (truth & beyond).sum() > 20                               # the wall's true shadow reaches beyond far
    assert (truth & floor & (depth < 3.9)).sum() > 20                # and starts before it
    assert not (_dark(gpu, none) & beyond).any()                     # drawn lit beyond far
    np.testing.assert_array_equal(model.to_uint8()[beyond], none.to_uint8()[beyond])


def _wall_at(x):
    """A wall at x, y in [-0.4, 0.4], z in [0, 0.5], facing -x (towards the light)."""
    return s.Mesh(positions=[[x, 0.4, 0.0], [x, -0.4, 0.0], [x, -0.4, 0.5], [x, 0.4, 0.5]],
                  indices=[[0, 1, 2], [0, 2, 3]], normals=[[-1.0, 0.0, 0.0]] * 4)


def test_light_inside_a_caster(make_renderer):
    """A spot light inside a closed sphere: the floor outside is in shadow (ambient only), GPU, model and truth."""
    spot = s.SpotLight(position=(0.0, 0.0, 1.5), direction=(0.0, 0.0, -1.0), cutoff=60.0, cast_shadows=True,
                       shadow_map_size=256, shadow_range=(0.05, 10.0), shadow_slope_bias=0.0, diffuse_color=(1, 1, 1),
                       specular_color=(0, 0, 0))
    draws = [(s.plane(8.0, 1), _effect(np.eye(4), spot=spot)),
             (s.icosphere(2, 0.4), _effect(translation((0.0, 0.0, 1.5)), (0.9, 0.3, 0.2), spot=spot))]
    cam = _cam((0.0, -6.0, 4.0), (0.0, 0.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    _held_to_model(gpu, model)
    W = _world(exact, cam)
    lit_cone = (exact.draw_id == 0) & (np.linalg.norm(W[..., :2], axis=-1) < 1.5)
    assert lit_cone.sum() > 200
    ambient = round(AMB * 0.8 * 255)
    for img in (gpu, exact.to_uint8(), model.to_uint8()):
        assert np.abs(img[..., 0][lit_cone].astype(int) - ambient).max() <= 1


def test_spot_near_far_ratio_1e5(make_renderer):
    """shadow_range (1e-4, 10): finite, the GPU held to the model; a window-depth bias b is b d^2 / near world units.

    At d ~ 2 that is 4e4 b: the default 0.002 erases every shadow (all lit), 1e-8 keeps the square's shadow.
    """
    def scene(bias):
        spot = s.SpotLight(position=(0.0, 0.0, 2.0), direction=(0.0, 0.0, -1.0), cutoff=50.0, cast_shadows=True,
                           shadow_map_size=256, shadow_range=(1e-4, 10.0), shadow_bias=bias, shadow_slope_bias=0.0,
                           diffuse_color=(1, 1, 1), specular_color=(0, 0, 0))
        return [(s.plane(8.0, 1), _effect(np.eye(4), spot=spot)),
                (s.plane(0.8, 1), _effect(translation((0.3, 0.0, 1.0)), (0.2, 0.8, 0.2), spot=spot))]

    cam = _cam((0.0, -5.0, 4.0), (0.0, 0.0, 0.0))
    r = make_renderer(SIZE, dtype="f4")
    gpu = r.render(scene(0.002), camera=cam).rgba
    assert np.isfinite(gpu).all()
    r8 = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r8, scene(0.002), cam)
    _held_to_model(gpu, model)
    truth = _dark(exact.to_uint8(), none) & (exact.draw_id == 0)
    assert truth.sum() > 100
    assert not (_dark(gpu, none) & (exact.draw_id == 0)).any()
    gpu, model, exact, none = _frames(r8, scene(1e-8), cam)
    _held_to_model(gpu, model)
    drawn = _dark(gpu, none) & (exact.draw_id == 0)
    assert (drawn & truth).sum() > 0.9 * truth.sum()


# ----------------------------------------------------------------------------- degenerate input

def test_zero_area_caster_casts_nothing(make_renderer):
    """A mesh of collinear triangles above the floor: the image is the unshadowed one (GPU, model, truth)."""
    sun = _sun((0.3, 0.2, -0.93))
    line = s.Mesh(positions=[[-1, 0, 1], [0, 0, 1], [1, 0, 1], [2, 0, 1]], indices=[[0, 1, 2], [1, 2, 3]],
                  normals=[[0.0, 0.0, 1.0]] * 4)
    draws = [(s.plane(6.0, 1), _effect(np.eye(4), sun=sun)), (line, _effect(np.eye(4), sun=sun))]
    cam = _cam((0.0, -5.0, 4.0), (0.0, 0.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    for img in (gpu, model.to_uint8(), exact.to_uint8()):
        np.testing.assert_array_equal(img, none.to_uint8())


def test_map_size_1_and_the_context_maximum(make_renderer):
    """Size 1: one texel holds the nearest caster depth at the map's centre; GPU and model agree.

    The context's GL_MAX_TEXTURE_SIZE is accepted, one more is refused naming the argument.
    """
    sun = _sun((0.3, 0.2, -0.93), shadow_map_size=1)
    draws = [(s.plane(6.0, 1), _effect(np.eye(4), sun=sun)),
             (s.uv_sphere(12, 24, 0.6), _effect(translation((0.0, 0.0, 1.2)), (0.9, 0.3, 0.2), sun=sun))]
    cam = _cam((0.0, -5.0, 4.0), (0.0, 0.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    assert _held_to_model(gpu, model) > 1000
    limit = r.context.info.max_texture_size
    sun.shadow_map_size = limit
    plan = plan_frame(pair_draws(draws, None, REFERENCE), cam, TargetFormat("u1"), size=SIZE,
                      executor=REFERENCE, max_texture_size=limit)
    assert plan.shadows.maps[0].size == limit
    sun.shadow_map_size = limit + 1
    with pytest.raises(InvalidArgumentError, match=f"shadow_map_size: expected at most .*{limit}, got {limit + 1}"):
        r.render(draws, camera=cam)


def test_the_context_maximum_map_is_drawn_and_held_to_the_model(make_renderer):
    """A map of GL_MAX_TEXTURE_SIZE (16384 on llvmpipe: a 1 GiB float32 depth texture) drawn once.

    A tiny colour frame (32 x 32) of a sphere over a floor (about 10 s on llvmpipe, most of it allocating,
    clearing and drawing the texture; 1.2 GB resident).  The reference rasterises a map this large
    texel by texel, only where it is looked up (``rasterize_shadow_map``, ``FULL_MAP_LIMIT``); the GPU is
    held to it within 1 LSB on interior pixels that are not knife edges, the shadow is there, and at
    this resolution the map's shadow is the exact one on every interior pixel not within a pixel of
    the exact shadow's edge.
    """
    size = (32, 32)
    r = make_renderer(size)
    limit = r.context.info.max_texture_size
    sun = _sun((0.3, 0.2, -0.93), shadow_map_size=limit, shadow_bias=0.0005)
    draws = [(s.plane(6.0, 1), _effect(np.eye(4), sun=sun)),
             (s.uv_sphere(12, 24, 0.6), _effect(translation((0.0, 0.0, 1.2)), (0.9, 0.3, 0.2), sun=sun))]
    cam = _cam((0.0, -3.0, 3.0), (0.2, 0.1, 0.4))
    gpu, model, exact, none = _frames(r, draws, cam, size=size)
    assert _held_to_model(gpu, model) > 300
    floor = (exact.draw_id == 0) & interior_mask(exact.triangle_id)
    truth = _dark(exact.to_uint8(), none)
    assert (truth & floor).sum() > 20                                 # the sphere's shadow on the floor
    edge = np.zeros_like(truth)                                       # within a pixel of the exact edge
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            edge |= np.roll(truth, (dy, dx), axis=(0, 1)) != truth
    inner = interior_mask(model.triangle_id) & ~edge
    np.testing.assert_array_equal(_dark(gpu, none)[inner], truth[inner])


# ----------------------------------------------------------------------------- two-sided, MSAA

def test_back_faces_with_two_sided_lighting_receive_shadows(make_renderer):
    """A ceiling sheet lit from below, seen from below (its back face, two-sided): a box's shadow falls on it."""
    sun = _sun((0.2, 0.1, 0.97), shadow_slope_bias=0.001)
    sheet = _effect(translation((0.0, 0.0, 2.0)), two_sided=True, sun=sun)
    draws = [(s.plane(8.0, 1), sheet), (s.cube(0.6), _effect(translation((0.0, 0.0, 1.0)), (0.9, 0.6, 0.3), sun=sun))]
    cam = _cam((0.0, -4.0, -1.0), (0.0, 0.0, 2.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    _held_to_model(gpu, model)
    back = exact.draw_id == 0
    truth = _dark(exact.to_uint8(), none) & back
    assert truth.sum() > 50
    assert not (_dark(exact.to_uint8(), none) & back & ~truth).any()
    inner = interior_mask(exact.triangle_id)
    assert ((_dark(gpu, none) != truth) & back & inner).sum() < 0.05 * truth.sum() + 5


def test_msaa_with_shadows(make_renderer):
    """4x MSAA: the GPU's resolved image held to the model's 4-sample reference on interior pixels."""
    sun = _sun((0.3, 0.2, -0.93))
    draws = [(s.plane(6.0, 1), _effect(np.eye(4), sun=sun)),
             (s.uv_sphere(12, 24, 0.6), _effect(translation((0.0, 0.0, 1.2)), (0.9, 0.3, 0.2), sun=sun))]
    cam = _cam((0.0, -5.0, 4.0), (0.0, 0.0, 0.0))
    r = make_renderer(SIZE, samples=4)
    gpu, model, exact, none = _frames(r, draws, cam, samples=4)
    assert _held_to_model(gpu, model) > 1000
    assert (_dark(gpu, none) & (exact.draw_id == 0)).sum() > 100
