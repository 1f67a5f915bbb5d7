"""Tests of the HLSL ports (shadelab.hlsl_effects): AmbientEffect, DiffuseEffect, SpecularEffect.

Two independent checks of the maths:
* each port against a float64 evaluation of the (fixed) HLSL equation at the
  vertices of a quad, interpolated to the pixel centres (orthographic camera,
  so screen-space interpolation is exact), written here from the lecture text;
* each port against BasicEffect configured the way the class docstrings say.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pyrr import matrix44

import shadelab as s
from shadelab.effects import TargetFormat
from shadelab.errors import InvalidArgumentError
from shadelab.hlsl_effects import AmbientEffect, DiffuseEffect, HlslDirtyFlags, SpecularEffect

pytestmark = pytest.mark.gl

NAN = float("nan")
EYE = np.array([0.0, 0.0, 2.0])


# --------------------------------------------------------------------------
# a quad filling an orthographic view, and the float64 reference
# --------------------------------------------------------------------------

QUAD_POS = np.array([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], np.float64)   # BL BR TR TL
QUAD_NRM = np.array([(-0.3, -0.2, 1.0), (0.5, 0.1, 1.0), (0.2, 0.6, 1.0), (-0.4, 0.5, 1.0)], np.float64)
QUAD_TRI = [(0, 1, 2), (0, 2, 3)]                 # split along the diagonal y = x
QUAD = s.Mesh(QUAD_POS, QUAD_TRI, normals=QUAD_NRM)


def ortho_view() -> np.ndarray:
    v = np.eye(4)
    v[3, :3] = -EYE
    return v


def ortho_projection(near: float = 0.5, far: float = 10.0) -> np.ndarray:
    """Row-vector glOrtho(-1, 1, -1, 1, near, far)."""
    m = np.eye(4)
    m[2, 2] = -2.0 / (far - near)
    m[3, 2] = -(far + near) / (far - near)
    return m


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def hlsl64(P, n_obj, world, ka, Ca, Cd=None, light_dir=None, eye=None, Cs=None, ks=None, p=None,
           naive_normal=False) -> np.ndarray:
    """The HLSL effects' equation (as fixed) in float64 at world point P with object normal n_obj."""
    c = ka * np.asarray(Ca, float)
    if Cd is None:
        return c
    w3 = np.asarray(world, float)[:3, :3]
    m = w3 if naive_normal else np.linalg.inv(w3).T
    N = unit(unit(n_obj) @ m)
    L = -unit(light_dir)
    n_dot_l = float(N @ L)
    c = c + max(n_dot_l, 0.0) * np.asarray(Cd, float)
    if Cs is None or n_dot_l <= 0.0:
        return c
    R = 2.0 * n_dot_l * N - L
    E = unit(np.asarray(eye, float) - P)
    x = max(float(R @ E), 0.0)
    return c + (1.0 if p == 0 else x ** p) * ks * np.asarray(Cs, float)


def quad_reference(w: int, h: int, vertex_colours: np.ndarray) -> np.ndarray:
    """Vertex colours interpolated linearly at every pixel centre (top-left origin)."""
    out = np.empty((h, w, 3))
    for row in range(h):
        y = 1.0 - 2.0 * (row + 0.5) / h
        for col in range(w):
            x = 2.0 * (col + 0.5) / w - 1.0
            tri = QUAD_TRI[0] if y <= x else QUAD_TRI[1]
            a, b, c = (QUAD_POS[i, :2] for i in tri)
            T = np.column_stack([b - a, c - a])
            u, v = np.linalg.solve(T, np.array([x, y]) - a)
            out[row, col] = ((1 - u - v) * vertex_colours[tri[0]] + u * vertex_colours[tri[1]]
                             + v * vertex_colours[tri[2]])
    return out


def render_quad(make_renderer, effect, size=(32, 32), **kw):
    r = make_renderer(size, dtype="f4", **kw)
    effect.view = ortho_view()
    effect.projection = ortho_projection()
    img = r.render(QUAD, effect, clear_color=(0, 0, 0, 0)).rgba
    assert np.all(img[..., 3] == 1.0), "the quad must cover every pixel"
    return img[..., :3].astype(np.float64)


