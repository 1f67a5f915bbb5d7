"""The float64 reference (shadelab/reference/): against closed forms, against the GPU, and
as the exact surface that tessellation and shading modes converge to.

Three kinds of test (docs/LIGHTING.md section 4):

* closed form -- the reference against values written out by hand from the
  lighting contract (docs/LIGHTING.md); no GL;
* implementation error -- the GPU image against the reference of the SAME
  algorithm on the same mesh.  Interior pixels (covered in both, and whose 3x3
  neighbourhood is one triangle in the reference) are held to float32
  rounding; edge pixels are reported and held to a 3x3 neighbourhood compare;
* model error -- the GPU image against the analytic sphere: Phong shading
  converges with tessellation, and flat > Gouraud > Phong.

Tolerances (Mesa llvmpipe, measured; see ``F4_RTOL`` below):

* f4: |gpu - ref| <= rtol |ref| + F4_ATOL with rtol = max(F4_RTOL, F4_RTOL_PER_POWER * p)
  (2e-5 relative, 1e-6 absolute; llvmpipe's worst case over these scenes is ~6e-6
  relative, per-pixel Phong with p = 128).  A specular term x^p turns a relative
  error dx of N.H or R.V into p dx, so the bound widens with the specular power p
  (p = 1e4 needs ~2.5e-5, the bound gives 1e-3);
* u1: 1 LSB of the reference quantised with floor(255 x + 1/2);
* f2: 2**-10 relative on top of the f4 bound -- llvmpipe converts float32 to
  float16 by truncation (round toward zero), an error of up to 1 ulp = 2**-10
  relative, not the half ulp of round-to-nearest.
"""

from __future__ import annotations

import math
import time
from itertools import pairwise

import numpy as np
import pytest

import shadelab as s
from shadelab.effects import TargetFormat
from shadelab.reference import (
    ATTENUATION_MIN_DENOM,
    HALF_MAX,
    ViewSpotLight,
    analytic_box,
    analytic_ellipsoid,
    analytic_plane,
    analytic_sphere,
    attenuation_factor,
    guarded_pow,
    interior_mask,
    light_vector,
    render_analytic,
    render_reference,
    safe_normalize,
    smoothstep,
    specular_term,
    spot_factor,
    to_uint8,
    view_vector,
)

F4_RTOL = 2e-5
F4_RTOL_PER_POWER = 1e-7      # ~2 float32 unit roundoffs of N.H per unit of specular power
F4_ATOL = 1e-6
F2_RTOL = 2.0 ** -10
U1_LSB = 1
EDGE_ATOL = 1.0 / 64          # edge pixels: loose, through a 3x3 neighbourhood
SIZE = (64, 64)


# ----------------------------------------------------------------------------- helpers

def gpu_depth(frame: s.Frame) -> np.ndarray:
    """The GPU frame's window depth (H, W) as float64 (render with ``with_depth=True``)."""
    return np.asarray(frame.depth, dtype=np.float64)


def tolerance(ref: np.ndarray, dtype: str, power: float = 0.0) -> np.ndarray:
    """Per-channel allowed |gpu - ref| for float targets (``power``: the largest specular power drawn)."""
    a = np.abs(ref)
    tol = max(F4_RTOL, F4_RTOL_PER_POWER * power) * a + F4_ATOL
    if dtype == "f2":
        tol = tol + F2_RTOL * a
    return tol


