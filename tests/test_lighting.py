"""Property tests of BasicEffect's lighting maths on GPU renders (float targets).

Expected values never come from shadelab: cameras are built here by hand
(row-vector matrices, docs/CONVENTIONS.md), pixel centres are unprojected
analytically onto the plane z = 0, and the lighting equation of docs/LIGHTING.md
section 1 is evaluated in float64 at that surface point.

Geometry used throughout: the plane z = 0 facing +Z (``shadelab.plane``), seen
by a perspective camera at ``EYE`` looking down -Z with no rotation, so a
pixel centre (col, row) maps to the world point

    x_ndc = 2 (col + 1/2) / W - 1,   y_ndc = 1 - 2 (row + 1/2) / H   (top-left origin)
    P = EYE + EYE_z * (x_ndc * aspect / f, y_ndc / f, -1),   f = 1 / tan(fov_y / 2).
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

import shadelab as s
from shadelab.effects import MAX_LIGHTS_PER_TYPE, EffectDirtyFlags, TargetFormat
from shadelab.errors import InvalidArgumentError, LimitExceededError

pytestmark = pytest.mark.gl

EYE = np.array([0.3, -0.2, 3.0])
FOV_Y = 60.0
NEAR, FAR = 0.5, 20.0


# --------------------------------------------------------------------------
# hand-made camera and float64 reference
# --------------------------------------------------------------------------

def view_matrix(eye=EYE) -> np.ndarray:
    """Row-vector view of a camera at ``eye`` looking down -Z, +Y up (a pure translation)."""
    v = np.eye(4)
    v[3, :3] = -np.asarray(eye, dtype=np.float64)
    return v


def perspective_matrix(aspect: float, fov_y: float = FOV_Y, near: float = NEAR, far: float = FAR) -> np.ndarray:
    """OpenGL's perspective matrix in the row-vector convention (p_clip = p @ M)."""
    f = 1.0 / math.tan(math.radians(fov_y) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = -1.0
    m[3, 2] = 2.0 * far * near / (near - far)
    return m


def pixel_to_plane(col: float, row: float, w: int, h: int, eye=EYE) -> np.ndarray:
    """World point on z = 0 seen through the centre of pixel (col, row)."""
    f = 1.0 / math.tan(math.radians(FOV_Y) / 2.0)
    x_ndc = 2.0 * (col + 0.5) / w - 1.0
    y_ndc = 1.0 - 2.0 * (row + 0.5) / h
    d = np.array([x_ndc * (w / h) / f, y_ndc / f, -1.0])
    return np.asarray(eye, dtype=np.float64) + eye[2] * d


def plane_to_pixel(p: np.ndarray, w: int, h: int, eye=EYE) -> tuple[float, float]:
    """(col, row) in pixel units (centres at integers) of world point ``p`` on z = 0."""
    f = 1.0 / math.tan(math.radians(FOV_Y) / 2.0)
    pv = np.asarray(p, dtype=np.float64) - eye
    x_ndc = f / (w / h) * pv[0] / -pv[2]
    y_ndc = f * pv[1] / -pv[2]
    return (x_ndc + 1.0) / 2.0 * w - 0.5, (1.0 - y_ndc) / 2.0 * h - 0.5


def unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def shade64(P, N, eye, material: dict, ambient_light, lights: list[dict], model: str) -> np.ndarray:
    """docs/LIGHTING.md section 1 in float64 (local viewer), written from the text, not from the shader."""
    P, N = np.asarray(P, float), unit(N)
    V = unit(np.asarray(eye, float) - P)
    Ma, Md, Ms = (np.asarray(material[k], float) for k in ("ambient", "diffuse", "specular"))
    p = material["power"]
    c = np.asarray(material["emissive"], float) + np.asarray(ambient_light, float) * Ma
    for li in lights:
        if li["type"] == "dir":
            L = -unit(li["direction"])
            att = spot = 1.0
        else:
            toL = np.asarray(li["position"], float) - P
            d = np.linalg.norm(toL)
            L = toL / d
            k0, k1, k2 = li.get("attenuation", (1.0, 0.0, 0.0))
            att = 1.0 / (k0 + k1 * d + k2 * d * d)
            spot = 1.0
            if li["type"] == "spot":
                cos_angle = float(np.dot(-L, unit(li["direction"])))
                cos_cut = math.cos(math.radians(li["cutoff"]))
                spot = 0.0 if cos_angle < cos_cut else cos_angle ** li["exponent"]
        n_dot_l = float(np.dot(N, L))
        term = np.asarray(li["ambient"], float) * Ma + max(n_dot_l, 0.0) * np.asarray(li["diffuse"], float) * Md
        if n_dot_l > 0.0:
            if model == "blinn":
                x = float(np.dot(N, unit(L + V)))
            else:
                R = 2.0 * n_dot_l * N - L          # reflect(-L, N)
                x = float(np.dot(R, V))
            sp = 1.0 if p == 0 else max(x, 0.0) ** p
            term = term + sp * np.asarray(li["specular"], float) * Ms
        c = c + att * spot * term
    return c


def make_light(li: dict):
    """The shadelab light for a reference light dict."""
    common = dict(diffuse_color=li["diffuse"], specular_color=li["specular"], ambient_color=li["ambient"])
    if li["type"] == "dir":
        return s.DirectionalLight(direction=li["direction"], **common)
    if li["type"] == "point":
        return s.PointLight(position=li["position"], attenuation=li["attenuation"], **common)
    return s.SpotLight(position=li["position"], attenuation=li["attenuation"], direction=li["direction"],
                       cutoff=li["cutoff"], exponent=li["exponent"], **common)


def plane_effect(size: tuple[int, int], **kw) -> s.BasicEffect:
    e = s.BasicEffect(lighting_enabled=True, **kw)
    e.view = view_matrix()
    e.projection = perspective_matrix(size[0] / size[1])
    return e


PLANE = s.plane(8.0)


# --------------------------------------------------------------------------
# ambient, Lambert, specular peak
# --------------------------------------------------------------------------

@pytest.mark.parametrize("shading", ["gouraud", "phong", "flat"])
def test_ambient_only_output_is_flat(make_renderer, shading):
    r = make_renderer((48, 48), dtype="f4")
    e = s.BasicEffect(lighting_enabled=True, shading=shading, ambient_light_color=(0.3, 0.2, 0.1),
                      diffuse_color=(0.5, 1.0, 0.8))
    e.directional_light0.enabled = False
    f = r.render(s.uv_sphere(12, 24), e, camera=s.Camera(eye=(0.4, 0.7, 3.0)), clear_color=(0, 0, 0, 0))
    covered = f.rgba[..., 3] > 0
    assert covered.sum() > 300
    px = f.rgba[covered][:, :3]
    want = [0.3 * 0.5, 0.2 * 1.0, 0.1 * 0.8]
    if shading == "gouraud":
        # llvmpipe's perspective-correct interpolation of equal vertex colours is not
        # exact: a few float32 ulps (measured <= 4e-6 relative) from pixel to pixel.
        np.testing.assert_allclose(px, np.broadcast_to(want, px.shape), rtol=1e-5)
    else:
        assert np.all(px == px[0]), "ambient-only output must be the same in every covered pixel"
        np.testing.assert_allclose(px[0], want, rtol=1e-6)


def test_lambert_falls_off_away_from_a_point_light_on_a_plane(make_renderer):
    w = h = 64
    r = make_renderer((w, h), dtype="f4", hdr=True)
    e = plane_effect((w, h), shading="phong")
    e.directional_light0.enabled = False
    foot = np.array([-0.5, 0.1, 0.0])
    e.point_lights = [s.PointLight(position=foot + (0, 0, 0.8), specular_color=(0, 0, 0))]
    f = r.render(PLANE, e, clear_color=(0, 0, 0, 0)).rgba[..., 0].astype(np.float64)
    col0, row0 = plane_to_pixel(foot, w, h)
    row = int(round(row0))
    c = int(math.ceil(col0))
    line = f[row, c:]                       # from the light's foot towards the right edge
    assert line.size > 20
    assert np.all(np.diff(line) < 0), "Lambert must fall off strictly away from the light"
    left = f[row, : int(math.floor(col0)) + 1][::-1]
    assert np.all(np.diff(left) < 0)


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_lambert_falls_off_across_a_sphere(make_renderer, shading):
    r = make_renderer((64, 64), dtype="f4")
    e = s.BasicEffect(lighting_enabled=True, shading=shading)
    e.directional_light0.direction = (0.0, 0.0, -1.0)       # from the camera into the scene
    f = r.render(s.uv_sphere(24, 48), e, camera=s.Camera(eye=(0, 0, 3)), clear_color=(0, 0, 0, 0))
    row = f.rgba[31, 32:, 0].astype(np.float64)
    row = row[f.rgba[31, 32:, 3] > 0]
    assert row.size > 10
    slack = 0.0 if shading == "phong" else 1e-6            # Gouraud: linear between vertices
    assert np.all(np.diff(row) <= slack)
    assert row[0] > 0.99 and row[0] - row[-1] > 0.3


def _peak_case(case):
    """(light for BasicEffect, predicted mirror point on z = 0)."""
    if case == "directional":
        d = np.array([0.3, -0.25, -1.0])
        L = -unit(d)
        R = np.array([-L[0], -L[1], L[2]])                   # reflect(-L, N) for N = +Z
        t = EYE[2] / R[2]
        return s.DirectionalLight(direction=d, specular_color=(1, 1, 1)), EYE - t * R
    S = np.array([-0.6, 0.5, 1.5])
    mirror = S * (1, 1, -1)
    t = EYE[2] / (EYE[2] + S[2])
    return s.PointLight(position=S, specular_color=(1, 1, 1)), EYE + t * (mirror - EYE)


@pytest.mark.parametrize("model", ["phong", "blinn"])
@pytest.mark.parametrize("case", ["directional", "point"])
def test_specular_peak_sits_at_the_mirror_point(make_renderer, model, case):
    # On a plane, R.V = 1 and N.H = 1 at the same point, where V is the mirror of L:
    # both models peak where the angle of incidence equals the angle of reflection.
    w = h = 96
    r = make_renderer((w, h), dtype="f4", hdr=True)
    e = plane_effect((w, h), shading="phong", specular_model=model, diffuse_color=(0, 0, 0),
                     specular_power=300.0)
    light, predicted = _peak_case(case)
    if case == "directional":
        e.directional_light0 = light
    else:
        e.directional_light0.enabled = False
        e.point_lights = [light]
    img = r.render(PLANE, e, clear_color=(0, 0, 0, 0)).rgba[..., 0]
    row, col = np.unravel_index(int(np.argmax(img)), img.shape)
    pc, pr = plane_to_pixel(predicted, w, h)
    assert 5 < pc < w - 5 and 5 < pr < h - 5, "the predicted peak must lie well inside the image"
    assert math.hypot(col - pc, row - pr) <= 1.5, f"peak at {(col, row)}, predicted {(pc, pr)}"
    assert img.max() > 0.9                   # the peak pixel's centre is near, not at, the mirror point


# --------------------------------------------------------------------------
# slots, zero lights, far point lights
# --------------------------------------------------------------------------

def _light_kw():
    return dict(direction=(0.2, -0.4, -1.0), diffuse_color=(0.8, 0.5, 0.3), specular_color=(0.6, 0.6, 0.2),
                ambient_color=(0.05, 0.02, 0.0))


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_light_in_slot_0_renders_as_in_slot_2(make_renderer, shading):
    r = make_renderer((48, 48), dtype="f4")
    cam = s.Camera(eye=(0.5, 0.8, 3.0))
    mesh = s.uv_sphere(12, 24)
    a = s.BasicEffect(lighting_enabled=True, shading=shading, ambient_light_color=(0.1, 0.1, 0.1))
    a.directional_light0 = s.DirectionalLight(**_light_kw())
    b = s.BasicEffect(lighting_enabled=True, shading=shading, ambient_light_color=(0.1, 0.1, 0.1))
    b.directional_light0.enabled = False
    b.directional_light2 = s.DirectionalLight(**_light_kw())
    fa = r.render(mesh, a, camera=cam).rgba
    fb = r.render(mesh, b, camera=cam).rgba
    assert fa[..., 3].sum() > 100
    assert np.array_equal(fa, fb)


def test_point_light_in_list_slot_0_renders_as_in_slot_2(make_renderer):
    r = make_renderer((48, 48), dtype="f4")
    cam = s.Camera(eye=(0.0, 0.5, 3.0))
    pl = dict(position=(1.0, 1.5, 2.0), attenuation=(1.0, 0.1, 0.02), diffuse_color=(0.9, 0.7, 0.4))
    a = s.BasicEffect(lighting_enabled=True, shading="phong", point_lights=[s.PointLight(**pl)])
    b = s.BasicEffect(lighting_enabled=True, shading="phong",
                      point_lights=[s.PointLight(enabled=False), s.PointLight(enabled=False, position=(5, 5, 5)),
                                    s.PointLight(**pl)])
    a.directional_light0.enabled = b.directional_light0.enabled = False
    mesh = s.uv_sphere(12, 24)
    assert np.array_equal(r.render(mesh, a, camera=cam).rgba, r.render(mesh, b, camera=cam).rgba)


@pytest.mark.parametrize("kind", ["dir", "point", "spot"])
def test_light_of_zero_colour_equals_no_light(make_renderer, kind):
    r = make_renderer((48, 48), dtype="f4")
    cam = s.Camera(eye=(0.5, 0.8, 3.0))
    mesh = s.uv_sphere(12, 24)
    base = dict(lighting_enabled=True, shading="phong", ambient_light_color=(0.2, 0.1, 0.3),
                emissive_color=(0.05, 0.0, 0.0))
    none = s.BasicEffect(**base)
    none.directional_light0.enabled = False
    zero = s.BasicEffect(**base)
    black = dict(diffuse_color=(0, 0, 0), specular_color=(0, 0, 0), ambient_color=(0, 0, 0))
    if kind == "dir":
        zero.directional_light0 = s.DirectionalLight(direction=(0, 0, -1), **black)
    else:
        zero.directional_light0.enabled = False
        cls = s.PointLight if kind == "point" else s.SpotLight
        setattr(zero, "point_lights" if kind == "point" else "spot_lights", [cls(position=(0, 0, 2), **black)])
    assert zero.defines() != none.defines()          # the zero light is really drawn
    assert np.array_equal(r.render(mesh, zero, camera=cam).rgba, r.render(mesh, none, camera=cam).rgba)


def test_far_point_light_approaches_a_directional_light(make_renderer):
    w = h = 48
    r = make_renderer((w, h), dtype="f4", hdr=True)
    d = unit([0.4, -0.3, -1.0])
    light = dict(diffuse_color=(0.8, 0.7, 0.6), specular_color=(0.5, 0.5, 0.5))
    ref = plane_effect((w, h), shading="phong", specular_model="phong", specular_power=8.0)
    ref.directional_light0 = s.DirectionalLight(direction=d, **light)
    want = r.render(PLANE, ref).rgba[..., :3].astype(np.float64)
    errors = []
    effects = []                                       # kept alive: see test_new_effect_never_inherits...
    for dist in (1e1, 1e2, 1e3, 1e4):
        e = plane_effect((w, h), shading="phong", specular_model="phong", specular_power=8.0)
        e.directional_light0.enabled = False
        e.point_lights = [s.PointLight(position=-d * dist, attenuation=(1, 0, 0), **light)]
        effects.append(e)
        errors.append(float(np.max(np.abs(r.render(PLANE, e).rgba[..., :3] - want))))
    assert all(a > b for a, b in pairwise(errors)), errors
    assert errors[0] > 1e-2 and errors[-1] < 1e-3, errors


# --------------------------------------------------------------------------
# single-pixel probes against the float64 equation
# --------------------------------------------------------------------------

MATERIAL = dict(diffuse=(0.6, 0.5, 0.4), ambient=(0.3, 0.2, 0.35), specular=(0.5, 0.6, 0.7),
                emissive=(0.01, 0.02, 0.03), power=8.0)
AMBIENT_LIGHT = (0.05, 0.06, 0.07)
PROBE_LIGHTS = {
    "directional": dict(type="dir", direction=(0.35, -0.3, -1.0), diffuse=(0.8, 0.7, 0.6),
                        specular=(0.9, 0.8, 0.7), ambient=(0.02, 0.03, 0.04)),
    "point": dict(type="point", position=(0.4, 0.3, 1.2), attenuation=(0.6, 0.3, 0.2), diffuse=(1.2, 1.0, 0.8),
                  specular=(1.0, 0.9, 0.8), ambient=(0.05, 0.04, 0.03)),
    "spot": dict(type="spot", position=(0.2, -0.1, 1.5), direction=(-0.1, 0.1, -1.0), cutoff=52.0,
                 exponent=2.0, attenuation=(0.8, 0.2, 0.1), diffuse=(1.1, 1.0, 0.9), specular=(0.8, 0.8, 0.9),
                 ambient=(0.03, 0.03, 0.03)),
}
PROBES = [(8, 8), (20, 40), (32, 32), (44, 14), (52, 50), (12, 55), (60, 30)]   # (row, col)


@pytest.mark.parametrize("model", ["blinn", "phong"])
@pytest.mark.parametrize("kind", list(PROBE_LIGHTS))
def test_pixel_probes_match_the_float64_equation(make_renderer, kind, model):
    w = h = 64
    r = make_renderer((w, h), dtype="f4", hdr=True)
    m = MATERIAL
    e = plane_effect((w, h), shading="phong", specular_model=model, diffuse_color=m["diffuse"],
                     specular_color=m["specular"], emissive_color=m["emissive"], specular_power=m["power"],
                     ambient_light_color=AMBIENT_LIGHT)
    e.material.ambient_color = m["ambient"]
    li = PROBE_LIGHTS[kind]
    if kind == "directional":
        e.directional_light0 = make_light(li)
    else:
        e.directional_light0.enabled = False
        setattr(e, "point_lights" if kind == "point" else "spot_lights", [make_light(li)])
    img = r.render(PLANE, e, clear_color=(0, 0, 0, 0)).rgba
    base = np.asarray(m["emissive"]) + np.asarray(AMBIENT_LIGHT) * np.asarray(m["ambient"])
    inside = 0
    for row, col in PROBES:
        P = pixel_to_plane(col, row, w, h)
        want = shade64(P, (0, 0, 1), EYE, m, AMBIENT_LIGHT, [li], model)
        got = img[row, col, :3].astype(np.float64)
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-7, err_msg=f"pixel (row {row}, col {col}) P={P}")
        inside += not np.allclose(want, base)
    assert inside >= 4, "most probes must see the light"