STRETCH = np.diag([1.0, 1.0, 4.0, 1.0])     # leaves z = 0 in place, changes the normals a lot


# --------------------------------------------------------------------------
# the ports against the float64 equation
# --------------------------------------------------------------------------

def test_ambient_effect_is_intensity_times_colour(make_renderer):
    e = AmbientEffect(ambient_color=(0.9, 0.5, 0.2), ambient_intensity=0.75)
    img = render_quad(make_renderer, e)
    np.testing.assert_allclose(img, np.broadcast_to([0.675, 0.375, 0.15], img.shape), rtol=1e-6)


@pytest.mark.parametrize("world", [np.eye(4), STRETCH], ids=["identity", "non-uniform"])
def test_diffuse_effect_matches_float64_per_vertex_lighting(make_renderer, world):
    kw = dict(ambient_color=(0.2, 0.3, 0.4), ambient_intensity=0.5, diffuse_color=(0.9, 0.7, 0.5),
              light_direction=(0.8, 0.3, -1.0))
    e = DiffuseEffect(world=world, **kw)
    img = render_quad(make_renderer, e, hdr=True)
    args = dict(world=world, ka=0.5, Ca=kw["ambient_color"], Cd=kw["diffuse_color"], light_dir=kw["light_direction"])
    colours = np.array([hlsl64(p, n, **args) for p, n in zip(QUAD_POS, QUAD_NRM, strict=True)])
    np.testing.assert_allclose(img, quad_reference(32, 32, colours), rtol=2e-5, atol=1e-6)
    if world is STRETCH:     # the printed HLSL's mul(normal, World) would be visibly wrong
        naive = np.array([hlsl64(p, n, naive_normal=True, **args) for p, n in zip(QUAD_POS, QUAD_NRM, strict=True)])
        assert np.max(np.abs(quad_reference(32, 32, naive) - img)) > 0.05


@pytest.mark.parametrize("power", [0.0, 1.0, 12.0])
@pytest.mark.parametrize("world", [np.eye(4), STRETCH], ids=["identity", "non-uniform"])
def test_specular_effect_matches_float64_per_vertex_lighting(make_renderer, world, power):
    kw = dict(ambient_color=(0.2, 0.3, 0.4), ambient_intensity=0.3, diffuse_color=(0.6, 0.5, 0.4),
              light_direction=(0.4, 0.3, -1.0), specular_color=(0.9, 0.8, 0.6), specular_intensity=0.7,
              specular_power=power)
    e = SpecularEffect(world=world, **kw)
    img = render_quad(make_renderer, e, hdr=True)
    colours = np.array([hlsl64(p, n, world, 0.3, kw["ambient_color"], kw["diffuse_color"], kw["light_direction"],
                               EYE, kw["specular_color"], 0.7, power) for p, n in zip(QUAD_POS, QUAD_NRM, strict=True)])
    np.testing.assert_allclose(img, quad_reference(32, 32, colours), rtol=2e-5, atol=1e-6)


def test_directional_light_is_not_used_as_a_position(make_renderer):
    # The printed specular effect computes normalize(LightDirection - worldPosition): on a
    # flat quad that would make the diffuse term vary across it.  It must not.
    e = SpecularEffect(ambient_intensity=0.0, diffuse_color=(1, 1, 1), light_direction=(0.3, -0.2, -1.0),
                       specular_intensity=0.0)
    flat = s.Mesh(QUAD_POS, QUAD_TRI, normals=np.tile((0.0, 0.0, 1.0), (4, 1)))
    r = make_renderer((24, 24), dtype="f4")
    e.view, e.projection = ortho_view(), ortho_projection()
    img = r.render(flat, e).rgba[..., :3]
    np.testing.assert_allclose(img, 1.0 / np.linalg.norm((0.3, -0.2, -1.0)), rtol=1e-5)


