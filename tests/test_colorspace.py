"""The colour-space contract (docs/COLOR.md): linear in, linear out, sRGB only when asked for.

Expected values are the sRGB curve written out here in numpy (IEC 61966-2-1),
and published constants; nothing is taken from shadelab.colorspace itself.
"""

import math

import numpy as np
import pytest
from PIL import Image

import shadelab as sl
from shadelab import colorspace
from shadelab.errors import InvalidArgumentError

pytestmark = pytest.mark.gl

ORTHO = sl.orthographic(-1, 1, -1, 1, 0.1, 10)
VIEW = sl.look_at((0, 0, 5), (0, 0, 0))


def encode(x):
    """sRGB encode, straight from the standard (float64, no clamp)."""
    x = np.asarray(x, np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.abs(x) ** (1 / 2.4) - 0.055)


def encode8(x):
    return np.floor(encode(np.clip(x, 0.0, 1.0)) * 255.0 + 0.5)


def decode(y):
    y = np.asarray(y, np.float64)
    return np.where(y <= 0.04045, y / 12.92, ((np.abs(y) + 0.055) / 1.055) ** 2.4)


# --------------------------------------------------------------------------
# the float64 functions
# --------------------------------------------------------------------------

def test_transfer_functions_hit_published_values():
    # linear 0.5 is sRGB 0.735357; sRGB 0.5 is linear 0.214041 (the standard's curve, not gamma 2.2)
    assert colorspace.linear_to_srgb(0.5) == pytest.approx(0.7353569830524495, abs=1e-12)
    assert colorspace.srgb_to_linear(0.5) == pytest.approx(0.21404114048223255, abs=1e-12)
    assert colorspace.linear_to_srgb(0.0031308) == pytest.approx(0.0031308 * 12.92, abs=1e-15)   # linear segment
    assert colorspace.srgb_to_linear(0.04045) == pytest.approx(0.04045 / 12.92, abs=1e-15)
    assert colorspace.linear_to_srgb(1.0) == pytest.approx(1.0, abs=1e-15)
    assert colorspace.linear_to_srgb(0.0) == 0.0 and colorspace.srgb_to_linear(0.0) == 0.0
    # the bare curves do not clamp: the linear segment continues below 0, the power law above 1
    assert colorspace.linear_to_srgb(-0.1) == pytest.approx(-1.292, abs=1e-12)
    assert colorspace.linear_to_srgb(1.5) == pytest.approx(1.055 * 1.5 ** (1 / 2.4) - 0.055, abs=1e-12)
    assert colorspace.linear_to_srgb(1.5) > 1.0


def test_transfer_functions_are_inverse_and_match_the_standard_everywhere():
    x = np.linspace(0.0, 1.0, 10001)
    assert np.max(np.abs(colorspace.srgb_to_linear(colorspace.linear_to_srgb(x)) - x)) < 1e-12
    np.testing.assert_allclose(colorspace.linear_to_srgb(x), encode(x), rtol=0, atol=1e-15)
    np.testing.assert_allclose(colorspace.srgb_to_linear(x), decode(x), rtol=0, atol=1e-15)
    assert colorspace.linear_to_srgb(np.float32(0.25)).dtype == np.float64


def test_byte_helpers():
    codes = np.arange(256)
    # a byte decoded to linear encodes back to itself
    assert (colorspace.linear_to_srgb8(decode(codes / 255.0)) == codes).all()
    assert colorspace.linear_to_srgb8([-0.1, 1.5, np.nan]).tolist() == [0, 255, 0]
    np.testing.assert_allclose(colorspace.srgb8_to_linear(codes), decode(codes / 255.0), atol=1e-15)


# --------------------------------------------------------------------------
# the GPU encode
# --------------------------------------------------------------------------

def _pixel_quads(values, size):
    """One unlit, flat quad per pixel (row-major from the top-left) with vertex colour values[k]."""
    w, h = size
    pos, idx, col = [], [], []
    for k, v in enumerate(values):
        px, py = k % w, k // w
        x0, x1 = -1 + 2 * px / w, -1 + 2 * (px + 1) / w
        y1, y0 = 1 - 2 * py / h, 1 - 2 * (py + 1) / h
        pos.append([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]])
        idx.append(np.array([[0, 1, 2], [0, 2, 3]]) + 4 * k)
        col.append(np.tile([v[0], v[1], v[2], 1.0], (4, 1)))
    return sl.Mesh(np.concatenate(pos), np.concatenate(idx), colors=np.concatenate(col))