def test_spot_cone_probe_outside_gets_no_light(make_renderer):
    w = h = 64
    r = make_renderer((w, h), dtype="f4", hdr=True)
    e = plane_effect((w, h), shading="phong", ambient_light_color=(0.1, 0.1, 0.1))
    e.directional_light0.enabled = False
    e.spot_lights = [s.SpotLight(position=(0.3, -0.2, 1.0), direction=(0, 0, -1), cutoff=20.0)]
    img = r.render(PLANE, e).rgba
    hit = 0
    for row in range(0, h, 3):
        for col in range(0, w, 3):
            P = pixel_to_plane(col, row, w, h)
            ang = math.degrees(math.atan2(math.hypot(P[0] - 0.3, P[1] + 0.2), 1.0))
            if ang > 21.0:
                np.testing.assert_array_equal(img[row, col, :3], np.float32(0.1))
            elif ang < 19.0:
                assert img[row, col, 0] > 0.5
                hit += 1
    assert hit > 3


# --------------------------------------------------------------------------
# saturation and HDR
# --------------------------------------------------------------------------

def _three_lights(shading, size):
    e = plane_effect(size, shading=shading)
    for light in e.directional_lights:
        light.enabled = True
        light.direction = (0, 0, -1)
        light.diffuse_color = (0.6, 0.6, 0.6)
    return e


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_float_hdr_target_keeps_values_above_one(make_renderer, shading):
    r = make_renderer((32, 32), dtype="f4", hdr=True)
    img = r.render(PLANE, _three_lights(shading, (32, 32))).rgba
    np.testing.assert_allclose(img[..., :3], 1.8, rtol=1e-6)