@pytest.mark.parametrize("power", [0.0, 16.0])
def test_no_highlight_on_the_unlit_side(make_renderer, power):
    # L grazes the quad from behind (N.L < 0) while R.E is close to 1 for an eye far along +X:
    # an unguarded port would paint a highlight (and p = 0 would give pow(x, 0) = 1 everywhere).
    flat = s.Mesh(QUAD_POS, QUAD_TRI, normals=np.tile((0.0, 0.0, 1.0), (4, 1)))
    e = SpecularEffect(ambient_color=(0.2, 0.4, 0.6), ambient_intensity=0.5, light_direction=(1.0, 0.0, 0.1),
                       specular_power=power, eye_position=(10.0, 0.0, 0.5))
    L = -unit((1.0, 0.0, 0.1))
    R = 2.0 * L[2] * np.array([0.0, 0.0, 1.0]) - L
    assert L[2] < 0 and R @ unit(np.array([10.0, 0.0, 0.5])) > 0.9       # the trap is set
    r = make_renderer((16, 16), dtype="f4")
    e.view, e.projection = ortho_view(), ortho_projection()
    img = r.render(flat, e).rgba[..., :3]
    np.testing.assert_allclose(img, np.broadcast_to([0.1, 0.2, 0.3], img.shape), rtol=1e-6)


@pytest.mark.parametrize("power", [0.0, 1e-3, 128.0, 1e4])
def test_hard_specular_powers_render_finite(make_renderer, power):
    r = make_renderer((32, 32), dtype="f4", hdr=True)
    e = SpecularEffect(specular_power=power, light_direction=(0.0, 0.0, -1.0))
    img = r.render(s.uv_sphere(12, 24), e, camera=s.Camera(eye=(0, 0, 3))).rgba
    assert np.all(np.isfinite(img))
    assert img[16, 16, 0] > 1.0                   # head-on: ambient + diffuse + a full highlight


def test_zero_normal_gives_ambient_only(make_renderer):
    zero = s.Mesh(QUAD_POS, QUAD_TRI, normals=np.zeros((4, 3)))
    for E in (DiffuseEffect, SpecularEffect):
        e = E(ambient_color=(0.5, 0.5, 0.5), ambient_intensity=0.4, light_direction=(0, 0, -1))
        r = make_renderer((16, 16), dtype="f4")
        e.view, e.projection = ortho_view(), ortho_projection()
        img = r.render(zero, e).rgba[..., :3]
        np.testing.assert_allclose(img, 0.2, rtol=1e-6)


@pytest.mark.parametrize("hdr", [False, True])
def test_vertex_colour_clamps_unless_hdr(make_renderer, hdr):
    e = AmbientEffect(ambient_color=(3.0, 1.0, 0.5), ambient_intensity=1.0)
    img = render_quad(make_renderer, e, size=(8, 8), hdr=hdr)
    want = [3.0, 1.0, 0.5] if hdr else [1.0, 1.0, 0.5]
    np.testing.assert_allclose(img, np.broadcast_to(want, img.shape), rtol=1e-6)


def test_rgba8_target_saturates(make_renderer):
    r = make_renderer((8, 8), dtype="u1")
    e = DiffuseEffect(ambient_intensity=1.0, light_direction=(0, 0, -1))
    img = r.render(s.plane(4.0), e, camera=s.Camera(eye=(0, 0, 2))).rgba
    assert np.all(img == 255)


# --------------------------------------------------------------------------
# the ports against BasicEffect configured as their docstrings say
# --------------------------------------------------------------------------

WORLD = np.diag([1.6, 0.7, 1.2, 1.0]) @ matrix44.create_from_eulers([0.3, 0.5, 0.2], dtype=np.float64)
SPHERE = s.uv_sphere(16, 32)
CAM = s.Camera(eye=(0.5, 1.0, 3.5))


def _compare(make_renderer, hlsl, basic, hdr):
    r = make_renderer((64, 64), dtype="f4", hdr=hdr)
    a = r.render(SPHERE, hlsl, camera=CAM).rgba
    b = r.render(SPHERE, basic, camera=CAM).rgba
    ca, cb = a[..., 3] > 0, b[..., 3] > 0
    assert ca.sum() > 800
    assert np.sum(ca != cb) <= 4, "the same geometry must cover the same pixels"
    both = ca & cb
    np.testing.assert_allclose(a[both], b[both], rtol=0, atol=2e-5)
    return a[both]


