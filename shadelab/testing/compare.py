"""Compare two images and say, with numbers, how far apart they are.

Everything here works on plain arrays and needs NumPy only (Pillow to read
and write PNG files); it never touches OpenGL.  The optional perceptual
metrics :func:`flip_mean` and :func:`ssim` import their packages when called.

Images
------
Every function takes anything :func:`load_image` accepts: a path to a PNG
(or any format Pillow reads) or a ``.npy`` file, a NumPy array, a Pillow
image, or an object with an ``.rgba`` array (a shadelab :class:`~shadelab.Frame`).
Values are compared on a ``0..1`` scale: uint8 is divided by 255, uint16 by
65535, floats are taken as they are.  Both images must have the same
``(H, W, C)`` shape.  Two integer images of the same kind are differenced in
integers first, so a one-LSB difference is exactly ``1/255`` and compares
equal to a threshold of ``1/255``; thresholds and tolerances also allow a
relative slack of 1e-9 so that ``k/255`` worked out from floats counts the
same (a zero threshold stays exact).

A ``mask`` is a boolean ``(H, W)`` array; metrics then count only the pixels
where it is True (a mask selecting nothing is an error, not a silent pass).
Per-pixel tests (``fraction_over``, ``neighborhood_compare``) take the largest
difference over the channels of a pixel.

NaN counts as equal to NaN and as infinitely far from any number.

Command line
------------
``python -m shadelab.testing.compare A B [--out diff.png] [--metric NAME ...]
[--tolerance X] [--threshold X]`` (also ``shadelab compare``); see :func:`main`.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np
from numpy.typing import NDArray

from .._validate import is_number, not_a_number
from ..errors import InvalidArgumentError

# the public API of image comparison lives in images / metrics / masks and is re-exported here
from .images import REL_SLACK, Loaded, absdiff, as_raw, check_mask, load_image, masked_values, over_threshold, pair
from .masks import DEFAULT_AMPLIFY, background_mask, diff_image, edge_mask, interior_mask
from .metrics import (
    DEFAULT_METRICS,
    DEFAULT_THRESHOLD,
    HIGHER_IS_BETTER,
    METRICS,
    NeighborhoodResult,
    check_threshold,
    flip_loaded,
    flip_mean,
    fraction_over,
    max_abs,
    mean_abs,
    mse_of,
    neighborhood_compare,
    neighborhood_result,
    psnr,
    psnr_from_mse,
    rmse,
    ssim,
    ssim_loaded,
)

__all__ = [
    "DEFAULT_AMPLIFY",
    "DEFAULT_METRICS",
    "DEFAULT_THRESHOLD",
    "METRICS",
    "CompareResult",
    "NeighborhoodResult",
    "background_mask",
    "check_images",
    "compare_images",
    "diff_image",
    "edge_mask",
    "flip_mean",
    "fraction_over",
    "interior_mask",
    "load_image",
    "main",
    "max_abs",
    "mean_abs",
    "neighborhood_compare",
    "psnr",
    "rmse",
    "save_png",
    "ssim",
]

# --------------------------------------------------------------------------- #
# All together
# --------------------------------------------------------------------------- #
def _check_metric_names(metrics: object) -> tuple[str, ...]:
    if isinstance(metrics, str):
        metrics = (metrics,)
    try:
        names: tuple[str, ...] = tuple(metrics)  # type: ignore[arg-type]
    except TypeError:
        raise InvalidArgumentError(f"metrics: expected a sequence of names from {METRICS}; got {metrics!r}") from None
    if not names:
        raise InvalidArgumentError("metrics: name at least one metric")
    for n in names:
        if n not in METRICS:
            raise InvalidArgumentError(f"metrics: unknown metric {n!r}; choose from {', '.join(METRICS)}")
    return names


def compare_images(a: object, b: object, *, metrics: Sequence[str] = DEFAULT_METRICS,
                   threshold: float = DEFAULT_THRESHOLD, mask: object = None) -> dict[str, float]:
    """The named metrics of two images: ``{"max_abs": ..., "rmse": ..., ...}``.

    `threshold` (0..1 scale) is the per-pixel threshold of ``fraction`` and
    ``neighborhood``.  Names are those in :data:`METRICS`.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    metrics : sequence of str, optional
        Names from :data:`METRICS`, in the order wanted.
    threshold : float, optional
        The per-pixel threshold of ``fraction`` and ``neighborhood``, >= 0, 0..1 scale.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    dict of str to float
        ``name -> value`` in the order of ``metrics``.

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
        Or when a metric name is unknown or ``threshold`` is not a number >= 0.
    ImportError
        When ``flip`` or ``ssim`` is asked for without the ``metrics`` extra.
    """
    names = _check_metric_names(metrics)
    t = check_threshold(threshold)
    ra, rb = pair(a, b)
    m = check_mask(mask, ra[0].shape[:2])
    return metric_values(ra, rb, names, t, m)


def metric_values(ra: Loaded, rb: Loaded, names: tuple[str, ...], t: float, m: NDArray | None) -> dict[str, float]:
    """The metrics ``names`` of two loaded images (:func:`as_raw`) at threshold ``t`` over mask ``m``."""
    d = absdiff(ra, rb)
    out: dict[str, float] = {}
    for n in names:
        if n == "max_abs":
            out[n] = float(np.max(masked_values(d, m)))
        elif n == "mean_abs":
            out[n] = float(np.mean(masked_values(d, m)))
        elif n == "rmse":
            out[n] = math.sqrt(mse_of(d, m))
        elif n == "psnr":
            out[n] = psnr_from_mse(mse_of(d, m))
        elif n == "fraction":
            over = over_threshold(d.max(axis=2), t)
            out[n] = float(np.mean(over if m is None else over[m]))
        elif n == "neighborhood":
            out[n] = neighborhood_result(ra, rb, t, m).fraction_failed
        elif n == "flip":
            out[n] = flip_loaded(ra, rb, m)
        elif n == "ssim":
            out[n] = ssim_loaded(ra, rb, m)
    return out


def _default_tolerance(metric: str) -> float:
    return {"psnr": math.inf, "ssim": 1.0}.get(metric, 0.0)


def _within(metric: str, value: float, tolerance: float) -> bool:
    if math.isnan(value):
        return False
    slack = abs(tolerance) * REL_SLACK if math.isfinite(tolerance) else 0.0
    return value >= tolerance - slack if metric in HIGHER_IS_BETTER else value <= tolerance + slack


@dataclass(frozen=True)
class CompareResult:
    """Metrics of two images judged against a tolerance (see :func:`check_images`).

    Attributes
    ----------
    metrics : dict
        ``name -> value`` in the order asked for.
    primary : str
        The metric the tolerance applies to (the first one asked for).
    tolerance : float
        Largest allowed value of `primary` (smallest, for ``psnr`` / ``ssim``).
    threshold : float
        Per-pixel threshold used by ``fraction`` / ``neighborhood``.
    passed : bool
        `primary` is within `tolerance`.
    shape : tuple
        ``(H, W, C)`` of the images.
    """

    metrics: dict[str, float]
    primary: str
    tolerance: float
    threshold: float
    passed: bool
    shape: tuple[int, int, int]

    def lines(self) -> list[str]:
        """``"name value"`` per metric, as the command line prints them.

        Returns
        -------
        list of str
            One line per metric, in order.
        """
        return [f"{k} {_fmt(v)}" for k, v in self.metrics.items()]

    def verdict(self) -> str:
        """The primary metric against the tolerance, one line.

        Returns
        -------
        str
            ``"PASS: ..."`` or ``"FAIL: ..."``.
        """
        v = self.metrics[self.primary]
        if self.passed:
            return f"PASS: {self.primary} {_fmt(v)} within tolerance {_fmt(self.tolerance)}"
        rel = "<" if self.primary in HIGHER_IS_BETTER else ">"
        return f"FAIL: {self.primary} {_fmt(v)} {rel} tolerance {_fmt(self.tolerance)}"

    def __str__(self) -> str:
        return "\n".join([*self.lines(), self.verdict()])

    def __bool__(self) -> bool:
        return self.passed


def _fmt(v: float) -> str:
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.10g}"


def check_images(a: object, b: object, *, metrics: Sequence[str] = DEFAULT_METRICS,
                 tolerance: float | None = None, threshold: float = DEFAULT_THRESHOLD,
                 mask: object = None) -> CompareResult:
    """:func:`compare_images` plus a verdict on the first metric.

    The tolerance is the largest allowed value of the first metric (for
    ``psnr`` and ``ssim``, the smallest).  Without one, the images must be
    equal: 0 for the error metrics, ``inf`` for psnr, 1 for ssim.

    Parameters
    ----------
    a, b : image
        Anything :func:`load_image` accepts, of the same shape.
    metrics : sequence of str, optional
        Names from :data:`METRICS`, in the order wanted; the first is judged.
    tolerance : float, optional
        The largest allowed value of the first metric (the smallest for ``psnr`` and ``ssim``).
    threshold : float, optional
        The per-pixel threshold of ``fraction`` and ``neighborhood``, >= 0, 0..1 scale.
    mask : ndarray of bool, optional
        ``(H, W)``: only these pixels count (at least one); default all.

    Returns
    -------
    CompareResult
        The metrics and the verdict (true when passed).

    Raises
    ------
    InvalidArgumentError
        When an image cannot be read, the shapes differ or ``mask`` is not a non-empty (H, W) bool array.
        Or when a metric name is unknown, ``threshold`` is not a number >= 0 or ``tolerance`` not a number.
    ImportError
        When ``flip`` or ``ssim`` is asked for without the ``metrics`` extra.
    """
    names = _check_metric_names(metrics)
    t = check_threshold(threshold)
    ra, rb = pair(a, b)
    values = metric_values(ra, rb, names, t, check_mask(mask, ra[0].shape[:2]))
    primary = names[0]
    if tolerance is None:
        tol = _default_tolerance(primary)
    else:
        if not is_number(tolerance):
            raise not_a_number("tolerance", "a number", tolerance)
        tol = float(tolerance)  # type: ignore[arg-type]
        if math.isnan(tol):
            raise InvalidArgumentError("tolerance: expected a number; got NaN")
    shape = cast("tuple[int, int, int]", tuple(int(s) for s in ra[0].shape))  # (H, W, C): as_raw made it 3-D
    return CompareResult(values, primary, tol, t, _within(primary, values[primary], tol), shape)


def save_png(rgb: NDArray, path: str | Path) -> Path:
    """Write a uint8 (H, W[, C]) array as PNG, creating parent folders.

    Parameters
    ----------
    rgb : numpy.ndarray
        ``(H, W)``, ``(H, W, 3)`` or ``(H, W, 4)`` uint8.
    path : str or Path
        The file to write.

    Returns
    -------
    Path
        ``path``.
    """
    from PIL import Image

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.ascontiguousarray(rgb)).save(p, format="PNG")
    return p


# --------------------------------------------------------------------------- #
# Command line
# --------------------------------------------------------------------------- #
class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(message)


def _number(text: str) -> float:
    """A float, or a fraction such as ``2/255``."""
    try:
        if "/" in text:
            num, den = text.split("/", 1)
            return float(num) / float(den)
        return float(text)
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"expected a number such as 0.01 or 2/255; got {text!r}") from None


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="shadelab compare",
        description="Compare two images (PNG or .npy). Prints one metric per line; exits 0 when "
        "the first metric is within --tolerance, 1 when it is not, 2 on bad input.",
    )
    p.add_argument("a", help="reference image (PNG or .npy)")
    p.add_argument("b", help="image to check (PNG or .npy)")
    p.add_argument("--out", metavar="DIFF.png", help="write a false-colour difference image here")
    p.add_argument("--metric", action="append", choices=METRICS, metavar="NAME",
                   help=f"metric to print, repeatable; one of {', '.join(METRICS)} "
                   f"(default: {' '.join(DEFAULT_METRICS)}); --tolerance applies to the first")
    p.add_argument("--tolerance", type=_number, metavar="X",
                   help="largest allowed value of the first metric (smallest for psnr/ssim); "
                   "default: the images must be equal")
    p.add_argument("--threshold", type=_number, default=DEFAULT_THRESHOLD, metavar="X",
                   help="per-pixel threshold for fraction and neighborhood, 0..1 scale "
                   "(default 2/255)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """``shadelab compare A B``: exit status 0 within tolerance, 1 over it, 2 on bad input.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``shadelab compare`` (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 within tolerance, 1 over it, 2 on bad input.
    """
    prog = "shadelab compare"
    try:
        args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    except _UsageError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    try:
        a, b = as_raw(args.a, "A"), as_raw(args.b, "B")
        result = check_images(a, b, metrics=tuple(args.metric or DEFAULT_METRICS),
                              tolerance=args.tolerance, threshold=args.threshold)
        if args.out:
            try:
                save_png(diff_image(a, b), args.out)
            except OSError as exc:
                raise InvalidArgumentError(f"--out: cannot write {args.out!r}: {exc.strerror or exc}") from None
    except (InvalidArgumentError, ImportError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    for line in result.lines():
        print(line)
    if not result.passed:
        print(result.verdict(), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover - exercised through a subprocess in the tests
    sys.exit(main())
