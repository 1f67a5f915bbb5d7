"""The exact shadow plugged into the reference: ``render_reference(..., shadows="exact")`` and
``render_analytic``'s shadows, against closed forms computed here from the scene's geometry.

A square of side 2 at height h under a directional light travelling at angle t from straight
down shadows the floor inside the square shifted by h tan(t); an exact sphere of radius R at
height h shadows the ellipse ((x - h tan t) cos t / R)^2 + (y / R)^2 < 1; under a spot light at S
it shadows the section of the cone of half-angle asin(R / |C - S|).  A shadowed floor pixel is
exactly its ambient value (diffuse and specular of that light gone), a lit one equals the
unshadowed reference.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import shadelab as s
from shadelab.errors import InvalidArgumentError
from shadelab.reference import analytic_plane, analytic_sphere, render_analytic, render_reference
from shadelab.transforms import translation

THETA = math.radians(35.0)
SUN = (math.sin(THETA), 0.0, -math.cos(THETA))
AMBIENT = 0.1
DIFFUSE = 0.8
CAM = s.Camera(eye=(0.0, -7.0, 9.0), target=(0.8, 0.0, 0.0), up=(0.0, 0.0, 1.0), aspect=1.0)


def _effect(world, light_kind="directional", casts=True, receives=True, cast_shadows=True):
    e = s.BasicEffect(lighting_enabled=True, prefer_per_pixel_lighting=True)
    e.world = world
    e.diffuse_color = (DIFFUSE,) * 3
    e.specular_color = (0.0, 0.0, 0.0)
    e.ambient_light_color = (AMBIENT,) * 3
    if light_kind == "directional":
        e.directional_light0.direction = SUN
        e.directional_light0.diffuse_color = (1.0, 1.0, 1.0)
        e.directional_light0.cast_shadows = cast_shadows
    else:
        e.directional_light0.enabled = False
        e.spot_lights = [s.SpotLight(position=(0.6, 0.4, 4.0), direction=(-0.1, -0.1, -1.0), cutoff=60.0,
                                     diffuse_color=(1.0, 1.0, 1.0), specular_color=(0.0, 0.0, 0.0),
                                     cast_shadows=cast_shadows)]
    e.casts_shadow = casts
    e.receives_shadow = receives
    return e


def _world_points(frame):
    P = frame.position.reshape(-1, 3)
    return (np.concatenate([P, np.ones((len(P), 1))], axis=1) @ np.linalg.inv(CAM.view))[:, :3]


H_SQUARE = 1.25


def _square_scene(**kw):
    return [(s.plane(size=8.0), _effect(np.eye(4), **kw)),
            (s.plane(size=2.0), _effect(translation((0, 0, H_SQUARE)), **kw))]


def test_render_reference_exact_shadow_is_the_shifted_square():
    """Floor pixels inside the shifted square are ambient only; outside they equal the unshadowed image."""
    draws = _square_scene()
    ex = render_reference(draws, size=(96, 96), camera=CAM, shadows="exact")
    no = render_reference(draws, size=(96, 96), camera=CAM, shadows="none")
    W = _world_points(ex)
    floor = ex.draw_id.reshape(-1) == 0
    u, v = W[:, 0] - H_SQUARE * math.tan(THETA), W[:, 1]
    inside = floor & (np.abs(u) < 0.98) & (np.abs(v) < 0.98)
    outside = floor & ((np.abs(u) > 1.02) | (np.abs(v) > 1.02))
    rgb, rgb0 = ex.rgba.reshape(-1, 4)[:, :3], no.rgba.reshape(-1, 4)[:, :3]
    assert inside.sum() > 150
    np.testing.assert_allclose(rgb[inside], AMBIENT * DIFFUSE, atol=1e-12)
    np.testing.assert_array_equal(rgb[outside], rgb0[outside])
    assert np.all(rgb0[inside] > AMBIENT * DIFFUSE + 0.3)      # the light is really there without shadows


def test_exact_respects_casts_and_receives_shadow():
    """A square with casts_shadow=False casts nothing; a floor with receives_shadow=False receives nothing."""
    floor, sq = _square_scene()
    sq[1].casts_shadow = False
    no = render_reference([floor, sq], size=(48, 48), camera=CAM, shadows="none")
    ex = render_reference([floor, sq], size=(48, 48), camera=CAM, shadows="exact")
    np.testing.assert_array_equal(ex.rgba, no.rgba)
    floor2, sq2 = _square_scene()
    floor2[1].receives_shadow = False
    no = render_reference([floor2, sq2], size=(48, 48), camera=CAM, shadows="none")
    ex = render_reference([floor2, sq2], size=(48, 48), camera=CAM, shadows="exact")
    np.testing.assert_array_equal(ex.rgba, no.rgba)


def test_without_shadow_casting_lights_exact_changes_nothing():
    """No light casts shadows: shadows="exact" is the very image of shadows="none" (and of the default)."""
    draws = _square_scene(cast_shadows=False)
    a = render_reference(draws, size=(32, 32), camera=CAM)
    b = render_reference(draws, size=(32, 32), camera=CAM, shadows="exact")
    np.testing.assert_array_equal(a.rgba, b.rgba)
    pairs = [(analytic_plane((0, 0, 0), (0, 0, 1), (4, 4)), _effect(np.eye(4), cast_shadows=False)),
             (analytic_sphere((0, 0, 1.5), 0.7), _effect(np.eye(4), cast_shadows=False))]
    np.testing.assert_array_equal(render_analytic(pairs, size=(32, 32), camera=CAM).rgba,
                                  render_analytic(pairs, size=(32, 32), camera=CAM, shadows="none").rgba)


def test_render_analytic_sphere_shadow_is_the_ellipse():
    """The exact sphere's shadow on the exact plane: floor hits inside the ellipse are ambient only."""
    R, h = 0.7, 1.5
    pairs = [(analytic_plane((0, 0, 0), (0, 0, 1), (4, 4)), _effect(np.eye(4))),
             (analytic_sphere((0, 0, 0), R), _effect(translation((0, 0, h))))]
    ex = render_analytic(pairs, size=(96, 96), camera=CAM)
    no = render_analytic(pairs, size=(96, 96), camera=CAM, shadows="none")
    W = _world_points(ex)
    f = ((W[:, 0] - h * math.tan(THETA)) * math.cos(THETA) / R) ** 2 + (W[:, 1] / R) ** 2
    floor = ex.draw_id.reshape(-1) == 0
    clear = floor & (np.abs(f - 1.0) > 1e-6)
    rgb, rgb0 = ex.rgba.reshape(-1, 4)[:, 0], no.rgba.reshape(-1, 4)[:, 0]
    assert (clear & (f < 1)).sum() > 100
    np.testing.assert_allclose(rgb[clear & (f < 1)], AMBIENT * DIFFUSE, atol=1e-12)
    np.testing.assert_array_equal(rgb[clear & (f > 1)], rgb0[clear & (f > 1)])