@pytest.mark.parametrize("form", ["ambient_light", "material_ambient"])
def test_ambient_effect_equals_basic_effect(make_renderer, form):
    c, k = (0.8, 0.4, 0.9), 0.6
    hlsl = AmbientEffect(world=WORLD, ambient_color=c, ambient_intensity=k)
    b = s.BasicEffect(world=WORLD, lighting_enabled=True, shading="gouraud",
                      ambient_light_color=tuple(k * np.asarray(c)))
    b.directional_light0.enabled = False
    if form == "material_ambient":
        b.diffuse_color = (0.0, 0.0, 0.0)
        b.material.ambient_color = (1.0, 1.0, 1.0)
    px = _compare(make_renderer, hlsl, b, hdr=False)
    np.testing.assert_allclose(px[:, :3], np.broadcast_to(k * np.asarray(c), px[:, :3].shape), rtol=1e-5)


def _basic_twin(world, ka, Ca, Cd, light_direction, spec=None):
    b = s.BasicEffect(world=world, lighting_enabled=True, shading="gouraud",
                      ambient_light_color=tuple(ka * np.asarray(Ca)), diffuse_color=(1, 1, 1))
    b.directional_light0 = s.DirectionalLight(direction=light_direction, diffuse_color=Cd,
                                              specular_color=(0, 0, 0), ambient_color=(0, 0, 0))
    if spec is None:
        b.specular_color = (0, 0, 0)
    else:
        Cs, ks, p = spec
        b.specular_model = "phong"
        b.local_viewer = True
        b.specular_color = (1, 1, 1)
        b.specular_power = p
        b.directional_light0.specular_color = tuple(ks * np.asarray(Cs))
    return b


@pytest.mark.parametrize("hdr", [False, True])
def test_diffuse_effect_equals_basic_effect(make_renderer, hdr):
    kw = dict(ambient_color=(0.3, 0.5, 0.7), ambient_intensity=0.4, diffuse_color=(0.9, 0.8, 0.6),
              light_direction=(-1.0, -0.5, -1.5))
    hlsl = DiffuseEffect(world=WORLD, **kw)
    b = _basic_twin(WORLD, 0.4, kw["ambient_color"], kw["diffuse_color"], kw["light_direction"])
    px = _compare(make_renderer, hlsl, b, hdr)
    assert px[:, 0].max() - px[:, 0].min() > 0.5          # really lit, not flat


@pytest.mark.parametrize("power", [0.0, 12.0, 60.0])
@pytest.mark.parametrize("hdr", [False, True])
def test_specular_effect_equals_basic_effect(make_renderer, hdr, power):
    kw = dict(ambient_color=(0.2, 0.4, 0.6), ambient_intensity=0.5, diffuse_color=(0.7, 0.6, 0.5),
              light_direction=(-1.0, -0.5, -1.5), specular_color=(0.9, 0.8, 0.3), specular_intensity=0.8,
              specular_power=power)
    hlsl = SpecularEffect(world=WORLD, **kw)
    b = _basic_twin(WORLD, 0.5, kw["ambient_color"], kw["diffuse_color"], kw["light_direction"],
                    spec=(kw["specular_color"], 0.8, power))
    px = _compare(make_renderer, hlsl, b, hdr)
    if hdr and power < 20:
        assert px[:, :3].max() > 1.0                     # HDR kept: no clamp per vertex


# --------------------------------------------------------------------------
# eye position
# --------------------------------------------------------------------------

def test_eye_position_is_derived_from_the_inverted_view():
    e = SpecularEffect()
    assert e.eye_position == (0.0, 0.0, 0.0)
    e.view = s.look_at((1.0, -2.0, 3.5), (0.2, 0.1, 0.0), (0, 1, 0))
    np.testing.assert_allclose(e.eye_position, (1.0, -2.0, 3.5), atol=1e-12)
    u = e.prepare().uniforms
    np.testing.assert_array_equal(np.frombuffer(u["eye_position"], np.float32), np.float32([1.0, -2.0, 3.5]))
    e.eye_position = (5.0, 6.0, 7.0)
    assert e.eye_position == (5.0, 6.0, 7.0)
    e.view = s.look_at((0.0, 0.0, 9.0), (0, 0, 0), (0, 1, 0))
    assert e.eye_position == (5.0, 6.0, 7.0)            # the override wins over the view
    e.eye_position = None
    np.testing.assert_allclose(e.eye_position, (0.0, 0.0, 9.0), atol=1e-12)


