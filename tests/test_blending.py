"""Alpha: material and vertex alpha, blend modes, RGBA readback and the draw order.

Two screen-aligned quads overlap in the middle of the target; the expected
pixels are the "over" operator by hand::

    straight:       rgb = a_s c_s + (1 - a_s) rgb_d        alpha = a_s + (1 - a_s) a_d
    premultiplied:  rgb = (a_s c_s) + (1 - a_s) rgb_d      (the shader premultiplies)
"""

import numpy as np
import pytest

import shadelab as sl
from shadelab.errors import InvalidArgumentError

pytestmark = pytest.mark.gl

VIEW = sl.look_at((0, 0, 5), (0, 0, 0))
ORTHO = sl.orthographic(-1, 1, -1, 1, 0.1, 10)
CLEAR = (0.12, 0.2, 0.4, 0.25)   # no channel near a rounding boundary in 8 bits


def quad(x0, x1, z):
    """A quad spanning x0..x1 over the full height, at depth z (world = view-aligned)."""
    return sl.Mesh([[x0, -1, z], [x1, -1, z], [x1, 1, z], [x0, 1, z]], [[0, 1, 2], [0, 2, 3]])


FAR = quad(-1.0, 0.5, -1.0)     # left part of the target, farther from the camera
NEAR = quad(-0.5, 1.0, 0.0)     # right part, nearer


def eff(color, alpha, blend):
    return sl.BasicEffect(view=VIEW, projection=ORTHO, diffuse_color=color, alpha=alpha, blend=blend)


def over(src, a, dst):
    """Straight-alpha "over" of colour src with alpha a onto RGBA dst."""
    dst = np.asarray(dst, np.float64)
    return np.array([*(a * np.asarray(src) + (1 - a) * dst[:3]), a + (1 - a) * dst[3]])


# columns of a 16-wide target: 0..3 FAR only, 4..11 both, 12..15 NEAR only
FAR_ONLY, BOTH, NEAR_ONLY = 1, 8, 14
RED, BLUE = (1.0, 0.2, 0.0), (0.0, 0.4, 1.0)


@pytest.mark.parametrize("blend", ["alpha", "premultiplied"])
def test_two_blended_quads_match_the_over_operator(make_renderer, blend):
    r = make_renderer((16, 4), dtype="f4")
    img = r.render([(FAR, eff(RED, 0.6, blend)), (NEAR, eff(BLUE, 0.3, blend))], clear_color=CLEAR).rgba
    np.testing.assert_allclose(img[2, FAR_ONLY], over(RED, 0.6, CLEAR), atol=2e-6)
    np.testing.assert_allclose(img[2, NEAR_ONLY], over(BLUE, 0.3, CLEAR), atol=2e-6)
    np.testing.assert_allclose(img[2, BOTH], over(BLUE, 0.3, over(RED, 0.6, CLEAR)), atol=2e-6)


@pytest.mark.parametrize("blend", ["alpha", "premultiplied"])
def test_blended_draws_are_sorted_back_to_front(make_renderer, blend):
    # given near-first: drawn as given (no depth writes) the far quad would land on top
    r = make_renderer((16, 4), dtype="f4")
    img = r.render([(NEAR, eff(BLUE, 0.3, blend)), (FAR, eff(RED, 0.6, blend))], clear_color=CLEAR).rgba
    want = over(BLUE, 0.3, over(RED, 0.6, CLEAR))
    wrong = over(RED, 0.6, over(BLUE, 0.3, CLEAR))
    assert np.abs(want - wrong).max() > 0.05
    np.testing.assert_allclose(img[2, BOTH], want, atol=2e-6)


def test_opaque_draws_go_first(make_renderer):
    r = make_renderer((16, 4), dtype="f4")
    # the blended near quad is given first; the opaque far one must still end up beneath it
    img = r.render([(NEAR, eff(BLUE, 0.3, "alpha")), (FAR, eff(RED, 1.0, "opaque"))], clear_color=CLEAR).rgba
    np.testing.assert_allclose(img[2, BOTH], over(BLUE, 0.3, [*RED, 1.0]), atol=2e-6)
    np.testing.assert_allclose(img[2, FAR_ONLY], [*RED, 1.0], atol=2e-6)
    # an opaque quad in front hides a blended one behind it (the depth test still applies)
    img = r.render([(FAR, eff(RED, 0.6, "alpha")), (NEAR, eff(BLUE, 1.0, "opaque"))], clear_color=CLEAR).rgba
    np.testing.assert_allclose(img[2, BOTH], [*BLUE, 1.0], atol=2e-6)