def neighborhood_pass(a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """(H, W) mask: pixel of ``a`` has some pixel of ``b`` in its 3x3 neighbourhood within ``tol`` (all channels)."""
    h, w = a.shape[:2]
    pad = np.pad(b, ((1, 1), (1, 1), (0, 0)), mode="edge")
    ok = np.zeros((h, w), dtype=bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nb = pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            ok |= np.all(np.abs(a - nb) <= tol, axis=-1)
    return ok


def compare_to_reference(frame: s.Frame, depth: np.ndarray, ref, dtype: str, label: str = "",
                         power: float = 0.0) -> dict:
    """Interior pixels tight, edge pixels by neighbourhood; returns stats (and asserts)."""
    gpu_cov = depth < 1.0
    interior = interior_mask(ref.triangle_id) & gpu_cov & ref.coverage
    edge = ~interior
    if dtype == "u1":
        g = frame.rgba.astype(np.int64)
        r = to_uint8(ref.rgba).astype(np.int64)
        diff = np.abs(g - r)
        bad = np.any(diff > U1_LSB, axis=-1) & interior
        stats = {"interior_max_lsb": int(diff[interior].max(initial=0)), "edge_max_lsb": int(diff[edge].max(initial=0))}
        ga, ra, etol = g / 255.0, r / 255.0, EDGE_ATOL
    else:
        g = frame.rgba.astype(np.float64)
        diff = np.abs(g - ref.rgba)
        excess = diff / tolerance(ref.rgba, dtype, power)
        bad = np.any(excess > 1.0, axis=-1) & interior
        stats = {"interior_max_abs": float(diff[interior].max(initial=0.0)),
                 "interior_max_tol_ratio": float(excess[interior].max(initial=0.0)),
                 "edge_max_abs": float(diff[edge].max(initial=0.0))}
        ga, ra, etol = g, ref.rgba, EDGE_ATOL
    stats["n_interior"] = int(interior.sum())
    stats["coverage_mismatch"] = int((gpu_cov != ref.coverage).sum())
    print(label, stats)
    assert stats["n_interior"] > 50, f"{label}: too few interior pixels to test ({stats['n_interior']})"
    assert not bad.any(), f"{label}: {int(bad.sum())} interior pixels beyond tolerance, {stats}"
    # edges: both directions through the 3x3 neighbourhood
    e1 = neighborhood_pass(ga, ra, etol) | ~edge
    e2 = neighborhood_pass(ra, ga, etol) | ~edge
    assert e1.all() and e2.all(), f"{label}: {int((~e1).sum() + (~e2).sum())} edge pixels fail the 3x3 compare, {stats}"
    assert stats["coverage_mismatch"] <= max(2, int(0.005 * ref.coverage.sum())), f"{label}: coverage differs, {stats}"
    return stats


def centre_ray(camera: s.Camera, size: tuple[int, int], px: float, py_top: float) -> tuple[np.ndarray, np.ndarray]:
    """World-space ray (origin, unit direction) through window point (px, py) given top-left origin (hand-written)."""
    w, h = size
    x = 2.0 * px / w - 1.0
    y = 1.0 - 2.0 * py_top / h
    P = camera.projection_for(w / h)
    V = camera.view
    inv = np.linalg.inv(V @ P)
    a = np.array([x, y, -1.0, 1.0]) @ inv
    b = np.array([x, y, 1.0, 1.0]) @ inv
    a, b = a[:3] / a[3], b[:3] / b[3]
    d = b - a
    return a, d / np.linalg.norm(d)


# ============================================================================= closed forms (no GL)

def test_glsl_twins_guards():
    # safe_normalize: tiny, huge, zero, inf
    v = np.array([[1e-20, 0, 0], [0, 3e20, 4e20], [0, 0, 0], [np.inf, 0, 0], [3, 4, 0]])
    n = safe_normalize(v)
    assert np.allclose(n, [[1, 0, 0], [0, 0.6, 0.8], [0, 0, 0], [0, 0, 0], [0.6, 0.8, 0]], rtol=0, atol=1e-15)
    # guarded_pow: pow(0, 0) = 1, negative base clamped, p = 0 -> 1 everywhere
    assert guarded_pow(0.0, 0.0) == 1.0
    assert guarded_pow(-0.5, 2.0) == 0.0
    assert guarded_pow(-0.5, 0.0) == 1.0
    assert guarded_pow(0.5, 3.0) == 0.125
    # attenuation denominator clamp
    assert attenuation_factor((0.0, 0.0, 1.0), 0.0) == 1.0 / ATTENUATION_MIN_DENOM
    assert attenuation_factor((1.0, 2.0, 3.0), 2.0) == 1.0 / 17.0
    # specular: unlit side 0, L = -V gives 0 for Blinn, p = 0 gives 1 on the lit side
    N = np.array([[0.0, 0.0, 1.0]])
    L_back = np.array([[0.0, 0.0, -1.0]])
    V = np.array([[0.0, 0.0, 1.0]])
    for blinn in (True, False):
        assert specular_term(N, L_back, V, 0.0, blinn)[0, 0] == 0.0
        L = np.array([[0.6, 0.0, 0.8]])
        assert specular_term(N, L, V, 0.0, blinn)[0, 0] == 1.0
    L_graze = np.array([[1.0, 0.0, 0.0]])
    assert specular_term(N, L_graze, -L_graze, 16.0, True)[0, 0] == 0.0
    # Phong reflection: L at 60 deg from N, V the mirror direction -> 1
    L = np.array([[math.sin(math.pi / 3), 0.0, math.cos(math.pi / 3)]])
    Vm = np.array([[-math.sin(math.pi / 3), 0.0, math.cos(math.pi / 3)]])
    assert specular_term(N, L, Vm, 64.0, False)[0, 0] == pytest.approx(1.0, abs=1e-12)
    # Blinn half-vector: N.H = cos(30 deg) for L at 60 deg and V = N
    assert specular_term(N, L, V, 2.0, True)[0, 0] == pytest.approx(math.cos(math.pi / 6) ** 2, rel=1e-12)
    # light on the surface: L = N, d = 0; eye on the surface: V = N
    P = np.array([[1.0, 2.0, 3.0]])
    Nn = np.array([[0.0, 1.0, 0.0]])
    L, d = light_vector((1.0, 2.0, 3.0), P, Nn)
    assert np.array_equal(L, Nn) and d[0, 0] == 0.0
    assert np.array_equal(view_vector(np.zeros((1, 3)), Nn, True), Nn)
    assert np.array_equal(view_vector(P, Nn, False), [[0.0, 0.0, 1.0]])
    # smoothstep
    assert smoothstep(0.0, 1.0, 0.5) == 0.5 and smoothstep(0.0, 1.0, -1.0) == 0.0 and smoothstep(0.0, 1.0, 2.0) == 1.0


def test_spot_factor_closed_form():
    axis = np.array([0.0, 0.0, -1.0])
    def L_at(angle_deg):  # light vector towards a light on the axis, point at angle from the axis
        a = math.radians(angle_deg)
        return -np.array([[math.sin(a), 0.0, -math.cos(a)]])
    cc = math.cos(math.radians(30.0))
    hard = ViewSpotLight(np.zeros(3), np.zeros(3), np.ones(3), np.ones(3), np.array([1.0, 0, 0]), axis, cc, -2.0, 2.0)
    assert spot_factor(hard, L_at(0.0))[0, 0] == pytest.approx(1.0)
    assert spot_factor(hard, L_at(20.0))[0, 0] == pytest.approx(math.cos(math.radians(20.0)) ** 2, rel=1e-12)
    assert spot_factor(hard, L_at(31.0))[0, 0] == 0.0
    ci = math.cos(math.radians(10.0))
    soft = ViewSpotLight(np.zeros(3), np.zeros(3), np.ones(3), np.ones(3), np.array([1.0, 0, 0]), axis, cc, ci, 0.0)
    c = math.cos(math.radians(20.0))
    t = (c - cc) / (ci - cc)
    assert spot_factor(soft, L_at(20.0))[0, 0] == pytest.approx(t * t * (3 - 2 * t), rel=1e-12)
    assert spot_factor(soft, L_at(5.0))[0, 0] == 1.0
    no_cone = ViewSpotLight(np.zeros(3), np.zeros(3), np.ones(3), np.ones(3), np.array([1.0, 0, 0]), axis,
                            -1.0, -2.0, 5.0)
    assert spot_factor(no_cone, L_at(170.0))[0, 0] == 1.0


def _head_on_effect(model: str) -> s.BasicEffect:
    e = s.BasicEffect(lighting_enabled=True, specular_model=model)
    e.emissive_color = (0.01, 0.02, 0.03)
    e.diffuse_color = (0.3, 0.2, 0.1)
    e.material.ambient_color = (0.05, 0.06, 0.07)
    e.specular_color = (0.2, 0.3, 0.4)
    e.specular_power = 37.0
    e.ambient_light_color = (0.1, 0.2, 0.3)
    l0 = e.directional_light0
    l0.direction = (0.0, 0.0, -1.0)
    l0.ambient_color = (0.3, 0.2, 0.1)
    l0.diffuse_color = (0.9, 0.8, 0.7)
    l0.specular_color = (0.6, 0.5, 0.4)
    return e


@pytest.mark.parametrize("model", ["blinn", "phong"])
def test_analytic_sphere_head_on_centre_pixel(model):
    # odd size: the centre pixel's ray is the optical axis, so N = L = V = +Z and N.H = R.V = 1
    e = _head_on_effect(model)
    size = (63, 63)
    f = render_analytic(analytic_sphere((0, 0, 0), 1.0), e, size, camera=s.Camera(eye=(0, 0, 3)))
    Me, Md = np.array([0.01, 0.02, 0.03]), np.array([0.3, 0.2, 0.1])
    Ma, Ms = np.array([0.05, 0.06, 0.07]), np.array([0.2, 0.3, 0.4])
    A, La = np.array([0.1, 0.2, 0.3]), np.array([0.3, 0.2, 0.1])
    Ld, Ls = np.array([0.9, 0.8, 0.7]), np.array([0.6, 0.5, 0.4])
    expected = Me + A * Ma + La * Ma + 1.0 * Ld * Md + 1.0 * Ls * Ms
    c = f.rgba[31, 31]
    assert np.allclose(c[:3], expected, rtol=1e-12, atol=0)
    assert c[3] == 1.0
    assert np.allclose(f.normals[31, 31], [0, 0, 1], atol=1e-12)
    # window depth of the hit point (0, 0, -2) in view space, by hand: z_ndc = (f+n)/(f-n) - 2fn/((f-n) d)
    n, fa, dist = 0.1, 100.0, 2.0
    z_ndc = (fa + n) / (fa - n) - 2 * fa * n / ((fa - n) * dist)
    assert f.depth[31, 31] == pytest.approx(0.5 * z_ndc + 0.5, abs=1e-12)
    assert f.linear_depth[31, 31] == pytest.approx(2.0, abs=1e-12)
    # corners miss the sphere
    assert not f.coverage[0, 0] and f.depth[0, 0] == 1.0 and f.triangle_id[0, 0] == -1


def test_analytic_normals_exact_under_nonuniform_scale():
    # an ellipsoid and a unit sphere under world = diag(radii) are the same surface with the same exact normals
    radii = (1.5, 0.7, 1.0)
    cam = s.Camera(eye=(0.4, 0.9, 4.0))
    e1 = s.BasicEffect(lighting_enabled=True)
    e2 = s.BasicEffect(lighting_enabled=True)
    e2.world = np.diag([*radii, 1.0])
    a = render_analytic(analytic_ellipsoid((0, 0, 0), radii), e1, SIZE, camera=cam)
    b = render_analytic(analytic_sphere((0, 0, 0), 1.0), e2, SIZE, camera=cam)
    assert np.array_equal(a.coverage, b.coverage) and a.coverage.sum() > 500
    assert np.allclose(a.normals[a.coverage], b.normals[b.coverage], atol=1e-12)
    # hand check: normal at the hit = grad((x/r)^2) normalised, from the view-space hit position
    P = a.position[a.coverage]
    world = np.c_[P, np.ones(len(P))] @ np.linalg.inv(cam.view)
    g = world[:, :3] / np.square(radii)
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    n_view = g @ cam.view[:3, :3]
    assert np.allclose(a.normals[a.coverage], n_view, atol=1e-10)
    assert np.allclose(np.sum(np.square(world[:, :3] / radii), axis=1), 1.0, atol=1e-10)


def test_plane_point_light_attenuation():
    # plane z = 0 facing +Z; point light at height d over the foot point F; eye straight above F
    F = np.array([0.3, -0.2, 0.0])
    dist = 1.7
    k = (0.4, 0.3, 0.2)
    e = s.BasicEffect(lighting_enabled=True, specular_power=8.0)
    e.directional_light0.enabled = False
    e.diffuse_color = (0.5, 0.6, 0.7)
    e.specular_color = (0.3, 0.3, 0.3)
    e.ambient_light_color = (0.0, 0.0, 0.0)
    e.point_lights.append(s.PointLight(position=tuple(F + [0, 0, dist]), attenuation=k,
                                       diffuse_color=(1.0, 0.9, 0.8), specular_color=(0.5, 0.5, 0.5),
                                       ambient_color=(0.2, 0.2, 0.2)))
    size = (63, 63)
    cam = s.Camera(eye=tuple(F + [0, 0, 4.0]), target=tuple(F), fov_y=60.0)
    f = render_analytic(analytic_plane((0, 0, 0), (0, 0, 1)), e, size, camera=cam)
    att = 1.0 / (k[0] + k[1] * dist + k[2] * dist ** 2)
    Md, Ms = np.array([0.5, 0.6, 0.7]), np.array([0.3, 0.3, 0.3])
    expected = att * (np.array([0.2] * 3) * Md + np.array([1.0, 0.9, 0.8]) * Md + np.array([0.5] * 3) * Ms)
    assert np.allclose(f.rgba[31, 31, :3], expected, rtol=1e-12)
    # every pixel: on the plane, and the diffuse+ambient term from the geometry by hand (no specular)
    e.specular_color = (0, 0, 0)
    f = render_analytic(analytic_plane((0, 0, 0), (0, 0, 1)), e, size, camera=cam)
    assert f.coverage.all()
    world = np.c_[f.position.reshape(-1, 3), np.ones(63 * 63)] @ np.linalg.inv(cam.view)
    assert np.allclose(world[:, 2], 0.0, atol=1e-12)
    S = F + [0, 0, dist]
    r = np.linalg.norm(S - world[:, :3], axis=1)
    att_r = 1.0 / (k[0] + k[1] * r + k[2] * r * r)
    cos = dist / r
    exp_rgb = att_r[:, None] * (0.2 * Md + cos[:, None] * np.array([1.0, 0.9, 0.8]) * Md)
    assert np.allclose(f.rgba.reshape(-1, 4)[:, :3], exp_rgb, rtol=1e-10)


def test_spot_outside_cone_is_global_ambient_only():
    # spot ambient is scaled by att * spot too: outside the cone only M_e + A (x) M_a remains
    e = s.BasicEffect(lighting_enabled=True)
    e.directional_light0.enabled = False
    e.emissive_color = (0.05, 0.0, 0.0)
    e.diffuse_color = (0.5, 0.5, 0.5)
    e.ambient_light_color = (0.2, 0.1, 0.0)
    spot = s.SpotLight(position=(0, 0, 2), direction=(0, 0, -1), cutoff=10.0, exponent=3.0,
                       ambient_color=(0.7, 0.7, 0.7), diffuse_color=(1, 1, 1), specular_color=(0, 0, 0))
    e.spot_lights.append(spot)
    size = (63, 63)
    cam = s.Camera(eye=(0, 0, 3))
    f = render_analytic(analytic_plane((0, 0, 0), (0, 0, 1)), e, size, camera=cam)
    ambient_only = np.array([0.05, 0.0, 0.0]) + np.array([0.2, 0.1, 0.0]) * 0.5
    corner = f.rgba[2, 2, :3]   # far outside a 10 deg cone seen from 2 units
    assert np.array_equal(corner, ambient_only)
    # on the axis: spot = cos(0)^3 = 1, att = 1, N.L = 1
    centre = f.rgba[31, 31, :3]
    assert np.allclose(centre, ambient_only + 0.7 * 0.5 + 1.0 * 0.5, rtol=1e-12)
    # inside the cone off axis: c^exponent, by hand from the hit point
    world = np.append(f.position[31, 33], 1.0) @ np.linalg.inv(cam.view)
    toL = np.array([0, 0, 2.0]) - world[:3]
    c = toL[2] / np.linalg.norm(toL)          # cos of the angle to the axis (0, 0, -1)
    assert c > math.cos(math.radians(10.0))
    exp_rgb = ambient_only + c ** 3 * (0.7 * 0.5 + c * 0.5)
    assert np.allclose(f.rgba[31, 33, :3], exp_rgb, rtol=1e-12)


@pytest.mark.parametrize("mode", ["linear", "exp", "exp2"])
def test_fog_factor_at_known_depth(mode):
    D, start, end, dens = 3.0, 1.0, 5.0, 0.35
    e = s.BasicEffect(fog_enabled=True, fog_mode=mode, fog_start=start, fog_end=end, fog_density=dens,
                      fog_color=(0.2, 0.4, 0.6), diffuse_color=(0.9, 0.5, 0.1))
    size = (63, 63)
    f = render_analytic(analytic_plane((0, 0, 0), (0, 0, 1)), e, size, camera=s.Camera(eye=(0, 0, D)))
    vis = {"linear": (end - D) / (end - start), "exp": math.exp(-dens * D), "exp2": math.exp(-(dens * D) ** 2)}[mode]
    expected = np.array([0.2, 0.4, 0.6]) * (1 - vis) + np.array([0.9, 0.5, 0.1]) * vis
    assert np.allclose(f.rgba[31, 31, :3], expected, rtol=1e-12)
    assert f.rgba[31, 31, 3] == 1.0


def test_unlit_flat_colours_exact_and_quantised():
    # unlit colour = (diffuse + emissive) * vertex colour, flat takes the FIRST vertex, RGBA8 bit-exact
    cols = np.array([[1.0, 0.5, 0.25, 0.75], [0.0, 1.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]])
    m = s.Mesh(np.array([[-0.9, -0.9, 0.0], [0.9, -0.9, 0.0], [0.0, 0.9, 0.0]]), np.array([[0, 1, 2]]), colors=cols)
    e = s.BasicEffect(vertex_color_enabled=True, shading="flat", diffuse_color=(0.4, 0.6, 0.8),
                      emissive_color=(0.2, 0.2, 0.0), alpha=0.5)
    ref = render_reference(m, e, SIZE, dtype="u1", clear_color=(0, 0, 0, 0))
    want = np.array([0.6 * 1.0, 0.8 * 0.5, 0.8 * 0.25, 0.5 * 0.75])  # vertex colours dyadic: exact in float32
    assert ref.coverage.sum() > 1000
    assert np.allclose(ref.rgba[ref.coverage], want, rtol=0, atol=1e-15)
    assert np.all(ref.to_uint8()[ref.coverage] == np.floor(want * 255 + 0.5).astype(np.uint8))
    assert np.all(ref.rgba[~ref.coverage] == 0.0)


def test_perspective_correct_interpolation():
    # colours = a linear function of the world position: at every pixel the interpolated colour
    # must equal that function at the ray/plane hit (computed here by hand), not the screen-linear blend
    pos = np.array([[-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -6.0], [-1.0, 0.0, -6.0]])
    def fcol(p):
        return np.c_[(p[:, 0] + 1) / 2, (p[:, 2] + 6) / 7, np.full(len(p), 0.5), np.ones(len(p))]

    m = s.Mesh(pos, np.array([[0, 1, 2], [0, 2, 3]]), colors=fcol(pos))
    e = s.BasicEffect(vertex_color_enabled=True)
    cam = s.Camera(eye=(0.0, 1.0, 2.0), target=(0.0, 0.0, -2.0))
    ref = render_reference(m, e, SIZE, camera=cam)
    ys, xs = np.nonzero(ref.coverage)
    assert len(ys) > 800
    # by hand: window positions of the corners, for the screen-linear blend a renderer without
    # perspective correction would produce
    clip = np.c_[pos, np.ones(4)] @ cam.view @ cam.projection_for(1.0)
    win = (clip[:, :2] / clip[:, 3:] + 1.0) * 32.0
    got, want, affine = [], [], []
    for y, x in zip(ys[::7], xs[::7], strict=True):
        o, d = centre_ray(cam, SIZE, x + 0.5, y + 0.5)
        t = -o[1] / d[1]
        hit = o + t * d
        want.append(fcol(hit[None])[0])
        got.append(ref.rgba[y, x])
        tri = m.indices[ref.triangle_id[y, x]]
        a, b, c = win[tri]
        p = np.array([x + 0.5, SIZE[1] - y - 0.5])
        T = np.array([b - a, c - a]).T
        l1, l2 = np.linalg.solve(T, p - a)
        affine.append((1 - l1 - l2) * fcol(pos[tri[:1]])[0] + l1 * fcol(pos[tri[1:2]])[0] + l2 * fcol(pos[tri[2:]])[0])
    assert np.allclose(got, want, atol=1e-9)
    # the screen-linear blend is far off: the test can tell the difference
    assert np.max(np.abs(np.array(affine) - np.array(want))) > 0.05


def _grid_triangles(W: int, H: int) -> s.Mesh:
    """Triangles whose vertices sit on pixel centres (every edge runs through pixel centres): ties everywhere."""
    xs = np.array([8.5, 20.5, 33.5, 47.5])
    ys = np.array([6.5, 18.5, 31.5, 50.5])
    gx, gy = np.meshgrid(xs, ys)
    pts = np.c_[gx.ravel() / W * 2 - 1, gy.ravel() / H * 2 - 1, np.zeros(gx.size)]
    idx = []
    for j in range(3):
        for i in range(3):
            a, b, c, d = j * 4 + i, j * 4 + i + 1, (j + 1) * 4 + i + 1, (j + 1) * 4 + i
            idx += [(a, b, c), (a, c, d)] if (i + j) % 2 else [(a, b, d), (b, c, d)]
    return s.Mesh(pts, np.array(idx))


def test_fill_rule_shared_edges_exactly_once(make_renderer):
    W, H = SIZE
    m = _grid_triangles(W, H)
    e = s.BasicEffect()
    count = np.zeros((H, W), dtype=int)
    for t in range(m.n_triangles):
        one = s.Mesh(m.positions, m.indices[t:t + 1])
        count += render_reference(one, e, SIZE).coverage
    # NDC y = gy/H*2-1 lands on framebuffer row coordinate H - gy (row 0 = image top): the grid
    # spans x in [8.5, 47.5), rows in [H-50.5, H-6.5); left edges and the edge at the smaller
    # framebuffer row are in, right edges and the larger-row edge out
    cols = (np.arange(W) + 0.5 >= 8.5) & (np.arange(W) + 0.5 < 47.5)
    rows = (np.arange(H) + 0.5 >= H - 50.5) & (np.arange(H) + 0.5 < H - 6.5)
    want = rows[:, None] & cols[None, :]
    assert np.array_equal(count, want.astype(int))
    whole = render_reference(m, e, SIZE)
    assert np.array_equal(whole.coverage, want)
    # and llvmpipe agrees, pixel for pixel, on every tie
    gpu = make_renderer(SIZE).render(m, e, clear_color=(0, 0, 0, 0)).rgba[..., 3] > 0
    assert np.array_equal(gpu, want)


def test_depth_test_order_and_ties():
    near = s.plane(1.5)
    far = s.plane(1.5)
    e_near = s.BasicEffect(diffuse_color=(1, 0, 0))
    e_far = s.BasicEffect(diffuse_color=(0, 1, 0))
    e_far.world = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0.3, 0.2, -0.5, 1.0]])
    cam = s.Camera(eye=(0, 0, 3))
    for pairs in ([(near, e_near), (far, e_far)], [(far, e_far), (near, e_near)]):
        f = render_reference(pairs, size=SIZE, camera=cam)
        assert np.all(f.rgba[32, 30, :3] == [1, 0, 0])     # overlap: the nearer plane wins in any order
    # equal depth: the earlier draw wins (LESS)
    e_a, e_b = s.BasicEffect(diffuse_color=(1, 0, 0)), s.BasicEffect(diffuse_color=(0, 0, 1))
    f = render_reference([(near, e_a), (near, e_b)], size=SIZE, camera=cam)
    cov = f.coverage
    assert cov.sum() > 400 and np.allclose(f.rgba[cov][:, :3], [1, 0, 0], atol=1e-15) and np.all(f.draw_id[cov] == 0)
    assert set(np.unique(f.triangle_id[cov])) == {0, 1}