def test_eye_position_override_changes_the_highlight(make_renderer):
    r = make_renderer((32, 32), dtype="f4")
    e = SpecularEffect(light_direction=(0, 0, -1), specular_power=8, ambient_intensity=0.0,
                       diffuse_color=(0, 0, 0))
    a = r.render(SPHERE, e, camera=s.Camera(eye=(0, 0, 3))).rgba
    e.eye_position = (3.0, 0.0, 0.0)
    b = r.render(SPHERE, e, camera=s.Camera(eye=(0, 0, 3))).rgba
    assert a[16, 16, 0] > 0.8 and b[16, 16, 0] < 0.05


def test_world_inverse_transpose_is_float64_inverse_transpose():
    e = DiffuseEffect(world=WORLD)
    want = np.linalg.inv(WORLD[:3, :3]).T
    np.testing.assert_allclose(e.world_inverse_transpose, want, rtol=1e-14)
    got = np.frombuffer(e.prepare().uniforms["world_inverse_transpose"], np.float32).reshape(3, 3)
    np.testing.assert_array_equal(got, want.astype(np.float32))


def test_light_direction_is_uploaded_normalised():
    e = DiffuseEffect(light_direction=(0.0, 3e-30, -4e-30))
    got = np.frombuffer(e.prepare().uniforms["light_direction"], np.float32)
    np.testing.assert_allclose(got, [0.0, 0.6, -0.8], rtol=1e-7)
    e.light_direction = (1e300, 0.0, 1e300)
    got = np.frombuffer(e.prepare().uniforms["light_direction"], np.float32)
    np.testing.assert_allclose(got, [math.sqrt(0.5), 0.0, math.sqrt(0.5)], rtol=1e-7)


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------

@pytest.mark.parametrize("cls, kw, message", [
    (AmbientEffect, dict(ambient_color=(-0.1, 0, 0)), r"ambient_color: expected colour components >= 0"),
    (AmbientEffect, dict(ambient_color=(0, NAN, 0)), r"ambient_color: expected finite values"),
    (AmbientEffect, dict(ambient_intensity=NAN), r"ambient_intensity: expected a finite number"),
    (AmbientEffect, dict(ambient_intensity=-0.5), r"ambient_intensity: expected >= 0, got -0\.5"),
    (AmbientEffect, dict(ambient_intensity="bright"), r"ambient_intensity: expected a number"),
    (AmbientEffect, dict(world=np.eye(3)), r"world: expected a 4x4 matrix, got shape \(3, 3\)"),
    (AmbientEffect, dict(view=np.full((4, 4), np.inf)), r"view: expected finite values"),
    (AmbientEffect, dict(projection=[[1, 2]]), r"projection: expected a 4x4 matrix"),
    (AmbientEffect, dict(diffuse_color=(1, 1, 1)), r"AmbientEffect: unknown property 'diffuse_color'"),
    (AmbientEffect, dict(dirty=1), r"AmbientEffect: unknown property 'dirty'"),
    (DiffuseEffect, dict(light_direction=(0, 0, 0)), r"light_direction: expected a non-zero vector"),
    (DiffuseEffect, dict(light_direction=(NAN, 0, 1)), r"light_direction: expected finite values"),
    (DiffuseEffect, dict(light_direction=(0, 1)), r"light_direction: expected 3 components"),
    (DiffuseEffect, dict(diffuse_color=(1, np.inf, 0)), r"diffuse_color: expected finite values"),
    (DiffuseEffect, dict(diffuse_color=(1, -2, 0)), r"diffuse_color: expected colour components >= 0"),
    (DiffuseEffect, dict(specular_power=4), r"DiffuseEffect: unknown property 'specular_power'"),
    (SpecularEffect, dict(specular_power=-1), r"specular_power: expected >= 0, got -1"),
    (SpecularEffect, dict(specular_power=np.inf), r"specular_power: expected a finite number"),
    (SpecularEffect, dict(specular_intensity=-0.1), r"specular_intensity: expected >= 0"),
    (SpecularEffect, dict(specular_color=(0, 0, -1)), r"specular_color: expected colour components >= 0"),
    (SpecularEffect, dict(eye_position=(0, NAN, 0)), r"eye_position: expected finite values"),
])
def test_validation_errors_name_the_argument(cls, kw, message):
    with pytest.raises(InvalidArgumentError, match=message):
        cls(**kw)


