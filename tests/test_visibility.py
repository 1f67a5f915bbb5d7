"""The exact shadow (shadelab/reference/visibility.py) against closed forms, no GL.

Expected values come from geometry written out here: a sphere's shadow on a plane under a
directional light is an ellipse (semi-axes R / cos(theta) and R, centre h tan(theta)); under a
point light it is the section of the cone of half-angle asin(R / |C - S|) about S -> C; a
square's shadow is the square shifted by h tan(theta); a brute-force solve of the 3x3 system
o + t d = v0 + u e1 + v e2 per ray and triangle is the independent check of the BVH.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import shadelab as s
from shadelab.errors import InvalidArgumentError
from shadelab.reference import analytic_box, analytic_plane, analytic_sphere
from shadelab.reference.visibility import (
    EPS_REL,
    Occluders,
    light_visibility,
    segments_occluded,
    triangles_of,
)


class _Dir:
    def __init__(self, d):
        self.direction = np.asarray(d, dtype=np.float64)


class _Pt:
    def __init__(self, p):
        self.position = np.asarray(p, dtype=np.float64)


def _floor_points(n=161, half=4.0):
    g = np.linspace(-half, half, n)
    x, y = np.meshgrid(g, g)
    return np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)


def _sun(theta_deg):
    t = math.radians(theta_deg)
    return np.array([math.sin(t), 0.0, -math.cos(t)])   # travels down and towards +x


def _mesh_tris(mesh, matrix=None):
    return triangles_of(np.asarray(mesh.positions, dtype=np.float64), mesh.indices, matrix)


def _translate(x, y, z):
    m = np.eye(4)
    m[3, :3] = (x, y, z)
    return m


@pytest.mark.parametrize("theta", [0.0, 30.0, 60.0])
def test_sphere_shadow_is_the_ellipse(theta):
    """An exact sphere at height h: shadowed exactly inside ((x - h tan t) cos t / R)^2 + (y / R)^2 < 1."""
    R, h = 0.7, 1.5
    occ = Occluders(surfaces=[(analytic_sphere((0.0, 0.0, h), R), np.eye(4))])
    P = _floor_points()
    vis = light_visibility(P, occ, _Dir(_sun(theta)))
    t = math.radians(theta)
    f = ((P[:, 0] - h * math.tan(t)) * math.cos(t) / R) ** 2 + (P[:, 1] / R) ** 2
    clear = np.abs(f - 1.0) > 1e-9
    assert clear.sum() > 0.99 * len(P)
    assert ((f < 1.0) & clear).sum() > 300                     # the shadow is really there
    np.testing.assert_array_equal(vis[clear], np.where(f[clear] < 1.0, 0.0, 1.0))


def test_point_light_shadow_of_a_sphere_is_the_cone_section():
    """Under a point light S a sphere shadows the floor inside the cone of half-angle asin(R / |C - S|)."""
    C, R, S = np.array([0.3, -0.2, 1.2]), 0.5, np.array([0.8, 0.4, 3.0])
    occ = Occluders(surfaces=[(analytic_sphere(C, R), np.eye(4))])
    P = _floor_points()
    vis = light_visibility(P, occ, _Pt(S))
    a, b = P - S, C - S
    cosang = (a @ b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b))
    cos_half = math.cos(math.asin(R / np.linalg.norm(b)))
    clear = np.abs(cosang - cos_half) > 1e-9
    assert ((cosang > cos_half) & clear).sum() > 300
    np.testing.assert_array_equal(vis[clear], np.where(cosang[clear] > cos_half, 0.0, 1.0))


def test_tessellated_sphere_shadow_lies_between_inscribed_and_circumscribed_ellipses():
    """An icosphere's shadow contains the ellipse of its inradius and lies inside that of its radius."""
    R, h, theta = 0.8, 1.6, 40.0
    mesh = s.icosphere(3, radius=R)
    tris = _mesh_tris(mesh, _translate(0.0, 0.0, h))
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    r_in = float(np.min(np.abs(np.einsum("ij,ij->i", tris[:, 0] - [0.0, 0.0, h], n))))
    r_out = float(np.max(np.linalg.norm(tris.reshape(-1, 3) - [0.0, 0.0, h], axis=1)))
    assert 0.98 * R < r_in < r_out <= R * (1 + 1e-6)
    occ = Occluders(tris)
    P = _floor_points()
    vis = light_visibility(P, occ, _Dir(_sun(theta)))
    t = math.radians(theta)

    def f(r):
        return ((P[:, 0] - h * math.tan(t)) * math.cos(t) / r) ** 2 + (P[:, 1] / r) ** 2

    inside = f(r_in) < 1.0 - 1e-9
    outside = f(r_out) > 1.0 + 1e-9
    assert inside.sum() > 300
    assert np.all(vis[inside] == 0.0)
    assert np.all(vis[outside] == 1.0)


