"""Lay frames side by side (the demos' multi-panel images)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from .frame import to_uint8

__all__ = ["montage"]


def montage(images: Sequence[NDArray], *, gap: int = 4,
            background: tuple[int, int, int, int] = (24, 24, 24, 255)) -> NDArray[np.uint8]:
    """Concatenate ``(H, W, 4)`` images left to right with a ``gap``-pixel border.

    Float images are quantised like the GL (clamp, then ``floor(x*255+0.5)``).

    Parameters
    ----------
    images : sequence of numpy.ndarray
        The ``(H, W, 4)`` images, uint8 or float; shorter ones are top-aligned.
    gap : int, optional
        The border around and between the images, in pixels.
    background : tuple of int, optional
        The RGBA bytes of the border and of the space below shorter images.

    Returns
    -------
    numpy.ndarray
        The ``(max H + 2 * gap, sum W + gap * (n + 1), 4)`` uint8 image.
    """
    tiles = [to_uint8(np.asarray(im)) for im in images]
    h = max(t.shape[0] for t in tiles)
    w = sum(t.shape[1] for t in tiles) + gap * (len(tiles) + 1)
    out = np.empty((h + 2 * gap, w, 4), dtype=np.uint8)
    out[:] = background
    x = gap
    for t in tiles:
        out[gap:gap + t.shape[0], x:x + t.shape[1]] = t
        x += t.shape[1] + gap
    return out