def test_interior_mask():
    ids = -np.ones((6, 6), dtype=int)
    ids[1:5, 1:5] = 3
    ids[1:5, 4] = 4
    m = interior_mask(ids)
    assert m.sum() == 2 and m[2, 2] and m[3, 2]


def test_near_plane_clipping_reference_exact():
    # a floor running from behind the eye to far in front, seen steeply from above with a far-out near
    # plane: the near plane cuts a visible hole in it.  Coverage must be exactly the pixels whose ray
    # hits the floor triangle at a view depth >= near (by hand), and the colour of every pixel the
    # linear colour function at the hit point (attributes linear in clip space)
    pos = np.array([[-3.0, -0.5, 4.0], [3.0, -0.5, 4.0], [0.0, -0.5, -8.0]])
    def fcol(p):
        return np.c_[(p[:, 0] + 3) / 6, (p[:, 2] + 8) / 12, np.full(len(p), 0.25), np.ones(len(p))]

    m = s.Mesh(pos, np.array([[0, 1, 2]]), colors=fcol(pos))
    near = 0.9
    cam = s.Camera(eye=(0, 0, 1.0), target=(0, -0.6, 0), near=near, far=50.0)
    ref = render_reference(m, s.BasicEffect(vertex_color_enabled=True), SIZE, camera=cam)
    assert np.all(ref.depth[ref.coverage] >= 0.0) and np.all(ref.depth[ref.coverage] <= 1.0)
    fwd = np.array([0.0, -0.6, -1.0]) / np.linalg.norm([0.0, -0.6, -1.0])
    # every pixel centre's world ray, by hand (vectorised centre_ray)
    w, h = SIZE
    yy, xx = np.mgrid[0:h, 0:w]
    ndc = np.stack([2.0 * (xx + 0.5) / w - 1.0, 1.0 - 2.0 * (yy + 0.5) / h], -1).reshape(-1, 2)
    inv = np.linalg.inv(cam.view @ cam.projection_for(w / h))
    a = np.c_[ndc, -np.ones(len(ndc)), np.ones(len(ndc))] @ inv
    b = np.c_[ndc, np.ones(len(ndc)), np.ones(len(ndc))] @ inv
    o, d = a[:, :3] / a[:, 3:], b[:, :3] / b[:, 3:] - a[:, :3] / a[:, 3:]
    with np.errstate(divide="ignore", invalid="ignore"):
        hit = o + ((-0.5 - o[:, 1]) / d[:, 1])[:, None] * d
    t2 = pos[:, [0, 2]]
    q = hit[:, [0, 2]]
    sg = np.stack([(t2[(k + 1) % 3, 0] - t2[k, 0]) * (q[:, 1] - t2[k, 1])
                   - (t2[(k + 1) % 3, 1] - t2[k, 1]) * (q[:, 0] - t2[k, 0]) for k in range(3)], 1)
    inside = (d[:, 1] < 0) & (np.all(sg > 0, axis=1) | np.all(sg < 0, axis=1))
    view_depth = (hit - np.array([0.0, 0.0, 1.0])) @ fwd
    want = (inside & (view_depth >= near)).reshape(h, w)
    cut = int((inside & (view_depth < near)).sum())
    assert cut > 200                                        # the near plane really removes part of the floor
    assert int((want != ref.coverage).sum()) <= 3, int((want != ref.coverage).sum())   # boundary centres only
    ys, xs = np.nonzero(ref.coverage)
    for y, x in zip(ys[::11], xs[::11], strict=True):
        o, d = centre_ray(cam, SIZE, x + 0.5, y + 0.5)
        hit = o + (-0.5 - o[1]) / d[1] * d
        assert np.allclose(ref.rgba[y, x], fcol(hit[None])[0], atol=1e-9)


