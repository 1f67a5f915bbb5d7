"""Hard cases (docs/HARD_CASES.md): each renders finite and right, or fails with a clear error.

Every scene renders into a float32 target (NaN hides as black in RGBA8) and
counts non-finite pixels.  Expected values come from the closed-form lighting
equation evaluated here in float64, or from a second render of an equivalent
scene (mirror, scale, offset), never from the code under test.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import shadelab as sl
from shadelab.camera import DEPTH_RATIO_WARN
from shadelab.transforms import rotation_x, scaling, translation

SIZE = 48
SHADINGS = ("flat", "gouraud", "phong")
MODELS = ("blinn", "phong")
POWERS = (0.0, 1e-3, 1.0, 128.0, 1e4)


def ortho(h=2.5, eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), **kw):
    return sl.Camera(eye=eye, target=target, ortho_height=h, near=0.1, far=20.0, **kw)


def pixel_xy(n=SIZE, h=2.5):
    """World x, y of pixel centres for ``ortho()`` (row 0 = top)."""
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    x = c[None, :] * h / 2.0
    y = -c[:, None] * h / 2.0
    return np.broadcast_to(x, (n, n)), np.broadcast_to(y, (n, n))


def lit(**kw):
    e = sl.BasicEffect(lighting_enabled=True)
    e.directional_light0.enabled = False
    e.diffuse_color = (0.0, 0.0, 0.0)
    e.specular_color = (0.0, 0.0, 0.0)
    for k, v in kw.items():
        setattr(e, k, v)
    return e


def n_nonfinite(frame):
    return int(np.sum(~np.isfinite(frame.rgba)))


@pytest.fixture
def f4(make_renderer):
    return make_renderer((SIZE, SIZE), dtype="f4", hdr=True)


def render(r, mesh, effect, camera=None, **kw):
    f = r.render(mesh, effect, camera=camera or ortho(), **kw)
    assert n_nonfinite(f) == 0, "non-finite pixels"
    return f


# ----------------------------------------------------------------------------- specular power
@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("power", POWERS)
@pytest.mark.parametrize("shading", ("gouraud", "phong"))
def test_specular_power_finite_and_bounded(f4, model, power, shading):
    # A sphere lit from the side: over its visible half N.H and R.V sweep [-1, 1].
    e = lit(shading=shading, specular_model=model, specular_color=(1, 1, 1), specular_power=power)
    e.point_lights = [sl.PointLight(position=(-3.0, 0.5, 0.2), diffuse_color=(0, 0, 0), specular_color=(1, 1, 1))]
    f = render(f4, sl.uv_sphere(24, 48), e)
    rgb = f.rgba[..., :3]
    assert rgb.min() >= 0.0 and rgb.max() <= 1.0 + 1e-6


@pytest.mark.parametrize("model", MODELS)
def test_specular_power_zero_is_one_on_lit_side(f4, model):
    # p = 0: s = 1 wherever N.L > 0 (OpenGL's limit), including where R.V <= 0 (pow(0, 0)).
    e = lit(shading="phong", specular_model=model, specular_color=(1, 1, 1), specular_power=0.0)
    e.directional_light0.enabled = True
    e.directional_light0.direction = (1.0, 0.0, 0.0)     # travels +x: the x < 0 half is lit
    e.directional_light0.diffuse_color = (0, 0, 0)
    e.directional_light0.specular_color = (1, 1, 1)
    f = render(f4, sl.uv_sphere(32, 64), e)
    x, y = pixel_xy()
    r2 = x * x + y * y
    inside = r2 < 0.9 ** 2
    px = 2.5 / SIZE
    lit_side = inside & (x < -2 * px)
    dark_side = inside & (x > 2 * px)
    red = f.rgba[..., 0]
    assert lit_side.sum() > 100 and dark_side.sum() > 100
    np.testing.assert_array_equal(red[lit_side], 1.0)
    np.testing.assert_array_equal(red[dark_side], 0.0)


# ----------------------------------------------------------------------------- degenerate normals
@pytest.mark.parametrize("shading", ("gouraud", "phong"))
def test_zero_normal_gives_ambient_plus_emissive(f4, shading):
    m = sl.plane(2.0, 4)
    m = m.with_normals(np.zeros((m.n_vertices, 3)))
    e = lit(shading=shading, diffuse_color=(0.5, 0.5, 0.5), specular_color=(1, 1, 1),
            emissive_color=(0.1, 0.2, 0.0), ambient_light_color=(0.2, 0.2, 0.2))
    e.point_lights = [sl.PointLight(position=(0.3, 0.2, 1.0))]
    e.directional_light0.enabled = True
    e.directional_light0.direction = (0, 0, -1)
    f = render(f4, m, e)
    cov = f.rgba[..., 3] > 0
    assert cov.sum() > 0.5 * SIZE * SIZE
    want = np.array([0.1 + 0.2 * 0.5, 0.2 + 0.2 * 0.5, 0.0 + 0.2 * 0.5], np.float32)
    np.testing.assert_allclose(f.rgba[cov][:, :3], np.broadcast_to(want, (cov.sum(), 3)), atol=1e-6)


def test_vertex_whose_faces_are_all_degenerate(f4):
    # vertex 4 is used only by a zero-area triangle: it gets the documented fallback normal.
    pos = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0], [0.5, 0.5, 0.5]], np.float64)
    idx = np.array([[0, 1, 2], [0, 2, 3], [4, 4, 2]])
    m = sl.Mesh(pos, idx).compute_vertex_normals()
    n = m.normals.astype(np.float64)
    assert np.all(np.isfinite(n))
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-6)
    d = pos[4] - pos.mean(axis=0)
    np.testing.assert_allclose(n[4], d / np.linalg.norm(d), atol=1e-6)
    for shading in SHADINGS:
        e = lit(shading=shading, diffuse_color=(1, 1, 1))
        e.point_lights = [sl.PointLight(position=(0.0, 0.0, 2.0))]
        render(f4, m, e)


@pytest.mark.parametrize("scale", (1e-20, 1e20))
@pytest.mark.parametrize("shading", ("gouraud", "phong"))
def test_tiny_and_huge_normals_render_like_unit(make_renderer, scale, shading):
    r = make_renderer((SIZE, SIZE), dtype="u1")
    rf = make_renderer((SIZE, SIZE), dtype="f4", hdr=True)
    unit = sl.uv_sphere(16, 32)
    odd = unit.with_normals(unit.normals.astype(np.float64) * scale)
    def eff():
        e = lit(shading=shading, diffuse_color=(0.8, 0.6, 0.4), specular_color=(1, 1, 1), specular_power=16)
        e.point_lights = [sl.PointLight(position=(2.0, 1.5, 3.0))]
        return e
    a = r.render(unit, eff(), camera=ortho()).rgba.astype(int)
    b = r.render(odd, eff(), camera=ortho()).rgba.astype(int)
    assert np.abs(a - b).max() <= 1
    render(rf, odd, eff())


# ----------------------------------------------------------------------------- world matrices
def test_nonuniform_scale_normals_match_analytic_ellipsoid(make_renderer):
    n = 96
    r = make_renderer((n, n), dtype="f4")
    axes = np.array([1.0, 0.6, 0.8])      # ellipsoid semi-axes (world scaling of the unit sphere)
    mesh = sl.icosphere(5)
    h = 2.5
    comp = np.zeros((n, n, 3))
    cov = None
    for a in range(3):
        for sign in (1.0, -1.0):
            e = lit(shading="phong", diffuse_color=(1, 1, 1))
            e.world = scaling(tuple(axes))
            d = np.zeros(3)
            d[a] = -sign                   # travels -sign*e_a, so L = sign*e_a: colour = max(sign*N_a, 0)
            e.directional_light0.enabled = True
            e.directional_light0.direction = tuple(d)
            f = render(r, mesh, e, camera=ortho(h))
            comp[..., a] += sign * f.rgba[..., 0]
            cov = f.rgba[..., 3] > 0
    x, y = pixel_xy(n, h)
    q = 1.0 - (x / axes[0]) ** 2 - (y / axes[1]) ** 2
    hit = q > 0
    z = axes[2] * np.sqrt(np.where(hit, q, 0.0))
    na = np.stack([x / axes[0] ** 2, y / axes[1] ** 2, z / axes[2] ** 2], axis=-1)
    na /= np.linalg.norm(na, axis=-1, keepdims=True)
    use = hit & cov & (na[..., 2] > 0.3)   # away from the silhouette, where the tessellation differs
    assert use.sum() > 0.15 * n * n
    g = comp[use] / np.linalg.norm(comp[use], axis=-1, keepdims=True)
    ang = np.degrees(np.arccos(np.clip(np.sum(g * na[use], axis=-1), -1, 1)))
    assert np.percentile(ang, 99) < 0.1, np.percentile(ang, [50, 99])


@pytest.mark.parametrize("shading", SHADINGS)
def test_mirrored_world_mirrors_the_image(f4, shading):
    mesh = sl.uv_sphere(16, 32)
    def eff(mirror):
        e = lit(shading=shading, diffuse_color=(0.7, 0.5, 0.3), specular_color=(1, 1, 1), specular_power=20)
        sx = -1.0 if mirror else 1.0
        e.world = scaling((0.8, 1.0, 0.9)) @ translation((0.3 * sx, 0.2, 0.0)) if not mirror else \
            scaling((0.8, 1.0, 0.9)) @ translation((0.3, 0.2, 0.0)) @ scaling((-1.0, 1.0, 1.0))
        e.point_lights = [sl.PointLight(position=(2.0 * sx, 1.0, 3.0))]
        return e
    a = render(f4, mesh, eff(False)).rgba
    b = render(f4, mesh, eff(True)).rgba
    assert (a[..., 3] > 0).sum() > 200
    diff = np.abs(a - b[:, ::-1]).max(axis=-1)
    # Interior pixels agree to float32 rounding; the rasteriser's tie rule is not mirror-symmetric,
    # so a few edge pixels may differ in coverage.
    assert np.mean(diff > 1e-4) < 0.02
    assert np.percentile(diff, 95) < 1e-4


@pytest.mark.parametrize("shading", SHADINGS)
def test_singular_world_matrix_is_a_clear_error(renderer, shading):
    e = lit(shading=shading, diffuse_color=(1, 1, 1))
    e.directional_light0.enabled = True
    e.world = scaling((1.0, 0.0, 1.0))
    before = len(renderer.programs)
    with pytest.raises(sl.InvalidArgumentError, match="singular"):
        renderer.render(sl.uv_sphere(8, 16), e, camera=ortho())
    assert len(renderer.programs) == before and renderer.n_cached_meshes == 0


def test_degenerate_triangles_leave_normals_and_image_unchanged(make_renderer):
    r = make_renderer((SIZE, SIZE), dtype="u1")
    base = sl.uv_sphere(12, 24)
    pos = base.positions.astype(np.float64)
    idx = base.indices.reshape(-1, 3)
    a, b = int(idx[40, 0]), int(idx[40, 1])
    extra_pos = np.vstack([pos, (pos[a] + pos[b]) / 2 + 1e-7 * np.array([0.3, 0.5, 0.8])])
    s = len(pos)
    extra = np.array([
        [a, a, b],                       # repeated vertex
        [a, b, a],
        [a, s, b],                       # 1e-7 sliver off the edge a-b
    ])
    # collinear: three vertices on one meridian line are not collinear on a sphere, so add a line
    line = np.array([[2.0, 2.0, 2.0], [2.5, 2.5, 2.5], [3.0, 3.0, 3.0]])
    extra_pos = np.vstack([extra_pos, line])
    extra = np.vstack([extra, [[s + 1, s + 2, s + 3]]])
    dirty = sl.Mesh(extra_pos, np.vstack([idx, extra]))
    clean_n = sl.Mesh(pos, idx).compute_vertex_normals().normals
    dirty_n = dirty.compute_vertex_normals().normals
    np.testing.assert_array_equal(dirty_n[:s], clean_n)
    clean = sl.Mesh(pos, idx).compute_vertex_normals()
    dirty = dirty.compute_vertex_normals()
    for shading in SHADINGS:
        def eff(shading=shading):
            e = lit(shading=shading, diffuse_color=(0.9, 0.7, 0.5), specular_color=(1, 1, 1))
            e.point_lights = [sl.PointLight(position=(1.5, 2.0, 3.0))]
            return e
        ia = r.render(clean, eff(), camera=ortho()).rgba
        ib = r.render(dirty, eff(), camera=ortho()).rgba
        np.testing.assert_array_equal(ia, ib, err_msg=shading)


# ----------------------------------------------------------------------------- light placement
AMB = (0.1, 0.05, 0.02)


def _plane_effect(shading, model, power, **kw):
    return lit(shading=shading, specular_model=model, specular_power=power, diffuse_color=(1, 1, 1),
               specular_color=(1, 1, 1), ambient_light_color=AMB, **kw)


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("shading", SHADINGS)
def test_grazing_light_adds_nothing(f4, shading, model):
    for power in POWERS:
        e = _plane_effect(shading, model, power)
        e.directional_light0.enabled = True
        e.directional_light0.direction = (1.0, 0.0, 0.0)     # N.L = 0 exactly on a +Z plane
        e.directional_light0.specular_color = (1, 1, 1)
        f = render(f4, sl.plane(2.0, 4), e)
        cov = f.rgba[..., 3] > 0
        np.testing.assert_allclose(f.rgba[cov][:, :3], np.broadcast_to(AMB, (cov.sum(), 3)), atol=1e-7,
                                   err_msg=f"power {power}")


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("shading", SHADINGS)
@pytest.mark.parametrize("local_viewer", (True, False))
def test_light_behind_surface_no_specular_leak(f4, shading, model, local_viewer):
    for power in POWERS:
        e = _plane_effect(shading, model, power, local_viewer=local_viewer)
        e.directional_light0.enabled = True
        e.directional_light0.direction = (0.3, 0.2, 1.0)      # travels +z: behind a +Z plane
        e.directional_light0.specular_color = (1, 1, 1)
        e.point_lights = [sl.PointLight(position=(0.2, 0.1, -0.5)), sl.PointLight(position=(0.0, 0.0, -1e-3))]
        e.spot_lights = [sl.SpotLight(position=(0, 0, -1), direction=(0, 0, 1), cutoff=90)]
        f = render(f4, sl.plane(2.0, 4), e)
        cov = f.rgba[..., 3] > 0
        np.testing.assert_array_equal(f.rgba[cov][:, :3], np.broadcast_to(np.float32(AMB), (cov.sum(), 3)),
                                      err_msg=f"power {power}")


def test_point_light_on_surface_and_on_a_gouraud_vertex(f4):
    # The light sits exactly on the plane's centre vertex (0, 0, 0): d = 0 there, N.L = 0 elsewhere.
    for shading in ("gouraud", "phong"):
        e = lit(shading=shading, diffuse_color=(1, 1, 1), specular_color=(1, 1, 1), ambient_light_color=AMB)
        e.point_lights = [sl.PointLight(position=(0.0, 0.0, 0.0))]
        f = render(f4, sl.plane(2.0, 2), e)
        red = f.rgba[..., 0]
        c = SIZE // 2
        if shading == "gouraud":
            # d = 0 is head-on (L = N): the vertex gets diffuse 1 + specular 1, and its triangles are
            # not blackened -- the pixels around it interpolate from 2 + ambient towards the ambient.
            x, y = pixel_xy()
            rad = np.maximum(np.abs(x), np.abs(y))
            near = rad < 0.1
            assert red[near].min() > AMB[0] + 1.0
            assert np.all(red[rad > 1.01 * 1.0] == 0)  # outside the plane: clear colour
        else:
            cov = f.rgba[..., 3] > 0
            np.testing.assert_allclose(red[cov], AMB[0], atol=1e-6)
        assert np.isfinite(red[c, c])


def test_attenuation_at_distance_zero_is_finite(f4):
    e = lit(shading="gouraud", diffuse_color=(1, 1, 1))
    e.point_lights = [sl.PointLight(position=(0.0, 0.0, 0.0), attenuation=(0.0, 0.0, 1.0))]
    f = render(f4, sl.plane(2.0, 2), e)
    # 1 / max(k0 + k1 d + k2 d^2, 1e-6) at the vertex on the light, interpolated (hdr keeps it)
    assert f.rgba[..., 0].max() > 1e4


@pytest.mark.parametrize("k", [(0, 0, 0), (-1, 0, 0), (1, -0.5, 0), (0, 0, -1), (float("nan"), 0, 1)])
def test_bad_attenuation_is_a_clear_error(k):
    with pytest.raises(sl.InvalidArgumentError, match="attenuation"):
        sl.PointLight(attenuation=k)
    light = sl.PointLight()
    with pytest.raises(sl.InvalidArgumentError, match="attenuation"):
        light.attenuation = k
    assert light.attenuation == (1.0, 0.0, 0.0)


# ----------------------------------------------------------------------------- spot lights
H = 0.8


def _spot_scene(r, shading="phong", **spot):
    e = lit(shading=shading, diffuse_color=(1, 1, 1))
    if spot.pop("point", False):
        e.point_lights = [sl.PointLight(position=(0.0, 0.0, H))]
    else:
        e.spot_lights = [sl.SpotLight(position=(0.0, 0.0, H), direction=(0, 0, -1), **spot)]
    return render(r, sl.plane(2.4, 4), e).rgba[..., 0]


@pytest.mark.parametrize("cutoff", (0.0, 5.0, 45.0, 90.0))
def test_spot_cone_matches_closed_form(f4, cutoff):
    got = _spot_scene(f4, cutoff=cutoff)
    x, y = pixel_xy()
    rr = np.hypot(x, y)
    cosang = H / np.sqrt(rr * rr + H * H)
    want = np.where(cosang >= math.cos(math.radians(cutoff)), cosang, 0.0)
    edge = np.abs(np.degrees(np.arctan2(rr, H)) - cutoff) < np.degrees(np.arctan2(2 * 2.5 / SIZE, H))
    keep = ~edge & (np.maximum(np.abs(x), np.abs(y)) < 1.15)
    np.testing.assert_allclose(got[keep], want[keep], atol=2e-6)
    if cutoff == 0.0:
        assert got.max() == 0.0


def test_spot_180_equals_point_light(f4):
    for shading in SHADINGS:
        a = _spot_scene(f4, shading, cutoff=180.0)
        b = _spot_scene(f4, shading, point=True)
        np.testing.assert_array_equal(a, b)


def test_inner_equals_outer_is_a_hard_edge(f4):
    a = _spot_scene(f4, cutoff=30.0, inner_cutoff=30.0)
    b = _spot_scene(f4, cutoff=30.0)
    np.testing.assert_array_equal(a, b)


def test_vertex_exactly_on_cone_edge(f4):
    # Plane vertices at r = 0.6 with the light 0.6 above: the 45-degree cone passes through them.
    global H
    old, H = H, 0.6
    try:
        got = _spot_scene(f4, "gouraud", cutoff=45.0)
    finally:
        H = old
    assert np.isfinite(got).all() and got.min() >= 0.0 and got.max() <= 1.0


# ----------------------------------------------------------------------------- many lights
def _many(r, diffuse):
    e = lit(shading="phong", diffuse_color=(diffuse,) * 3)
    e.point_lights = [sl.PointLight(position=(0.0, 0.0, 50.0), diffuse_color=(0.5, 0.5, 0.5)) for _ in range(8)]
    return r.render(sl.plane(2.0), e, camera=ortho()).rgba


def test_many_lights_sum_past_one(make_renderer):
    x, y = pixel_xy()
    cov = (np.abs(x) < 0.95) & (np.abs(y) < 0.95)
    ndotl = 50.0 / np.sqrt(x * x + y * y + 2500.0)
    u1 = _many(make_renderer((SIZE, SIZE), dtype="u1"), 1.0)
    assert np.all(u1[cov][:, :3] == 255)
    f = _many(make_renderer((SIZE, SIZE), dtype="f4"), 1.0)
    np.testing.assert_allclose(f[cov][:, 0], 8 * 0.5 * ndotl[cov], rtol=1e-5)
    h = _many(make_renderer((SIZE, SIZE), dtype="f2"), 1e5)         # 8 * 0.5 * 1e5 = 4e5 > 65504
    assert np.isfinite(h).all()
    np.testing.assert_array_equal(h[cov][:, :3], 65504.0)


# ----------------------------------------------------------------------------- coordinates and scale
@pytest.mark.parametrize("offset_by", ("world", "positions"))
def test_far_from_origin_flat_shading_stays_right(f4, offset_by):
    # Mesh AND camera 1e5 from the origin.  The cube stays axis-aligned so that its corners
    # (integers near 1e5) are exact in float32; the camera looks at it from an oblique angle.
    off = np.array([1e5, -1e5, 1e5])
    cube = sl.cube(2.0)
    light = np.array([-0.3, -0.5, -0.8])

    def scene(o):
        e = lit(shading="flat", diffuse_color=(1, 1, 1))
        e.directional_light0.enabled = True
        e.directional_light0.direction = tuple(light)
        if offset_by == "world":
            e.world = translation(o)
            m = cube
        else:
            m = sl.Mesh(cube.positions.astype(np.float64) + o, cube.indices)
        cam = sl.Camera(eye=tuple(o + (3.0, 2.5, 4.5)), target=tuple(o), ortho_height=4.0, near=0.1, far=20.0)
        return render(f4, m, e, camera=cam).rgba

    far = scene(off)
    near = scene(np.zeros(3))
    cov = near[..., 3] > 0
    assert cov.sum() > 300
    # every covered pixel has one of the closed-form face colours max(N.L, 0)
    L = -light / np.linalg.norm(light)
    colours = np.maximum(np.vstack([np.eye(3), -np.eye(3)]) @ L, 0.0)
    d = np.abs(far[cov][:, 0][:, None] - colours[None, :]).min(axis=1)
    assert d.max() < 1e-5, np.percentile(d, [50, 99, 100])
    assert (far[..., 3] > 0).sum() == pytest.approx(cov.sum(), rel=0.02)
    assert np.mean(np.abs(far - near).max(axis=-1) > 1e-5) < 0.02


@pytest.mark.parametrize("s", (1e-3, 1e3))
@pytest.mark.parametrize("shading", SHADINGS)
def test_scene_scale_does_not_change_the_image(make_renderer, s, shading):
    r = make_renderer((SIZE, SIZE), dtype="u1")

    def scene(k):
        e = lit(shading=shading, diffuse_color=(0.8, 0.6, 0.4), specular_color=(1, 1, 1), specular_power=24,
                ambient_light_color=(0.05, 0.05, 0.05))
        e.world = scaling(k)
        e.point_lights = [sl.PointLight(position=(2.0 * k, 1.5 * k, 3.0 * k))]
        e.directional_light0.enabled = True
        e.directional_light0.direction = (0.5, -0.3, -1.0)
        e.directional_light0.diffuse_color = (0.3, 0.3, 0.3)
        cam = sl.Camera(eye=(0.5 * k, 0.7 * k, 4.0 * k), target=(0, 0, 0), near=0.5 * k, far=20.0 * k, fov_y=40)
        return r.render(sl.uv_sphere(16, 32), e, camera=cam).rgba.astype(int)

    a, b = scene(1.0), scene(s)
    diff = np.abs(a - b)
    assert np.mean(diff.max(axis=-1) > 2) < 0.005 and np.percentile(diff, 99) <= 2


# ----------------------------------------------------------------------------- camera planes
@pytest.mark.parametrize("kw,name", [
    (dict(near=0.0), "near"), (dict(near=-1.0), "near"), (dict(near=1.0, far=1.0), "far"),
    (dict(near=2.0, far=1.0), "far"), (dict(near=float("nan")), "near"), (dict(far=float("inf")), "far"),
    (dict(fov_y=0.0), "fov_y"), (dict(fov_y=180.0), "fov_y"), (dict(fov_y=-10.0), "fov_y"),
    (dict(fov_y=200.0), "fov_y"), (dict(fov_y=float("nan")), "fov_y"),
])
def test_bad_camera_planes_are_clear_errors(kw, name):
    with pytest.raises(sl.InvalidArgumentError, match=name):
        sl.Camera(**kw)
    with pytest.raises(sl.InvalidArgumentError, match=name):
        sl.perspective(kw.get("fov_y", 45.0), 1.0, kw.get("near", 0.1), kw.get("far", 100.0))


# ----------------------------------------------------------------------------- depth precision
def _two_surfaces(r, ratio, reversed_z):
    """Two tilted planes 0.1 % apart at half the far distance, drawn in both orders.

    Returns how many pixels show the FAR surface (green); 0 means no z-fighting.
    """
    near = 1e-2
    far = near * ratio
    dist = 0.5 * far
    cam = sl.Camera(eye=(0, 0, 0), target=(0, 0, -1), near=near, far=far, fov_y=30, reversed_z=reversed_z)
    worst = 0
    for order in (1, -1):
        draws = []
        for k, col in ((1.0, (1, 0, 0)), (1.001, (0, 1, 0))):
            e = sl.BasicEffect(diffuse_color=col)
            e.world = rotation_x(-60) @ scaling(dist) @ translation((0, 0, -dist * k))
            draws.append((sl.plane(), e))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            f = r.render(draws[::order], camera=cam)
        assert (f.rgba[..., 3] > 0).all()
        worst = max(worst, int(np.sum(f.rgba[..., 1] > 0.5)))
    return worst


@pytest.mark.parametrize("ratio", (1e5, 1e6))
def test_default_depth_z_fights_at_large_ratio(make_renderer, ratio):
    r = make_renderer((64, 64), dtype="f4")
    assert _two_surfaces(r, ratio, False) > 100


def test_default_depth_resolves_small_ratio(make_renderer):
    r = make_renderer((64, 64), dtype="f4")
    assert _two_surfaces(r, 1e3, False) == 0


@pytest.mark.parametrize("ratio", (1e5, 1e6))
def test_reversed_z_float_depth_removes_z_fighting(make_renderer, gl_context, ratio):
    r = make_renderer((64, 64), dtype="f4", reversed_z=True)
    assert r.target.depth_dtype == "f4"
    assert _two_surfaces(r, ratio, True) == 0
    from shadelab.gl.rawgl import GL_LOWER_LEFT, GL_NEGATIVE_ONE_TO_ONE, gl_functions

    assert gl_functions(gl_context.ctx).clip_control() == (GL_LOWER_LEFT, GL_NEGATIVE_ONE_TO_ONE)
    assert gl_functions(gl_context.ctx).get_int(0x0B74) == 0x0201  # GL_DEPTH_FUNC == GL_LESS


def test_reversed_z_needs_the_float_buffer(make_renderer, gl_context):
    # Reversed-Z into a 24-bit fixed-point buffer: depth ~ near/z is crushed near 0 and still fights.
    r = make_renderer((64, 64), dtype="f4", reversed_z=True)
    fixed = sl.RenderTarget(gl_context, (64, 64), dtype="f4", depth_dtype="u3")
    try:
        orig, r.target = r.target, fixed
        assert _two_surfaces(r, 1e6, True) > 100
    finally:
        r.target = orig
        fixed.release()


def test_reversed_z_image_and_linear_depth(make_renderer):
    # The same scene through both modes gives the same image and linear depth.
    mesh = sl.uv_sphere(16, 32)
    out = []
    for rev in (False, True):
        r = make_renderer((SIZE, SIZE), dtype="f4", reversed_z=rev)
        e = lit(shading="phong", diffuse_color=(1, 1, 1))
        e.directional_light0.enabled = True
        cam = sl.Camera(eye=(0, 0, 4), near=0.5, far=10, reversed_z=rev)
        f = r.render([(mesh, e), (sl.plane(1.0), sl.BasicEffect(world=translation((0.5, 0.5, 0.5))))],
                     camera=cam, with_depth=True)
        out.append(f)
    a, b = out
    assert np.mean(np.abs(a.rgba - b.rgba).max(axis=-1) > 1e-3) < 0.01
    hit = np.isfinite(a.linear_depth)
    np.testing.assert_array_equal(hit, np.isfinite(b.linear_depth))
    np.testing.assert_allclose(a.linear_depth[hit], b.linear_depth[hit], rtol=1e-3)
    assert 2.9 < np.nanmin(np.where(hit, a.linear_depth, np.nan)) < 3.6


def test_camera_and_renderer_modes_must_match(make_renderer):
    r = make_renderer((16, 16), reversed_z=True)
    with pytest.raises(sl.InvalidArgumentError, match="reversed_z"):
        r.render(sl.plane(), sl.BasicEffect(), camera=sl.Camera())
    r2 = make_renderer((16, 16))
    with pytest.raises(sl.InvalidArgumentError, match="reversed_z"):
        r2.render(sl.plane(), sl.BasicEffect(), camera=sl.Camera(reversed_z=True))


def test_reversed_z_projection_maps_near_to_one_far_to_zero():
    n, f = 0.1, 1e5
    P = sl.perspective(60, 1.0, n, f, reversed_z=True)
    for z, want in ((-n, 1.0), (-f, 0.0)):
        c = np.array([0.0, 0.0, z, 1.0]) @ P
        assert c[2] / c[3] == pytest.approx(want, abs=1e-12)


def test_default_mode_warns_past_depth_ratio():
    assert DEPTH_RATIO_WARN == 1e4
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sl.Camera(near=0.1, far=0.1 * DEPTH_RATIO_WARN * 0.99).projection_for(1.0)
        sl.Camera(near=0.1, far=1e5, reversed_z=True).projection_for(1.0)
    with pytest.warns(RuntimeWarning, match="reversed_z"):
        sl.Camera(near=0.1, far=0.1 * DEPTH_RATIO_WARN * 1.5).projection_for(1.0)


@pytest.mark.parametrize("filter", ["nearest", "linear"])
@pytest.mark.parametrize("blend", ["opaque", "alpha", "premultiplied"])
def test_premultiplied_texels_with_alpha_zero_give_no_colour_and_no_nan(f4, filter, blend):
    # alpha 0 texels -- a valid one (colour 0) and an invalid one (colour > 0, "additive") -- must not divide by 0
    tex = np.zeros((2, 2, 4), np.float32)
    tex[0, 0] = (0.5, 0.25, 0.1, 0.5)         # premultiplied (1, 0.5, 0.2) at alpha 0.5
    tex[0, 1] = (0.0, 0.0, 0.0, 0.0)
    tex[1, 0] = (0.7, 0.2, 0.1, 0.0)          # colour without coverage: dropped
    tex[1, 1] = (0.3, 0.3, 0.3, 0.3)
    e = sl.BasicEffect(texture_enabled=True, blend=blend,
                       texture=sl.Texture(tex, filter=filter, premultiplied=True, wrap="clamp"))
    f = render(f4, sl.plane(2.5), e, ortho(1.25), clear_color=(0.0, 0.0, 0.0, 0.0))
    assert n_nonfinite(f) == 0
    px = f.rgba
    h, w = px.shape[:2]
    if filter == "nearest":
        if blend == "opaque":                      # the straight colour: rgb / a, and 0 where a = 0
            np.testing.assert_allclose(px[h // 4, w // 4], (1.0, 0.5, 0.2, 0.5), atol=1e-6)
            np.testing.assert_allclose(px[3 * h // 4, w // 4], (0.0, 0.0, 0.0, 0.0), atol=0)
        else:                                      # over a transparent black clear: the texel as stored
            np.testing.assert_allclose(px[h // 4, w // 4], (0.5, 0.25, 0.1, 0.5), atol=1e-6)
            np.testing.assert_allclose(px[3 * h // 4, w // 4], (0.0, 0.0, 0.0, 0.0), atol=0)


@pytest.mark.parametrize("effect_cls", [sl.BasicEffect, sl.AmbientEffect])
@pytest.mark.parametrize("prop", ["world", "view"])
def test_a_matrix_changed_in_place_and_set_again_moves_the_frame(renderer, effect_cls, prop):
    # A user who keeps one array and edits it each frame (m[3, :3] = pos; effect.world = m): the effect
    # kept the caller's array itself, so the second assignment compared it with itself, saw no change
    # and drew the last frame's matrix.  The frame must equal a fresh effect given a copy.
    mesh = sl.color_cube()
    cam = sl.Camera(eye=(0.0, 0.0, 6.0))
    m = np.eye(4)
    m[3, 0] = 1.0
    e = effect_cls()
    setattr(e, prop, m)
    first = renderer.render(mesh, e, camera=None if prop == "view" else cam).rgba.copy()
    m[3, 0] = -1.0
    setattr(e, prop, m)
    moved = renderer.render(mesh, e, camera=None if prop == "view" else cam).rgba.copy()
    fresh = effect_cls()
    setattr(fresh, prop, m.copy())
    expected = renderer.render(mesh, fresh, camera=None if prop == "view" else cam).rgba
    assert not np.array_equal(first, expected)      # the two placements differ on screen
    np.testing.assert_array_equal(moved, expected)
