"""A rendered frame: pixels, optional depth, and where they came from."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InvalidArgumentError, ShadelabError

__all__ = ["Frame", "to_pil", "to_uint8", "save_image", "image_format", "png_bytes"]


def to_uint8(rgba: NDArray) -> NDArray[np.uint8]:
    """uint8 copy of an image, quantised as the GL does.

    uint8 passes through; floats are clamped to [0, 1] and rounded half up (``floor(x * 255 + 0.5)``),
    NaN as 0.

    Parameters
    ----------
    rgba : numpy.ndarray
        An image of any shape, uint8 or float.

    Returns
    -------
    numpy.ndarray
        uint8, the shape of ``rgba`` (``rgba`` itself when it is uint8).
    """
    if rgba.dtype == np.uint8:
        return rgba
    a = np.nan_to_num(np.asarray(rgba, dtype=np.float64), nan=0.0)
    return np.floor(np.clip(a, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def to_pil(rgba: NDArray):
    """A Pillow image (mode RGBA, or L / RGB for 2-D / 3-channel arrays).

    Parameters
    ----------
    rgba : array_like
        ``(H, W)``, ``(H, W, 3)`` or ``(H, W, 4)``, uint8 or float (quantised by :func:`to_uint8`).

    Returns
    -------
    PIL.Image.Image
        The image.
    """
    from PIL import Image

    return Image.fromarray(np.ascontiguousarray(to_uint8(np.asarray(rgba))))


def png_bytes(rgba: NDArray) -> bytes:
    """The image as PNG file bytes (8-bit, quantised by :func:`to_uint8`): what Jupyter shows inline.

    Parameters
    ----------
    rgba : array_like
        ``(H, W)``, ``(H, W, 3)`` or ``(H, W, 4)``, uint8 or float.

    Returns
    -------
    bytes
        The PNG file.
    """
    import io

    buf = io.BytesIO()
    to_pil(rgba).save(buf, format="PNG")
    return buf.getvalue()


_ALPHA: dict[str, bool] = {}  # Pillow format -> whether it stores RGBA


def _takes_rgba(fmt: str) -> bool | None:
    """Whether Pillow writes RGBA in ``fmt`` (True), only RGB (False), or neither (None); tried on 1x1."""
    if fmt not in _ALPHA:
        import io

        from PIL import Image

        for mode in ("RGBA", "RGB"):
            try:
                Image.new(mode, (1, 1)).save(io.BytesIO(), format=fmt)
            except Exception:  # Pillow raises OSError, ValueError, KeyError ... per plugin
                continue
            _ALPHA[fmt] = mode == "RGBA"
            break
    return _ALPHA.get(fmt)


def image_format(path: str | Path, argname: str = "path") -> tuple[str, bool]:
    """``(format, keeps_alpha)`` that :func:`save_image` writes ``path`` in; writes nothing.

    ``("NPY", True)`` for ``.npy``, else Pillow's format name.

    Raises :class:`InvalidArgumentError` naming ``argname`` for an extension Pillow cannot write.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".npy":
        return "NPY", True
    if ext == ".png":
        # PNG alone: Image.preinit() would import four more plugins (BMP, GIF, JPEG, PPM: ~10 ms of a
        # cold `shadelab render`); Pillow writes PNG in RGBA
        from PIL import PngImagePlugin  # noqa: F401 - registers PNG with PIL.Image

        return "PNG", True
    from PIL import Image

    # Pillow's preinit (BMP, GIF, JPEG, PPM, PNG) answers the usual extensions; its full init
    # imports every other plugin (~70 modules, ~100 ms of a cold `shadelab render`): only for the rest
    Image.preinit()
    fmt = Image.EXTENSION.get(ext) or Image.registered_extensions().get(ext)
    alpha = None if fmt is None or fmt not in Image.SAVE else _takes_rgba(fmt)
    if fmt is None or alpha is None:
        what = f"the extension {ext!r}" if ext else "a name without an extension"
        why = "is not an image format Pillow writes" if fmt is None or fmt not in Image.SAVE else \
            f"is {fmt}, which Pillow cannot write in RGB or RGBA"
        raise InvalidArgumentError(f"{argname}: expected .png, .jpg, .tif, .webp, .bmp, ... or .npy; "
                                   f"{what} of {str(p)!r} {why}")
    return fmt, alpha


