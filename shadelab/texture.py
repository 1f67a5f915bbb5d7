"""Textures: an immutable image plus its sampler settings (no GL code here).

A :class:`Texture` is built from a Pillow image, a numpy array or a file path
and validated once.  The renderer uploads it once per context (cached by the
object, freed when it dies, as meshes are) and binds it to unit 0 for a draw
whose effect has ``texture_enabled``.

Orientation: row 0 of the image is its **top**; texture coordinates are v-up
(``v = 0`` is the bottom row of the image, ``docs/CONVENTIONS.md``), so the
rows are flipped on upload.  Texel (i, j) -- row i from the top, column j --
has its centre at ``u = (j + 0.5) / W``, ``v = 1 - (i + 0.5) / H``.

Colour: texels are taken as given, like every colour in shadelab: bytes are
``b / 255`` and floats are used as they are (linear), with no decoding.  Pass
``srgb=True`` for an image whose bytes are sRGB-encoded (an ordinary photo or
painted PNG): GL then decodes each texel with the exact sRGB curve *before*
filtering (an ``GL_SRGB8_ALPHA8`` texture), which is the correct order.
"""

from __future__ import annotations

import os
import threading
import weakref
from collections import OrderedDict
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import flag, integer_typed
from .errors import InvalidArgumentError

__all__ = ["Texture", "FILTERS", "WRAP_MODES"]

FILTERS = ("nearest", "linear")
WRAP_MODES = ("repeat", "clamp", "mirror")


def _image_array(source: Any) -> NDArray[Any]:
    from PIL import Image

    if isinstance(source, (str, os.PathLike)):
        path = os.fspath(source)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"source: no such file: {path!r}")
        try:
            with Image.open(path) as img:
                img.load()
                source = img.copy()
        except (OSError, SyntaxError) as exc:  # UnidentifiedImageError, truncated files
            raise InvalidArgumentError(f"source: cannot read {path!r} as an image: {exc}") from None
    if isinstance(source, Image.Image):
        img = source
        if img.mode not in ("RGB", "RGBA"):
            img = img.convert("RGBA" if ("A" in img.getbands() or "transparency" in img.info) else "RGB")
        return np.asarray(img, dtype=np.uint8)
    try:
        return np.asarray(source)
    except (TypeError, ValueError) as exc:
        raise InvalidArgumentError(f"source: could not convert to an array ({exc})") from None


def _check_flags(data: NDArray[Any], srgb: Any, premultiplied: Any) -> None:
    flag("srgb", srgb)
    if srgb and data.dtype != np.uint8:
        raise InvalidArgumentError("srgb: sRGB decoding applies to uint8 texels; give float texels in linear space")
    flag("premultiplied", premultiplied)
    if premultiplied and srgb:
        raise InvalidArgumentError(
            "premultiplied: a premultiplied texture cannot also be srgb=True (GL decodes each byte, and the "
            "decode of a*c is not a times the decode of c); premultiply in linear space and give srgb=False")


