"""Point-light shadow hard cases (docs/HARD_CASES.md, the shadow rows for cubes): each with its defined behaviour.

As tests/test_shadow_hard_cases.py: the GPU, the reference's model of the same cube (``shadows="map"``)
and the EXACT shadow (``shadows="exact"``).  The GPU is held to the model within 1 LSB of RGBA8 on
interior pixels that are not shadow knife edges (face ties included); the algorithm's own answer
(a far plane, a face edge, the tie rule) is stated against the exact shadow, closed forms written here.
"""

from __future__ import annotations

import numpy as np
import pytest
from shadow_checks import dark as _dark
from shadow_checks import frames, shadow_effect
from shadow_checks import held_to_model as _held_to_model
from shadow_checks import world_positions as _world

import shadelab as s
from shadelab.reference import interior_mask
from shadelab.shadow_cube import cube_face
from shadelab.transforms import translation

pytestmark = pytest.mark.gl

SIZE = (96, 96)
AMB = 0.15


def _effect(world, color=(0.8, 0.8, 0.8), point=None, **kw):
    return shadow_effect(world, color, points=[point], ambient=AMB, specular_color=(0, 0, 0), **kw)


def _point(position, **kw):
    kw = {"cast_shadows": True, "shadow_map_size": 256, "shadow_bias": 0.002, "shadow_slope_bias": 0.0, **kw}
    return s.PointLight(position=position, diffuse_color=(1, 1, 1), specular_color=(0, 0, 0), **kw)


def _cam(eye, target):
    return s.Camera(eye=eye, target=target, up=(0.0, 0.0, 1.0), fov_y=45.0, near=0.3, far=50.0)


def _frames(r, draws, cam, size=SIZE):
    return frames(r, draws, cam, size)


def test_point_light_inside_a_closed_caster(make_renderer):
    """A point light inside a closed box: every floor point outside is ambient only; the box's inside is lit.

    Seen from outside: the floor (GPU, model and truth) is AMB * 0.8 everywhere.  Seen from inside (the camera
    in the box too, lit on both sides): the inner walls are the first surface in every direction from the light,
    so they are lit: the model equals the unshadowed image on the interior pixels, and so does the truth.
    """
    light = _point((0.0, 0.0, 1.0), shadow_range=(0.05, 10.0), shadow_slope_bias=0.002)
    box = _effect(translation((0.0, 0.0, 1.0)), (0.9, 0.6, 0.3), light, two_sided=True)
    draws = [(s.plane(8.0, 1), _effect(np.eye(4), point=light)), (s.cube(1.6), box)]
    r = make_renderer(SIZE)
    outside = _cam((0.0, -6.0, 4.0), (0.0, 0.0, 0.0))
    gpu, model, exact, none = _frames(r, draws, outside)
    _held_to_model(gpu, model)
    floor = (exact.draw_id == 0) & interior_mask(exact.triangle_id)
    assert floor.sum() > 1000
    ambient = round(AMB * 0.8 * 255)
    for img in (gpu, model.to_uint8(), exact.to_uint8()):
        assert np.abs(img[..., 0][floor].astype(int) - ambient).max() <= 1
    assert (none.to_uint8()[..., 0][floor].astype(int) > ambient + 20).mean() > 0.9     # lit without shadows
    inside = _cam((0.5, -0.6, 0.7), (-0.3, 0.5, 1.3))
    gpu, model, exact, none = _frames(r, draws, inside)
    inner = _held_to_model(gpu, model)
    walls = (model.draw_id == 1) & inner
    assert walls.sum() > 0.5 * SIZE[0] * SIZE[1]
    np.testing.assert_array_equal(exact.to_uint8()[walls], none.to_uint8()[walls])          # truth: lit
    assert (model.to_uint8()[walls] == none.to_uint8()[walls]).all(axis=-1).mean() > 0.99  # the cube: lit