def test_reference_validates_like_renderer():
    e = s.BasicEffect(lighting_enabled=True)
    with pytest.raises(s.InvalidArgumentError, match="normals"):
        render_reference(s.Mesh(np.eye(3), np.array([[0, 1, 2]])), e, SIZE)
    e.world = np.diag([1.0, 0.0, 1.0, 1.0])
    with pytest.raises(s.InvalidArgumentError, match="singular"):
        render_reference(s.uv_sphere(4, 8), e, SIZE)
    with pytest.raises(s.InvalidArgumentError, match="dtype"):
        render_reference(s.uv_sphere(4, 8), s.BasicEffect(), SIZE, dtype="f8")
    with pytest.raises(s.InvalidArgumentError, match="vertex colours"):
        render_reference(s.uv_sphere(4, 8), s.BasicEffect(vertex_color_enabled=True), SIZE)
    with pytest.raises(s.InvalidArgumentError, match="not both"):
        render_reference([(s.uv_sphere(4, 8), s.BasicEffect())], s.BasicEffect(), SIZE)
    with pytest.raises(s.InvalidArgumentError, match="size"):
        render_reference(s.uv_sphere(4, 8), s.BasicEffect())
    with pytest.raises(s.InvalidArgumentError, match="singular"):
        e2 = s.BasicEffect(lighting_enabled=True)
        e2.world = np.diag([1.0, 1.0, 0.0, 1.0])
        render_analytic(analytic_sphere(), e2, SIZE)