def test_failed_set_changes_nothing():
    e = SpecularEffect(specular_power=8)
    e.prepare()
    with pytest.raises(InvalidArgumentError):
        e.specular_power = -2
    with pytest.raises(InvalidArgumentError):
        e.light_direction = (0, 0, 0)
    assert e.specular_power == 8.0 and e.light_direction == (0.0, -1.0, 0.0)
    assert e.dirty == HlslDirtyFlags.NONE


def test_colour_accepts_a_shadelab_colour():
    e = AmbientEffect(ambient_color=s.Color(0.25, 0.5, 1.0, 0.3))
    assert e.ambient_color == (0.25, 0.5, 1.0)


@pytest.mark.parametrize("cls", [DiffuseEffect, SpecularEffect])
def test_singular_world_fails_before_any_draw(renderer, cls):
    first = renderer.render(s.plane(), AmbientEffect(), camera=s.Camera(), clear_color=(1, 0, 0, 1)).rgba
    e = cls(world=np.diag([1.0, 1.0, 0.0, 1.0]))
    with pytest.raises(InvalidArgumentError, match=r"world: the world matrix is singular .* needs an invertible"):
        renderer.render(s.plane(), e, camera=s.Camera(), clear_color=(0, 1, 0, 1))
    assert np.array_equal(renderer.target.read_rgba(), first)
    AmbientEffect(world=np.diag([1.0, 1.0, 0.0, 1.0])).prepare()      # no normals: nothing to invert


def test_singular_view_needs_an_eye_position():
    e = SpecularEffect(view=np.zeros((4, 4)))
    with pytest.raises(InvalidArgumentError, match=r"view: the view matrix is singular .*set eye_position"):
        e.prepare()
    e.eye_position = (0, 0, 3)
    e.prepare()
    DiffuseEffect(view=np.zeros((4, 4))).prepare()                     # no eye: nothing to invert


def test_missing_normals_are_reported(renderer):
    no_normals = s.Mesh(QUAD_POS, QUAD_TRI)
    renderer.render(no_normals, AmbientEffect(), camera=s.Camera())    # positions are all it reads
    with pytest.raises(InvalidArgumentError, match=r"needs vertex normals"):
        renderer.render(no_normals, DiffuseEffect(), camera=s.Camera())


# --------------------------------------------------------------------------
# dirty flags, uploads, variants
# --------------------------------------------------------------------------

def test_setting_the_same_value_raises_no_bit():
    e = SpecularEffect(world=WORLD, ambient_color=(0.1, 0.2, 0.3))
    assert e.dirty == HlslDirtyFlags.ALL
    e.prepare()
    assert e.dirty == HlslDirtyFlags.NONE
    e.world = WORLD.copy()
    e.ambient_color = (0.1, 0.2, 0.3)
    e.specular_power = 16
    e.light_direction = (0, -1, 0)
    e.eye_position = None
    assert e.dirty == HlslDirtyFlags.NONE
    e.world = np.eye(4)
    assert e.dirty == HlslDirtyFlags.WORLD
    e.specular_intensity = 0.5
    e.view = np.eye(4)                                             # the same identity: no bit
    assert e.dirty == HlslDirtyFlags.WORLD | HlslDirtyFlags.MATERIAL
    e.eye_position = (0, 0, 1)
    assert e.dirty & HlslDirtyFlags.EYE


