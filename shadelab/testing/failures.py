"""The failure report of an image check: what differs, where, by how much, and where the images went."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray


def display_path(path: Path, here: Path) -> str:
    """``path`` relative to ``here`` where it is inside it, else as given."""
    try:
        return str(Path(path).resolve().relative_to(Path(here).resolve()))
    except ValueError:
        return str(path)


def lsb(v: float) -> str:
    """A threshold on the 0..1 scale and in 8-bit steps."""
    return f"{v:.6g} ({v * 255:.3g}/255)"


def metric_str(k: str, v: float) -> str:
    """The value of metric ``k`` as the report prints it."""
    if k == "psnr":
        return "inf dB" if math.isinf(v) else f"{v:.2f} dB"
    return lsb(v) if k == "max_abs" else f"{v:.6g}"


def bbox(mask: NDArray) -> str:
    """Where the pixels of ``mask`` are (their bounding box), or nothing when there are none."""
    if not mask.any():
        return ""
    rows, cols = np.nonzero(mask)
    return f", in rows {rows.min()}..{rows.max()}, columns {cols.min()}..{cols.max()}"


def failure_message(name: str, baseline: Path, here: Path, info: tuple, base_meta: dict | None,
                     same: bool, method: str | None, lines: list[str], results: list[Path]) -> str:
    """The message of a failed check: the image, its baseline, the renderers, the figures, the files written."""
    base_r = None if base_meta is None else base_meta.get("renderer")
    side = "" if base_meta is not None else " (baseline has no .json sidecar)"
    head = [
        f"image {name!r} does not match its baseline {display_path(baseline, here)}",
        f"  renderer: actual {info[0]!r}, baseline {base_r!r}{side} -> "
        + ("same renderer" if same else "different renderer"),
    ]
    tail = [f"  written: {', '.join(display_path(p, here) for p in results)}",
            "  if the new image is right, rerun with --shadelab-regen to replace the baseline"]
    return "\n".join(head + lines + tail)