def test_output_clamps_per_dtype():
    e = s.BasicEffect(lighting_enabled=True, shading="phong")
    e.ambient_light_color = (1e5, 2.0, 0.5)
    m = s.uv_sphere(6, 12)
    cam = s.Camera(eye=(0, 0, 3))
    u1 = render_reference(m, e, (32, 32), camera=cam, dtype="u1")
    f2 = render_reference(m, e, (32, 32), camera=cam, dtype="f2")
    f4 = render_reference(m, e, (32, 32), camera=cam, dtype="f4")
    cov = f4.coverage
    assert f4.rgba[cov][:, 0].min() >= 1e5 and f4.rgba[cov][:, 1].min() >= 2.0
    assert np.all(f2.rgba[cov][:, 0] == HALF_MAX) and np.array_equal(f2.rgba[cov][:, 1], f4.rgba[cov][:, 1])
    assert np.all(u1.rgba[cov][:, :2] == 1.0) and u1.rgba.max() <= 1.0


def test_reference_speed_256_2k_triangles():
    m = s.uv_sphere(32, 32)     # 1984 triangles
    assert m.n_triangles >= 1900
    e = s.BasicEffect(lighting_enabled=True, shading="phong")
    e.point_lights.append(s.PointLight(position=(1, 1, 2), attenuation=(1, 0.1, 0.05)))
    e.spot_lights.append(s.SpotLight(position=(0, 1, 3), direction=(0, -0.3, -1), cutoff=30, inner_cutoff=20))
    t0 = time.perf_counter()
    f = render_reference(m, e, (256, 256), camera=s.Camera(eye=(0, 0, 2.6)))
    dt = time.perf_counter() - t0
    print(f"reference 256x256, {m.n_triangles} triangles, phong: {dt:.2f} s")
    assert f.coverage.mean() > 0.5
    assert dt < 3.0


# ============================================================================= GPU against the reference

MESH = s.uv_sphere(12, 24)
CAMERA = dict(eye=(0.3, 0.4, 3.2))


def _matrix_effect(shading: str, light: str, model: str) -> s.BasicEffect:
    e = s.BasicEffect(lighting_enabled=True, shading=shading, specular_model=model)
    e.ambient_light_color = (0.05, 0.1, 0.15)
    e.diffuse_color = (0.8, 0.6, 0.4)
    e.emissive_color = (0.02, 0.01, 0.0)
    e.specular_power = 20.0
    if light == "dir":
        e.directional_light0.direction = (-0.4, -0.5, -1.0)
        e.directional_light0.specular_color = (1.0, 1.0, 1.0)
        e.directional_light0.ambient_color = (0.1, 0.1, 0.1)
    else:
        e.directional_light0.enabled = False
        if light == "point":
            e.point_lights.append(s.PointLight(position=(1.0, 1.2, 2.0), attenuation=(0.5, 0.2, 0.1),
                                               ambient_color=(0.1, 0.1, 0.1)))
        else:
            # smooth inner cone: the cone edge is continuous, so no pixel sits on a float32 knife edge
            e.spot_lights.append(s.SpotLight(position=(0.5, 1.5, 2.5), direction=(-0.2, -0.5, -1.0), cutoff=30.0,
                                             inner_cutoff=15.0, exponent=4.0, attenuation=(1.0, 0.1, 0.0),
                                             ambient_color=(0.1, 0.05, 0.0)))
    return e


