"""Two-sided lighting, back materials, face culling and mirrored world matrices.

The scene: a quad in the z = 0 plane, counter-clockwise (front) seen from +Z,
normal +Z; the camera on +Z looks down -Z; a directional light travels down
-Z (so it lights whatever faces the camera).  Turning the quad round (a 180 deg
rotation about Y) shows the camera its back face, whose normal now points away
from the light.  Expected colours are the lighting equation by hand.
"""

import numpy as np
import pytest

import shadelab as sl
from shadelab.errors import InvalidArgumentError

pytestmark = pytest.mark.gl

VIEW = sl.look_at((0, 0, 5), (0, 0, 0))
ORTHO = sl.orthographic(-1, 1, -1, 1, 0.1, 10)
QUAD = sl.Mesh([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]], [[0, 1, 2], [0, 2, 3]],
               normals=[[0, 0, 1]] * 4)
TURNED = sl.rotation_y(180.0)
AMBIENT = np.array([0.1, 0.1, 0.1])
LIGHT = np.array([0.6, 0.6, 0.6])
SPEC = np.array([0.2, 0.2, 0.2])


def effect(shading, **kw):
    e = sl.BasicEffect(view=VIEW, projection=ORTHO, lighting_enabled=True, shading=shading, local_viewer=False,
                       ambient_light_color=tuple(AMBIENT), diffuse_color=(1.0, 0.5, 0.25), specular_power=4, **kw)
    d = e.directional_light0
    d.direction, d.diffuse_color, d.specular_color = (0, 0, -1), tuple(LIGHT), tuple(SPEC)
    return e


def centre(r, e, world=None):
    if world is not None:
        e.world = world
    return r.render(QUAD, e, clear_color=(0, 0, 0, 0)).rgba[8, 8]


SHADINGS = ["flat", "gouraud", "phong"]


@pytest.mark.parametrize("shading", SHADINGS)
def test_one_sided_back_face_gets_only_ambient(make_renderer, shading):
    r = make_renderer((16, 16), dtype="f4")
    md = np.array([1.0, 0.5, 0.25])
    np.testing.assert_allclose(centre(r, effect(shading))[:3], AMBIENT * md + LIGHT * md + SPEC, atol=2e-6)
    # the back: N.L = -1, no diffuse, no specular
    np.testing.assert_allclose(centre(r, effect(shading), TURNED)[:3], AMBIENT * md, atol=2e-6)


@pytest.mark.parametrize("shading", SHADINGS)
def test_two_sided_lights_the_back_with_the_flipped_normal(make_renderer, shading):
    r = make_renderer((16, 16), dtype="f4")
    md = np.array([1.0, 0.5, 0.25])
    front = AMBIENT * md + LIGHT * md + SPEC
    np.testing.assert_allclose(centre(r, effect(shading, two_sided=True))[:3], front, atol=2e-6)
    np.testing.assert_allclose(centre(r, effect(shading, two_sided=True), TURNED)[:3], front, atol=2e-6)


@pytest.mark.parametrize("shading", SHADINGS)
def test_back_material(make_renderer, shading):
    r = make_renderer((16, 16), dtype="f4")
    back = sl.Material(diffuse_color=(0.0, 0.8, 0.2), specular_color=(0, 0, 0), emissive_color=(0.05, 0, 0), alpha=0.5)
    e = effect(shading, two_sided=True, back_material=back)
    md = np.array([1.0, 0.5, 0.25])
    np.testing.assert_allclose(centre(r, e), [*(AMBIENT * md + LIGHT * md + SPEC), 1.0], atol=2e-6)
    mb = np.array([0.0, 0.8, 0.2])
    np.testing.assert_allclose(centre(r, e, TURNED), [*(np.array([0.05, 0, 0]) + AMBIENT * mb + LIGHT * mb), 0.5],
                               atol=2e-6)
    back.diffuse_color = (1.0, 1.0, 1.0)                     # a change to the back material reaches the GPU
    np.testing.assert_allclose(centre(r, e, TURNED)[:3], np.array([0.05, 0, 0]) + AMBIENT + LIGHT, atol=2e-6)