def test_render_analytic_spot_shadow_is_the_cone_section():
    """Under a spot light at S, the sphere shadows the floor inside the cone of half-angle asin(R / |C - S|)."""
    C, R = np.array([0.2, 0.1, 1.6]), 0.6
    pairs = [(analytic_plane((0, 0, 0), (0, 0, 1), (4, 4)), _effect(np.eye(4), "spot")),
             (analytic_sphere(C, R), _effect(np.eye(4), "spot"))]
    ex = render_analytic(pairs, size=(96, 96), camera=CAM)
    no = render_analytic(pairs, size=(96, 96), camera=CAM, shadows="none")
    S = np.array([0.6, 0.4, 4.0])
    W = _world_points(ex)
    a, b = W - S, C - S
    cosang = (a @ b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b))
    cos_half = math.cos(math.asin(R / np.linalg.norm(b)))
    floor = ex.draw_id.reshape(-1) == 0
    clear = floor & (np.abs(cosang - cos_half) > 1e-6)
    inside = clear & (cosang > cos_half)
    rgb, rgb0 = ex.rgba.reshape(-1, 4)[:, 0], no.rgba.reshape(-1, 4)[:, 0]
    assert inside.sum() > 100
    np.testing.assert_allclose(rgb[inside], AMBIENT * DIFFUSE, atol=1e-12)
    np.testing.assert_array_equal(rgb[clear & ~inside], rgb0[clear & ~inside])


def test_render_analytic_shadows_argument():
    """An unknown ``shadows`` is refused, naming the argument."""
    pairs = [(analytic_sphere(), _effect(np.eye(4)))]
    with pytest.raises(InvalidArgumentError, match="shadows: expected 'exact' or 'none', got 'map'"):
        render_analytic(pairs, size=(8, 8), camera=CAM, shadows="map")


def test_gpu_shadow_map_approaches_the_exact_shadow(make_renderer):
    """The GPU's 2048-texel hard map on the square scene: under 1 % of the floor pixels disagree with the truth."""
    draws = _square_scene()
    for _, e in draws:
        e.directional_light0.shadow_map_size = 2048
    ex = render_reference(draws, size=(96, 96), camera=CAM, shadows="exact", dtype="u1")
    r = make_renderer((96, 96))
    gpu = r.render(draws, camera=CAM).rgba.astype(np.float64) / 255.0
    floor = ex.draw_id == 0
    bad = (np.abs(gpu[..., :3] - ex.rgba[..., :3]).max(axis=-1) > 2 / 255) & floor
    assert bad.sum() < 0.01 * floor.sum()
    small = [d for d in _square_scene()]
    for _, e in small:
        e.directional_light0.shadow_map_size = 16
    gpu16 = r.render(small, camera=CAM).rgba.astype(np.float64) / 255.0
    bad16 = (np.abs(gpu16[..., :3] - ex.rgba[..., :3]).max(axis=-1) > 2 / 255) & floor
    assert bad16.sum() > 3 * max(bad.sum(), 1)              # a coarse map is measurably further from the truth


def test_render_analytic_scene_light_casts_the_same_shadow():
    """The sun as a frame's scene light (``lights=[...]``) shadows exactly as the effects' own sun does."""
    R, h = 0.7, 1.5
    own = [(analytic_plane((0, 0, 0), (0, 0, 1), (4, 4)), _effect(np.eye(4))),
           (analytic_sphere((0, 0, 0), R), _effect(translation((0, 0, h))))]
    bare = [(surf, _effect(e.world)) for surf, e in own]
    for _, e in bare:
        e.directional_light0.enabled = False
    sun = s.DirectionalLight(direction=SUN, diffuse_color=(1.0, 1.0, 1.0), specular_color=(0.0, 0.0, 0.0),
                             cast_shadows=True)
    a = render_analytic(own, size=(48, 48), camera=CAM)
    b = render_analytic(bare, size=(48, 48), camera=CAM, lights=[sun])
    c = render_analytic(bare, size=(48, 48), camera=CAM, lights=[sun], shadows="none")
    np.testing.assert_array_equal(a.rgba, b.rgba)
    assert (b.rgba[..., 0] < c.rgba[..., 0] - 0.3).sum() > 20