@pytest.mark.parametrize("dtype", ["u1", "f2", "f4"])
@pytest.mark.parametrize("model", ["blinn", "phong"])
@pytest.mark.parametrize("light", ["dir", "point", "spot"])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.gl
def test_gpu_matches_reference(make_renderer, shading, light, model, dtype):
    r = make_renderer(SIZE, dtype=dtype)
    cam = s.Camera(**CAMERA)
    e = _matrix_effect(shading, light, model)
    f = r.render(MESH, e, camera=cam, clear_color=(0, 0, 0, 1), with_depth=True)
    ref = render_reference(MESH, e, SIZE, camera=cam, clear_color=(0, 0, 0, 1), dtype=dtype)
    compare_to_reference(f, gpu_depth(f), ref, dtype, f"{shading}/{light}/{model}/{dtype}")
    # the variant really is the one under test
    d = e.defines(TargetFormat(dtype))
    assert d["FLAT_SHADING"] == (shading == "flat") and d["PER_PIXEL_LIGHTING"] == (shading == "phong")
    assert d["SPECULAR_BLINN"] == (model == "blinn")


def _vc_mesh() -> s.Mesh:
    m = s.uv_sphere(10, 20)
    rng = np.random.default_rng(1)
    col = np.c_[rng.uniform(0.2, 1.0, (m.n_vertices, 3)), rng.uniform(0.5, 1.0, (m.n_vertices, 1))]
    return m.with_colors(col)


def _scenario(name: str):
    """(mesh or list of pairs, effect or None, camera or None) for the feature scenarios below."""
    m = _vc_mesh()
    e = s.BasicEffect(lighting_enabled=True, shading="gouraud")
    if name.startswith("vertex_color"):
        _, mode, shading = name.split(":")
        e = s.BasicEffect(lighting_enabled=True, shading=shading, vertex_color_enabled=True)
        e.material.ambient_color = None if mode == "1" else (0.3, 0.2, 0.1)
        e.ambient_light_color = (0.2, 0.2, 0.2)
        e.directional_light0.direction = (1, -1, -1)
        e.directional_light0.specular_color = (0.5, 0.5, 0.5)
        assert e.defines()["VERTEX_COLOR_ENABLED"] == int(mode)
    elif name.startswith("unlit"):
        e = s.BasicEffect(vertex_color_enabled=True, shading=name.split(":")[1], emissive_color=(0.1, 0, 0),
                          diffuse_color=(0.5, 0.8, 1.0), alpha=0.7)
    elif name.startswith("fog"):
        e = s.BasicEffect(lighting_enabled=True, shading="gouraud", fog_enabled=True, fog_mode=name.split(":")[1],
                          fog_start=2.0, fog_end=4.0, fog_density=0.4, fog_color=(0.3, 0.4, 0.5))
    elif name.startswith("viewer"):
        e = s.BasicEffect(lighting_enabled=True, shading="phong", local_viewer=name.endswith("local"))
        e.directional_light0.direction = (0.3, -0.2, -1)
        e.directional_light0.specular_color = (1, 1, 1)
    elif name == "default_rig_nonuniform_world":
        e = s.BasicEffect(shading="phong")
        e.enable_default_lighting()
        e.world = np.diag([1.5, 0.6, 1.0, 1.0])
    elif name == "mirrored_world":
        e = s.BasicEffect(shading="phong", lighting_enabled=True)
        e.world = np.diag([-1.0, 1.0, 1.0, 1.0])
        e.point_lights.append(s.PointLight(position=(1, 1, 2)))
    elif name == "two_draws":
        e1 = s.BasicEffect(lighting_enabled=True, shading="phong")
        e2 = s.BasicEffect(lighting_enabled=True, shading="flat", diffuse_color=(1, 0.2, 0.2))
        e2.world = np.array([[0.7, 0, 0, 0], [0, 0.7, 0, 0], [0, 0, 0.7, 0], [0.6, 0.2, 0.4, 1]])
        return [(m, e1), (s.cube(), e2)], None, None
    elif name.startswith("power"):
        p = float(name.split(":")[1])
        e = s.BasicEffect(lighting_enabled=True, shading="phong", specular_power=p)
        e.directional_light0.direction = (-0.2, -0.3, -1)
        e.directional_light0.specular_color = (0.5, 0.5, 0.5)
    elif name.startswith("normals_scaled"):
        k = float(name.split(":")[1])
        m = m.with_normals(m.normals.astype(np.float64) * k)     # 1e-20, 1e20 and 0 (zero normals)
        e = s.BasicEffect(lighting_enabled=True, shading=name.split(":")[2], ambient_light_color=(0.2, 0.2, 0.2))
        e.directional_light0.specular_color = (1, 1, 1)
        # not the default (0, -1, 0): that puts the sphere's equator ring exactly on the terminator, where
        # the [N.L > 0] specular step flips on float32 noise in either implementation
        e.directional_light0.direction = (0.3, -1.0, -0.4)
    elif name == "degenerate_faces_flat":
        idx = m.indices.copy()
        idx[::3, 2] = idx[::3, 1]
        m = s.Mesh(m.positions, idx, normals=m.normals)
        e = s.BasicEffect(lighting_enabled=True, shading="flat", ambient_light_color=(0.2, 0.2, 0.2))
    elif name.startswith("spot_cutoff"):
        e = s.BasicEffect(lighting_enabled=True, shading="gouraud")
        e.directional_light0.enabled = False
        e.spot_lights.append(s.SpotLight(position=(0, 0, 3), direction=(0, -0.1, -1),
                                         cutoff=float(name.split(":")[1]), exponent=1.0))
    elif name == "far_from_origin_world":
        # the world matrix carries the offset: world @ view is folded in float64, so float32 stays exact
        off = np.array([1e4, -2e4, 5e3])
        e = s.BasicEffect(lighting_enabled=True, shading="phong")
        e.world = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [*off, 1.0]])
        e.point_lights.append(s.PointLight(position=tuple(off + [1, 1, 2])))
        return m, e, s.Camera(eye=tuple(off + [0, 0.5, 3]), target=tuple(off))
    elif name == "orthographic":
        e = s.BasicEffect(lighting_enabled=True, shading="phong")
        e.directional_light0.specular_color = (1, 1, 1)
        return m, e, s.Camera(eye=(0, 0.5, 3), ortho_height=3.0)
    elif name == "light_on_surface_and_spot_cones":
        e = s.BasicEffect(lighting_enabled=True, shading="gouraud")
        e.directional_light0.enabled = False
        e.point_lights.append(s.PointLight(position=tuple(m.positions[40]), attenuation=(1, 1, 1)))
        e.spot_lights.append(s.SpotLight(position=(0, 0, 3), direction=(0, 0, -1), cutoff=180.0))
        e.spot_lights.append(s.SpotLight(position=(0, 2, 0), direction=(0, -1, 0), cutoff=90.0, exponent=2.0,
                                         diffuse_color=(0.3, 0.2, 0.1)))
    return m, e, None


SCENARIOS = ["vertex_color:1:flat", "vertex_color:1:gouraud", "vertex_color:1:phong",
             "vertex_color:2:gouraud", "vertex_color:2:phong",
             "unlit:flat", "unlit:gouraud", "fog:linear", "fog:exp", "fog:exp2",
             "viewer:local", "viewer:infinite", "default_rig_nonuniform_world", "mirrored_world",
             "two_draws", "power:0", "power:0.001", "power:128", "power:10000", "light_on_surface_and_spot_cones",
             "normals_scaled:1e-20:phong", "normals_scaled:1e20:gouraud", "normals_scaled:0:phong",
             "normals_scaled:0:gouraud", "degenerate_faces_flat", "spot_cutoff:0", "spot_cutoff:5",
             "spot_cutoff:90", "far_from_origin_world", "orthographic"]


