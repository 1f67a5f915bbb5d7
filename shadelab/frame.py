"""A rendered frame: pixels, optional depth, and where they came from."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ShadelabError

__all__ = ["Frame", "to_pil", "to_uint8"]


def to_uint8(rgba: NDArray) -> NDArray[np.uint8]:
    """uint8 copy of an image: uint8 passes through; floats are clamped to [0, 1] and
    rounded half up (``floor(x * 255 + 0.5)``), the same quantisation the GL uses."""
    if rgba.dtype == np.uint8:
        return rgba
    a = np.nan_to_num(np.asarray(rgba, dtype=np.float64), nan=0.0)
    return np.floor(np.clip(a, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def to_pil(rgba: NDArray):
    """A Pillow image (mode RGBA, or L / RGB for 2-D / 3-channel arrays)."""
    from PIL import Image

    return Image.fromarray(np.ascontiguousarray(to_uint8(np.asarray(rgba))))


@dataclass
class Frame:
    """The result of :meth:`Renderer.render`.

    Attributes
    ----------
    rgba : ndarray
        ``(H, W, 4)``, top-left origin; uint8 for RGBA8 targets, float32 for
        float targets; linear colour (as the shader wrote it).
    renderer, backend : str
        GL_RENDERER string and the context backend ("egl" / "osmesa").
    """

    rgba: NDArray
    renderer: str
    backend: str
    size: tuple[int, int]
    dtype: str
    samples: int = 0
    variants: tuple = ()
    mesa_version: str | None = None
    _depth: NDArray | None = field(default=None, repr=False)
    _linear_depth: NDArray | None = field(default=None, repr=False)

    @property
    def depth(self) -> NDArray[np.float32]:
        """Window-space depth (H, W) in [0, 1] (render with ``with_depth=True``)."""
        if self._depth is None:
            raise ShadelabError("Frame.depth: render with with_depth=True to read depth")
        return self._depth

    @property
    def linear_depth(self) -> NDArray[np.float32]:
        """View-space distance along -Z, (H, W); ``inf`` where nothing was drawn."""
        if self._linear_depth is None:
            raise ShadelabError("Frame.linear_depth: render with with_depth=True (and a perspective camera)")
        return self._linear_depth

    @property
    def image(self):
        """The frame as a Pillow RGBA image (float frames clamped and quantised)."""
        return to_pil(self.rgba)

    def save(self, path: str | Path) -> Path:
        """Save as PNG (8-bit) or, for ``.npy``, the raw array."""
        p = Path(path)
        if p.suffix.lower() == ".npy":
            np.save(p, self.rgba)
        else:
            self.image.save(p)
        return p

    @property
    def metadata(self) -> dict[str, Any]:
        return {"renderer": self.renderer, "backend": self.backend, "size": list(self.size),
                "dtype": self.dtype, "samples": self.samples, "mesa_version": self.mesa_version}