def test_float_target_without_hdr_clamps_per_vertex_lighting(make_renderer):
    r = make_renderer((32, 32), dtype="f4", hdr=False)
    img = r.render(PLANE, _three_lights("gouraud", (32, 32))).rgba
    np.testing.assert_array_equal(img[..., :3], 1.0)
    img = r.render(PLANE, _three_lights("phong", (32, 32))).rgba       # per pixel: never clamped
    np.testing.assert_allclose(img[..., :3], 1.8, rtol=1e-6)


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_rgba8_target_saturates_to_255(make_renderer, shading):
    r = make_renderer((32, 32), dtype="u1")
    img = r.render(PLANE, _three_lights(shading, (32, 32))).rgba
    assert img.dtype == np.uint8
    assert np.all(img == 255)


# --------------------------------------------------------------------------
# XNA defaults and the default rig
# --------------------------------------------------------------------------

def test_basic_effect_defaults_match_xna():
    e = s.BasicEffect()
    assert e.specular_color == (1.0, 1.0, 1.0)
    assert e.specular_power == 16.0
    assert e.diffuse_color == (1.0, 1.0, 1.0)
    assert e.emissive_color == (0.0, 0.0, 0.0)
    assert e.alpha == 1.0
    assert e.ambient_light_color == (0.0, 0.0, 0.0)
    assert e.lighting_enabled is False and e.prefer_per_pixel_lighting is False
    assert e.vertex_color_enabled is False and e.fog_enabled is False
    assert (e.fog_start, e.fog_end, e.fog_color) == (0.0, 1.0, (0.0, 0.0, 0.0))
    assert e.directional_light0.enabled is True
    assert e.directional_light1.enabled is False and e.directional_light2.enabled is False
    for m in (e.world, e.view, e.projection):
        np.testing.assert_array_equal(m, np.eye(4))
    assert e.shading == "gouraud" and e.specular_model == "blinn" and e.local_viewer is True
    e.prefer_per_pixel_lighting = True
    assert e.shading == "phong"