@pytest.mark.parametrize("name", SCENARIOS)
@pytest.mark.gl
def test_gpu_matches_reference_features(make_renderer, name):
    r = make_renderer(SIZE, dtype="f4")
    mesh, e, cam = _scenario(name)
    cam = cam or s.Camera(eye=(0, 0.5, 3))
    if e is None:
        f = r.render(mesh, camera=cam, with_depth=True)
        ref = render_reference(mesh, size=SIZE, camera=cam)
    else:
        f = r.render(mesh, e, camera=cam, with_depth=True)
        ref = render_reference(mesh, e, SIZE, camera=cam)
    assert np.isfinite(f.rgba).all()
    effects = [e] if e is not None else [pe for _, pe in mesh]
    power = max(x.specular_power for x in effects)
    compare_to_reference(f, gpu_depth(f), ref, "f4", name, power)


@pytest.mark.parametrize("hdr", [False, True])
@pytest.mark.gl
def test_gpu_matches_reference_hdr_gouraud(make_renderer, hdr):
    # many lights summing past 1: per-vertex colours are clamped before interpolation unless hdr
    r = make_renderer(SIZE, dtype="f4", hdr=hdr)
    m = _vc_mesh()
    e = s.BasicEffect(lighting_enabled=True, shading="gouraud")
    e.enable_default_lighting()
    e.ambient_light_color = (0.8, 0.8, 0.8)
    for k in range(3):
        e.point_lights.append(s.PointLight(position=(k - 1.0, 1.0, 2.0)))
    cam = s.Camera(eye=(0, 0.5, 3))
    f = r.render(m, e, camera=cam, with_depth=True)
    ref = render_reference(m, e, SIZE, camera=cam, hdr=hdr)
    compare_to_reference(f, gpu_depth(f), ref, "f4", f"hdr={hdr}")
    cov = ref.coverage
    if hdr:
        assert ref.rgba[cov][:, :3].max() > 2.0
    else:
        assert ref.rgba[cov][:, :3].max() <= 1.0 + 1e-12


@pytest.mark.gl
def test_gpu_near_plane_clipping(make_renderer):
    # a lit floor from behind the eye to the distance, and a vertex-coloured triangle crossing the near plane
    r = make_renderer(SIZE, dtype="f4")
    floor = s.plane(6.0, 3)
    e = s.BasicEffect(lighting_enabled=True, shading="phong")
    # XY plane -> XZ floor at y = -0.5
    e.world = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, -0.5, 0, 1.0]])
    e.point_lights.append(s.PointLight(position=(0.2, 0.3, 0.4), attenuation=(0.2, 0.5, 0.5)))
    cam = s.Camera(eye=(0, 0, 1.2), target=(0, -0.3, 0), near=0.5)
    f = r.render(floor, e, camera=cam, with_depth=True)
    ref = render_reference(floor, e, SIZE, camera=cam)
    # the floor really crosses the near plane
    wv = e.world @ cam.view          # the camera is the frame's view (the effect keeps its own)
    z = (np.c_[floor.positions, np.ones(floor.n_vertices)] @ wv)[:, 2]
    assert z.max() > -0.5 > z.min()
    compare_to_reference(f, gpu_depth(f), ref, "f4", "near-clip floor")

    tri = s.Mesh(np.array([[-1.0, -1.0, 0.45], [1.0, -0.5, -3.0], [0.2, 1.0, 2.0]]), np.array([[0, 1, 2]]),
                 colors=np.array([[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1.0]]))
    e2 = s.BasicEffect(vertex_color_enabled=True)
    cam2 = s.Camera(eye=(0, 0, 1), near=0.5, far=10)
    f = r.render(tri, e2, camera=cam2, with_depth=True)
    ref = render_reference(tri, e2, SIZE, camera=cam2)
    compare_to_reference(f, gpu_depth(f), ref, "f4", "near-clip triangle")


@pytest.mark.gl
def test_gpu_coverage_fill_rule(make_renderer):
    # ties on every edge: the GPU's and the reference's coverage agree exactly, triangle by triangle
    r = make_renderer(SIZE, dtype="f4")
    m = _grid_triangles(*SIZE)
    e = s.BasicEffect()
    for t in range(m.n_triangles):
        one = s.Mesh(m.positions, m.indices[t:t + 1])
        f = r.render(one, e, with_depth=True)
        assert np.array_equal(gpu_depth(f) < 1.0, render_reference(one, e, SIZE).coverage), f"triangle {t}"
    rng = np.random.default_rng(7)
    for _ in range(20):
        pts = np.c_[rng.uniform(-1.0, 1.0, (3, 2)), rng.uniform(-0.5, 0.5, 3)]
        one = s.Mesh(pts, np.array([[0, 1, 2]]))
        f = r.render(one, e, with_depth=True)
        ref = render_reference(one, e, SIZE)
        assert np.array_equal(gpu_depth(f) < 1.0, ref.coverage)
        assert np.allclose(gpu_depth(f)[ref.coverage], ref.depth[ref.coverage], atol=2e-7)


@pytest.mark.gl
def test_gpu_depth_matches_reference(make_renderer):
    # Frame.depth / Frame.linear_depth against the reference's window depth and view depth
    r = make_renderer(SIZE, dtype="f4")
    cam = s.Camera(**CAMERA)
    e = _matrix_effect("phong", "dir", "blinn")
    f = r.render(MESH, e, camera=cam, with_depth=True)
    ref = render_reference(MESH, e, SIZE, camera=cam)
    d = gpu_depth(f)
    assert np.array_equal(d < 1.0, ref.coverage)
    both = ref.coverage
    # 24-bit depth buffer: 2**-24 quantisation plus float32 interpolation
    assert np.abs(d[both] - ref.depth[both]).max() < 1e-6
    assert np.all(ref.depth[~both] == 1.0) and np.all(d[~both] == 1.0)
    assert np.allclose(f.linear_depth[both], ref.linear_depth[both], rtol=1e-4)


# ============================================================================= model error against the exact surface

def _conv_effect(shading: str) -> s.BasicEffect:
    # colours stay below 1, so per-vertex clamping does not mix into the model error
    e = s.BasicEffect(lighting_enabled=True, shading=shading, specular_power=32.0, diffuse_color=(0.5, 0.4, 0.3))
    e.directional_light0.direction = (-0.5, -0.6, -1.0)
    e.directional_light0.specular_color = (0.4, 0.4, 0.4)
    e.ambient_light_color = (0.1, 0.1, 0.1)
    return e