def test_two_sided_with_texture_and_vertex_colours(make_renderer):
    # per-vertex two-sided with separate specular: both sides carry their own specular
    r = make_renderer((16, 16), dtype="f4")
    tex = sl.Texture(np.full((1, 1, 4), 0.5, np.float32))
    m = QUAD.with_texcoords([[0, 0], [1, 0], [1, 1], [0, 1]]).with_colors([1.0, 1.0, 0.5, 1.0])
    for shading in ("gouraud", "phong"):
        e = effect(shading, two_sided=True, texture_enabled=True, texture=tex, vertex_color_enabled=True)
        md = np.array([1.0, 0.5, 0.125])
        want = 0.5 * (AMBIENT * md + LIGHT * md) + SPEC
        for world in (np.eye(4), TURNED):
            e.world = world
            got = r.render(m, e).rgba[8, 8]
            np.testing.assert_allclose(got[:3], want, atol=2e-6, err_msg=shading)
            assert got[3] == pytest.approx(0.5)


def test_unlit_effects_ignore_two_sided(renderer):
    e = sl.BasicEffect(two_sided=True)
    assert e.defines()["TWO_SIDED"] == 0
    e.lighting_enabled = True
    assert e.defines()["TWO_SIDED"] == 1


# --------------------------------------------------------------------------
# culling and mirrors
# --------------------------------------------------------------------------

def coverage(r, e, world=None):
    e.world = np.eye(4) if world is None else world
    return int((r.render(QUAD, e, clear_color=(0, 0, 0, 0)).rgba[..., 3] > 0).sum())


def test_cull_modes(make_renderer):
    r = make_renderer((16, 16))
    e = sl.BasicEffect(view=VIEW, projection=ORTHO)
    assert e.cull == "none"
    full = 8 * 8
    assert coverage(r, e) == full and coverage(r, e, TURNED) == full
    e.cull = "back"
    assert coverage(r, e) == full and coverage(r, e, TURNED) == 0
    e.cull = "front"
    assert coverage(r, e) == 0 and coverage(r, e, TURNED) == full
    # culling state does not leak into the next draw of another effect
    assert coverage(r, sl.BasicEffect(view=VIEW, projection=ORTHO), TURNED) == full


@pytest.mark.parametrize("mirror, seen", [
    (sl.scaling((-1.0, 1.0, 1.0)), "front"),                        # mirror in x: the +Z side still faces us
    (sl.scaling((1.0, 1.0, -1.0)) @ sl.rotation_x(30.0), "back"),   # mirror in z: the old +Z side now faces away
])
def test_a_mirrored_world_keeps_the_right_faces(make_renderer, mirror, seen):
    # A mirror turns counter-clockwise faces clockwise: the renderer flips GL's front face for a
    # world*view with det < 0, so the side the (inverse-transpose) normal points to stays the front.
    # On screen both quads wind counter-clockwise: GL alone would call both "front".
    r = make_renderer((16, 16), dtype="f4")
    e = effect("phong", two_sided=True, back_material=sl.Material(diffuse_color=(0, 1, 0), specular_color=(0, 0, 0)))
    e.world = mirror
    assert e.prepare().mirrored
    c = r.render(QUAD, e).rgba[8, 8, :3]
    if seen == "front":
        assert c[0] > 0.5 and c[1] < 0.6                      # lit, orange front material
    else:
        assert c[0] == 0.0 and c[1] > 0.5                     # lit through the flipped normal, green back material
    e.cull = "back"
    assert ((r.render(QUAD, e).rgba[..., 3] > 0).sum() > 0) == (seen == "front")
    e.cull = "front"
    assert ((r.render(QUAD, e).rgba[..., 3] > 0).sum() > 0) == (seen == "back")
    e.world = np.eye(4)
    assert not e.prepare().mirrored


def test_cull_argument_is_checked():
    with pytest.raises(InvalidArgumentError, match=r"cull: expected one of 'none', 'back', 'front', got 'both'"):
        sl.BasicEffect(cull="both")
    with pytest.raises(InvalidArgumentError, match=r"back_material: expected a shadelab.Material or None"):
        sl.BasicEffect(back_material=(1, 0, 0))