def test_enable_default_lighting_is_xnas_rig():
    e = s.BasicEffect()
    e.enable_default_lighting()
    assert e.lighting_enabled is True
    assert e.ambient_light_color == (0.05333332, 0.09882354, 0.1819608)
    rig = [
        ((-0.5265408, -0.5735765, -0.6275069), (1, 0.9607844, 0.8078432), (1, 0.9607844, 0.8078432)),
        ((0.7198464, 0.3420201, 0.6040227), (0.9647059, 0.7607844, 0.4078432), (0, 0, 0)),
        ((0.4545195, -0.7660444, 0.4545195), (0.3231373, 0.3607844, 0.3937255), (0.3231373, 0.3607844, 0.3937255)),
    ]
    lights = (e.directional_light0, e.directional_light1, e.directional_light2)
    for light, (d, diff, spec) in zip(lights, rig, strict=True):
        assert light.enabled is True
        assert light.direction == d
        assert light.diffuse_color == diff
        assert light.specular_color == spec
        assert abs(np.linalg.norm(d) - 1.0) < 1e-6          # XNA's directions are unit vectors
    assert e.defines()["NUM_DIR_LIGHTS"] == 3


# --------------------------------------------------------------------------
# validation (asserted by message)
# --------------------------------------------------------------------------