def test_uploads_only_what_changed(renderer):
    e = SpecularEffect(light_direction=(0, 0, -1))
    cam = s.Camera(eye=(0, 0, 3))
    key = renderer.render(SPHERE, e, camera=cam).variants[0]
    entry = renderer.programs.get(key)
    assert entry.uploads == 12            # every uniform of the specular effect once
    renderer.render(SPHERE, e, camera=cam)
    e.ambient_color = (1, 1, 1)
    renderer.render(SPHERE, e, camera=s.Camera(eye=(0, 0, 3)))
    assert entry.uploads == 12
    e.ambient_color = (0.5, 0.5, 0.5)
    renderer.render(SPHERE, e, camera=cam)
    assert entry.uploads == 13
    renderer.render(SPHERE, e, camera=s.Camera(eye=(0, 1, 3)))     # view and the derived eye
    assert entry.uploads == 15
    e.eye_position = (0, 1, 3)                                    # the same eye, now explicit
    renderer.render(SPHERE, e, camera=s.Camera(eye=(0, 1, 3)))
    assert entry.uploads == 15
    e.world = np.diag([2.0, 1.0, 1.0, 1.0])                       # world and its normal matrix
    renderer.render(SPHERE, e, camera=s.Camera(eye=(0, 1, 3)))
    assert entry.uploads == 17


def test_new_effect_at_a_reused_address_uploads_its_uniforms(make_renderer):
    r = make_renderer((8, 8), dtype="f4")
    got = []
    for c in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]:
        e = AmbientEffect(ambient_color=c, ambient_intensity=1.0)
        got.append(tuple(r.render(s.plane(4.0), e, camera=s.Camera()).rgba[4, 4, :3]))
        del e
    assert got == [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]


def test_variants_and_cache(make_renderer):
    for cls, name in ((AmbientEffect, "ambient_effect"), (DiffuseEffect, "diffuse_effect"),
                      (SpecularEffect, "specular_effect")):
        e = cls()
        assert e.variant.effect == name
        assert e.defines(TargetFormat("u1")) == {"CLAMP_VERTEX_COLOR": 1, "HALF_FLOAT_OUTPUT": 0}
        assert e.defines(TargetFormat("f4", hdr=True)) == {"CLAMP_VERTEX_COLOR": 0, "HALF_FLOAT_OUTPUT": 0}
        assert e.defines(TargetFormat("f2", hdr=True)) == {"CLAMP_VERTEX_COLOR": 0, "HALF_FLOAT_OUTPUT": 1}
        p = e.prepare(TargetFormat("f4"))
        assert p.flat is False
        assert p.attributes == (("position",) if cls is AmbientEffect else ("position", "normal"))
        assert e.prepare(TargetFormat("f4")) is p          # unchanged: the cached draw
    r = make_renderer((16, 16), dtype="f4")
    e = SpecularEffect()
    for i in range(4):
        e.ambient_intensity = 0.1 * i
        r.render(SPHERE, e, camera=CAM)
    assert len(r.programs) == 1 and r.programs.compiles == 1


def test_half_float_target_renders(make_renderer):
    r = make_renderer((16, 16), dtype="f2", hdr=True)
    e = AmbientEffect(ambient_color=(1e6, 2.0, 0.5), ambient_intensity=1.0)
    img = r.render(s.plane(4.0), e, camera=s.Camera(eye=(0, 0, 2))).rgba
    np.testing.assert_allclose(img[8, 8, :3], [65504.0, 2.0, 0.5])


def test_mixed_draw_with_basic_effect(make_renderer):
    r = make_renderer((32, 32), dtype="f4")
    left = s.uv_sphere(8, 16).transformed(matrix44.create_from_translation((-1.2, 0, 0), dtype=np.float64))
    right = s.uv_sphere(8, 16).transformed(matrix44.create_from_translation((1.2, 0, 0), dtype=np.float64))
    b = s.BasicEffect(diffuse_color=(0, 1, 0))
    a = AmbientEffect(ambient_color=(1, 0, 0), ambient_intensity=1.0)
    f = r.render([(left, a), (right, b)], camera=s.Camera(eye=(0, 0, 5)))
    np.testing.assert_array_equal(f.rgba[16, 8, :3], [1, 0, 0])
    np.testing.assert_array_equal(f.rgba[16, 24, :3], [0, 1, 0])
    assert [k.effect for k in f.variants] == ["ambient_effect", "basic_effect"]