class Texture:
    """An RGBA texture and how it is sampled.

    A texture is immutable (its pixels are a read-only array); use
    :meth:`with_sampler` for the same pixels sampled differently.

    Parameters
    ----------
    source : PIL.Image.Image, ndarray or path
        A Pillow image (converted to RGB/RGBA), an ``(H, W, 3)`` or
        ``(H, W, 4)`` array -- ``uint8`` (bytes, ``b / 255``) or float (used
        as given; stored float32, values outside [0, 1] allowed) -- or the path
        of an image file.  Row 0 is the top of the image.  RGB gets alpha 1.
    filter : {"linear", "nearest"}
        Magnification and minification filter: bilinear or nearest texel.
    mipmaps : bool
        Build a mipmap chain on upload and minify through it (trilinear with
        ``"linear"``, nearest-mipmap-nearest with ``"nearest"``).
    wrap : {"repeat", "clamp", "mirror"} or (wrap_u, wrap_v)
        What coordinates outside [0, 1] read: ``GL_REPEAT``,
        ``GL_CLAMP_TO_EDGE`` or ``GL_MIRRORED_REPEAT``.
    srgb : bool
        The bytes are sRGB-encoded: decode them to linear when sampling (only
        for ``uint8`` sources).
    premultiplied : bool
        The texels hold premultiplied (associated) alpha, ``(a*r, a*g, a*b, a)``
        (XNA's content pipeline writes them so).  They are filtered as stored --
        so a transparent texel's colour cannot bleed into its neighbours -- and
        divided by their alpha after filtering, which makes the rest of the
        pipeline the same as for straight texels (a texel with alpha 0 has no
        colour).  Not with ``srgb`` (GL would decode the premultiplied bytes).
    name : str, optional
        A label for ``repr``.

    Raises
    ------
    InvalidArgumentError
        When ``source`` is not an image of 3 or 4 channels, an image file cannot be read, or a sampler
        setting or flag is not one of those above.
    """

    __slots__ = ("_data", "_filter", "_mipmaps", "_wrap", "_srgb", "_premultiplied", "_name", "_path", "_token",
                 "__weakref__")

    def __init__(self, source: Any, *, filter: str = "linear", mipmaps: bool = False,
                 wrap: str | tuple[str, str] = "repeat", srgb: bool = False, premultiplied: bool = False,
                 name: str | None = None) -> None:
        arr = _image_array(source)
        self._path = os.fspath(source) if isinstance(source, (str, os.PathLike)) else None
        self._token: str | None = None
        if arr.ndim != 3 or arr.shape[2] not in (3, 4) or arr.shape[0] < 1 or arr.shape[1] < 1:
            raise InvalidArgumentError(f"source: expected an (H, W, 3) or (H, W, 4) image, got shape {arr.shape}")
        if arr.dtype == np.uint8:
            data = arr
        elif arr.dtype.kind in "iu" and integer_typed(source):  # the rule: integer-typed texels are bytes
            if arr.size and (arr.min() < 0 or arr.max() > 255):
                raise InvalidArgumentError(
                    f"source: integer texels ({arr.dtype}) are bytes 0..255, got values in "
                    f"[{int(arr.min())}, {int(arr.max())}]; give floats for other ranges")
            data = arr.astype(np.uint8)
        elif arr.dtype.kind == "f":
            with np.errstate(over="ignore"):
                data = arr.astype(np.float32)
            if not np.all(np.isfinite(data)):  # after the cast: float64 beyond float32's range is inf
                raise InvalidArgumentError("source: expected finite texel values, got NaN/Inf")
        else:
            ints = arr.dtype.kind in "iu"
            plain = " (plain Python ints: give floats 0..1, or a uint8 array of bytes)" if ints else ""
            raise InvalidArgumentError(f"source: expected integer (bytes 0..255) or float texels, "
                                       f"got dtype {arr.dtype}{plain}")
        if data.shape[2] == 3:
            one = np.full(data.shape[:2] + (1,), 255 if data.dtype == np.uint8 else 1.0, dtype=data.dtype)
            data = np.concatenate([data, one], axis=2)
        data = np.array(data, order="C", copy=True)
        data.flags.writeable = False
        _check_flags(data, srgb, premultiplied)
        if name is not None and not isinstance(name, str):
            raise InvalidArgumentError(f"name: expected a str or None, got {type(name).__name__}")
        self._data = data
        self._srgb = bool(srgb)
        self._premultiplied = bool(premultiplied)
        self._name = name
        self._set_sampler(filter, mipmaps, wrap)

    def _set_sampler(self, filter: Any, mipmaps: Any, wrap: Any) -> None:
        if filter not in FILTERS:
            raise InvalidArgumentError(f"filter: expected one of {', '.join(map(repr, FILTERS))}, got {filter!r}")
        if not isinstance(mipmaps, (bool, np.bool_)):
            raise InvalidArgumentError(f"mipmaps: expected True or False, got {mipmaps!r}")
        pair = (wrap, wrap) if isinstance(wrap, str) else tuple(wrap) if isinstance(wrap, (tuple, list)) else None
        if pair is None or len(pair) != 2 or any(w not in WRAP_MODES for w in pair):
            raise InvalidArgumentError(
                f"wrap: expected one of {', '.join(map(repr, WRAP_MODES))} or a (wrap_u, wrap_v) pair of them,"
                f" got {wrap!r}")
        self._filter = filter
        self._mipmaps = bool(mipmaps)
        self._wrap = (str(pair[0]), str(pair[1]))

    # -- views -------------------------------------------------------------------
    @property
    def data(self) -> NDArray[Any]:
        """The texels, ``(H, W, 4)`` uint8 or float32, row 0 = top (read-only)."""
        return self._data

    @property
    def width(self) -> int:
        """Width in texels."""
        return int(self._data.shape[1])

    @property
    def height(self) -> int:
        """Height in texels."""
        return int(self._data.shape[0])

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in texels."""
        return self.width, self.height

    @property
    def dtype(self) -> str:
        """``"u1"`` (bytes) or ``"f4"`` (float32 texels)."""
        return "u1" if self._data.dtype == np.uint8 else "f4"

    @property
    def filter(self) -> str:
        """``"linear"`` or ``"nearest"`` (magnification and minification)."""
        return self._filter

    @property
    def mipmaps(self) -> bool:
        """Whether a mipmap chain is built on upload and minification goes through it."""
        return self._mipmaps

    @property
    def wrap(self) -> tuple[str, str]:
        """(wrap_u, wrap_v)."""
        return self._wrap

    @property
    def srgb(self) -> bool:
        """Whether the bytes are sRGB-encoded (decoded to linear when sampled)."""
        return self._srgb

    @property
    def path(self) -> str | None:
        """The image file the texels were read from (as given), or None (an array or a Pillow image)."""
        return self._path

    @property
    def premultiplied(self) -> bool:
        """Whether the texels hold premultiplied alpha (un-premultiplied after filtering)."""
        return self._premultiplied

    def with_sampler(self, *, filter: str | None = None, mipmaps: bool | None = None,
                     wrap: str | tuple[str, str] | None = None) -> "Texture":
        """The same pixels (shared, not copied) with other sampler settings.

        One texture per source and settings: asking twice gives the same object (so a
        renderer uploads it once), and asking for the texture's own settings gives itself.
        A derived texture is kept as long as its source is (its GL copy too).

        Parameters
        ----------
        filter : {"linear", "nearest"}, optional
            The new filter; None keeps this texture's.
        mipmaps : bool, optional
            Whether to minify through mipmaps; None keeps this texture's.
        wrap : str or (wrap_u, wrap_v), optional
            The new wrap modes; None keeps this texture's.

        Returns
        -------
        Texture
            The texture with those settings (this one when they are its own).

        Raises
        ------
        InvalidArgumentError
            When a setting is not one :class:`Texture` accepts.
        """
        return self.derived(filter=filter, mipmaps=mipmaps, wrap=wrap)

    def derived(self, *, filter: str | None = None, mipmaps: bool | None = None,
                wrap: str | tuple[str, str] | None = None, srgb: bool | None = None,
                premultiplied: bool | None = None) -> "Texture":
        """:meth:`with_sampler` that may also change how the bytes are read.

        The pixels, ``path`` and ``name`` are kept; ``srgb`` and ``premultiplied`` may change.

        Parameters
        ----------
        filter : {"linear", "nearest"}, optional
            The new filter; None keeps this texture's.
        mipmaps : bool, optional
            Whether to minify through mipmaps; None keeps this texture's.
        wrap : str or (wrap_u, wrap_v), optional
            The new wrap modes; None keeps this texture's.
        srgb : bool, optional
            Whether the bytes are sRGB-encoded; None keeps this texture's.
        premultiplied : bool, optional
            Whether the texels hold premultiplied alpha; None keeps this texture's.

        Returns
        -------
        Texture
            The texture with those settings (this one when they are its own; one object per settings).

        Raises
        ------
        InvalidArgumentError
            When a setting is not one :class:`Texture` accepts, or ``srgb`` and ``premultiplied`` are both set.
        """
        t = Texture.__new__(Texture)
        t._data, t._name, t._path, t._token = self._data, self._name, self._path, None
        t._srgb = self._srgb if srgb is None else srgb
        t._premultiplied = self._premultiplied if premultiplied is None else premultiplied
        _check_flags(t._data, t._srgb, t._premultiplied)
        t._srgb, t._premultiplied = bool(t._srgb), bool(t._premultiplied)
        t._set_sampler(self._filter if filter is None else filter, self._mipmaps if mipmaps is None else mipmaps,
                       self._wrap if wrap is None else wrap)
        key = (t._filter, t._mipmaps, t._wrap, t._srgb, t._premultiplied)
        if key == (self._filter, self._mipmaps, self._wrap, self._srgb, self._premultiplied):
            return self
        with _LOCK:
            memo = _DERIVED.setdefault(self, {})
            return memo.setdefault(key, t)

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickle with an identity: every copy of one Texture unpickled in a process is one object.

        A batch sends its jobs to worker processes one by one; without this each job would
        arrive with a new Texture and the worker's renderer would upload (and build the
        mipmaps of) the same pixels again for every frame.
        """
        if self._token is None:
            import uuid  # only when a texture is pickled (a batch's jobs)

            self._token = uuid.uuid4().hex
        return (_unpickle, (self._token, self._data, self._filter, self._mipmaps, self._wrap, self._srgb,
                            self._premultiplied, self._name, self._path))

    def __copy__(self) -> "Texture":
        return self  # immutable: a copy may share it (and its GL upload)

    def __deepcopy__(self, memo: dict) -> "Texture":
        return self

    def upload_rows(self) -> NDArray[Any]:
        """The texels in GL's row order (row 0 = bottom = v 0), C-contiguous.

        Returns
        -------
        numpy.ndarray
            ``(H, W, 4)``, the rows of :attr:`data` bottom first.
        """
        return np.ascontiguousarray(self._data[::-1])

    def __repr__(self) -> str:
        label = f"{self._name!r}, " if self._name else ""
        return (f"Texture({label}{self.width}x{self.height} {self.dtype}, filter={self._filter!r}, "
                f"mipmaps={self._mipmaps}, wrap={self._wrap!r}{', srgb=True' if self._srgb else ''}"
                f"{', premultiplied=True' if self._premultiplied else ''})")