NAN = float("nan")


@pytest.mark.parametrize("make, message", [
    (lambda: s.DirectionalLight(direction=(0, 0, 0)), r"DirectionalLight\.direction: expected a non-zero vector"),
    (lambda: s.DirectionalLight(direction=(NAN, 0, 1)), r"DirectionalLight\.direction: expected finite values"),
    (lambda: s.DirectionalLight(direction=(1, 0)), r"DirectionalLight\.direction: expected 3 components"),
    (lambda: s.DirectionalLight(diffuse_color=(-0.1, 0, 0)),
     r"DirectionalLight\.diffuse_color: expected colour components >= 0"),
    (lambda: s.DirectionalLight(enabled=1), r"DirectionalLight\.enabled: expected True or False, got 1"),
    (lambda: s.DirectionalLight(colour=(1, 1, 1)), r"DirectionalLight: unknown argument\(s\) \['colour'\]"),
    (lambda: s.PointLight(position=(0, float("inf"), 0)), r"PointLight\.position: expected finite values"),
    (lambda: s.PointLight(attenuation=(1, -0.5, 0)), r"PointLight\.attenuation: expected \(k0, k1, k2\) all >= 0"),
    (lambda: s.PointLight(attenuation=(0, 0, 0)), r"PointLight\.attenuation: expected at least one .* > 0"),
    (lambda: s.PointLight(specular_color=(0, 0, -1)), r"PointLight\.specular_color: expected colour components >= 0"),
    (lambda: s.SpotLight(cutoff=95), r"SpotLight\.cutoff: expected degrees in \[0, 90\] or exactly 180, got 95"),
    (lambda: s.SpotLight(cutoff=-1), r"SpotLight\.cutoff: expected >= 0"),
    (lambda: s.SpotLight(exponent=-2), r"SpotLight\.exponent: expected >= 0"),
    (lambda: s.SpotLight(direction=(0, 0, 0)), r"SpotLight\.direction: expected a non-zero vector"),
    (lambda: s.SpotLight(cutoff=30, inner_cutoff=40), r"SpotLight\.inner_cutoff: expected <= cutoff \(30\), got 40"),
    (lambda: s.Material(specular_power=-1), r"specular_power: expected >= 0, got -1"),
    (lambda: s.Material(specular_power=NAN), r"specular_power: expected a finite number"),
    (lambda: s.Material(alpha=1.5), r"alpha: expected <= 1, got 1\.5"),
    (lambda: s.Material(diffuse_color=(1, -1, 0)), r"diffuse_color: expected colour components >= 0"),
    (lambda: s.BasicEffect(shading="smooth"), r"shading: expected one of 'flat', 'gouraud', 'phong', got 'smooth'"),
    (lambda: s.BasicEffect(specular_model="ward"), r"specular_model: expected one of 'blinn', 'phong'"),
    (lambda: s.BasicEffect(lighting_enabled=1), r"lighting_enabled: expected True or False, got 1"),
    (lambda: s.BasicEffect(ambient_light_color=(0, -1, 0)), r"ambient_light_color: expected colour components >= 0"),
    (lambda: s.BasicEffect(specular_power=-3), r"specular_power: expected >= 0"),
    (lambda: s.BasicEffect(emissive_color=(NAN, 0, 0)), r"emissive_color: expected finite values"),
    (lambda: s.BasicEffect(fog_density=-1), r"fog_density: expected >= 0"),
    (lambda: s.BasicEffect(world=np.eye(3)), r"world: expected a 4x4 matrix, got shape \(3, 3\)"),
    (lambda: s.BasicEffect(view=np.full((4, 4), NAN)), r"view: expected finite values"),
    (lambda: s.BasicEffect(specular_colour=(1, 1, 1)), r"BasicEffect: unknown property 'specular_colour'"),
])
def test_validation_errors_name_the_argument(make, message):
    with pytest.raises(InvalidArgumentError, match=message):
        make()