def save_image(rgba: NDArray, path: str | Path, argname: str = "path") -> Path:
    """Write an ``(H, W, 4)`` image to ``path``; the format follows the extension.

    ``.npy`` stores the array as it is (float frames keep their values).  Any
    image format Pillow writes is taken, as 8 bits per channel (floats clamped
    to [0, 1] and quantised, :func:`to_uint8`).  Formats with an alpha channel
    (PNG, TIFF, WebP, TGA, ...) keep alpha; formats without one (JPEG, BMP,
    PPM, PCX, ...) get the RGB channels as they are and alpha is dropped, which
    is the image composited over the clear colour it was rendered on (render
    with an opaque clear colour, e.g. ``(0, 0, 0, 1)``, for a defined
    background).  An unknown extension, or a format Pillow cannot write in RGB
    or RGBA, raises :class:`InvalidArgumentError` before anything is written.
    """
    p = Path(path)
    fmt, alpha = image_format(p, argname)
    if fmt == "NPY":
        np.save(p, rgba)
        return p
    from PIL import Image

    img = np.ascontiguousarray(to_uint8(np.asarray(rgba)))
    if not alpha and img.ndim == 3 and img.shape[-1] == 4:
        img = np.ascontiguousarray(img[..., :3])
    if fmt == "PNG" and p.suffix.lower() == ".png":
        # no format=: Pillow then imports only the plugin of the extension (a format calls preinit());
        # the same PNG plugin writes the same file
        Image.fromarray(img).save(p)
    else:
        Image.fromarray(img).save(p, format=fmt)
    return p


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
    size : (int, int)
        (width, height).
    dtype : str
        The target format: "u1", "f2" or "f4".
    samples : int
        The MSAA samples of the target (0: none).
    variants : tuple
        The program keys of the shader variants the frame was drawn with.
    mesa_version : str or None
        Mesa's version, when the driver is Mesa's.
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
    _outputs: dict[str, NDArray] = field(default_factory=dict, repr=False)  # normal, object_id, triangle_id

    def _output(self, name: str) -> NDArray:
        a = self._outputs.get(name)
        if a is None:
            raise ShadelabError(f"Frame.{name}: render with outputs=(..., {name!r}) to read it")
        return a

    @property
    def normal(self) -> NDArray[np.float32]:
        """View-space unit shading normal (H, W, 3) float32, 0 where empty (``outputs=("normal",)``).

        Raises
        ------
        ShadelabError
            When the frame was rendered without the ``"normal"`` output.
        """
        return self._output("normal")

    @property
    def object_id(self) -> NDArray[np.int32]:
        """The index of the draw (in the list given) each pixel shows, (H, W) int32, -1 where empty.

        Raises
        ------
        ShadelabError
            When the frame was rendered without the ``"object_id"`` output.
        """
        return self._output("object_id")

    @property
    def triangle_id(self) -> NDArray[np.int32]:
        """The triangle each pixel shows, numbered over all draws in the order given, (H, W) int32, -1 where empty.

        Raises
        ------
        ShadelabError
            When the frame was rendered without the ``"triangle_id"`` output.
        """
        return self._output("triangle_id")

    @property
    def depth(self) -> NDArray[np.float32]:
        """Window-space depth (H, W) in [0, 1] (render with ``with_depth=True``).

        Raises
        ------
        ShadelabError
            When the frame was rendered without ``with_depth=True``.
        """
        if self._depth is None:
            raise ShadelabError("Frame.depth: render with with_depth=True to read depth")
        return self._depth

    @property
    def linear_depth(self) -> NDArray[np.float32]:
        """View-space distance along -Z, (H, W); ``inf`` where nothing was drawn.

        Raises
        ------
        ShadelabError
            When the frame was rendered without ``with_depth=True`` (or with an orthographic camera).
        """
        if self._linear_depth is None:
            raise ShadelabError("Frame.linear_depth: render with with_depth=True (and a perspective camera)")
        return self._linear_depth

    @property
    def image(self):
        """The frame as a Pillow RGBA image (float frames clamped and quantised)."""
        return to_pil(self.rgba)

    def save(self, path: str | Path) -> Path:
        """Save as an 8-bit image in the format of the extension (``.png``, ``.jpg``, ...).

        For ``.npy``, the raw array.  Formats without alpha (JPEG, BMP, ...) drop it; an
        unknown extension raises before anything is written (:func:`save_image`).

        Parameters
        ----------
        path : str or Path
            The file to write; its extension chooses the format.

        Returns
        -------
        Path
            ``path``.

        Raises
        ------
        InvalidArgumentError
            When the extension names no format Pillow writes.
        """
        return save_image(self.rgba, path)

    def _repr_png_(self) -> bytes:
        """The frame as PNG bytes: Jupyter and IPython show a frame inline (8-bit, as :meth:`save` writes)."""
        return png_bytes(self.rgba)

    def __repr__(self) -> str:
        """One line: size, target format, samples, renderer and backend (no pixels)."""
        w, h = self.size
        ms = f", {self.samples}x MSAA" if self.samples else ""
        depth = ", depth" if self._depth is not None else ""
        return f"Frame({w}x{h}, dtype={self.dtype!r}{ms}{depth}, renderer={self.renderer!r}, backend={self.backend!r})"

    @property
    def metadata(self) -> dict[str, Any]:
        """Where the frame came from: renderer, backend, size, dtype, samples, Mesa's version (JSON-able)."""
        return {"renderer": self.renderer, "backend": self.backend, "size": list(self.size),
                "dtype": self.dtype, "samples": self.samples, "mesa_version": self.mesa_version}


def linear_depth(depth: np.ndarray, projection: Any, reversed_z: bool = False) -> np.ndarray:
    """View-space distance from window depth, using the (first) draw's projection."""
    out = np.full(depth.shape, np.inf, dtype=np.float32)
    if projection is None:
        return out
    P = np.asarray(projection, dtype=np.float64)
    hit = depth > 0.0 if reversed_z else depth < 1.0
    z_ndc = depth.astype(np.float64) if reversed_z else depth.astype(np.float64) * 2.0 - 1.0
    # Row-vector P: z_clip = z*P[2,2] + P[3,2], w_clip = z*P[2,3] + P[3,3]; solve z_ndc = z_clip / w_clip.
    num = P[3, 2] - z_ndc * P[3, 3]
    den = z_ndc * P[2, 3] - P[2, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        z = num / den
    out[hit] = (-z[hit]).astype(np.float32)
    return out
