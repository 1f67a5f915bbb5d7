"""Tests for :mod:`shadelab.testing.compare` (no GL needed).

Expected values are worked out by hand in the comments next to them, never
computed with the code under test.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from shadelab.color import Color
from shadelab.errors import InvalidArgumentError
from shadelab.frame import Frame
from shadelab.testing import compare as cmp

ROOT = Path(__file__).resolve().parents[1]


def col(*rows):
    """(H, W, 1) float64 image from nested lists."""
    return np.asarray(rows, dtype=np.float64)[:, :, None]


# --------------------------------------------------------------------------- #
# load_image
# --------------------------------------------------------------------------- #
def test_load_png_divides_by_255(tmp_path):
    px = np.array([[[0, 51, 255], [255, 0, 102]]], dtype=np.uint8)  # (1, 2, 3)
    Image.fromarray(px).save(tmp_path / "a.png")
    got = cmp.load_image(tmp_path / "a.png")
    assert got.dtype == np.float64 and got.shape == (1, 2, 3)
    np.testing.assert_array_equal(got, [[[0.0, 0.2, 1.0], [1.0, 0.0, 0.4]]])  # 51/255 = 0.2, 102/255 = 0.4


def test_load_png_rgba_and_grey(tmp_path):
    Image.fromarray(np.full((3, 4, 4), 255, np.uint8)).save(tmp_path / "rgba.png")
    Image.fromarray(np.zeros((3, 4), np.uint8)).save(tmp_path / "grey.png")
    assert cmp.load_image(str(tmp_path / "rgba.png")).shape == (3, 4, 4)
    assert cmp.load_image(tmp_path / "grey.png").shape == (3, 4, 1)


def test_load_npy_float_as_is(tmp_path):
    arr = np.array([[[0.25, 1.5, -0.5]]], dtype=np.float32)
    np.save(tmp_path / "a.npy", arr)
    got = cmp.load_image(tmp_path / "a.npy")
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, [[[0.25, 1.5, -0.5]]])


def test_load_arrays_pillow_and_frame():
    u8 = np.array([[255, 0]], dtype=np.uint8)
    np.testing.assert_array_equal(cmp.load_image(u8), [[[1.0], [0.0]]])  # 2-D gets a channel axis
    f = np.array([[0.5, 2.0]], dtype=np.float32)
    np.testing.assert_array_equal(cmp.load_image(f), [[[0.5], [2.0]]])
    np.testing.assert_array_equal(cmp.load_image(np.array([[True, False]])), [[[1.0], [0.0]]])
    np.testing.assert_array_equal(cmp.load_image(np.array([[65535, 0]], np.uint16)), [[[1.0], [0.0]]])
    pil = Image.fromarray(np.array([[[255, 0, 0, 255]]], np.uint8))
    np.testing.assert_array_equal(cmp.load_image(pil), [[[1.0, 0.0, 0.0, 1.0]]])
    frame = Frame(np.zeros((2, 3, 4), np.uint8), "llvmpipe", "egl", (3, 2), "f1")
    assert cmp.load_image(frame).shape == (2, 3, 4)


def test_load_image_does_not_alias_float_input():
    f = np.zeros((1, 1, 1))
    got = cmp.load_image(f)
    got[...] = 1.0
    assert f[0, 0, 0] == 0.0


@pytest.mark.parametrize(
    "bad, words",
    [
        (np.zeros((2, 2, 5)), "shape (2, 2, 5)"),
        (np.zeros((2,)), "shape (2,)"),
        (np.zeros((0, 2, 3)), "empty"),
        (np.zeros((2, 2), np.int64), "dtype int64"),
        (np.zeros((2, 2), np.complex64), "dtype complex64"),
        ([[0, 1]], "got list"),
    ],
)
def test_load_image_rejects(bad, words):
    with pytest.raises(InvalidArgumentError, match=None) as info:
        cmp.load_image(bad)
    assert words in str(info.value)


def test_load_image_missing_and_unreadable_files(tmp_path):
    with pytest.raises(InvalidArgumentError, match="no such file"):
        cmp.load_image(tmp_path / "nope.png")
    (tmp_path / "junk.png").write_bytes(b"not a png")
    with pytest.raises(InvalidArgumentError, match="cannot read"):
        cmp.load_image(tmp_path / "junk.png")


def test_shape_mismatch_names_both_shapes():
    with pytest.raises(InvalidArgumentError) as info:
        cmp.max_abs(np.zeros((2, 2, 1)), np.zeros((2, 3, 1)))
    assert "(2, 2, 1)" in str(info.value) and "(2, 3, 1)" in str(info.value)
    with pytest.raises(InvalidArgumentError, match=r"\(4, 4, 3\).*\(4, 4, 4\)"):
        cmp.compare_images(np.zeros((4, 4, 3)), np.zeros((4, 4, 4)))


# --------------------------------------------------------------------------- #
# Metrics on hand-computed arrays
# --------------------------------------------------------------------------- #
A = col([0.0, 0.0], [0.0, 0.0])
B = col([0.0, 0.5], [0.25, 0.25])
# |A - B| = 0, .5, .25, .25
# max = .5; mean = 1 / 4 = .25; mse = (.25 + .0625 + .0625) / 4 = .09375
# psnr = 10 log10(1 / .09375) = 10 log10(32 / 3)


def test_metrics_by_hand():
    assert cmp.max_abs(A, B) == 0.5
    assert cmp.mean_abs(A, B) == 0.25
    assert cmp.rmse(A, B) == pytest.approx(math.sqrt(0.09375), abs=1e-15)
    assert cmp.psnr(A, B) == pytest.approx(10.0 * math.log10(32.0 / 3.0), abs=1e-12)
    assert cmp.psnr(A, B) == pytest.approx(10.2803, abs=1e-4)  # the same, from a calculator


def test_metrics_are_symmetric():
    for f in (cmp.max_abs, cmp.mean_abs, cmp.rmse, cmp.psnr):
        assert f(A, B) == f(B, A)


def test_fraction_over_is_strict_and_per_pixel():
    assert cmp.fraction_over(A, B, 0.25) == 0.25  # only the 0.5 pixel is strictly over
    assert cmp.fraction_over(A, B, 0.2) == 0.75
    assert cmp.fraction_over(A, B, 0.5) == 0.0
    # Multi-channel: a pixel counts once, by its largest channel.
    a = np.zeros((1, 2, 3))
    b = np.array([[[0.0, 0.5, 0.0], [0.1, 0.1, 0.1]]])
    assert cmp.fraction_over(a, b, 0.2) == 0.5
    assert cmp.mean_abs(a, b) == pytest.approx(0.8 / 6)  # (.5 + .3) over six values


def test_identical_images():
    img = np.random.default_rng(1).random((5, 7, 4))
    assert cmp.max_abs(img, img.copy()) == 0.0
    assert cmp.rmse(img, img.copy()) == 0.0
    assert cmp.psnr(img, img.copy()) == math.inf
    assert cmp.fraction_over(img, img.copy(), 0.0) == 0.0


def test_uint8_lsb_is_exact():
    a = np.array([[10, 20]], np.uint8)
    b = np.array([[11, 22]], np.uint8)
    assert cmp.max_abs(a, b) == 2 / 255
    assert cmp.fraction_over(a, b, 2 / 255) == 0.0  # exactly at the threshold is not over
    assert cmp.fraction_over(a, b, 1 / 255) == 0.5
    # (1 + 4) / 2 LSB^2 -> psnr = 10 log10(255^2 / 2.5)
    assert cmp.psnr(a, b) == pytest.approx(10 * math.log10(255**2 / 2.5))


def test_lsb_thresholds_hold_for_float_inputs_too():
    # 33/255 - 32/255 in float64 is a hair over 1/255; it must still count as one step.
    assert 33 / 255 - 32 / 255 > 1 / 255
    u8 = np.arange(0, 254, dtype=np.uint8)[None, :]
    f = (u8.astype(np.float64) + 1) / 255  # every pixel exactly one step brighter
    assert cmp.fraction_over(u8, f, 1 / 255) == 0.0
    assert cmp.fraction_over(u8, f, 0.9 / 255) == 1.0
    assert cmp.neighborhood_compare(u8, f, 1 / 255).passed
    assert cmp.check_images(u8, f, tolerance=1 / 255).passed
    assert not cmp.check_images(u8, f, tolerance=0.0).passed


def test_png_and_float_compare_on_one_scale():
    u8 = np.array([[0, 255]], np.uint8)
    f = np.array([[0.0, 0.5]])
    assert cmp.max_abs(u8, f) == 0.5


def test_mask_selects_pixels():
    mask = np.array([[False, True], [False, False]])
    assert cmp.max_abs(A, B, mask=mask) == 0.5
    assert cmp.mean_abs(A, B, mask=mask) == 0.5
    assert cmp.rmse(A, B, mask=mask) == 0.5
    assert cmp.psnr(A, B, mask=mask) == pytest.approx(20 * math.log10(2))  # mse .25
    mask2 = np.array([[True, False], [True, True]])  # diffs 0, .25, .25
    assert cmp.max_abs(A, B, mask=mask2) == 0.25
    assert cmp.fraction_over(A, B, 0.2, mask=mask2) == pytest.approx(2 / 3)


@pytest.mark.parametrize(
    "mask, words",
    [
        (np.ones((2, 3), bool), "shape (2, 2)"),
        (np.ones((2, 2), np.uint8), "boolean"),
        (np.zeros((2, 2), bool), "selects no pixels"),
    ],
)
def test_bad_masks(mask, words):
    with pytest.raises(InvalidArgumentError) as info:
        cmp.rmse(A, B, mask=mask)
    assert words in str(info.value)


def test_nan_handling():
    nan = float("nan")
    assert cmp.max_abs(col([nan, 1.0]), col([nan, 1.0])) == 0.0  # NaN matches NaN
    assert cmp.max_abs(col([nan, 1.0]), col([0.0, 1.0])) == math.inf  # but nothing else
    assert cmp.fraction_over(col([nan, 1.0]), col([0.0, 1.0]), 10.0) == 0.5
    assert cmp.psnr(col([nan]), col([0.0])) == -math.inf


@pytest.mark.parametrize("bad", [-0.1, float("nan"), "x"])
def test_bad_threshold(bad):
    with pytest.raises(InvalidArgumentError, match="threshold"):
        cmp.fraction_over(A, B, bad)


# --------------------------------------------------------------------------- #
# Neighbourhood compare
# --------------------------------------------------------------------------- #
def edge_image(edge_col, h=8, w=10):
    """Black image, white left of column `edge_col` (uint8 RGB)."""
    img = np.zeros((h, w, 3), np.uint8)
    img[:, :edge_col] = 255
    return img


def test_neighborhood_passes_one_pixel_edge_shift():
    a, b = edge_image(4), edge_image(5)
    assert cmp.max_abs(a, b) == 1.0  # a plain compare sees a full-scale difference
    res = cmp.neighborhood_compare(a, b, 2 / 255)
    assert res.passed and res.n_failed == 0 and not res.failed_mask.any()
    assert cmp.neighborhood_compare(b, a, 0.0).passed


def test_neighborhood_passes_diagonal_shift_of_a_square_and_a_thin_line():
    a = np.zeros((9, 9), np.uint8)
    b = np.zeros((9, 9), np.uint8)
    a[2:5, 2:5] = 255
    b[3:6, 3:6] = 255  # one pixel right and down
    assert cmp.neighborhood_compare(a, b, 0.0).passed
    line_a = np.zeros((6, 9), np.uint8)
    line_b = np.zeros((6, 9), np.uint8)
    line_a[:, 4] = 255
    line_b[:, 5] = 255
    assert cmp.neighborhood_compare(line_a, line_b, 0.0).passed


def test_neighborhood_fails_two_pixel_wide_real_change():
    a = np.full((8, 8, 3), 128, np.uint8)
    b = a.copy()
    b[2:5, 3:5] = 150  # a 3 x 2 block that is only in b
    res = cmp.neighborhood_compare(a, b, 2 / 255)
    assert not res.passed
    # Every block pixel touches an unchanged pixel, so a -> b passes there; it is
    # b -> a that fails: a block pixel finds no 150 anywhere around it in a.
    expected = np.zeros((8, 8), bool)
    expected[2:5, 3:5] = True
    np.testing.assert_array_equal(res.failed_mask, expected)
    assert res.n_failed == 6 and res.n_pixels == 64
    assert res.fraction_failed == 6 / 64


def test_neighborhood_fails_single_pixel_dot_and_missing_line():
    a = np.zeros((7, 7), np.uint8)
    b = a.copy()
    b[3, 3] = 255
    assert cmp.neighborhood_compare(a, b).n_failed == 1
    line = np.zeros((7, 7), np.uint8)
    line[:, 3] = 255
    res = cmp.neighborhood_compare(line, a)  # the line is gone: a -> b fails
    assert res.n_failed == 7


def test_neighborhood_fails_silhouette_change():
    a = np.zeros((8, 10), np.uint8)
    b = a.copy()
    a[2:6, 2:6] = 255
    b[2:6, 2:8] = 255  # the square grew two columns to the right
    res = cmp.neighborhood_compare(a, b, 2 / 255)
    assert not res.passed
    # By hand: b's column 7 (rows 2..5) has no white within one pixel in a; a's
    # black (3, 6) and (4, 6) have no black within one pixel in b.
    expected = np.zeros((8, 10), bool)
    expected[2:6, 7] = True
    expected[3:5, 6] = True
    np.testing.assert_array_equal(res.failed_mask, expected)


def test_neighborhood_threshold_and_mask():
    a = np.full((4, 4, 3), 100, np.uint8)
    b = a.copy()
    b[1, 1] = 102
    assert cmp.neighborhood_compare(a, b, 2 / 255).passed
    assert not cmp.neighborhood_compare(a, b, 1 / 255).passed
    mask = np.ones((4, 4), bool)
    mask[1, 1] = False
    res = cmp.neighborhood_compare(a, b, 1 / 255, mask=mask)
    assert res.passed and res.n_pixels == 15


def test_neighborhood_result_is_falsy_on_failure():
    a = np.zeros((3, 3))
    b = np.ones((3, 3))
    assert not cmp.neighborhood_compare(a, b)
    assert cmp.neighborhood_compare(a, a)


# --------------------------------------------------------------------------- #
# Masks
# --------------------------------------------------------------------------- #
def test_background_mask_uint8():
    # clear (0.2, 0.4, 0.6, 1.0) in RGBA8: floor(x * 255 + .5) -> 51, 102, 153, 255
    img = np.zeros((2, 2, 4), np.uint8)
    img[:] = (51, 102, 153, 255)
    img[0, 1] = (200, 0, 0, 255)
    img[1, 0] = (51, 102, 153, 0)  # differs in alpha only
    expected = np.array([[True, False], [False, True]])
    np.testing.assert_array_equal(cmp.background_mask(img, (0.2, 0.4, 0.6, 1.0)), expected)
    np.testing.assert_array_equal(cmp.background_mask(img, Color(0.2, 0.4, 0.6)), expected)
    rgb_only = np.array([[True, False], [True, True]])
    np.testing.assert_array_equal(cmp.background_mask(img, (0.2, 0.4, 0.6)), rgb_only)


def test_background_mask_float_and_tolerance():
    img = np.full((1, 3, 4), 0.1, np.float32)  # what glClear(0.1) leaves in a float target
    img[0, 2, 0] = 0.11
    np.testing.assert_array_equal(cmp.background_mask(img, [0.1] * 4), [[True, True, False]])
    np.testing.assert_array_equal(cmp.background_mask(img, [0.1] * 4, tolerance=0.02), [[True, True, True]])


def test_background_mask_wrong_length():
    with pytest.raises(InvalidArgumentError, match="3 values"):
        cmp.background_mask(np.zeros((2, 2, 3)), (0, 0))


def test_edge_and_interior_masks():
    cov = np.zeros((7, 7), bool)
    cov[2:5, 2:5] = True
    # Edge: every pixel within one pixel of the square's boundary, i.e. the
    # 5x5 block [1:6, 1:6] less its centre (3, 3), which sees only covered pixels.
    expected_edge = np.zeros((7, 7), bool)
    expected_edge[1:6, 1:6] = True
    expected_edge[3, 3] = False
    np.testing.assert_array_equal(cmp.edge_mask(cov), expected_edge)
    expected_interior = np.zeros((7, 7), bool)
    expected_interior[3, 3] = True
    np.testing.assert_array_equal(cmp.interior_mask(cov), expected_interior)
    assert cmp.interior_mask(cov.astype(np.uint8) * 7).sum() == 1  # non-zero is covered


def test_edge_mask_ids_and_colour_images():
    ids = np.array([[1, 1, 2, 2]] * 3)
    np.testing.assert_array_equal(cmp.edge_mask(ids), [[False, True, True, False]] * 3)
    rgb = np.zeros((3, 4, 3), np.uint8)
    rgb[:, 2:, 1] = 9  # only the green channel differs
    np.testing.assert_array_equal(cmp.edge_mask(rgb), [[False, True, True, False]] * 3)
    assert not cmp.edge_mask(np.ones((3, 3))).any()  # uniform: no edges, not even the border


# --------------------------------------------------------------------------- #
# Diff image
# --------------------------------------------------------------------------- #
def test_diff_image_equal_is_black():
    img = np.random.default_rng(0).integers(0, 256, (5, 6, 4), dtype=np.uint8)
    d = cmp.diff_image(img, img.copy())
    assert d.shape == (5, 6, 3) and d.dtype == np.uint8
    assert not d.any()


def test_diff_image_one_lsb_visible_and_large_is_white():
    a = np.zeros((1, 3, 3), np.uint8)
    b = a.copy()
    b[0, 1, 2] = 1  # one LSB in blue
    b[0, 2] = 255
    d = cmp.diff_image(a, b)
    assert d[0, 0].tolist() == [0, 0, 0]
    assert d[0, 1, 0] >= 64 and d[0, 1, 1] == 0 and d[0, 1, 2] == 0  # clearly red, not yet yellow
    assert d[0, 2].tolist() == [255, 255, 255]


def test_diff_image_tiny_float_difference_is_not_black_and_ramp_is_monotonic():
    a = np.zeros((1, 4, 1))
    b = np.array([[[1e-7], [2 / 255], [6 / 255], [1.0]]])
    d = cmp.diff_image(a, b).astype(int)
    brightness = d.sum(axis=2)[0]
    assert brightness[0] > 0
    assert list(brightness) == sorted(brightness) and brightness[3] == 765


def test_diff_image_bad_amplify():
    with pytest.raises(InvalidArgumentError, match="amplify"):
        cmp.diff_image(A, B, amplify=0)


# --------------------------------------------------------------------------- #
# compare_images / check_images
# --------------------------------------------------------------------------- #
def test_compare_images_dict():
    got = cmp.compare_images(A, B)
    assert list(got) == ["max_abs", "rmse", "psnr"]
    assert got["max_abs"] == 0.5
    got = cmp.compare_images(A, B, metrics=("mean_abs", "fraction", "neighborhood"), threshold=0.2)
    assert got == {"mean_abs": 0.25, "fraction": 0.75, "neighborhood": 0.75}
    # neighbourhood by hand: every A pixel (0) finds the 0 at (0, 0) of B, but only
    # B's (0, 0) finds a value within 0.2 in A -> 3 of 4 fail.


def test_compare_images_unknown_metric():
    with pytest.raises(InvalidArgumentError, match="unknown metric 'ssd'"):
        cmp.compare_images(A, B, metrics=("ssd",))


def test_check_images_verdict():
    res = cmp.check_images(A, B, metrics=("max_abs", "rmse"), tolerance=0.5)
    assert res.passed and bool(res) and res.primary == "max_abs" and res.shape == (2, 2, 1)
    assert res.lines()[0] == "max_abs 0.5"
    assert not cmp.check_images(A, B, tolerance=0.4).passed
    assert not cmp.check_images(A, B).passed  # default: must be equal
    assert cmp.check_images(A, A.copy()).passed
    # psnr: the tolerance is a minimum (10.28 dB here)
    assert cmp.check_images(A, B, metrics=("psnr",), tolerance=10.0).passed
    assert not cmp.check_images(A, B, metrics=("psnr",), tolerance=11.0).passed
    assert isinstance(cmp.CompareResult, type)
    assert "FAIL: max_abs 0.5 > tolerance 0.4" in str(cmp.check_images(A, B, tolerance=0.4))


# --------------------------------------------------------------------------- #
# Optional metrics
# --------------------------------------------------------------------------- #
def test_flip_mean():
    pytest.importorskip("flip_evaluator")
    img = np.zeros((16, 16, 3))
    other = img.copy()
    other[4:8, 4:8] = 1.0
    assert cmp.flip_mean(img, img.copy()) == 0.0
    full = cmp.flip_mean(img, other)
    assert 0.0 < full <= 1.0
    mask = np.zeros((16, 16), bool)
    mask[0:2, 12:16] = True  # far from the change
    assert cmp.flip_mean(img, other, mask=mask) < full
    assert cmp.compare_images(img, other, metrics=("flip",))["flip"] == full


def test_ssim():
    pytest.importorskip("skimage")
    rng = np.random.default_rng(3)
    img = rng.random((16, 16, 3))
    assert cmp.ssim(img, img.copy()) == pytest.approx(1.0)
    noisy = np.clip(img + rng.normal(0, 0.2, img.shape), 0, 1)
    assert cmp.ssim(img, noisy) < 0.95
    assert cmp.ssim(np.zeros((4, 4)), np.zeros((4, 4))) == pytest.approx(1.0)  # small window
    with pytest.raises(InvalidArgumentError, match="at least 3x3"):
        cmp.ssim(np.zeros((2, 5)), np.zeros((2, 5)))


@pytest.mark.parametrize("func, module", [(cmp.flip_mean, "flip_evaluator"), (cmp.ssim, "skimage.metrics")])
def test_optional_metrics_say_how_to_install(monkeypatch, func, module):
    monkeypatch.setitem(sys.modules, module, None)  # makes the import fail
    with pytest.raises(ImportError, match=r"pip install 'shadelab\[metrics\]'"):
        func(np.zeros((8, 8, 3)), np.zeros((8, 8, 3)))


# --------------------------------------------------------------------------- #
# Command line
# --------------------------------------------------------------------------- #
@pytest.fixture
def pngs(tmp_path):
    a = np.zeros((6, 8, 4), np.uint8)
    a[..., 3] = 255
    b = a.copy()
    b[2, 3, 0] = 3  # 3 LSB in one channel
    paths = {}
    for name, arr in (("a", a), ("b", b), ("a2", a.copy())):
        Image.fromarray(arr).save(tmp_path / f"{name}.png")
        paths[name] = str(tmp_path / f"{name}.png")
    Image.fromarray(np.zeros((5, 8, 4), np.uint8)).save(tmp_path / "small.png")
    paths["small"] = str(tmp_path / "small.png")
    return paths


def test_cli_identical_exit_0(pngs, capsys):
    assert cmp.main([pngs["a"], pngs["a2"]]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == ["max_abs 0", "rmse 0", "psnr inf"]


def test_cli_over_tolerance_exit_1(pngs, capsys):
    assert cmp.main([pngs["a"], pngs["b"]]) == 1
    cap = capsys.readouterr()
    assert cap.out.splitlines()[0] == f"max_abs {3 / 255:.10g}"
    assert "FAIL" in cap.err
    assert cmp.main([pngs["a"], pngs["b"], "--tolerance", "3/255"]) == 0
    assert cmp.main([pngs["a"], pngs["b"], "--tolerance", "0.01"]) == 1  # 3/255 = 0.01176...
    assert cmp.main([pngs["a"], pngs["b"], "--tolerance", "0.012"]) == 0
    capsys.readouterr()


def test_cli_metrics_and_threshold(pngs, capsys):
    rc = cmp.main([pngs["a"], pngs["b"], "--metric", "fraction", "--metric", "mean_abs", "--threshold", "3/255"])
    assert rc == 0  # nothing strictly over 3 LSB
    assert capsys.readouterr().out.splitlines() == ["fraction 0", f"mean_abs {3 / 255 / 192:.10g}"]
    assert cmp.main([pngs["a"], pngs["b"], "--metric", "fraction", "--threshold", "2/255"]) == 1
    # one of 48 pixels is over 2 LSB
    assert capsys.readouterr().out.splitlines() == [f"fraction {1 / 48:.10g}"]
    assert cmp.main([pngs["a"], pngs["b"], "--metric", "neighborhood", "--threshold", "2/255",
                     "--tolerance", "0.05"]) == 0
    assert cmp.main([pngs["a"], pngs["b"], "--metric", "psnr", "--tolerance", "40"]) == 0
    capsys.readouterr()


def test_cli_out_writes_diff_png(pngs, tmp_path, capsys):
    out = tmp_path / "sub" / "diff.png"
    assert cmp.main([pngs["a"], pngs["b"], "--out", str(out)]) == 1
    with Image.open(out) as im:
        assert im.format == "PNG" and im.mode == "RGB" and im.size == (8, 6)
        d = np.asarray(im)
    assert d[2, 3].any() and d.sum() == d[2, 3].sum()  # only the changed pixel lights up
    capsys.readouterr()


@pytest.mark.parametrize(
    "args, words",
    [
        (["{a}", "{missing}"], "no such file"),
        (["{a}", "{small}"], "(6, 8, 4)"),
        (["{a}", "{b}", "--metric", "ssd"], "invalid choice"),
        (["{a}", "{b}", "--tolerance", "lots"], "--tolerance"),
        (["{a}"], "required"),
    ],
)
def test_cli_bad_input_exit_2(pngs, tmp_path, capsys, args, words):
    fill = dict(pngs, missing=str(tmp_path / "missing.png"))
    assert cmp.main([x.format(**fill) for x in args]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], cap.err


def test_cli_subprocess(pngs, tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    out = tmp_path / "d.png"
    proc = subprocess.run(
        [sys.executable, "-m", "shadelab.testing.compare", pngs["a"], pngs["b"], "--out", str(out),
         "--metric", "max_abs", "--metric", "mean_abs"],
        capture_output=True, text=True, env=env, timeout=120,
    )
    assert proc.returncode == 1, proc.stderr
    assert proc.stdout.splitlines()[0] == f"max_abs {3 / 255:.10g}"
    assert out.is_file()
    ok = subprocess.run([sys.executable, "-m", "shadelab.testing.compare", pngs["a"], pngs["a2"]],
                        capture_output=True, text=True, env=env, timeout=120)
    assert ok.returncode == 0 and ok.stdout.splitlines() == ["max_abs 0", "rmse 0", "psnr inf"]
    bad = subprocess.run([sys.executable, "-m", "shadelab.testing.compare", pngs["a"], str(tmp_path / "x.png")],
                         capture_output=True, text=True, env=env, timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("dtype", [">u2", ">f4", ">f8"])
def test_big_endian_arrays_compare_as_their_values(tmp_path, dtype):
    rng = np.random.default_rng(3)
    vals = rng.integers(0, 65535, (8, 8, 4)) if dtype == ">u2" else rng.random((8, 8, 4))
    be, le = vals.astype(dtype), vals.astype(dtype.replace(">", "<"))
    np.save(tmp_path / "be.npy", be)
    np.save(tmp_path / "le.npy", le)
    assert cmp.max_abs(tmp_path / "be.npy", tmp_path / "le.npy") == 0.0
    assert cmp.max_abs(be, le) == 0.0
    assert np.array_equal(cmp.load_image(be), cmp.load_image(le))


def test_masks_refuse_nan_labels():
    lab = np.zeros((4, 4), np.float32)
    lab[1, 2] = np.nan
    with pytest.raises(InvalidArgumentError,
                       match=r"^coverage_or_id_image: expected labels or coverage without NaN; got 1 NaN"):
        cmp.edge_mask(lab)
    with pytest.raises(InvalidArgumentError, match=r"^coverage: expected labels or coverage without NaN; got 1 NaN"):
        cmp.interior_mask(lab)