def test_failed_set_changes_nothing():
    light = s.DirectionalLight(direction=(0, 0, -1))
    v = light.version
    with pytest.raises(InvalidArgumentError):
        light.direction = (0, 0, 0)
    assert light.direction == (0.0, 0.0, -1.0) and light.version == v
    spot = s.SpotLight(cutoff=30, inner_cutoff=20)
    with pytest.raises(InvalidArgumentError, match="inner_cutoff"):
        spot.inner_cutoff = 45
    assert spot.inner_cutoff == 20.0


def test_wrong_light_type_in_a_list_is_rejected_before_any_draw(renderer):
    e = s.BasicEffect(lighting_enabled=True)
    e.point_lights = [s.DirectionalLight()]
    with pytest.raises(InvalidArgumentError, match=r"point_lights\[0\]: expected a PointLight, got DirectionalLight"):
        renderer.render(PLANE, e)
    assert len(renderer.programs) == 0


def test_singular_world_is_rejected_when_lighting(renderer):
    e = s.BasicEffect(lighting_enabled=True, world=np.diag([1.0, 0.0, 1.0, 1.0]))
    with pytest.raises(InvalidArgumentError, match=r"world: the world matrix is singular"):
        renderer.render(PLANE, e, camera=s.Camera())
    e.lighting_enabled = False                   # unlit: no normals, nothing to invert
    renderer.render(PLANE, e, camera=s.Camera())


# --------------------------------------------------------------------------
# dirty flags and uploads
# --------------------------------------------------------------------------

def test_setting_the_same_value_raises_no_bit():
    e = s.BasicEffect(lighting_enabled=True, world=np.diag([2.0, 1.0, 1.0, 1.0]))
    e.prepare()
    assert e.dirty == EffectDirtyFlags.NONE
    mv, lv = e.material.version, e.directional_light0.version
    e.world = np.diag([2.0, 1.0, 1.0, 1.0])
    e.view = np.eye(4)
    e.projection = np.eye(4)
    e.ambient_light_color = (0.0, 0.0, 0.0)
    e.lighting_enabled = True
    e.diffuse_color = (1.0, 1.0, 1.0)
    e.specular_power = 16
    e.directional_light0.direction = (0.0, -1.0, 0.0)
    e.directional_light0.diffuse_color = (1, 1, 1)
    assert e.dirty == EffectDirtyFlags.NONE
    assert (e.material.version, e.directional_light0.version) == (mv, lv)
    e.world = np.eye(4)
    assert e.dirty == EffectDirtyFlags.WORLD_VIEW
    e.projection = np.diag([1.0, 1.0, -1.0, 1.0])
    assert e.dirty == EffectDirtyFlags.WORLD_VIEW | EffectDirtyFlags.PROJECTION
    e.diffuse_color = (0.5, 0.5, 0.5)
    assert e.material.version == mv + 1