_LOCK = threading.Lock()
#: Textures derived from a texture (with_sampler / derived), per source and settings.
_DERIVED: "weakref.WeakKeyDictionary[Texture, dict[tuple[Any, ...], Texture]]" = weakref.WeakKeyDictionary()
#: Textures unpickled in this process, by token: the most recent ones held (a worker's jobs
#: arrive one at a time, and the renderer's GL copy lives only as long as the Texture does).
_UNPICKLED: "OrderedDict[str, Texture]" = OrderedDict()
_UNPICKLED_KEEP = 16


def _unpickle(token: str, data: NDArray[Any], filter: str, mipmaps: bool, wrap: tuple[str, str], srgb: bool,
              premultiplied: bool, name: str | None, path: str | None) -> Texture:
    with _LOCK:
        t = _UNPICKLED.get(token)
        if t is None:
            t = Texture.__new__(Texture)
            data.flags.writeable = False      # a fresh array from the pickle: immutable like the original
            t._data, t._filter, t._mipmaps, t._wrap = data, filter, mipmaps, (str(wrap[0]), str(wrap[1]))
            t._srgb, t._premultiplied, t._name, t._path, t._token = srgb, premultiplied, name, path, token
            _UNPICKLED[token] = t
            while len(_UNPICKLED) > _UNPICKLED_KEEP:
                _UNPICKLED.popitem(last=False)
        else:
            _UNPICKLED.move_to_end(token)
        return t