@pytest.mark.parametrize("theta", [0.0, 35.0, 80.0])
def test_square_shadow_is_the_shifted_square_and_does_not_leak_through_the_diagonal(theta):
    """A square of two triangles at height h: its shadow is [-1 + h tan t, 1 + h tan t] x [-1, 1].

    Points whose rays cross exactly the shared diagonal are shadowed (inclusive barycentric bounds).
    """
    h = 1.25
    quad = np.array([[[-1, -1, h], [1, -1, h], [1, 1, h]], [[-1, -1, h], [1, 1, h], [-1, 1, h]]], float)
    occ = Occluders(quad)
    shift = h * math.tan(math.radians(theta))
    P = _floor_points(n=201, half=6.0)
    vis = light_visibility(P, occ, _Dir(_sun(theta)))
    u, v = P[:, 0] - shift, P[:, 1]
    clear = (np.abs(np.abs(u) - 1.0) > 1e-9) & (np.abs(np.abs(v) - 1.0) > 1e-9)
    inside = (np.abs(u) < 1.0) & (np.abs(v) < 1.0)
    np.testing.assert_array_equal(vis[clear], np.where(inside[clear], 0.0, 1.0))
    diag = np.linspace(-0.99, 0.99, 397)
    on_diag = np.stack([diag + shift, diag, np.zeros_like(diag)], axis=1)
    assert np.all(light_visibility(on_diag, occ, _Dir(_sun(theta))) == 0.0)


def _brute_force(tris, o, d, lo, hi):
    """Solve o + t d = v0 + u e1 + v e2 for every ray x triangle (np.linalg.solve), independent of the BVH."""
    v0 = tris[:, 0]
    e1, e2 = tris[:, 1] - v0, tris[:, 2] - v0
    hit = np.zeros(len(o), bool)
    near = np.zeros(len(o), bool)     # rays too close to a boundary for either method to be the judge
    for k in range(len(tris)):
        A = np.stack([-d, np.broadcast_to(e1[k], d.shape), np.broadcast_to(e2[k], d.shape)], axis=2)
        tuv = np.linalg.solve(A, (o - v0[k])[:, :, None])[:, :, 0]
        t, u, v = tuv.T
        h = (u > 0) & (v > 0) & (u + v < 1) & (t > lo) & (t < hi)
        margin = np.minimum.reduce([np.abs(u), np.abs(v), np.abs(1 - u - v), np.abs(t - lo), np.abs(t - hi)])
        near |= (margin < 1e-7) & (u > -1e-7) & (v > -1e-7) & (u + v < 1 + 1e-7) & (t > lo - 1e-7) & (t < hi + 1e-7)
        hit |= h
    return hit, near


def test_bvh_answers_what_brute_force_answers():
    """A random triangle soup and random segments: any-hit equals the per-pair linear solve."""
    rng = np.random.default_rng(15)
    c = rng.uniform(-3, 3, (600, 1, 3))
    tris = c + rng.normal(0, 0.4, (600, 3, 3))
    a = rng.uniform(-4, 4, (3000, 3))
    b = rng.uniform(-4, 4, (3000, 3))
    occ = Occluders(tris)
    got = segments_occluded(occ, a, b)
    eps = EPS_REL * max(np.abs(tris).max(), np.abs(a).max(), np.abs(b).max())
    dist = np.linalg.norm(b - a, axis=1)
    want, near = _brute_force(tris, a, b - a, eps / dist, 1 - eps / dist)
    assert want.sum() > 1000 and (~want).sum() > 500
    ok = ~near
    assert ok.sum() > 2900
    np.testing.assert_array_equal(got[ok], want[ok])


