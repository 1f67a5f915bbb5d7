"""Driver models (shadelab/reference/drivers.py): llvmpipe's specifics are one DriverModel instance that
render_reference takes as ``driver=``; a custom instance reaches every site it describes."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

import shadelab as sl
import shadelab.reference.raster as RP  # the module whose triangle set-up calls _clip_planes
from shadelab.reference import render_reference
from shadelab.reference.drivers import GENERIC, LLVMPIPE, DriverModel, as_driver, detect_driver

SIZE = (48, 40)
CAM = sl.Camera(eye=(0.5, -1.7, 2.1), target=(0.0, 0.1, 0.0))


def _ids_differ(a, b):
    return bool(np.any(a.triangle_id != b.triangle_id) or np.any(a.coverage != b.coverage))


def test_the_default_is_llvmpipe_on_this_machine():
    with sl.Renderer((8, 8)) as r:
        renderer = r.info.renderer
        assert "llvmpipe" in renderer.lower()
        assert detect_driver(renderer) is LLVMPIPE and as_driver(r.info) is LLVMPIPE and as_driver(r) is LLVMPIPE
        ref = render_reference(sl.uv_sphere(6, 12), sl.BasicEffect(), size=(8, 8), camera=sl.Camera(eye=(0, 0, 4)))
    assert ref.driver is LLVMPIPE
    # a fresh process that opened no context also models llvmpipe (documented fallback)
    code = ("import shadelab.reference as R, shadelab as sl; "
            "f = R.render_reference(sl.plane(), sl.BasicEffect(), size=(4, 4)); print(f.driver.name)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "llvmpipe"


def test_an_unknown_renderer_gets_the_generic_model_with_a_tolerance():
    assert detect_driver("NVIDIA GeForce RTX 4090/PCIe/SSE2") is GENERIC
    assert detect_driver(None) is GENERIC
    assert as_driver("llvmpipe (LLVM 15.0.7, 256 bits)") is LLVMPIPE
    assert not GENERIC.exact and GENERIC.tolerance > 0 and LLVMPIPE.exact
    ref = render_reference(sl.plane(), sl.BasicEffect(), size=(4, 4), driver="AMD Radeon RX 7900")
    assert ref.driver is GENERIC
    with pytest.raises(sl.InvalidArgumentError, match=r"^driver: expected a shadelab.reference.drivers.DriverModel"):
        render_reference(sl.plane(), sl.BasicEffect(), size=(4, 4), driver=3.5)
    with pytest.raises(sl.InvalidArgumentError, match=r"^subpixel_bits: expected an integer in 0..16 or None"):
        DriverModel("x", subpixel_bits=40)
    with pytest.raises(sl.InvalidArgumentError, match=r"^msaa4_positions: expected 4"):
        DriverModel("x", msaa4_positions=((0.5, 0.5),))


def test_subpixel_bits_of_a_custom_driver_change_edge_pixels_and_match_the_keyword():
    m, e = sl.uv_sphere(8, 16), sl.BasicEffect()
    base = render_reference(m, e, SIZE, camera=CAM)
    coarse = render_reference(m, e, SIZE, camera=CAM, driver=replace(LLVMPIPE, subpixel_bits=1))
    assert _ids_differ(base, coarse)
    kw = render_reference(m, e, SIZE, camera=CAM, subpixel_bits=1)
    assert np.array_equal(kw.triangle_id, coarse.triangle_id) and kw.driver.subpixel_bits == 1


def _textured(mipmaps: bool) -> sl.BasicEffect:
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (32, 32, 4), dtype=np.uint8)
    img[..., 3] = 255
    tex = sl.Texture(img, filter="linear", mipmaps=mipmaps)
    return sl.BasicEffect(texture_enabled=True, texture=tex)


def _plane(scale: float) -> sl.Mesh:
    m = sl.plane(2.0, 4)
    return m.with_texcoords(m.texcoords.astype(np.float64) * scale)


def test_texture_filter_bits_of_a_custom_driver_reach_the_bilinear_filter():
    m, e = _plane(1.3), _textured(False)
    base = render_reference(m, e, SIZE, camera=CAM)
    flt = render_reference(m, e, SIZE, camera=CAM, driver=replace(LLVMPIPE, texture_filter_bits=None))
    cov = base.coverage
    assert np.array_equal(base.coverage, flt.coverage) and np.any(base.rgba[cov] != flt.rgba[cov])
    codes = base.rgba[cov][:, :3] * 255.0
    np.testing.assert_allclose(codes, np.rint(codes), rtol=0, atol=1e-9)   # 8-bit path: whole codes


def test_lod_log2_and_level_mix_of_a_custom_driver_reach_the_mipmap_sampler():
    m, e = _plane(6.0), _textured(True)
    base = render_reference(m, e, SIZE, camera=CAM)
    cov = base.coverage
    exact_log = render_reference(m, e, SIZE, camera=CAM, driver=replace(LLVMPIPE, fast_lod_log2=False))
    assert np.any(base.rgba[cov] != exact_log.rgba[cov])
    float_mix = render_reference(m, e, SIZE, camera=CAM, driver=replace(LLVMPIPE, level_mix_bits=None))
    assert np.any(base.rgba[cov] != float_mix.rgba[cov])
    assert np.abs(base.rgba - float_mix.rgba).max() <= 1.5 / 255      # one code of rounding, not another image


def test_msaa_positions_of_a_custom_driver_reach_the_resolve():
    m, e = sl.uv_sphere(8, 16), sl.BasicEffect(diffuse_color=(1.0, 0.5, 0.2))
    base = render_reference(m, e, SIZE, camera=CAM, samples=4)
    centre = render_reference(m, e, SIZE, camera=CAM, samples=4,
                              driver=replace(LLVMPIPE, msaa4_positions=((0.5, 0.5),) * 4))
    assert np.any((base.coverage_fraction > 0) & (base.coverage_fraction < 1))
    assert set(np.unique(centre.coverage_fraction)) <= {0.0, 1.0}      # four samples at one point


def test_clipping_without_guard_band_is_the_drivers_choice(monkeypatch):
    seen = []
    real = RP._clip_planes

    def spy(reversed_z=False, clip_xy=True):
        seen.append(clip_xy)
        return real(reversed_z, clip_xy)

    monkeypatch.setattr(RP, "_clip_planes", spy)
    m, e = sl.uv_sphere(8, 16), sl.BasicEffect()
    render_reference(m, e, SIZE, camera=CAM)
    assert seen and all(seen)
    seen.clear()
    render_reference(m, e, SIZE, camera=CAM, driver=replace(LLVMPIPE, clip_xy_at_viewport=False))
    assert seen and not any(seen)
    assert real(False, False).shape == (2, 4) and real(False, True).shape == (6, 4)


def test_the_cli_starts_without_importing_the_reference():
    """Cold `shadelab render` pays for GL, not for the float64 reference (gl.context no longer imports it)."""
    code = "import sys, shadelab.cli; print('shadelab.reference' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
