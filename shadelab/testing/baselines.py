"""Baseline files of the pytest plugin.

Reading and writing baseline images, their JSON sidecars and the result images a failure leaves.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from . import compare as _cmp


def images_equal(a: NDArray, b: NDArray) -> bool:
    """Whether two images are the same shape and values (NaN equal to NaN in float images)."""
    if a.shape != b.shape:
        return False
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        return bool(np.array_equal(a, b, equal_nan=True))
    return bool(np.array_equal(a, b))


def load_baseline(path: Path, fmt: str) -> NDArray | None:
    """The baseline image at ``path`` (RGBA uint8 from a PNG, the array of a .npy); None if unreadable."""
    try:
        if fmt == "npy":
            arr = np.load(path, allow_pickle=False)
            return arr[:, :, None] if arr.ndim == 2 else arr
        from PIL import Image

        with Image.open(path) as im:
            return np.asarray(im.convert("RGBA"))
    except Exception:  # noqa: BLE001 - reported as an unreadable baseline
        return None


def read_sidecar(path: Path) -> dict | None:
    """The JSON sidecar at ``path`` as a dict; None if missing or not a JSON object."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def write_sidecar(path: Path, data: dict) -> None:
    """Write ``data`` as the JSON sidecar ``path`` (sorted keys, creating the folder)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")


def _preview(image: NDArray) -> NDArray:
    """uint8 picture of an image for PNG output."""
    from ..frame import to_uint8

    raw, scale = _cmp.as_raw(image, "image")
    u8 = to_uint8(raw) if scale is None else to_uint8(raw.astype(np.float64) / scale)
    return u8[:, :, 0] if u8.shape[2] == 1 else (u8 if u8.shape[2] in (3, 4) else u8[:, :, 0])


def write_image(path: Path, image: NDArray, fmt: str) -> list[Path]:
    """Write `image` at `path` (.png or .npy); for .npy also a .png preview."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "npy":
        np.save(path, image)
        png = path.with_suffix(".png")
        _cmp.save_png(_preview(image), png)
        return [path, png]
    _cmp.save_png(image, path)
    return [path]


def write_baseline(baseline: Path, sidecar: Path, image: NDArray, meta: dict, fmt: str) -> None:
    """Write ``image`` as the baseline (PNG or .npy) and ``meta`` as its sidecar."""
    baseline.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "npy":
        np.save(baseline, image)
    else:
        _cmp.save_png(image, baseline)
    write_sidecar(sidecar, meta)


def _result_paths(result_dir: Path, name: str) -> list[Path]:
    stems = (name, f"{name}-expected")
    return ([result_dir / f"{s}{ext}" for s in stems for ext in (".png", ".npy")]
            + [result_dir / f"{name}-failed-diff.png", result_dir / f"{name}.json"])


def clear_results(result_dir: Path, name: str) -> None:
    """Remove what an earlier failing run of this check left behind."""
    for p in _result_paths(result_dir, name):
        try:
            p.unlink()
        except FileNotFoundError:
            pass


def write_results(result_dir: Path, name: str, image: NDArray, baseline: Path, fmt: str,
                   diff: NDArray | None) -> list[Path]:
    """Write what a failing check leaves: the actual image, the expected one, the difference; their paths."""
    out = write_image(result_dir / f"{name}.{fmt}", image, fmt)
    expected = result_dir / f"{name}-expected.{fmt}"
    shutil.copyfile(baseline, expected)
    out.append(expected)
    if fmt == "npy":
        exp = load_baseline(baseline, fmt)
        if exp is not None:
            png = expected.with_suffix(".png")
            _cmp.save_png(_preview(exp), png)
            out.append(png)
    if diff is not None:
        out.append(_cmp.save_png(diff, result_dir / f"{name}-failed-diff.png"))
    return out