@pytest.mark.parametrize("grazing_deg", [85.0, 89.0, 89.999])
def test_a_plane_never_shadows_itself_at_grazing_light(grazing_deg):
    """Points on a 20 x 20 floor mesh, lit 85 .. 89.999 degrees from its normal, are all lit (no acne in truth)."""
    floor = s.plane(size=8.0, segments=20)
    occ = Occluders(_mesh_tris(floor))
    rng = np.random.default_rng(3)
    P = np.column_stack([rng.uniform(-3.9, 3.9, (5000, 2)), np.zeros(5000)])
    assert np.all(light_visibility(P, occ, _Dir(_sun(grazing_deg))) == 1.0)
    # the same floor, tilted and moved off the origin: points interpolated on its triangles
    m = np.array([[0.8, 0.6, 0.0, 0.0], [-0.6, 0.8, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [30.0, -7.0, 12.0, 1.0]])
    tilt = np.array([[1, 0, 0, 0], [0, 0.6, 0.8, 0], [0, -0.8, 0.6, 0], [0, 0, 0, 1.0]]) @ m
    tris = _mesh_tris(floor, tilt)
    w = rng.dirichlet([1, 1, 1], 5000)
    k = rng.integers(0, len(tris), 5000)
    Q = np.einsum("ij,ijk->ik", w, tris[k])
    nrm = np.array([0.0, 0.0, 1.0]) @ tilt[:3, :3]
    side = np.cross(nrm, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    g = math.radians(grazing_deg)
    sun = -(math.cos(g) * nrm + math.sin(g) * side)
    assert np.all(light_visibility(Q, Occluders(tris), _Dir(sun)) == 1.0)


def test_a_closed_cube_shadows_its_far_faces_only():
    """Points on a cube's faces: the faces the light falls on are lit, the others shadowed by the cube itself."""
    cube = s.cube(2.0)
    tris = _mesh_tris(cube)
    sun = -np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8])
    rng = np.random.default_rng(9)
    w = rng.dirichlet([1, 1, 1], 4000)
    k = rng.integers(0, len(tris), 4000)
    P = np.einsum("ij,ijk->ik", w, tris[k])
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])[k]
    facing = n @ -sun > 0
    vis = light_visibility(P, Occluders(tris), _Dir(sun))
    np.testing.assert_array_equal(vis, np.where(facing, 1.0, 0.0))


def test_contact_cube_on_floor():
    """A cube resting on the floor: the floor under it is dark, the floor 1e-6 outside on the lit side is lit."""
    tris = _mesh_tris(s.cube(2.0), _translate(0.0, 0.0, 1.0))        # z in [0, 2], resting on z = 0
    occ = Occluders(tris)
    sun = _sun(45.0)                                                    # travels to +x: the lit side is x < -1
    y = np.linspace(-0.9, 0.9, 50)
    under = np.stack([np.full(50, 0.5), y, np.zeros(50)], axis=1)
    lit_side = np.stack([np.full(50, -1.0 - 1e-6), y, np.zeros(50)], axis=1)
    behind = np.stack([np.full(50, 1.0 + 1e-6), y, np.zeros(50)], axis=1)   # in the cube's cast shadow
    assert np.all(light_visibility(under, occ, _Dir(sun)) == 0.0)
    assert np.all(light_visibility(lit_side, occ, _Dir(sun)) == 1.0)
    assert np.all(light_visibility(behind, occ, _Dir(sun)) == 0.0)


def test_zero_area_casters_cast_nothing():
    """Collinear and repeated-vertex triangles are dropped: no shadow, as on a shadow map."""
    bad = np.array([[[-1, 0, 1], [0, 0, 1], [1, 0, 1]], [[0, 0, 1], [0, 0, 1], [1, 1, 1]]], float)
    occ = Occluders(bad)
    assert occ.n_triangles == 0
    P = _floor_points(n=41, half=1.5)
    assert np.all(light_visibility(P, occ, _Dir([0.0, 0.0, -1.0])) == 1.0)


def test_point_light_inside_a_closed_caster():
    """A point light inside an icosphere: everything outside is shadowed, the inside surface is lit."""
    mesh = s.icosphere(2, radius=1.0)
    tris = _mesh_tris(mesh)
    occ = Occluders(tris)
    S = _Pt([0.1, -0.2, 0.05])
    outside = _floor_points(n=21, half=3.0) + [0.0, 0.0, -1.5]
    assert np.all(light_visibility(outside, occ, S) == 0.0)
    on_surface = tris.mean(axis=1)
    assert np.all(light_visibility(on_surface, occ, S) == 1.0)