def test_blended_draws_do_not_write_depth(make_renderer):
    r = make_renderer((16, 4), dtype="f4")
    f = r.render([(NEAR, eff(BLUE, 0.3, "alpha")), (FAR, eff(RED, 1.0, "opaque"))], with_depth=True)
    assert f.depth[2, NEAR_ONLY] == 1.0                         # only the blended quad covers it: depth stays clear
    assert f.depth[2, FAR_ONLY] < 1.0
    # and the next frame clears depth normally (depth writes are back on)
    f = r.render(NEAR, eff(BLUE, 1.0, "opaque"), with_depth=True)
    assert f.depth[2, NEAR_ONLY] < 1.0 and f.depth[2, FAR_ONLY] == 1.0


def test_opaque_writes_alpha_as_computed_and_rgba8_reads_it_back(make_renderer):
    r = make_renderer((16, 4))
    img = r.render(NEAR, eff(BLUE, 0.35, "opaque"), clear_color=CLEAR).rgba
    # no blending: the fragment's rgba replaces the pixel, alpha included
    assert img[2, NEAR_ONLY].tolist() == [0, 102, 255, 89]       # floor(0.4*255+.5), floor(0.35*255+.5)
    assert img[2, FAR_ONLY].tolist() == [31, 51, 102, 64]        # the clear colour: 30.6, 51, 102, 63.75
    img = r.render([(FAR, eff(RED, 0.6, "alpha")), (NEAR, eff(BLUE, 0.3, "alpha"))], clear_color=CLEAR).rgba
    want = over(BLUE, 0.3, over(RED, 0.6, CLEAR))
    assert np.abs(img[2, BOTH].astype(float) - want * 255).max() <= 1.0


def test_vertex_alpha_multiplies_material_alpha(make_renderer):
    r = make_renderer((16, 4), dtype="f4")
    m = NEAR.with_colors([1.0, 1.0, 1.0, 0.5])
    e = eff(BLUE, 0.5, "alpha")
    e.vertex_color_enabled = True
    img = r.render(m, e, clear_color=CLEAR).rgba
    np.testing.assert_allclose(img[2, NEAR_ONLY], over(BLUE, 0.25, CLEAR), atol=2e-6)


def test_premultiplied_output_in_an_opaque_pass_is_rgb_times_alpha(make_renderer):
    # blend="premultiplied" premultiplies in the shader (PREMULTIPLY_ALPHA); seen on its own over
    # transparent black, the target then holds (a c, a)
    r = make_renderer((16, 4), dtype="f4")
    e = eff(BLUE, 0.3, "premultiplied")
    assert e.defines()["PREMULTIPLY_ALPHA"] == 1 and eff(BLUE, 0.3, "alpha").defines()["PREMULTIPLY_ALPHA"] == 0
    img = r.render(NEAR, e, clear_color=(0, 0, 0, 0)).rgba
    np.testing.assert_allclose(img[2, NEAR_ONLY], [0.0, 0.12, 0.3, 0.3], atol=2e-7)


def test_lit_blended_sphere_sorting_by_bounds_centre(make_renderer):
    # three blended spheres given in the wrong order along the view axis
    r = make_renderer((32, 32), dtype="f4")
    cam = sl.Camera(eye=(0, 0, 6), target=(0, 0, 0))
    meshes = [sl.uv_sphere(6, 12, radius=0.6).transformed(sl.translation((0.0, 0.0, z))) for z in (1.5, -1.5, 0.0)]
    effects = [eff(c, 0.5, "alpha") for c in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    for e in effects:
        e.cull = "back"                                          # one layer per sphere
    img = r.render(list(zip(meshes, effects, strict=True)), camera=cam, clear_color=(0, 0, 0, 0)).rgba
    # centre pixel: green (far) first, then blue, then red (near)
    want = over((1, 0, 0), 0.5, over((0, 0, 1), 0.5, over((0, 1, 0), 0.5, (0, 0, 0, 0))))
    np.testing.assert_allclose(img[16, 16], want, atol=2e-6)


def test_blend_argument_is_checked():
    with pytest.raises(InvalidArgumentError,
                       match=r"blend: expected one of 'opaque', 'alpha', 'premultiplied', got 'add'"):
        sl.BasicEffect(blend="add")