def test_unchanged_effect_uploads_nothing_and_one_change_uploads_one(renderer):
    cam = s.Camera(eye=(0.3, 0.4, 3.0))
    e = s.BasicEffect(lighting_enabled=True, shading="phong", ambient_light_color=(0.1, 0.1, 0.1))
    e.material.ambient_color = (0.2, 0.2, 0.2)         # else M_a follows M_d: see the next test
    key = renderer.render(PLANE, e, camera=cam).variants[0]
    entry = renderer.programs.get(key)
    first = entry.uploads
    assert first >= 8
    renderer.render(PLANE, e, camera=cam)
    e.diffuse_color = (1.0, 1.0, 1.0)                  # same value
    renderer.render(PLANE, e, camera=cam)
    assert entry.uploads == first, "an unchanged effect must upload nothing"
    e.diffuse_color = (0.5, 0.25, 1.0)
    renderer.render(PLANE, e, camera=cam)
    assert entry.uploads == first + 1, "a changed diffuse colour must upload exactly one uniform"
    e.directional_light0.diffuse_color = (0.3, 0.3, 0.3)
    renderer.render(PLANE, e, camera=cam)
    assert entry.uploads == first + 2
    renderer.render(PLANE, e, camera=s.Camera(eye=(0.3, 0.4, 3.0)))    # equal camera: nothing
    assert entry.uploads == first + 2


def test_folded_ambient_follows_a_changed_diffuse(renderer):
    # With ambient_color None, M_a = M_d (BasicEffect's folding), so a new diffuse colour
    # changes two uniforms: the light's L_d (x) M_d and the constant M_e + A (x) M_a
    # (the premultiplied products; material.diffuse and material.ambient before them).
    cam = s.Camera()
    e = s.BasicEffect(lighting_enabled=True, ambient_light_color=(0.1, 0.1, 0.1))
    entry = renderer.programs.get(renderer.render(PLANE, e, camera=cam).variants[0])
    before = entry.uploads
    e.diffuse_color = (0.5, 0.5, 0.5)
    renderer.render(PLANE, e, camera=cam)
    assert entry.uploads == before + 2
    assert entry.last["material.emissive"] == np.float32([0.05, 0.05, 0.05]).tobytes()


def test_new_effect_never_inherits_a_dead_effects_uniforms(make_renderer):
    r = make_renderer((8, 8), dtype="f4")
    got = []
    for c in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]:
        e = s.BasicEffect(diffuse_color=c)           # unlit: colour = diffuse
        got.append(tuple(r.render(PLANE, e, camera=s.Camera()).rgba[4, 4, :3]))
        del e
    assert got == [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]


def test_assigning_a_new_material_is_seen(make_renderer):
    r = make_renderer((8, 8), dtype="f4")
    e = s.BasicEffect()
    assert tuple(r.render(PLANE, e, camera=s.Camera()).rgba[4, 4, :3]) == (1.0, 1.0, 1.0)
    e.material = s.Material(diffuse_color=(1.0, 0.0, 0.0))
    assert tuple(r.render(PLANE, e, camera=s.Camera()).rgba[4, 4, :3]) == (1.0, 0.0, 0.0)


# --------------------------------------------------------------------------
# the variant and the program cache
# --------------------------------------------------------------------------

def test_disabled_light_costs_nothing():
    e = s.BasicEffect(lighting_enabled=True)
    v1 = e.variant
    assert e.defines()["NUM_DIR_LIGHTS"] == 1
    e.directional_light1.enabled = True
    assert e.defines()["NUM_DIR_LIGHTS"] == 2 and e.variant != v1
    assert any(k.startswith("dir_lights[1].") for k in e.prepare().uniforms)
    e.directional_light1.enabled = False
    assert e.variant == v1
    assert not any(k.startswith("dir_lights[1].") for k in e.prepare().uniforms)
    e.point_lights = [s.PointLight(enabled=False)]
    e.spot_lights = [s.SpotLight(enabled=False)]
    assert e.variant == v1
    assert dict(v1.defines)["NUM_POINT_LIGHTS"] == "0" and dict(v1.defines)["NUM_SPOT_LIGHTS"] == "0"