def _both_interior(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    m = a & b
    out = m.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out &= np.roll(np.roll(m, dy, 0), dx, 1)
    return out


def _rmse(img: np.ndarray, exact, mask: np.ndarray) -> float:
    return float(np.sqrt(np.mean((img[..., :3] - exact.rgba[..., :3])[mask] ** 2)))


@pytest.mark.gl
def test_phong_converges_to_analytic_sphere(make_renderer):
    r = make_renderer(SIZE, dtype="f4")
    cam = s.Camera(eye=(0, 0.8, 3.2))
    exact = render_analytic(analytic_sphere((0, 0, 0), 1.0), _conv_effect("phong"), SIZE, camera=cam)
    errs, ref_errs = [], []
    for tess in [(6, 12), (12, 24), (24, 48), (48, 96)]:
        m = s.uv_sphere(*tess)
        f = r.render(m, _conv_effect("phong"), camera=cam, with_depth=True)
        ref = render_reference(m, _conv_effect("phong"), SIZE, camera=cam)
        mask = _both_interior(gpu_depth(f) < 1.0, exact.coverage)
        errs.append(_rmse(f.rgba.astype(np.float64), exact, mask))
        ref_errs.append(_rmse(ref.rgba, exact, mask))
    print("phong RMSE vs analytic sphere (gpu, reference):", list(zip(errs, ref_errs, strict=True)))
    assert all(a > b for a, b in pairwise(errs)), errs
    assert all(a > b for a, b in pairwise(ref_errs)), ref_errs
    # second order: halving the edge length divides the error by more than 2.5
    assert all(a / b > 2.5 for a, b in pairwise(errs)), errs
    assert errs[-1] < 1e-3


@pytest.mark.parametrize("tess", [(12, 24), (24, 48)])
@pytest.mark.gl
def test_flat_worse_than_gouraud_worse_than_phong(make_renderer, tess):
    r = make_renderer(SIZE, dtype="f4")
    cam = s.Camera(eye=(0, 0.8, 3.2))
    exact = render_analytic(analytic_sphere((0, 0, 0), 1.0), _conv_effect("phong"), SIZE, camera=cam)
    m = s.uv_sphere(*tess)
    err = {}
    mask = None
    for shading in ("flat", "gouraud", "phong"):
        f = r.render(m, _conv_effect(shading), camera=cam, with_depth=True)
        if mask is None:
            mask = _both_interior(gpu_depth(f) < 1.0, exact.coverage)
        err[shading] = _rmse(f.rgba.astype(np.float64), exact, mask)
    print(tess, err)
    assert err["flat"] > 1.3 * err["gouraud"] > 1.3 * 1.3 * err["phong"], err


@pytest.mark.gl
def test_analytic_box_and_bounded_plane_match_meshes(make_renderer):
    # a cube (flat faces) and the bounded plane: tessellation is exact, so GPU and analytic agree to float32
    r = make_renderer(SIZE, dtype="f4")
    cam = s.Camera(eye=(2.0, 1.5, 3.0))
    e = s.BasicEffect(lighting_enabled=True, shading="phong")
    # (not in the plane of a face: a grazing light leaves float32 noise of ~1e-5 in N.L)
    e.point_lights.append(s.PointLight(position=(1.5, 2.0, 1.3), attenuation=(0.5, 0.2, 0.05)))
    f = r.render(s.cube(), e, camera=cam, with_depth=True)
    exact = render_analytic(analytic_box((0, 0, 0), (1, 1, 1)), e, SIZE, camera=cam)
    mask = _both_interior(gpu_depth(f) < 1.0, exact.coverage) & interior_mask(np.zeros(SIZE, int), exact.depth, 0.02)
    # drop the box's crease pixels (normal changes) via the exact normals' 3x3 neighbourhood
    n = exact.normals
    crease = np.zeros(SIZE, bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            crease |= np.any(np.abs(np.roll(np.roll(n, dy, 0), dx, 1) - n) > 1e-9, axis=-1)
    mask &= ~crease
    assert mask.sum() > 300
    diff = np.abs(f.rgba.astype(np.float64) - exact.rgba)[mask]
    assert np.all(diff <= tolerance(exact.rgba[mask], "f4") * 2), diff.max()
    assert np.allclose(gpu_depth(f)[mask], exact.depth[mask], atol=1e-6)

    cam = s.Camera(eye=(0.5, -0.8, 2.5))
    f = r.render(s.plane(2.0), e, camera=cam, with_depth=True)
    exact = render_analytic(analytic_plane((0, 0, 0), (0, 0, 1), (1.0, 1.0)), e, SIZE, camera=cam)
    mask = _both_interior(gpu_depth(f) < 1.0, exact.coverage)
    assert mask.sum() > 300
    diff = np.abs(f.rgba.astype(np.float64) - exact.rgba)[mask]
    assert np.all(diff <= tolerance(exact.rgba[mask], "f4") * 2), diff.max()
    assert np.array_equal(gpu_depth(f) < 1.0, render_reference(s.plane(2.0), e, SIZE, camera=cam).coverage)


def test_analytic_supersample_coverage_fraction():
    e = s.BasicEffect(diffuse_color=(1, 1, 1))
    cam = s.Camera(eye=(0, 0, 3))
    f = render_analytic(analytic_sphere(), e, (48, 48), camera=cam, supersample=4)
    frac = f.coverage_fraction
    assert frac is not None
    assert np.all(frac[f.coverage & interior_mask(f.triangle_id)] == 1.0)
    edge = (frac > 0) & (frac < 1)
    assert edge.sum() > 40
    # unlit white on black: the averaged colour is the covered fraction
    assert np.allclose(f.rgba[..., 0], frac)
    # and the covered area converges to the projected disc area (by hand)
    t = math.tan(math.radians(45.0) / 2.0)
    r_ndc = (1.0 / math.sqrt(3.0 ** 2 - 1.0)) / t     # tan of the sphere's angular radius over tan(fov/2)
    disc = math.pi * (r_ndc * 24.0) ** 2
    assert frac.sum() == pytest.approx(disc, rel=0.01)


def test_to_half_rounds_toward_zero_like_a_float16_target():
    from shadelab.reference import blend_over, to_half

    x = np.array([1.0, 1 + 2.0 ** -11, 1 + 3 * 2.0 ** -12, -(1 + 3 * 2.0 ** -12), 65504.0, 1e-8, 7e-8, 0.1, -0.0])
    want = np.array([1.0, 1.0, 1.0, -1.0, 65504.0, 0.0, 2.0 ** -24, 0.0999755859375, 0.0])
    assert np.array_equal(to_half(x), want)
    # an f2 blend stores its result so: 0.5 * 1.00146484375 + 0.5 * 1 = 1 + 3 * 2^-12, which
    # round-to-nearest would make 1 + 2^-10 and truncation makes 1
    dst, src = np.array([[1.0, 1.0, 1.0, 1.0]]), np.array([[1.00146484375, 0.3, 0.3, 0.5]])
    out = blend_over(dst, src, "alpha", "f2")
    assert out[0, 0] == 1.0 and out[0, 1] == float(np.float16(0.65)) and out[0, 3] == 1.0
    assert blend_over(dst, src, "alpha", "f4")[0, 0] == 1 + 3 * 2.0 ** -12


@pytest.mark.parametrize("two_sided", [False, True])
def test_analytic_plane_seen_from_behind_is_lit_as_the_gpu_lights_its_back(make_renderer, two_sided):
    # the plane mesh is the exact plane: GPU (per pixel) and ray caster must agree on both sides
    e = s.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.4, 0.7, 0.9), two_sided=two_sided,
                      back_material=s.Material(diffuse_color=(0.9, 0.4, 0.2), specular_power=5.0))
    e.directional_light0.direction = (0.3, -0.4, 1.0)          # lights the back (+Z -> -Z side)
    e.point_lights = [s.PointLight(position=(0.2, 0.3, -1.5), diffuse_color=(0.5, 0.5, 0.5))]
    cam = s.Camera(eye=(0.4, 0.3, -3.0))                       # behind the plane (its normal is +Z)
    r = make_renderer((48, 48), dtype="f4")
    gpu = r.render(s.plane(2.0, 4), e, camera=cam, with_depth=True)
    exact = render_analytic(analytic_plane((0, 0, 0), (0, 0, 1), (1.0, 1.0)), e, (48, 48), camera=cam)
    inner = interior_mask(exact.coverage.astype(np.int64)) & (np.asarray(gpu.depth) < 1.0)
    assert inner.sum() > 500
    np.testing.assert_allclose(gpu.rgba[inner], exact.rgba[inner], rtol=2e-5, atol=2e-6)
    lit_back = exact.rgba[inner][:, :3].max()
    assert (lit_back > 0.3) == two_sided                      # one-sided: the back sees only unlit terms