def test_casters_behind_a_point_light_and_at_the_light():
    """A caster beyond the light does not shadow; a point at the light position sees it."""
    quad = np.array([[[-5, -5, 3], [5, -5, 3], [5, 5, 3]], [[-5, -5, 3], [5, 5, 3], [-5, 5, 3]]], float)
    occ = Occluders(quad)
    P = _floor_points(n=21, half=2.0)
    assert np.all(light_visibility(P, occ, _Pt([0.0, 0.0, 2.0])) == 1.0)
    assert np.all(light_visibility(P, occ, _Pt([0.0, 0.0, 4.0])) == 0.0)
    assert light_visibility([[0.0, 0.0, 2.0]], occ, _Pt([0.0, 0.0, 2.0]))[0] == 1.0


def test_analytic_box_and_finite_plane_casters_under_a_placement_matrix():
    """A box and a plane rectangle placed by a translation shadow their shifted footprints (vertical light)."""
    box = analytic_box((0.0, 0.0, 0.0), (0.5, 0.25, 0.25))
    rect = analytic_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.3, 0.3))
    occ = Occluders(surfaces=[(box, _translate(1.0, 0.0, 2.0)), (rect, _translate(-1.5, 0.0, 1.0))])
    P = _floor_points(n=161, half=4.0)
    vis = light_visibility(P, occ, _Dir([0.0, 0.0, -1.0]))
    in_box = (np.abs(P[:, 0] - 1.0) < 0.5) & (np.abs(P[:, 1]) < 0.25)
    in_rect = (np.abs(P[:, 0] + 1.5) < 0.3) & (np.abs(P[:, 1]) < 0.3)
    edge = np.minimum.reduce([np.abs(np.abs(P[:, 0] - 1.0) - 0.5), np.abs(np.abs(P[:, 1]) - 0.25)])
    edge2 = np.minimum.reduce([np.abs(np.abs(P[:, 0] + 1.5) - 0.3), np.abs(np.abs(P[:, 1]) - 0.3)])
    clear = (edge > 1e-9) & (edge2 > 1e-9)
    np.testing.assert_array_equal(vis[clear], np.where((in_box | in_rect)[clear], 0.0, 1.0))
    # a point on the sphere's own surface: lit on the side facing the light, shadowed on the other
    sph = Occluders(surfaces=[(analytic_sphere((0.0, 0.0, 0.0), 1.0), np.eye(4))])
    pts = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.0, -1.0], [0.6, 0.0, -0.8]])
    np.testing.assert_array_equal(light_visibility(pts, sph, _Dir([0.0, 0.0, -1.0])), [1.0, 1.0, 0.0, 0.0])


def test_bad_input_names_the_argument():
    """Mis-shaped or non-finite input: a clear error naming the argument."""
    occ = Occluders(np.zeros((0, 3, 3)))
    with pytest.raises(InvalidArgumentError, match="points: expected an \\(n, 3\\)"):
        light_visibility(np.zeros((4, 2)), occ, _Dir([0, 0, -1]))
    with pytest.raises(InvalidArgumentError, match="points: expected finite"):
        light_visibility([[0.0, np.nan, 0.0]], occ, _Dir([0, 0, -1]))
    with pytest.raises(InvalidArgumentError, match="light.direction"):
        light_visibility(np.zeros((1, 3)), occ, _Dir([0, 0, 0]))
    with pytest.raises(InvalidArgumentError, match="light: expected a record"):
        light_visibility(np.zeros((1, 3)), occ, object())
    with pytest.raises(InvalidArgumentError, match="triangles: expected a \\(T, 3, 3\\)"):
        Occluders(np.zeros((2, 3)))
    with pytest.raises(InvalidArgumentError, match="occluders: expected an Occluders"):
        light_visibility(np.zeros((1, 3)), "casters", _Dir([0, 0, -1]))
    with pytest.raises(InvalidArgumentError, match="surfaces\\[0\\]: expected an AnalyticSurface"):
        Occluders(surfaces=[("sphere", np.eye(4))])
    with pytest.raises(InvalidArgumentError, match="surfaces\\[0\\] matrix: expected an invertible"):
        Occluders(surfaces=[(analytic_sphere(), np.zeros((4, 4)))])
    with pytest.raises(InvalidArgumentError, match="ends: expected the shape"):
        segments_occluded(occ, np.zeros((2, 3)), np.zeros((3, 3)))