def test_srgb_encode_ramp_matches_numpy_code_for_code(make_renderer):
    size = (32, 32)
    special = np.array([-0.1, 0.0, 0.0031308, 0.5, 1.5, 1.0, 0.00313, 0.0031309])
    exact_codes = decode(np.arange(256) / 255.0)          # decodes of every code: encode to that code
    ramp = np.linspace(-0.05, 1.05, 1024 - len(special) - 256)
    x = np.concatenate([special, exact_codes, ramp]).astype(np.float32).astype(np.float64)
    # the shader encodes in float32: a value whose exact code is within 1e-3 of a rounding
    # boundary may legitimately round either way, so those (and only those) are left out
    frac = encode(np.clip(x, 0, 1)) * 255.0 % 1.0
    decided = np.abs(frac - 0.5) > 1e-3
    assert decided[:len(special) + 256].all()             # the named values are all decided
    assert decided.sum() > 1000
    values = np.stack([x, x[::-1], np.roll(x, 7)], axis=1)  # different values in each channel
    r = make_renderer(size, srgb=True)
    e = sl.BasicEffect(view=VIEW, projection=ORTHO, vertex_color_enabled=True, shading="flat")
    img = r.render(_pixel_quads(values, size), e).rgba.reshape(-1, 4)
    assert img.dtype == np.uint8
    for ch in range(3):
        want = encode8(values[:, ch])
        ok = decided if ch == 0 else np.abs(encode(np.clip(values[:, ch], 0, 1)) * 255 % 1 - 0.5) > 1e-3
        got = img[:, ch].astype(np.float64)
        bad = np.flatnonzero(ok & (got != want))
        assert bad.size == 0, f"channel {ch}: x={values[bad[:5], ch]} got {got[bad[:5]]} want {want[bad[:5]]}"
    assert img[:len(special), 0].tolist() == [0, 0, 10, 188, 255, 255, 10, 10]   # by hand: 12.92*0.0031308*255
    assert (img[len(special):len(special) + 256, 0] == np.arange(256)).all()
    assert (img[:, 3] == 255).all()                                               # alpha is not encoded


def test_linear_target_writes_the_same_values_unencoded(make_renderer):
    # the ramp into a linear target: floor(clamp(x) * 255 + 0.5), no gamma anywhere
    codes = np.arange(256) / 255.0
    values = np.stack([codes] * 3, axis=1)
    img = make_renderer((16, 16)).render(
        _pixel_quads(values, (16, 16)),
        sl.BasicEffect(view=VIEW, projection=ORTHO, vertex_color_enabled=True, shading="flat")).rgba
    assert (img.reshape(-1, 4)[:, 0] == np.arange(256)).all()


def _lit_scene_effect(**kw):
    e = sl.BasicEffect(lighting_enabled=True, prefer_per_pixel_lighting=True, diffuse_color=(0.8, 0.5, 0.3),
                       specular_power=24, emissive_color=(0.02, 0.0, 0.05), alpha=0.75, **kw)
    e.enable_default_lighting()
    e.point_lights.append(sl.PointLight(position=(1.5, 1.0, 2.0), diffuse_color=(0.9, 0.9, 1.4)))  # saturates
    return e


@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_linear_and_srgb_targets_differ_only_by_the_encode(make_renderer, shading):
    scene = sl.uv_sphere(12, 24)
    cam = sl.Camera(eye=(0.4, 0.9, 3.2))
    clear = (0.2, 0.01, 0.7, 0.5)
    lin = make_renderer((48, 48), dtype="f4").render(scene, _lit_scene_effect(shading=shading), camera=cam,
                                                     clear_color=clear).rgba.astype(np.float64)
    enc = make_renderer((48, 48), dtype="f4", srgb=True).render(scene, _lit_scene_effect(shading=shading),
                                                                camera=cam, clear_color=clear).rgba
    if shading == "phong":                                  # (Gouraud clamps per vertex)
        assert (lin[..., :3] > 1.0).any()                   # the scene really saturates somewhere
    want = encode(np.clip(lin[..., :3], 0.0, 1.0))
    np.testing.assert_allclose(enc[..., :3], want, rtol=0, atol=2e-6)
    np.testing.assert_array_equal(enc[..., 3], np.clip(lin[..., 3], 0, 1))   # alpha untouched
    # the clear colour is encoded like everything else written to the target
    np.testing.assert_allclose(enc[0, 0], [*encode(clear[:3]), 0.5], atol=1e-6)
    # and an RGBA8 sRGB target stores those values rounded
    u1 = make_renderer((48, 48), srgb=True).render(scene, _lit_scene_effect(shading=shading), camera=cam,
                                                   clear_color=clear).rgba
    q = encode8(lin[..., :3])
    diff = np.abs(u1[..., :3].astype(np.float64) - q)
    assert diff.max() <= 1 and (diff == 0).mean() > 0.99