def test_variant_reflects_state():
    e = s.BasicEffect()
    d = dict(e.variant.defines)
    assert d["LIGHTING_ENABLED"] == "0" and d["NUM_DIR_LIGHTS"] == "0"
    e.lighting_enabled = True
    assert dict(e.variant.defines)["SPECULAR_ENABLED"] == "0"     # light 0's specular is black
    e.directional_light0.specular_color = (1, 1, 1)
    d = dict(e.variant.defines)
    assert d["SPECULAR_ENABLED"] == "1" and d["SPECULAR_BLINN"] == "1" and d["LOCAL_VIEWER"] == "1"
    e.specular_model = "phong"
    e.local_viewer = False
    d = dict(e.variant.defines)
    assert d["SPECULAR_BLINN"] == "0" and d["LOCAL_VIEWER"] == "0"
    e.specular_color = (0, 0, 0)                                 # specular that cannot show
    assert dict(e.variant.defines)["SPECULAR_ENABLED"] == "0"
    e.prefer_per_pixel_lighting = True
    assert dict(e.variant.defines)["PER_PIXEL_LIGHTING"] == "1"
    e.fog_enabled = True
    e.fog_mode = "exp2"
    assert dict(e.variant.defines)["FOG_MODE"] == "3"
    assert e.variant.effect == "basic_effect"


def test_program_cache_does_not_grow_for_repeated_renders(renderer):
    e = s.BasicEffect(lighting_enabled=True)
    cam = s.Camera()
    for _ in range(4):
        renderer.render(PLANE, e, camera=cam)
    assert len(renderer.programs) == 1 and renderer.programs.compiles == 1
    e.directional_light1.enabled = True
    renderer.render(PLANE, e, camera=cam)
    e.directional_light1.enabled = False
    for _ in range(3):
        renderer.render(PLANE, e, camera=cam)
    assert len(renderer.programs) == 2 and renderer.programs.compiles == 2


@pytest.mark.parametrize("kind", ["point_lights", "spot_lights"])
def test_too_many_lights_fail_before_any_draw(renderer, kind):
    cls = s.PointLight if kind == "point_lights" else s.SpotLight
    ok = s.BasicEffect(lighting_enabled=True)
    first = renderer.render(PLANE, ok, camera=s.Camera(), clear_color=(1, 0, 0, 1)).rgba
    n_programs = len(renderer.programs)
    e = s.BasicEffect(lighting_enabled=True)
    setattr(e, kind, [cls() for _ in range(MAX_LIGHTS_PER_TYPE + 1)])
    label = "point" if kind == "point_lights" else "spot"
    with pytest.raises(LimitExceededError,
                       match=rf"{label} lights: at most MAX_LIGHTS_PER_TYPE={MAX_LIGHTS_PER_TYPE} "
                             rf".*got {MAX_LIGHTS_PER_TYPE + 1}"):
        renderer.render(PLANE, e, camera=s.Camera(), clear_color=(0, 1, 0, 1))
    assert np.array_equal(renderer.target.read_rgba(), first), "the target must not be cleared or drawn"
    assert len(renderer.programs) == n_programs
    getattr(e, kind)[0].enabled = False                  # a disabled light does not count
    renderer.render(PLANE, e, camera=s.Camera())
    assert dict(e.variant.defines)["NUM_POINT_LIGHTS" if label == "point" else "NUM_SPOT_LIGHTS"] == str(
        MAX_LIGHTS_PER_TYPE)


def test_too_many_lights_in_a_list_of_draws_fail_before_the_first_draw(renderer):
    ok = s.BasicEffect()
    first = renderer.render(PLANE, ok, camera=s.Camera(), clear_color=(0, 0, 1, 1)).rgba
    bad = s.BasicEffect(lighting_enabled=True, point_lights=[s.PointLight() for _ in range(MAX_LIGHTS_PER_TYPE + 1)])
    with pytest.raises(LimitExceededError):
        renderer.render([(PLANE, ok), (PLANE, bad)], camera=s.Camera(), clear_color=(1, 1, 0, 1))
    assert np.array_equal(renderer.target.read_rgba(), first)


def test_target_format_selects_clamp_variant():
    e = s.BasicEffect(lighting_enabled=True)
    assert e.defines(TargetFormat("u1"))["CLAMP_VERTEX_COLOR"] == 1
    assert e.defines(TargetFormat("f4", hdr=False))["CLAMP_VERTEX_COLOR"] == 1
    assert e.defines(TargetFormat("f4", hdr=True))["CLAMP_VERTEX_COLOR"] == 0
    e.shading = "phong"
    assert e.defines(TargetFormat("u1"))["CLAMP_VERTEX_COLOR"] == 0


def test_dirty_flags_are_only_the_matrix_bits_prepare_reads():
    """No write-only bits: a material, fog or switch change moves the cache key, not a flag."""
    assert {f.name for f in EffectDirtyFlags if f.name not in ("NONE", "ALL")} == {"WORLD_VIEW", "PROJECTION"}
    e = s.BasicEffect(lighting_enabled=True)
    before = e.prepare(TargetFormat())
    e.diffuse_color = (0.2, 0.4, 0.6)
    e.fog_enabled = True
    e.ambient_light_color = (0.1, 0.1, 0.1)
    assert e.dirty == EffectDirtyFlags.NONE
    after = e.prepare(TargetFormat())
    assert after.key != before.key  # fog on is another variant
    assert after.uniforms != before.uniforms  # the new colours reached the uniforms
    e.view = s.translation((0.0, 0.0, -1.0))
    assert e.dirty == EffectDirtyFlags.WORLD_VIEW
