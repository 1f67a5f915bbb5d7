"""Camera, projections and transforms: the conventions of docs/CONVENTIONS.md."""

import math
import warnings

import numpy as np
import pytest

import shadelab as sl
from shadelab.camera import DEPTH_RATIO_WARN
from shadelab.errors import InvalidArgumentError


def _project(p, view, proj):
    c = np.append(p, 1.0) @ view @ proj
    return c[:3] / c[3]


def test_camera_looks_down_minus_z_right_handed():
    view = sl.look_at((0, 0, 5), (0, 0, 0))
    # a world point in front of the camera is at negative view z
    assert (np.array([0, 0, 0, 1.0]) @ view)[2] == pytest.approx(-5)
    proj = sl.perspective(90, 1, 1, 10)
    # +X world goes right, +Y goes up (positive NDC)
    x = _project((1, 0, 0), view, proj)
    y = _project((0, 1, 0), view, proj)
    assert x[0] == pytest.approx(1 / 5) and y[1] == pytest.approx(1 / 5)
    # near and far map to NDC -1 and +1
    assert _project((0, 0, 4), view, proj)[2] == pytest.approx(-1)
    assert _project((0, 0, -5), view, proj)[2] == pytest.approx(1)


def test_matrices_are_row_vector_like_pyrr():
    from pyrr import matrix44

    t = sl.translation((1, 2, 3))
    np.testing.assert_array_equal(t[3, :3], [1, 2, 3])
    np.testing.assert_allclose(t, matrix44.create_from_translation([1, 2, 3]))
    p = np.array([1.0, 0, 0, 1]) @ sl.rotation_z(90)
    np.testing.assert_allclose(p, [0, 1, 0, 1], atol=1e-15)
    p = np.array([0.0, 1, 0, 1]) @ sl.rotation_x(90)
    np.testing.assert_allclose(p, [0, 0, 1, 1], atol=1e-15)
    p = np.array([0.0, 0, 1, 1]) @ sl.rotation_y(90)
    np.testing.assert_allclose(p, [1, 0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(sl.rotation((0, 0, 1), 37), sl.rotation_z(37), atol=1e-15)
    np.testing.assert_allclose(np.array([1.0, 1, 1, 1]) @ sl.scaling((2, 3, 4)), [2, 3, 4, 1])


def test_projections_are_pyrrs_bit_for_bit():
    """perspective() and orthographic() write pyrr's construction out (no pyrr import on a cold start):
    every element, signed zeros included, equals pyrr's on random and edge-case arguments."""
    from pyrr import matrix44

    rng = np.random.default_rng(14)
    cases = [(45.0, 1.0, 0.1, 100.0), (179.9, 1e-3, 1e-6, 1e6), (1e-3, 1e3, 10.0, 10.0001), (90.0, 16 / 9, 1.0, 2.0)]
    cases += [(float(rng.uniform(0.01, 179.99)), float(rng.uniform(0.01, 10)), float(n),
               float(n * rng.uniform(1.0001, 1e5))) for n in rng.uniform(1e-4, 10, 300)]
    for fov, asp, n, f in cases:
        ours = sl.perspective(fov, asp, n, f)
        theirs = np.asarray(matrix44.create_perspective_projection(fov, asp, n, f, dtype=np.float64))
        assert ours.dtype == np.float64 and ours.tobytes() == theirs.tobytes(), (fov, asp, n, f)
    for lo, hi in (rng.uniform(-50, 50, (2, 3)) for _ in range(300)):
        args = tuple(float(v) for v in (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]))
        ours = sl.orthographic(*args)
        theirs = np.asarray(matrix44.create_orthogonal_projection(*args, dtype=np.float64))
        assert ours.tobytes() == theirs.tobytes(), args


def test_reversed_z_maps_near_to_one_and_far_to_zero():
    p = sl.perspective(60, 1.5, 0.5, 500, reversed_z=True)
    for z, expect in ((-0.5, 1.0), (-500, 0.0)):
        c = np.array([0, 0, z, 1.0]) @ p
        assert c[2] / c[3] == pytest.approx(expect, abs=1e-12)
    # x/y unchanged from the standard projection
    q = sl.perspective(60, 1.5, 0.5, 500)
    np.testing.assert_allclose(p[:2], q[:2])


@pytest.mark.parametrize("args, msg", [
    ((0, 1, 0.1, 10), r"fov_y: expected degrees in \(0, 180\), got 0.0"),
    ((180, 1, 0.1, 10), r"fov_y: expected degrees in \(0, 180\), got 180.0"),
    ((60, 0, 0.1, 10), "aspect: expected > 0, got 0.0"),
    ((60, 1, 0, 10), "near: expected > 0, got 0.0"),
    ((60, 1, -1, 10), "near: expected > 0, got -1.0"),
    ((60, 1, 1, 1), r"far: expected > near \(1.0\), got 1.0"),
    ((60, 1, 1, 0.5), r"far: expected > near \(1.0\), got 0.5"),
    ((60, 1, 0.1, float("inf")), "far: expected a finite number, got inf"),
    ((float("nan"), 1, 0.1, 10), "fov_y: expected a finite number, got nan"),
])
def test_perspective_rejects_bad_planes(args, msg):
    with pytest.raises(InvalidArgumentError, match=msg):
        sl.perspective(*args)


def test_look_at_and_camera_validation():
    with pytest.raises(InvalidArgumentError, match="target: must differ from eye"):
        sl.look_at((1, 1, 1), (1, 1, 1))
    with pytest.raises(InvalidArgumentError, match="up: must not be parallel"):
        sl.look_at((0, 0, 5), (0, 0, 0), up=(0, 0, 1))
    with pytest.raises(InvalidArgumentError, match="eye: expected 3 components"):
        sl.look_at((0, 0), (0, 0, 0))
    with pytest.raises(InvalidArgumentError, match="near: expected > 0"):
        sl.Camera(near=0)
    with pytest.raises(InvalidArgumentError, match="ortho_height: expected > 0"):
        sl.Camera(ortho_height=-1)


def test_camera_warns_past_the_depth_ratio_bound():
    cam = sl.Camera(near=1e-3, far=1e3)  # ratio 1e6 > DEPTH_RATIO_WARN
    assert 1e6 > DEPTH_RATIO_WARN
    with pytest.warns(RuntimeWarning, match="reversed_z=True"):
        cam.projection_for(1.0)
    ok = sl.Camera(near=0.1, far=100)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ok.projection_for(1.0)
        sl.Camera(near=1e-3, far=1e3, reversed_z=True).projection_for(1.0)


def test_orthographic_camera_maps_height():
    cam = sl.Camera(eye=(0, 0, 5), ortho_height=4.0)
    p = _project((2, 2, 0), cam.view, cam.projection_for(2.0))
    assert p[0] == pytest.approx(0.5) and p[1] == pytest.approx(1.0)
    assert math.isfinite(p[2])
