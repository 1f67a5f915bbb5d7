"""pytest plugin: compare rendered images with baseline PNGs.

Registered as the ``pytest11`` entry point ``shadelab``; before that (or
where plugin autoloading is off) load it with ``-p shadelab.testing.pytest_plugin``
or ``pytest_plugins = ["shadelab.testing.pytest_plugin"]`` in a conftest.

Works with any renderer: a NumPy array, a Pillow image or a shadelab
:class:`~shadelab.Frame` goes in, ``<test dir>/baseline_images/<module>/<name>.png``
(plus a ``<name>.json`` sidecar naming the renderer that made it) is what it is
compared with.  On the renderer that made the baseline the compare is exact;
on another one it is :func:`shadelab.testing.compare.neighborhood_compare` at
:data:`DEFAULT_CROSS_RENDERER_THRESHOLD`.  Full user documentation:
``docs/TESTING_IMAGES.md``.

Nothing here touches OpenGL: the renderer string is read from what the test
hands over (``renderer=``, ``actual.renderer``, or the
``image_regression_renderer`` fixture), never from a context.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn, cast

import numpy as np
import pytest
from numpy.typing import NDArray

from ..errors import InvalidArgumentError
from . import compare as _cmp
from . import images as _images
from .baselines import (
    clear_results,
    images_equal,
    load_baseline,
    read_sidecar,
    write_baseline,
    write_image,
    write_results,
    write_sidecar,
)
from .failures import bbox, display_path, failure_message, lsb, metric_str

__all__ = [
    "DEFAULT_CROSS_RENDERER_THRESHOLD",
    "ImageComparisonFailure",
    "ImageCheck",
    "ImageRegression",
    "assert_image_matches",
    "image_regression",
    "image_regression_renderer",
]

#: Per-pixel threshold (0..1 scale) of the neighbourhood compare used when the
#: baseline was made by another renderer: two 8-bit steps.
DEFAULT_CROSS_RENDERER_THRESHOLD = 2.0 / 255.0

BASELINE_DIRNAME = "baseline_images"
RESULT_DIRNAME = "result_images"
FORMATS = ("png", "npy")

_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$")
_REPORT_METRICS = ("max_abs", "mean_abs", "rmse", "psnr")

_session_written_key = pytest.StashKey[set]()
_written_key = pytest.StashKey[list]()
_call_passed_key = pytest.StashKey[bool]()


class ImageComparisonFailure(AssertionError):
    """An image did not match its baseline, or it has no baseline yet."""


# --------------------------------------------------------------------------- #
# pytest hooks
# --------------------------------------------------------------------------- #
def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("shadelab", "shadelab image regression")
    group.addoption(
        "--shadelab-regen", action="store_true", default=False,
        help="overwrite image_regression baselines with the actual images (and pass)",
    )
    group.addoption(
        "--shadelab-add-missing", action="store_true", default=False,
        help="write image_regression baselines that do not exist yet (and pass)",
    )
    group.addoption(
        "--shadelab-result-dir", default=None, metavar="DIR",
        help=f"where failing image checks write actual/expected/diff images "
        f"(default: <rootdir>/{RESULT_DIRNAME})",
    )


def pytest_configure(config: pytest.Config) -> None:
    config.stash[_session_written_key] = set()
    config.stash[_written_key] = []


def pytest_report_header(config: pytest.Config) -> list[str] | None:
    modes = [o for o, on in (("--shadelab-regen", config.getoption("shadelab_regen")),
                             ("--shadelab-add-missing", config.getoption("shadelab_add_missing"))) if on]
    return [f"shadelab image_regression: {' '.join(modes)} (baselines will be written)"] if modes else None


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Any:
    outcome = yield
    rep = outcome.get_result()
    if rep.when == "call":
        # Read by image_regression's teardown: only a test body that passed is
        # blamed for never calling check().
        item.stash[_call_passed_key] = rep.passed


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    written = config.stash.get(_written_key, [])
    if not written:
        return
    terminalreporter.section("shadelab baselines written")
    for why, path in written:
        terminalreporter.write_line(f"{why}: {display_path(path, config.invocation_params.dir)}")


# --------------------------------------------------------------------------- #
# Fixtures
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="session")
def image_regression_renderer() -> Any:
    """The renderer that made the images checked in this session.

    Written to the baselines' sidecars, and it chooses between exact and tolerant compares.
    Returns None (unknown) by default.  Override it in a conftest to return a
    ``GL_RENDERER`` string, a mapping ``{"renderer": ..., "mesa_version": ...}``
    or an object with ``.renderer`` (and ``.mesa_version``) such as
    :class:`shadelab.ContextInfo`.  A ``renderer=`` argument to ``check`` or an
    ``actual.renderer`` attribute takes precedence.

    Returns
    -------
    object
        None, a ``GL_RENDERER`` string, a mapping or an object with ``.renderer``.
    """
    return None


@pytest.fixture
def image_regression(request: pytest.FixtureRequest, image_regression_renderer: Any) -> Any:
    """Compare images with baselines: ``image_regression.check(actual, name)``.

    A test that requests this fixture and never calls ``check`` (in its body or
    in the teardown of a fixture built on this one) fails at teardown.

    Parameters
    ----------
    request : pytest.FixtureRequest
        The requesting test's (pytest passes it).
    image_regression_renderer : object
        The session's renderer (the fixture of that name), used when a check names none.

    Yields
    ------
    ImageRegression
        The test's checker.
    """
    reg = ImageRegression(request, default_renderer=image_regression_renderer)
    yield reg
    if reg.n_checks == 0 and request.node.stash.get(_call_passed_key, False):
        pytest.fail(
            f"{request.node.nodeid}: the image_regression fixture was requested but "
            "image_regression.check(...) was never called, so nothing was compared; "
            "call it with the rendered image or drop the fixture",
            pytrace=False,
        )


# --------------------------------------------------------------------------- #
# Public API
# --------------------------------------------------------------------------- #
@dataclass(frozen=True)
class ImageCheck:
    """What one check did.

    Under ``--shadelab-regen`` a baseline is written once per session: later checks
    of the same name are compared with it.

    Attributes
    ----------
    status : str
        ``"matched"`` (compared and within tolerance), ``"added"`` (baseline was missing and
        got written), ``"regenerated"`` (baseline overwritten by ``--shadelab-regen``) or
        ``"unchanged"`` (``--shadelab-regen`` found the baseline and sidecar already holding
        exactly this).
    baseline : Path
        The baseline file.
    method : str or None
        ``"exact"``, ``"threshold"`` or ``"neighborhood"`` (None when nothing was compared).
    metrics : dict of str to float
        What the compare measured (empty when nothing was compared).
    """

    status: str
    baseline: Path
    method: str | None = None
    metrics: dict[str, float] = field(default_factory=dict)


class ImageRegression:
    """The ``image_regression`` fixture's object (one per test).

    Parameters
    ----------
    request : pytest.FixtureRequest
        The test's request: names the baselines and their folder, and reads the plugin's options.
    default_renderer : object, optional
        The renderer of images whose own is not known (see :func:`image_regression_renderer`).
    """

    def __init__(self, request: pytest.FixtureRequest, default_renderer: Any = None) -> None:
        self._request = request
        self._default_renderer = default_renderer
        self._auto_names = 0
        self.n_checks = 0
        #: Folder holding this test module's baselines; assign to change it.
        self.baseline_dir: Path = _default_baseline_dir(Path(str(request.path)))

    def check(self, actual: Any, name: str | None = None, *, threshold: float | None = None,
              renderer: Any = None, fmt: str = "png", mask: Any = None) -> ImageCheck:
        """Compare `actual` with the baseline `name` (default: the test's name).

        Parameters
        ----------
        actual : ndarray, PIL.Image.Image or Frame
            ``(H, W)`` / ``(H, W, C)`` uint8 or float 0..1 (quantised like
            :func:`shadelab.frame.to_uint8` for PNG baselines); a Frame also
            supplies the renderer.
        name : str, optional
            Baseline file stem: letters, digits, ``_ . -``.  Defaults to the
            test's name (``_2``, ``_3`` ... for later unnamed checks in a test).
        threshold : float, optional
            Per-pixel tolerance (0..1 scale).  None: exact on the baseline's
            renderer, neighbourhood compare at 2/255 on another.  Given: a
            per-pixel compare at `threshold` on the same renderer and the
            neighbourhood compare at `threshold` on another.
        renderer : str, mapping or object, optional
            GL_RENDERER of the image (see :func:`image_regression_renderer`).
        fmt : {"png", "npy"}
            Baseline format: 8-bit RGBA PNG, or ``.npy`` keeping float values.
        mask : bool array (H, W), optional
            Compare only these pixels.

        Returns
        -------
        ImageCheck
            What the check did (it raises when the image does not match).

        Raises
        ------
        ImageComparisonFailure
            When the image does not match its baseline, or the baseline is missing (without
            ``--shadelab-add-missing``).
        InvalidArgumentError
            When a name, format, threshold or mask is not valid, or ``actual`` is not an image.
        """
        __tracebackhide__ = True
        self.n_checks += 1
        if name is None:
            self._auto_names += 1
            base = _test_name(self._request.node)
            name = base if self._auto_names == 1 else f"{base}_{self._auto_names}"
        if renderer is None and not _has_renderer(actual):
            renderer = self._default_renderer
        return assert_image_matches(actual, name, baseline_dir=self.baseline_dir, request=self._request,
                                    threshold=threshold, renderer=renderer, fmt=fmt, mask=mask)


def assert_image_matches(actual: Any, name: str, *, baseline_dir: str | Path | None = None,
                         request: pytest.FixtureRequest | None = None, threshold: float | None = None,
                         renderer: Any = None, fmt: str = "png", mask: Any = None,
                         result_dir: str | Path | None = None, regen: bool | None = None,
                         add_missing: bool | None = None) -> ImageCheck:
    """Compare `actual` with the baseline ``<baseline_dir>/<name>.png``.

    Raises :class:`ImageComparisonFailure` when it does not match or is missing.
    Works with or without pytest.  `baseline_dir` is the folder holding the
    baselines themselves; by default ``<dir of the test file>/baseline_images/
    <module stem>`` where the test file is ``request``'s, or the calling
    function's file.  Results of a failure go to `result_dir` (default
    ``<rootdir or cwd>/result_images/<module stem>``).  `regen` and
    `add_missing` default to the ``--shadelab-regen`` / ``--shadelab-add-missing``
    options when `request` is given, else False.  Other parameters: see
    :meth:`ImageRegression.check`.

    Parameters
    ----------
    actual : ndarray, PIL.Image.Image or Frame
        The image, as for :meth:`ImageRegression.check`.
    name : str
        The baseline file stem: letters, digits, ``_ . -``.
    baseline_dir : str or Path, optional
        The folder holding the baselines (default above).
    request : pytest.FixtureRequest, optional
        The test's request: the default folders and the plugin's options come from it.
    threshold : float, optional
        Per-pixel tolerance (0..1 scale), as for :meth:`ImageRegression.check`.
    renderer : str, mapping or object, optional
        GL_RENDERER of the image (see :func:`image_regression_renderer`).
    fmt : {"png", "npy"}
        Baseline format.
    mask : bool array (H, W), optional
        Compare only these pixels.
    result_dir : str or Path, optional
        Where a failure writes the actual, expected and difference images (default above).
    regen : bool, optional
        Overwrite the baseline instead of comparing.
    add_missing : bool, optional
        Write a missing baseline instead of failing.

    Returns
    -------
    ImageCheck
        What the check did.

    Raises
    ------
    ImageComparisonFailure
        When the image does not match its baseline, or the baseline is missing and may not be added.
    InvalidArgumentError
        When ``name``, ``fmt``, ``threshold`` or ``mask`` is not valid, or ``actual`` is not an image.
    """
    __tracebackhide__ = True
    _check_name(name)
    if fmt not in FORMATS:
        raise InvalidArgumentError(f"fmt: expected one of {FORMATS}; got {fmt!r}")
    if threshold is not None:
        threshold = _cmp.check_threshold(threshold)
    config = request.config if request is not None else None
    baseline_dir, result_dir = _folders(request, baseline_dir, result_dir)
    if regen is None:
        regen = bool(config.getoption("shadelab_regen")) if config is not None else False
    if add_missing is None:
        add_missing = bool(config.getoption("shadelab_add_missing")) if config is not None else False

    image = _normalise(actual, fmt)
    info = _renderer_info(renderer if renderer is not None else actual)
    meta = {"renderer": info[0], "mesa_version": info[1], "shape": list(image.shape),
            "dtype": str(image.dtype), "source_dtype": _source_dtype(actual)}
    suffix = "." + fmt
    baseline = baseline_dir / f"{name}{suffix}"
    sidecar = baseline_dir / f"{name}.json"
    here = config.invocation_params.dir if config is not None else Path.cwd()

    # Baselines this session already wrote: a later check of the same name (in
    # this test or another) is compared with it instead of overwriting it.
    session_written = config.stash.get(_session_written_key, set()) if config is not None else set()
    key = str(baseline.resolve())

    clear_results(result_dir, name)

    if regen and key not in session_written:
        session_written.add(key)
        existed = baseline.is_file()
        old = load_baseline(baseline, fmt) if existed else None
        if old is not None and old.dtype == image.dtype and images_equal(old, image) \
                and read_sidecar(sidecar) == meta:
            return ImageCheck("unchanged", baseline)
        write_baseline(baseline, sidecar, image, meta, fmt)
        status = "regenerated" if existed else "added"
        _note_written(config, status, baseline)
        return ImageCheck(status, baseline)

    if not baseline.is_file():
        if add_missing:
            write_baseline(baseline, sidecar, image, meta, fmt)
            session_written.add(key)
            _note_written(config, "added", baseline)
            return ImageCheck("added", baseline)
        written = write_image(result_dir / f"{name}{suffix}", image, fmt)
        write_sidecar(result_dir / f"{name}.json", meta)
        extra = [display_path(p, here) for p in written]
        _fail(
            f"image {name!r} has no baseline {display_path(baseline, here)}\n"
            f"  actual written to: {', '.join(extra)} (with {name}.json)\n"
            f"  look at it, then copy it (and the .json) there, or rerun with --shadelab-add-missing"
        )

    return _compare_with_baseline(image, name, baseline, sidecar, result_dir, fmt, info, threshold, mask, here)


def _folders(request: pytest.FixtureRequest | None, baseline_dir: str | Path | None,
             result_dir: str | Path | None) -> tuple[Path, Path]:
    """The baseline and result folders of a check: as given, or the defaults of :func:`assert_image_matches`."""
    config = request.config if request is not None else None
    if baseline_dir is None:
        test_file = Path(str(request.path)) if request is not None else _caller_file()
        baseline_dir = _default_baseline_dir(test_file)
    baseline_dir = Path(baseline_dir)
    module = baseline_dir.name
    if result_dir is None:
        if config is not None:
            opt = config.getoption("shadelab_result_dir")
            root = (config.invocation_params.dir / opt) if opt else (config.rootpath / RESULT_DIRNAME)
        else:
            root = Path.cwd() / RESULT_DIRNAME
        result_dir = root / module
    return baseline_dir, Path(result_dir)


def _compare_with_baseline(image: NDArray, name: str, baseline: Path, sidecar: Path, result_dir: Path, fmt: str,
                           info: tuple[str | None, str | None], threshold: float | None, mask: Any,
                           here: Path) -> ImageCheck:
    """The comparison step of :func:`assert_image_matches`: exact, threshold or neighbourhood; a failure raises."""
    __tracebackhide__ = True
    expected = load_baseline(baseline, fmt)
    if expected is None:
        _fail(f"image {name!r}: cannot read baseline {display_path(baseline, here)}")
    base_meta = read_sidecar(sidecar)
    same = _same_renderer(info, base_meta)

    lines: list[str] = []
    if expected.shape != image.shape:
        results = write_results(result_dir, name, image, baseline, fmt, diff=None)
        lines.append(f"  shape: actual {tuple(image.shape)}, baseline {tuple(expected.shape)}")
        _fail(failure_message(name, baseline, here, info, base_meta, same, None, lines, results))

    m = None if mask is None else _cmp.check_mask(mask, image.shape[:2])
    ra, rb = _cmp.as_raw(image, "actual"), _cmp.as_raw(expected, "baseline")
    if same and threshold is None:
        method, t = "exact", 0.0
        ok = images_equal(image, expected) if m is None else images_equal(image[m], expected[m])
    elif same:
        method, t = "threshold", cast(float, threshold)  # not None: the branch above took that
        ok = _cmp.metric_values(ra, rb, ("fraction",), t, m)["fraction"] == 0.0
    else:
        method = "neighborhood"
        t = DEFAULT_CROSS_RENDERER_THRESHOLD if threshold is None else threshold
        nb = _cmp.neighborhood_result(ra, rb, t, m)
        ok = nb.passed
    metrics = _cmp.metric_values(ra, rb, _REPORT_METRICS, t, m)
    if ok:
        return ImageCheck("matched", baseline, method, metrics)

    d = _cmp.absdiff(ra, rb).max(axis=2)
    n_px = d.size if m is None else int(m.sum())
    differing = _cmp.over_threshold(d, t) if method != "exact" else d > 0
    if method == "neighborhood":
        differing = nb.failed_mask
    if m is not None:
        differing = differing & m
    lines.append(f"  compare: {method}" + ("" if method == "exact" else f", threshold {lsb(t)}"))
    lines.append("  " + "  ".join(f"{k} {metric_str(k, v)}" for k, v in metrics.items()))
    lines.append(f"  failing pixels: {int(differing.sum())} of {n_px}{bbox(differing)}")
    results = write_results(result_dir, name, image, baseline, fmt, diff=_cmp.diff_image(ra, rb))
    _fail(failure_message(name, baseline, here, info, base_meta, same, method, lines, results))
    raise AssertionError("unreachable")  # pragma: no cover


# --------------------------------------------------------------------------- #
# Helpers
# --------------------------------------------------------------------------- #
def _fail(msg: str) -> NoReturn:
    __tracebackhide__ = True
    raise ImageComparisonFailure(msg)


def _default_baseline_dir(test_file: Path) -> Path:
    return test_file.parent / BASELINE_DIRNAME / test_file.stem


def _caller_file() -> Path:
    """The file of the first caller outside this module."""
    for frame in inspect.stack()[1:]:
        if Path(frame.filename).resolve() != Path(__file__).resolve():
            return Path(frame.filename)
    return Path.cwd() / "test"  # pragma: no cover


def _test_name(node: Any) -> str:
    # Include the class for methods so TestA::test_x and TestB::test_x differ.
    parts = node.nodeid.split("::")[1:] or [node.name]
    raw = ".".join(parts)
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", raw).strip("_.") or "image"


def _check_name(name: object) -> None:
    if not isinstance(name, str) or not _NAME_RE.match(name) or name.endswith((".png", ".npy", ".json")) \
            or name.endswith(("-expected", "-failed-diff")):
        raise InvalidArgumentError(
            "name: expected a file stem of letters, digits, '_', '.', '-' (no folders, no extension, "
            f"not ending in -expected / -failed-diff); got {name!r}"
        )


def _has_renderer(x: Any) -> bool:
    return isinstance(getattr(x, "renderer", None), str)


def _renderer_info(x: Any) -> tuple[str | None, str | None]:
    """``(renderer, mesa_version)`` from a string, mapping or object that has them.

    The object may be ContextInfo/Frame-like, or one whose ``.info`` / ``.context`` has them.
    """
    for _ in range(3):
        if x is None:
            return None, None
        if isinstance(x, str):
            return x, None
        if isinstance(x, Mapping):
            r, mv = x.get("renderer"), x.get("mesa_version")
            return (str(r) if r is not None else None), (str(mv) if mv is not None else None)
        r = getattr(x, "renderer", None)
        if isinstance(r, str):
            mv = getattr(x, "mesa_version", None)
            return r, (str(mv) if mv is not None else None)
        if isinstance(x, np.ndarray) or _images.is_pil(x):
            return None, None
        x = getattr(x, "info", None) or getattr(x, "context", None)
    return None, None


def _same_renderer(info: tuple[str | None, str | None], base_meta: dict | None) -> bool:
    if base_meta is None:
        return info[0] is None
    if info[0] != base_meta.get("renderer"):
        return False
    mv = base_meta.get("mesa_version")
    return info[1] is None or mv is None or info[1] == mv


def _source_dtype(actual: Any) -> str:
    if hasattr(actual, "rgba") and not isinstance(actual, np.ndarray):
        return str(np.asarray(actual.rgba).dtype)
    if isinstance(actual, np.ndarray):
        return str(actual.dtype)
    if _images.is_pil(actual):
        return f"PIL:{actual.mode}"
    return type(actual).__name__


def _normalise(actual: Any, fmt: str) -> NDArray:
    """PNG: uint8 RGBA (H, W, 4).  npy: the array as given, (H, W, C)."""
    from ..frame import to_uint8

    raw, scale = _cmp.as_raw(actual, "actual")
    if fmt == "npy":
        return raw.astype(np.float32) if scale == 1.0 else np.array(raw, copy=True)
    if scale is None:
        n_nan = int(np.isnan(raw).any(axis=2).sum())
        if n_nan:  # to_uint8 would store NaN as 0, and a NaN render would match a black baseline
            raise InvalidArgumentError(
                f"actual: {n_nan} pixel(s) hold NaN, which a PNG baseline cannot store; "
                "fix the render, or use fmt='npy' to keep (and compare) NaN")
        u8 = to_uint8(raw)
    elif scale == 255.0:
        u8 = np.asarray(raw, dtype=np.uint8)
    else:  # uint16 or bool
        u8 = to_uint8(raw.astype(np.float64) / scale)
    c = u8.shape[2]
    h, w = u8.shape[:2]
    opaque = np.full((h, w, 1), 255, np.uint8)
    if c == 1:
        u8 = np.concatenate([np.repeat(u8, 3, axis=2), opaque], axis=2)
    elif c == 2:
        u8 = np.concatenate([np.repeat(u8[:, :, :1], 3, axis=2), u8[:, :, 1:]], axis=2)
    elif c == 3:
        u8 = np.concatenate([u8, opaque], axis=2)
    return np.ascontiguousarray(u8)


def _note_written(config: pytest.Config | None, why: str, path: Path) -> None:
    if config is not None:
        config.stash.get(_written_key, []).append((why, path))