def test_srgb_output_is_a_variant_and_the_renderer_remembers_it(make_renderer):
    r = make_renderer((8, 8), srgb=True)
    assert r.target.srgb and "srgb=True" in repr(r.target)
    r.resize((16, 8))
    assert r.target.srgb
    frame = r.render(sl.plane(), sl.BasicEffect())
    assert ("SRGB_OUTPUT", "1") in frame.variants[0].defines
    plain = make_renderer((8, 8)).render(sl.plane(), sl.BasicEffect())
    assert ("SRGB_OUTPUT", "0") in plain.variants[0].defines


def test_hlsl_effects_refuse_an_srgb_target(make_renderer):
    r = make_renderer((8, 8), srgb=True)
    with pytest.raises(InvalidArgumentError, match=r"AmbientEffect cannot encode sRGB output"):
        r.render(sl.uv_sphere(4, 8), sl.AmbientEffect())


def test_srgb_argument_is_checked(gl_context):
    with pytest.raises(InvalidArgumentError, match=r"srgb: expected True or False, got 'yes'"):
        sl.RenderTarget(gl_context, (4, 4), srgb="yes")


# --------------------------------------------------------------------------
# convert_png
# --------------------------------------------------------------------------

def test_convert_png_both_ways(tmp_path):
    codes = np.array([[0, 10, 128, 188], [200, 255, 1, 55]], np.uint8)
    rgba = np.stack([codes, codes[::-1], codes.T.reshape(2, 4), np.full_like(codes, 77)], axis=2)
    src = tmp_path / "in.png"
    Image.fromarray(rgba).save(src)
    out = colorspace.convert_png(src, tmp_path / "lin.png", to="linear")
    back = np.asarray(Image.open(tmp_path / "lin.png"))
    assert back.shape == (2, 4, 4) and (back == out).all()
    want = np.floor(decode(rgba[..., :3] / 255.0) * 255 + 0.5)
    assert (back[..., :3] == want).all()
    assert (back[..., 3] == 77).all()                          # alpha copied
    # by hand: sRGB 128 -> ((128/255 + 0.055)/1.055)^2.4 = 0.21586 -> 55; sRGB 10 -> 10/12.92 = 0.774 -> 1
    assert back[0, 2, 0] == 55 and back[0, 1, 0] == 1 and back[0, 3, 0] == 128
    assert Image.open(tmp_path / "lin.png").info.get("gamma") == pytest.approx(1.0)
    srgb = colorspace.convert_png(tmp_path / "lin.png", tmp_path / "srgb.png", to="srgb")
    assert (srgb[..., :3] == encode8(back[..., :3] / 255.0)).all()
    assert srgb[0, 2, 0] == 128                                # linear 55/255 -> 0.50177 -> 128: survives
    assert srgb[0, 1, 0] == 13                                 # sRGB 10 -> linear 1 -> 12.92/255*255 = 13: lossy
    assert Image.open(tmp_path / "srgb.png").info.get("gamma") == pytest.approx(0.45455)


def test_convert_png_grey_and_errors(tmp_path):
    Image.fromarray(np.array([[0, 128, 255]], np.uint8)).save(tmp_path / "g.png")
    out = colorspace.convert_png(tmp_path / "g.png", tmp_path / "g2.png", to="linear")
    assert Image.open(tmp_path / "g2.png").mode == "L"
    assert out[..., 0].tolist() == [[0, 55, 255]]
    with pytest.raises(InvalidArgumentError, match=r"to: expected 'linear' or 'srgb', got 'gamma'"):
        colorspace.convert_png(tmp_path / "g.png", tmp_path / "x.png", to="gamma")
    assert math.isclose(float(colorspace.SRGB_LINEAR_KNEE * 12.92), 0.040449936, rel_tol=1e-8)


def test_convert_png_refuses_16_bit_images_instead_of_clipping_them(tmp_path):
    Image.fromarray(np.array([[0, 1000, 65535]], np.uint16)).save(tmp_path / "g16.png")
    with pytest.raises(InvalidArgumentError, match=r"src: expected an 8-bit image"):
        colorspace.convert_png(tmp_path / "g16.png", tmp_path / "o.png")
    assert not (tmp_path / "o.png").exists()


def test_convert_png_unreadable_or_missing_source_is_an_invalid_argument(tmp_path):
    (tmp_path / "text.png").write_text("hello")
    for src in (tmp_path / "text.png", tmp_path / "missing.png"):
        with pytest.raises(InvalidArgumentError, match=r"src: "):
            colorspace.convert_png(src, tmp_path / "o.png")
