"""Lay frames side by side (the demos' multi-panel images): :func:`montage` and its :class:`Montage`."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .errors import InvalidArgumentError
from .frame import png_bytes, save_image, to_pil, to_uint8

__all__ = ["montage", "Montage"]


class Montage(np.ndarray):
    """The ``(H, W, 4)`` uint8 image :func:`montage` returns: an array that saves and shows itself.

    A NumPy array (indexing, ``shape``, ``np.array_equal`` work as on the plain array it was), plus
    :meth:`save`, :attr:`image` and ``_repr_png_`` (Jupyter shows it inline).  Slices stay a
    ``Montage``; arithmetic gives a plain array (it is no longer the picture).
    """

    def __array_wrap__(self, obj: Any, context: Any = None, return_scalar: bool = False) -> Any:
        out = np.asarray(obj)
        return out[()] if return_scalar else out

    def _is_picture(self) -> bool:
        return self.dtype == np.uint8 and (self.ndim == 2 or (self.ndim == 3 and self.shape[-1] in (3, 4)))

    def save(self, path: str | Path) -> Path:
        """Save as an image file (format from the extension; ``.npy`` the raw array), as :meth:`Frame.save`.

        Parameters
        ----------
        path : str or Path
            The file to write.

        Returns
        -------
        Path
            ``path``.

        Raises
        ------
        InvalidArgumentError
            When the extension names no format Pillow writes.
        """
        return save_image(np.asarray(self), path)

    @property
    def image(self) -> Any:
        """The montage as a Pillow image."""
        return to_pil(np.asarray(self))

    def _repr_png_(self) -> bytes | None:
        """PNG bytes for Jupyter's inline display (None for a slice that is no image)."""
        return png_bytes(np.asarray(self)) if self._is_picture() and self.size else None

    def __repr__(self) -> str:
        if self._is_picture():
            h, w = self.shape[:2]
            return f"Montage({w}x{h}, {'RGBA' if self.ndim == 3 and self.shape[-1] == 4 else 'RGB/L'} uint8)"
        return repr(np.asarray(self))


def montage(images: Sequence[Any], *, gap: int = 4,
            background: tuple[int, int, int, int] = (24, 24, 24, 255)) -> Montage:
    """Concatenate ``(H, W, 4)`` images (or :class:`~shadelab.Frame` objects) left to right with a border.

    Float images are quantised like the GL (clamp, then ``floor(x*255+0.5)``).

    Parameters
    ----------
    images : sequence of numpy.ndarray or Frame
        The ``(H, W, 4)`` images, uint8 or float (a Frame: its ``rgba``); shorter ones are top-aligned.
    gap : int, optional
        The border around and between the images, in pixels.
    background : tuple of int, optional
        The RGBA bytes of the border and of the space below shorter images.

    Returns
    -------
    Montage
        The ``(max H + 2 * gap, sum W + gap * (n + 1), 4)`` uint8 image: a NumPy array with
        ``save(path)``, ``image`` (Pillow) and inline display in Jupyter.

    Raises
    ------
    InvalidArgumentError
        When ``images`` is empty or an image is not ``(H, W, 4)``.
    """
    tiles = [to_uint8(np.asarray(getattr(im, "rgba", im))) for im in images]
    if not tiles:
        raise InvalidArgumentError("images: expected at least one image, got none")
    for i, t in enumerate(tiles):
        if t.ndim != 3 or t.shape[-1] != 4:
            raise InvalidArgumentError(f"images[{i}]: expected an (H, W, 4) image, got shape {t.shape}")
    h = max(t.shape[0] for t in tiles)
    w = sum(t.shape[1] for t in tiles) + gap * (len(tiles) + 1)
    out = np.empty((h + 2 * gap, w, 4), dtype=np.uint8)
    out[:] = background
    x = gap
    for t in tiles:
        out[gap:gap + t.shape[0], x:x + t.shape[1]] = t
        x += t.shape[1] + gap
    return out.view(Montage)