def test_a_caster_straddling_a_face_edge_casts_one_continuous_shadow(make_renderer):
    """A bar whose shadow crosses the floor line x = 2 where the cube's -Z face meets its +X face: no seam.

    The light at height 2 above the floor: floor points with |x - x_S| > 2 fall on a side face.  GPU = model,
    and the map's shadow along the face edge (within 0.15 of it) is where the true shadow is.
    """
    light = _point((0.0, 0.0, 2.0), shadow_map_size=256, shadow_range=(0.1, 8.0), shadow_bias=0.001)
    bar = s.Mesh(positions=[[0.9, -0.8, 1.0], [1.1, -0.8, 1.0], [1.1, 0.8, 1.0], [0.9, 0.8, 1.0]],
                 indices=[[0, 1, 2], [0, 2, 3]], normals=[[0, 0, 1]] * 4)
    draws = [(s.plane(10.0, 1), _effect(np.eye(4), point=light)), (bar, _effect(np.eye(4), (0.2, 0.8, 0.2), light))]
    cam = _cam((2.0, -4.0, 3.0), (2.0, 0.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    inner = _held_to_model(gpu, model)
    W = _world(exact, cam)
    floor = (exact.draw_id == 0) & inner
    faces = cube_face((W - [0.0, 0.0, 2.0]).reshape(-1, 3)).reshape(W.shape[:2])
    truth = _dark(exact.to_uint8(), none) & floor
    assert (truth & (faces == 5)).sum() > 30 and (truth & (faces == 0)).sum() > 30   # the shadow is on both faces
    edge = floor & (np.abs(W[..., 0] - 2.0) < 0.15) & (np.abs(W[..., 1]) < 1.2)
    drawn = _dark(model.to_uint8(), none)
    assert (truth & edge).sum() > 10
    assert (drawn[truth & edge]).all()                                   # no lit seam along the face edge
    assert ((drawn != truth) & floor).sum() < 0.1 * truth.sum() + 5


def test_receiver_beyond_the_shadow_range_is_lit(make_renderer):
    """shadow_range (0.1, 2.5): floor points farther than 2.5 along their face's axis are lit, not black."""
    light = _point((0.0, 0.0, 1.0), shadow_range=(0.1, 2.5))
    wall = s.Mesh(positions=[[1.5, 0.5, 0.0], [1.5, -0.5, 0.0], [1.5, -0.5, 0.5], [1.5, 0.5, 0.5]],
                  indices=[[0, 1, 2], [0, 2, 3]], normals=[[-1, 0, 0]] * 4)
    draws = [(s.plane(12.0, 1), _effect(np.eye(4), point=light)), (wall, _effect(np.eye(4), (0.2, 0.8, 0.2), light))]
    cam = _cam((2.0, -6.0, 5.0), (3.0, 0.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    _held_to_model(gpu, model)
    W = _world(exact, cam)
    linf = np.abs(W - [0.0, 0.0, 1.0]).max(axis=-1)
    floor = exact.draw_id == 0
    beyond = floor & (linf > 2.55)
    truth = _dark(exact.to_uint8(), none)
    assert (truth & beyond).sum() > 20 and (truth & floor & (linf < 2.45)).sum() > 20
    assert not (_dark(gpu, none) & beyond).any()
    np.testing.assert_array_equal(model.to_uint8()[beyond], none.to_uint8()[beyond])


def test_point_light_on_a_receivers_surface_and_on_a_face_diagonal(make_renderer):
    """The light exactly on the floor: N.L = 0 there, the floor is ambient only (finite, GPU = model = truth).

    Then the light above the floor with a thin pole along the diagonal x = y: its shadow runs through the
    cube's corner (1, 1, -1) where three faces meet (ties to X, then Y: the face rule); GPU = model with the
    face ties' knife edges left out, and the map's shadow follows the true one through the corner.
    """
    on = _point((0.0, 0.0, 0.0), shadow_range=(0.05, 8.0))
    pole = s.cube(0.1)
    draws = [(s.plane(8.0, 1), _effect(np.eye(4), point=on)), (pole, _effect(translation((1, 1, 0.5)), point=on))]
    cam = _cam((0.0, -5.0, 4.0), (0.0, 0.0, 0.0))
    r = make_renderer(SIZE, dtype="f4")
    f4 = r.render(draws, camera=cam).rgba
    assert np.isfinite(f4).all()
    r8 = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r8, draws, cam)
    inner = _held_to_model(gpu, model)
    floor = (model.draw_id == 0) & inner
    ambient = round(AMB * 0.8 * 255)
    for img in (gpu, model.to_uint8(), exact.to_uint8(), none.to_uint8()):
        assert np.abs(img[..., 0][floor].astype(int) - ambient).max() <= 1
    # the diagonal: light at (0, 0, 1), a pole from (0.5, 0.5, 0) to (0.5, 0.5, 0.8): its shadow lies on x = y
    above = _point((0.0, 0.0, 1.0), shadow_range=(0.05, 8.0), shadow_map_size=256, shadow_bias=0.001)
    pole = s.Mesh(positions=[[0.43, 0.57, 0.0], [0.57, 0.43, 0.0], [0.57, 0.43, 0.8], [0.43, 0.57, 0.8]],
                  indices=[[0, 1, 2], [0, 2, 3]], normals=[[-0.7071, -0.7071, 0]] * 4)
    draws = [(s.plane(8.0, 1), _effect(np.eye(4), point=above)), (pole, _effect(np.eye(4), (0.2, 0.8, 0.2), above))]
    cam = _cam((3.5, -1.0, 3.0), (1.2, 1.2, 0.0))
    gpu, model, exact, none = _frames(r8, draws, cam)
    inner = _held_to_model(gpu, model)
    W = _world(exact, cam)
    floor = (exact.draw_id == 0) & inner
    truth = _dark(exact.to_uint8(), none) & floor
    faces = cube_face((W - [0.0, 0.0, 1.0]).reshape(-1, 3)).reshape(W.shape[:2])
    assert {0, 2, 5} <= set(np.unique(faces[truth]))          # the shadow crosses the three faces at the corner
    drawn = _dark(model.to_uint8(), none) & floor
    corner = floor & (np.abs(W[..., 0] - 1.0) < 0.25) & (np.abs(W[..., 1] - 1.0) < 0.25)
    core = truth & np.roll(truth, 1, 0) & np.roll(truth, -1, 0) & np.roll(truth, 1, 1) & np.roll(truth, -1, 1)
    assert (core & corner).sum() > 3 and drawn[core & corner].all()   # inside the true shadow: drawn, no seam
    assert (drawn != truth).sum() < 0.2 * truth.sum() + 5


def test_point_shadow_map_size_1(make_renderer):
    """One texel per face: finite, GPU = model; the texel answers for its whole face."""
    light = _point((0.0, 0.0, 1.5), shadow_map_size=1, shadow_range=(0.1, 6.0))
    draws = [(s.plane(6.0, 1), _effect(np.eye(4), point=light)),
             (s.uv_sphere(8, 16, 0.3), _effect(translation((0.0, 0.0, 0.8)), (0.9, 0.3, 0.2), light))]
    cam = _cam((0.0, -4.0, 3.5), (0.0, 0.0, 0.0))
    r = make_renderer(SIZE)
    gpu, model, exact, none = _frames(r, draws, cam)
    _held_to_model(gpu, model)
    W = _world(model, cam)
    floor = (model.draw_id == 0) & interior_mask(model.triangle_id)
    faces = cube_face((W - [0.0, 0.0, 1.5]).reshape(-1, 3)).reshape(W.shape[:2])
    # the -Z face's one texel holds the sphere's nearest depth: the whole -Z face region of the floor is dark
    under = floor & (faces == 5)
    assert under.sum() > 100 and _dark(model.to_uint8(), none)[under].all()
    assert not _dark(model.to_uint8(), none)[floor & (faces != 5)].any()
