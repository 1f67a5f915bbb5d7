"""Tests for :mod:`shadelab.testing.pytest_plugin`, run through pytest's ``pytester``.

Each test writes a small test module (and usually a baseline) into a fresh
folder, runs pytest on it in-process, and checks the outcome and the files
left behind.  No GL is needed: the images are plain arrays.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from shadelab.errors import InvalidArgumentError
from shadelab.frame import Frame
from shadelab.testing.pytest_plugin import (
    DEFAULT_CROSS_RENDERER_THRESHOLD,
    ImageComparisonFailure,
    assert_image_matches,
)

pytest_plugins = ["pytester"]

LLVMPIPE = "llvmpipe (LLVM 15.0.6, 256 bits)"
GPU = "NVIDIA H100 PCIe/PCIe/SSE2"


@pytest.fixture(autouse=True)
def _no_plugin_autoload(monkeypatch):
    """Inner runs load only pytester's own plugins and ours: other installed
    plugins (hypothesis's imports hypothesis afresh each run) cost seconds, and
    with shadelab's ``pytest11`` entry point installed, ``-p`` would load the
    plugin a second time under another name."""
    monkeypatch.setenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")


def _plugin_args() -> list[str]:
    return ["-p", "shadelab.testing.pytest_plugin"]


def scene(shift: int = 0, change: bool = False, size: int = 16) -> np.ndarray:
    """Opaque black RGBA8 image with a grey square; `shift` moves it right,
    `change` paints a 2x2 block of another colour inside it."""
    img = np.zeros((size, size, 4), np.uint8)
    img[..., 3] = 255
    img[4:12, 4 + shift : 12 + shift, :3] = 200
    if change:
        img[6:8, 6:8, :3] = (90, 200, 30)
    return img


TEST_MODULE = """
import json, pathlib
import numpy as np

HERE = pathlib.Path(__file__).parent

def test_scene(image_regression):
    kw = json.loads((HERE / "check.json").read_text())
    image_regression.check(np.load(HERE / "actual.npy"), "scene", **kw)
"""


class Project:
    """A pytester folder holding test_scene.py, the image it checks and its baseline."""

    def __init__(self, pytester: pytest.Pytester) -> None:
        self.pt = pytester
        self.root = pytester.path
        pytester.makepyfile(test_scene=TEST_MODULE)
        self.baselines = self.root / "baseline_images" / "test_scene"
        self.results = self.root / "result_images" / "test_scene"
        self.set_actual(scene())

    def set_actual(self, img: np.ndarray, **check_kw) -> None:
        np.save(self.root / "actual.npy", img)
        (self.root / "check.json").write_text(json.dumps(check_kw))

    def write_baseline(self, img: np.ndarray, renderer: str | None = None, name: str = "scene") -> None:
        self.baselines.mkdir(parents=True, exist_ok=True)
        Image.fromarray(img).save(self.baselines / f"{name}.png")
        meta = {"renderer": renderer, "mesa_version": None, "shape": list(img.shape), "dtype": "uint8"}
        (self.baselines / f"{name}.json").write_text(json.dumps(meta))

    def baseline_pixels(self, name: str = "scene") -> np.ndarray:
        with Image.open(self.baselines / f"{name}.png") as im:
            assert im.mode == "RGBA"
            return np.asarray(im).copy()

    def sidecar(self, name: str = "scene") -> dict:
        return json.loads((self.baselines / f"{name}.json").read_text())

    def run(self, *args: str) -> pytest.RunResult:
        return self.pt.runpytest(*_plugin_args(), *args)


@pytest.fixture
def project(pytester: pytest.Pytester) -> Project:
    return Project(pytester)


def result_files(project: Project) -> set[str]:
    return {p.name for p in project.results.iterdir()} if project.results.exists() else set()


# --------------------------------------------------------------------------- #
# Same renderer: exact
# --------------------------------------------------------------------------- #
def test_matching_baseline_passes(project):
    project.write_baseline(scene(), LLVMPIPE)
    project.set_actual(scene(), renderer=LLVMPIPE)
    project.run().assert_outcomes(passed=1)
    assert result_files(project) == set()


def test_changed_image_fails_and_writes_three_result_images(project):
    project.write_baseline(scene(), LLVMPIPE)
    project.set_actual(scene(change=True), renderer=LLVMPIPE)
    res = project.run()
    res.assert_outcomes(failed=1)
    assert result_files(project) == {"scene.png", "scene-expected.png", "scene-failed-diff.png"}
    out = res.stdout.str()
    assert "does not match its baseline baseline_images/test_scene/scene.png" in out
    assert "compare: exact" in out and "same renderer" in out
    assert "max_abs 0.666667 (170/255)" in out  # 200 -> 30 in blue
    assert "psnr" in out and "rmse" in out
    assert "failing pixels: 4 of 256, in rows 6..7, columns 6..7" in out
    for f in ("result_images/test_scene/scene.png", "result_images/test_scene/scene-expected.png",
              "result_images/test_scene/scene-failed-diff.png"):
        assert f in out
    with Image.open(project.results / "scene.png") as im:
        np.testing.assert_array_equal(np.asarray(im), scene(change=True))
    with Image.open(project.results / "scene-expected.png") as im:
        np.testing.assert_array_equal(np.asarray(im), scene())
    with Image.open(project.results / "scene-failed-diff.png") as im:
        diff = np.asarray(im)
    assert diff.shape == (16, 16, 3) and diff[6:8, 6:8].all() and diff.sum() == diff[6:8, 6:8].sum()
    # The baseline is left alone.
    np.testing.assert_array_equal(project.baseline_pixels(), scene())


def test_same_renderer_is_exact_even_for_one_lsb_and_one_pixel_shift(project):
    project.write_baseline(scene(), LLVMPIPE)
    one_lsb = scene()
    one_lsb[0, 0, 1] = 1
    project.set_actual(one_lsb, renderer=LLVMPIPE)
    project.run().assert_outcomes(failed=1)
    project.set_actual(scene(shift=1), renderer=LLVMPIPE)
    project.run().assert_outcomes(failed=1)


def test_result_images_are_cleared_once_it_passes(project):
    project.write_baseline(scene(), LLVMPIPE)
    project.set_actual(scene(change=True), renderer=LLVMPIPE)
    project.run().assert_outcomes(failed=1)
    assert result_files(project)
    project.set_actual(scene(), renderer=LLVMPIPE)
    project.run().assert_outcomes(passed=1)
    assert result_files(project) == set()


def test_threshold_allows_small_per_pixel_differences(project):
    project.write_baseline(scene(), LLVMPIPE)
    img = scene()
    img[..., 0] += 2  # 2 LSB everywhere in red
    project.set_actual(img, renderer=LLVMPIPE, threshold=2 / 255)
    project.run().assert_outcomes(passed=1)
    project.set_actual(img, renderer=LLVMPIPE, threshold=1 / 255)
    res = project.run()
    res.assert_outcomes(failed=1)
    res.stdout.fnmatch_lines(["*compare: threshold, threshold 0.00392157 (1/255)*"])


# --------------------------------------------------------------------------- #
# Missing baselines, --shadelab-add-missing, --shadelab-regen
# --------------------------------------------------------------------------- #
def test_missing_baseline_fails_and_writes_the_actual(project):
    project.set_actual(scene(), renderer=LLVMPIPE)
    res = project.run()
    res.assert_outcomes(failed=1)
    res.stdout.fnmatch_lines([
        "*image 'scene' has no baseline baseline_images/test_scene/scene.png*",
        "*actual written to: result_images/test_scene/scene.png*",
        "*--shadelab-add-missing*",
    ])
    assert not (project.baselines / "scene.png").exists()
    with Image.open(project.results / "scene.png") as im:
        np.testing.assert_array_equal(np.asarray(im), scene())
    assert json.loads((project.results / "scene.json").read_text())["renderer"] == LLVMPIPE


def test_add_missing_creates_baseline_and_sidecar(project):
    project.set_actual(scene(), renderer=LLVMPIPE)
    res = project.run("--shadelab-add-missing")
    res.assert_outcomes(passed=1)
    res.stdout.fnmatch_lines(["*shadelab baselines written*", "added: baseline_images/test_scene/scene.png"])
    np.testing.assert_array_equal(project.baseline_pixels(), scene())
    meta = project.sidecar()
    assert meta["renderer"] == LLVMPIPE
    assert meta["shape"] == [16, 16, 4] and meta["dtype"] == "uint8" and "mesa_version" in meta
    # ... and from then on it is compared against.
    project.run().assert_outcomes(passed=1)
    project.set_actual(scene(change=True), renderer=LLVMPIPE)
    project.run("--shadelab-add-missing").assert_outcomes(failed=1)  # exists: compared, not rewritten


def test_regen_overwrites_baseline(project):
    project.write_baseline(scene(), LLVMPIPE)
    project.set_actual(scene(change=True), renderer=GPU)
    res = project.run("--shadelab-regen")
    res.assert_outcomes(passed=1)
    res.stdout.fnmatch_lines(["*--shadelab-regen*", "regenerated: baseline_images/test_scene/scene.png"])
    np.testing.assert_array_equal(project.baseline_pixels(), scene(change=True))
    assert project.sidecar()["renderer"] == GPU
    project.run().assert_outcomes(passed=1)


def test_regen_leaves_identical_baseline_untouched(project):
    project.set_actual(scene(), renderer=LLVMPIPE)
    project.run("--shadelab-add-missing").assert_outcomes(passed=1)
    png = project.baselines / "scene.png"
    os.utime(png, (1_000_000, 1_000_000))
    res = project.run("--shadelab-regen")
    res.assert_outcomes(passed=1)
    assert png.stat().st_mtime == 1_000_000
    assert "shadelab baselines written" not in res.stdout.str()


# --------------------------------------------------------------------------- #
# Different renderer: neighbourhood compare
# --------------------------------------------------------------------------- #
def test_different_renderer_tolerates_one_pixel_shift(project):
    project.write_baseline(scene(), LLVMPIPE)
    project.set_actual(scene(shift=1), renderer=GPU)
    project.run().assert_outcomes(passed=1)
    wobble = scene()
    wobble[..., :3] = np.clip(wobble[..., :3].astype(int) + 2, 0, 255).astype(np.uint8)
    project.set_actual(wobble, renderer=GPU)  # 2/255 everywhere: the documented default
    project.run().assert_outcomes(passed=1)


def test_different_renderer_fails_real_change(project):
    project.write_baseline(scene(), LLVMPIPE)
    project.set_actual(scene(change=True), renderer=GPU)
    res = project.run()
    res.assert_outcomes(failed=1)
    res.stdout.fnmatch_lines([
        f"*renderer: actual '{GPU}', baseline '{LLVMPIPE}' -> different renderer*",
        "*compare: neighborhood, threshold 0.00784314 (2/255)*",
        "*failing pixels: 4 of 256*",
    ])
    assert result_files(project) == {"scene.png", "scene-expected.png", "scene-failed-diff.png"}


def test_different_renderer_fails_two_pixel_silhouette_change(project):
    project.write_baseline(scene(), LLVMPIPE)
    project.set_actual(scene(shift=2), renderer=GPU)
    project.run().assert_outcomes(failed=1)


def test_baseline_without_sidecar_counts_as_another_renderer(project):
    project.write_baseline(scene(), LLVMPIPE)
    (project.baselines / "scene.json").unlink()
    project.set_actual(scene(shift=1), renderer=LLVMPIPE)
    project.run().assert_outcomes(passed=1)  # neighbourhood, so the shift passes
    project.set_actual(scene(change=True), renderer=LLVMPIPE)
    project.run().stdout.fnmatch_lines(["*baseline has no .json sidecar*"])


def test_different_mesa_version_counts_as_another_renderer(project):
    project.write_baseline(scene(), LLVMPIPE)
    meta = project.sidecar()
    meta["mesa_version"] = "22.3.6"
    (project.baselines / "scene.json").write_text(json.dumps(meta))
    project.set_actual(scene(shift=1), renderer={"renderer": LLVMPIPE, "mesa_version": "24.0.1"})
    project.run().assert_outcomes(passed=1)
    project.set_actual(scene(shift=1), renderer={"renderer": LLVMPIPE, "mesa_version": "22.3.6"})
    project.run().assert_outcomes(failed=1)


# --------------------------------------------------------------------------- #
# The fixture itself
# --------------------------------------------------------------------------- #
def test_unused_fixture_fails_at_teardown(pytester):
    pytester.makepyfile(test_unused="""
        import pytest

        def test_forgot(image_regression):
            assert 1 + 1 == 2

        def test_fails_anyway(image_regression):
            assert False, "boom"

        def test_skipped(image_regression):
            pytest.skip("not today")
    """)
    res = pytester.runpytest(*_plugin_args(), "-rA")
    # test_forgot's body passes, then its teardown errors; the real failure and
    # the skip are left as they are, not buried under a second complaint.
    res.assert_outcomes(passed=1, errors=1, failed=1, skipped=1)
    res.stdout.fnmatch_lines([
        "*ERROR at teardown of test_forgot*",
        "*test_unused.py::test_forgot: the image_regression fixture was requested but "
        "image_regression.check(...) was never called*",
    ])
    out = res.stdout.str()
    assert "boom" in out
    assert "ERROR at teardown of test_fails_anyway" not in out
    assert "ERROR at teardown of test_skipped" not in out


def test_check_from_a_fixture_teardown_counts(pytester):
    pytester.makepyfile(test_deferred="""
        import numpy as np
        import pytest

        @pytest.fixture
        def snapshots(image_regression):
            images = []
            yield images
            for i, img in enumerate(images):
                image_regression.check(img, f"shot{i}")

        def test_collects(snapshots):
            snapshots.append(np.zeros((2, 2), np.uint8))
    """)
    pytester.runpytest(*_plugin_args(), "--shadelab-add-missing").assert_outcomes(passed=1)
    assert (pytester.path / "baseline_images" / "test_deferred" / "shot0.png").is_file()


def test_frame_supplies_renderer_and_default_name_is_the_test(pytester):
    pytester.makepyfile(test_frame="""
        import numpy as np
        from shadelab.frame import Frame

        def test_render(image_regression):
            rgba = np.zeros((4, 6, 4), np.float32)
            rgba[..., 0] = 0.5   # quantised to 128
            rgba[..., 3] = 1.0
            image_regression.check(Frame(rgba, "llvmpipe (LLVM 17)", "egl", (6, 4), "f4"))

        class TestGroup:
            def test_render(self, image_regression):
                image_regression.check(np.zeros((2, 2), np.uint8))
                image_regression.check(np.ones((2, 2), np.uint8))
    """)
    pytester.runpytest(*_plugin_args(), "--shadelab-add-missing").assert_outcomes(passed=2)
    d = pytester.path / "baseline_images" / "test_frame"
    assert sorted(p.name for p in d.iterdir()) == [
        "TestGroup.test_render.json", "TestGroup.test_render.png",
        "TestGroup.test_render_2.json", "TestGroup.test_render_2.png",
        "test_render.json", "test_render.png",
    ]
    meta = json.loads((d / "test_render.json").read_text())
    assert meta["renderer"] == "llvmpipe (LLVM 17)" and meta["source_dtype"] == "float32"
    with Image.open(d / "test_render.png") as im:
        px = np.asarray(im)
    assert px.shape == (4, 6, 4) and px[0, 0].tolist() == [128, 0, 0, 255]  # floor(0.5 * 255 + 0.5)
    with Image.open(d / "TestGroup.test_render.png") as im:
        assert np.asarray(im)[0, 0].tolist() == [0, 0, 0, 255]  # grey -> opaque RGBA
    pytester.runpytest(*_plugin_args()).assert_outcomes(passed=2)


def test_renderer_fixture_can_be_overridden(pytester):
    pytester.makeconftest(f"""
        import pytest

        @pytest.fixture(scope="session")
        def image_regression_renderer():
            return {{"renderer": {LLVMPIPE!r}, "mesa_version": "23.2.1"}}
    """)
    pytester.makepyfile(test_r="""
        import numpy as np
        from PIL import Image

        def test_pil(image_regression):
            image_regression.check(Image.new("RGB", (3, 2), (10, 20, 30)), "pil")
    """)
    pytester.runpytest(*_plugin_args(), "--shadelab-add-missing").assert_outcomes(passed=1)
    meta = json.loads((pytester.path / "baseline_images" / "test_r" / "pil.json").read_text())
    assert meta["renderer"] == LLVMPIPE and meta["mesa_version"] == "23.2.1"
    assert meta["shape"] == [2, 3, 4]


def test_npy_format_keeps_floats(pytester):
    pytester.makepyfile(test_f="""
        import numpy as np

        def test_hdr(image_regression):
            img = np.full((3, 3, 4), 2.5, np.float32)
            img[1, 1, 0] = float(__import__("os").environ.get("HDR_VALUE", "2.5"))
            image_regression.check(img, "hdr", fmt="npy")
    """)
    pytester.runpytest(*_plugin_args(), "--shadelab-add-missing").assert_outcomes(passed=1)
    base = np.load(pytester.path / "baseline_images" / "test_f" / "hdr.npy")
    assert base.dtype == np.float32 and base[1, 1, 0] == 2.5
    pytester.runpytest(*_plugin_args()).assert_outcomes(passed=1)
    os.environ["HDR_VALUE"] = "2.5001"
    try:
        pytester.runpytest(*_plugin_args()).assert_outcomes(failed=1)
    finally:
        del os.environ["HDR_VALUE"]
    names = {p.name for p in (pytester.path / "result_images" / "test_f").iterdir()}
    assert {"hdr.npy", "hdr-expected.npy", "hdr-failed-diff.png", "hdr.png", "hdr-expected.png"} <= names


SHARED = """
import numpy as np

def image(value):
    return np.full((2, 2), value, np.uint8)

def test_one_thread(image_regression):
    image_regression.check(image({a}), "shared")

def test_four_threads(image_regression):
    image_regression.check(image({b}), "shared")
    image_regression.check(image({b}), "shared")  # the same name twice in one test is fine too
"""


def test_tests_may_share_a_baseline(pytester):
    pytester.makepyfile(test_shared=SHARED.format(a=7, b=7))
    res = pytester.runpytest(*_plugin_args(), "--shadelab-add-missing")
    res.assert_outcomes(passed=2)
    assert res.stdout.str().count("added: baseline_images/test_shared/shared.png") == 1
    pytester.runpytest(*_plugin_args()).assert_outcomes(passed=2)
    pytester.runpytest(*_plugin_args(), "--shadelab-regen").assert_outcomes(passed=2)


def test_regen_writes_a_shared_baseline_once_and_compares_the_rest(pytester):
    pytester.makepyfile(test_shared=SHARED.format(a=7, b=9))
    res = pytester.runpytest(*_plugin_args(), "--shadelab-regen")
    # The first check writes it; the second test, disagreeing, fails instead of
    # silently overwriting what the first one wrote.
    res.assert_outcomes(passed=1, failed=1)
    res.stdout.fnmatch_lines(["*test_four_threads*", "*does not match its baseline*"])
    with Image.open(pytester.path / "baseline_images" / "test_shared" / "shared.png") as im:
        assert np.asarray(im)[0, 0].tolist() == [7, 7, 7, 255]
    # Again, now that the first check finds its baseline unchanged: still no overwrite.
    pytester.runpytest(*_plugin_args(), "--shadelab-regen").assert_outcomes(passed=1, failed=1)
    with Image.open(pytester.path / "baseline_images" / "test_shared" / "shared.png") as im:
        assert np.asarray(im)[0, 0].tolist() == [7, 7, 7, 255]


def test_bad_name_is_an_error(pytester):
    pytester.makepyfile(test_bad="""
        import numpy as np

        def test_slash(image_regression):
            image_regression.check(np.zeros((2, 2), np.uint8), "../escape")
    """)
    res = pytester.runpytest(*_plugin_args(), "--shadelab-add-missing")
    res.assert_outcomes(failed=1)
    res.stdout.fnmatch_lines(["*InvalidArgumentError*name: expected a file stem*"])
    assert not (pytester.path / "escape.png").exists()


def test_result_dir_option(project):
    project.set_actual(scene(), renderer=LLVMPIPE)
    project.run("--shadelab-result-dir", "out/imgs").assert_outcomes(failed=1)
    assert (project.root / "out" / "imgs" / "test_scene" / "scene.png").is_file()


def test_plugin_help_lists_options(pytester):
    res = pytester.runpytest(*_plugin_args(), "--help")
    res.stdout.fnmatch_lines(["*--shadelab-regen*", "*--shadelab-add-missing*"])


# --------------------------------------------------------------------------- #
# assert_image_matches without pytest's machinery
# --------------------------------------------------------------------------- #
def test_assert_image_matches_plain_function(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    base = tmp_path / "base"
    with pytest.raises(ImageComparisonFailure, match="has no baseline"):
        assert_image_matches(scene(), "plain", baseline_dir=base)
    assert (tmp_path / "result_images" / "base" / "plain.png").is_file()
    assert assert_image_matches(scene(), "plain", baseline_dir=base, add_missing=True).status == "added"
    check = assert_image_matches(scene(), "plain", baseline_dir=base)
    assert check.status == "matched" and check.method == "exact" and check.metrics["max_abs"] == 0.0
    with pytest.raises(ImageComparisonFailure, match="does not match"):
        assert_image_matches(scene(change=True), "plain", baseline_dir=base)
    check = assert_image_matches(scene(shift=1), "plain", baseline_dir=base, renderer=GPU)
    assert check.method == "neighborhood"
    assert assert_image_matches(scene(change=True), "plain", baseline_dir=base, regen=True).status == "regenerated"


def test_assert_image_matches_default_baseline_dir_is_next_to_the_caller(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ImageComparisonFailure) as info:
        assert_image_matches(np.zeros((2, 2), np.uint8), "nowhere_yet")
    expected = Path(__file__).parent / "baseline_images" / "test_plugin" / "nowhere_yet.png"
    assert str(expected) in str(info.value) or "baseline_images/test_plugin/nowhere_yet.png" in str(info.value)
    assert not expected.exists()


def test_assert_image_matches_shape_change_and_mask(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert_image_matches(scene(), "s", baseline_dir=tmp_path, add_missing=True)
    with pytest.raises(ImageComparisonFailure, match=r"shape: actual \(8, 8, 4\), baseline \(16, 16, 4\)"):
        assert_image_matches(scene(size=8), "s", baseline_dir=tmp_path)
    mask = np.ones((16, 16), bool)
    mask[6:8, 6:8] = False
    assert assert_image_matches(scene(change=True), "s", baseline_dir=tmp_path, mask=mask).status == "matched"


def test_assert_image_matches_rejects_bad_input(tmp_path):
    with pytest.raises(InvalidArgumentError, match="fmt"):
        assert_image_matches(scene(), "s", baseline_dir=tmp_path, fmt="jpg")
    with pytest.raises(InvalidArgumentError, match="dtype int64"):
        assert_image_matches(np.zeros((2, 2), np.int64), "s", baseline_dir=tmp_path, add_missing=True)


def test_default_threshold_is_two_lsb():
    assert DEFAULT_CROSS_RENDERER_THRESHOLD == 2 / 255


def test_frame_input_works_with_plain_function(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    frame = Frame(scene(), LLVMPIPE, "egl", (16, 16), "f1")
    assert_image_matches(frame, "f", baseline_dir=tmp_path, add_missing=True)
    assert json.loads((tmp_path / "f.json").read_text())["renderer"] == LLVMPIPE
    moved = Frame(scene(shift=1), GPU, "egl", (16, 16), "f1")
    assert assert_image_matches(moved, "f", baseline_dir=tmp_path).method == "neighborhood"


def test_nan_in_a_float_image_is_not_quantised_to_black_and_passed(tmp_path):
    black = np.zeros((4, 4, 4), np.float32)
    black[..., 3] = 1.0
    base = tmp_path / "base"
    assert_image_matches(black, "img", baseline_dir=base, result_dir=tmp_path / "res", add_missing=True)
    bad = black.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises((ImageComparisonFailure, InvalidArgumentError), match=r"NaN"):
        assert_image_matches(bad, "img", baseline_dir=base, result_dir=tmp_path / "res")
    with pytest.raises((ImageComparisonFailure, InvalidArgumentError), match=r"NaN"):
        assert_image_matches(bad, "other", baseline_dir=base, result_dir=tmp_path / "res", add_missing=True)
    assert not (base / "other.png").exists()
    # fmt="npy" keeps NaN and compares it as NaN (equal only to NaN)
    assert_image_matches(bad, "raw", baseline_dir=base, result_dir=tmp_path / "res", fmt="npy", add_missing=True)
    res = assert_image_matches(bad, "raw", baseline_dir=base, result_dir=tmp_path / "res", fmt="npy")
    assert res.status == "matched"
