"""An immutable RGBA colour, modelled on XNA 4.0's ``Microsoft.Xna.Framework.Color``.

:class:`Color` holds four Python floats in *linear* space (see
``docs/CONVENTIONS.md``): ``0..1`` is the nominal range, values outside it are
allowed (HDR, float render targets) but NaN and infinities are rejected.

Unlike XNA, which stores four bytes, a :class:`Color` stores floats; the byte
view is available through :meth:`Color.to_bytes`, :attr:`Color.packed_value`
and :meth:`Color.to_hex`.  Byte values survive a round trip exactly:
``Color.from_bytes(x).to_bytes() == x`` for every ``uint8`` quadruple.

All of XNA's named colours are class attributes, reachable in CamelCase
(``Color.CornflowerBlue``) and snake_case (``Color.cornflower_blue``), and by
name through :meth:`Color.named`.  Their components are exactly ``byte / 255``.
"""

from __future__ import annotations

import difflib
import math
import numbers
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, overload

import numpy as np
import numpy.typing as npt

from .errors import InvalidArgumentError

__all__ = ["Color"]

#: XNA 4.0's named colours, CamelCase name -> ``#rrggbb`` (or ``#rrggbbaa``).
#: ``Transparent`` is XNA 4.0's premultiplied transparent black (packed 0).
#: Values are XNA's (= .NET ``System.Drawing``), which differ from CSS in one
#: place: ``DarkSeaGreen`` is (143, 188, 139), not CSS's (143, 188, 143).
_NAMED_HEX: dict[str, str] = {
    "Transparent": "#00000000",
    "AliceBlue": "#f0f8ff",
    "AntiqueWhite": "#faebd7",
    "Aqua": "#00ffff",
    "Aquamarine": "#7fffd4",
    "Azure": "#f0ffff",
    "Beige": "#f5f5dc",
    "Bisque": "#ffe4c4",
    "Black": "#000000",
    "BlanchedAlmond": "#ffebcd",
    "Blue": "#0000ff",
    "BlueViolet": "#8a2be2",
    "Brown": "#a52a2a",
    "BurlyWood": "#deb887",
    "CadetBlue": "#5f9ea0",
    "Chartreuse": "#7fff00",
    "Chocolate": "#d2691e",
    "Coral": "#ff7f50",
    "CornflowerBlue": "#6495ed",
    "Cornsilk": "#fff8dc",
    "Crimson": "#dc143c",
    "Cyan": "#00ffff",
    "DarkBlue": "#00008b",
    "DarkCyan": "#008b8b",
    "DarkGoldenrod": "#b8860b",
    "DarkGray": "#a9a9a9",
    "DarkGreen": "#006400",
    "DarkKhaki": "#bdb76b",
    "DarkMagenta": "#8b008b",
    "DarkOliveGreen": "#556b2f",
    "DarkOrange": "#ff8c00",
    "DarkOrchid": "#9932cc",
    "DarkRed": "#8b0000",
    "DarkSalmon": "#e9967a",
    "DarkSeaGreen": "#8fbc8b",
    "DarkSlateBlue": "#483d8b",
    "DarkSlateGray": "#2f4f4f",
    "DarkTurquoise": "#00ced1",
    "DarkViolet": "#9400d3",
    "DeepPink": "#ff1493",
    "DeepSkyBlue": "#00bfff",
    "DimGray": "#696969",
    "DodgerBlue": "#1e90ff",
    "Firebrick": "#b22222",
    "FloralWhite": "#fffaf0",
    "ForestGreen": "#228b22",
    "Fuchsia": "#ff00ff",
    "Gainsboro": "#dcdcdc",
    "GhostWhite": "#f8f8ff",
    "Gold": "#ffd700",
    "Goldenrod": "#daa520",
    "Gray": "#808080",
    "Green": "#008000",
    "GreenYellow": "#adff2f",
    "Honeydew": "#f0fff0",
    "HotPink": "#ff69b4",
    "IndianRed": "#cd5c5c",
    "Indigo": "#4b0082",
    "Ivory": "#fffff0",
    "Khaki": "#f0e68c",
    "Lavender": "#e6e6fa",
    "LavenderBlush": "#fff0f5",
    "LawnGreen": "#7cfc00",
    "LemonChiffon": "#fffacd",
    "LightBlue": "#add8e6",
    "LightCoral": "#f08080",
    "LightCyan": "#e0ffff",
    "LightGoldenrodYellow": "#fafad2",
    "LightGray": "#d3d3d3",
    "LightGreen": "#90ee90",
    "LightPink": "#ffb6c1",
    "LightSalmon": "#ffa07a",
    "LightSeaGreen": "#20b2aa",
    "LightSkyBlue": "#87cefa",
    "LightSlateGray": "#778899",
    "LightSteelBlue": "#b0c4de",
    "LightYellow": "#ffffe0",
    "Lime": "#00ff00",
    "LimeGreen": "#32cd32",
    "Linen": "#faf0e6",
    "Magenta": "#ff00ff",
    "Maroon": "#800000",
    "MediumAquamarine": "#66cdaa",
    "MediumBlue": "#0000cd",
    "MediumOrchid": "#ba55d3",
    "MediumPurple": "#9370db",
    "MediumSeaGreen": "#3cb371",
    "MediumSlateBlue": "#7b68ee",
    "MediumSpringGreen": "#00fa9a",
    "MediumTurquoise": "#48d1cc",
    "MediumVioletRed": "#c71585",
    "MidnightBlue": "#191970",
    "MintCream": "#f5fffa",
    "MistyRose": "#ffe4e1",
    "Moccasin": "#ffe4b5",
    "NavajoWhite": "#ffdead",
    "Navy": "#000080",
    "OldLace": "#fdf5e6",
    "Olive": "#808000",
    "OliveDrab": "#6b8e23",
    "Orange": "#ffa500",
    "OrangeRed": "#ff4500",
    "Orchid": "#da70d6",
    "PaleGoldenrod": "#eee8aa",
    "PaleGreen": "#98fb98",
    "PaleTurquoise": "#afeeee",
    "PaleVioletRed": "#db7093",
    "PapayaWhip": "#ffefd5",
    "PeachPuff": "#ffdab9",
    "Peru": "#cd853f",
    "Pink": "#ffc0cb",
    "Plum": "#dda0dd",
    "PowderBlue": "#b0e0e6",
    "Purple": "#800080",
    "Red": "#ff0000",
    "RosyBrown": "#bc8f8f",
    "RoyalBlue": "#4169e1",
    "SaddleBrown": "#8b4513",
    "Salmon": "#fa8072",
    "SandyBrown": "#f4a460",
    "SeaGreen": "#2e8b57",
    "SeaShell": "#fff5ee",
    "Sienna": "#a0522d",
    "Silver": "#c0c0c0",
    "SkyBlue": "#87ceeb",
    "SlateBlue": "#6a5acd",
    "SlateGray": "#708090",
    "Snow": "#fffafa",
    "SpringGreen": "#00ff7f",
    "SteelBlue": "#4682b4",
    "Tan": "#d2b48c",
    "Teal": "#008080",
    "Thistle": "#d8bfd8",
    "Tomato": "#ff6347",
    "Turquoise": "#40e0d0",
    "Violet": "#ee82ee",
    "Wheat": "#f5deb3",
    "White": "#ffffff",
    "WhiteSmoke": "#f5f5f5",
    "Yellow": "#ffff00",
    "YellowGreen": "#9acd32",
}

_HEX_DIGITS = frozenset("0123456789abcdefABCDEF")
_CAMEL_BOUNDARY = re.compile(r"(?<!^)(?=[A-Z])")
_UINT32_MAX = 0xFFFFFFFF

_EXPECTED_ANY = (
    "a Color, a sequence of 3 or 4 floats, an array of shape (3,) or (4,), "
    "a '#rrggbb' / '#rrggbbaa' hex string, a colour name or a packed uint32 int"
)


def _snake(name: str) -> str:
    """``"CornflowerBlue"`` -> ``"cornflower_blue"``."""
    return _CAMEL_BOUNDARY.sub("_", name).lower()


def _name_key(name: str) -> str:
    """Lookup key: case-insensitive, ignoring ``_``, ``-`` and spaces."""
    return re.sub(r"[\s_\-]", "", name).lower()


#: lookup key (see :func:`_name_key`) -> CamelCase name
_NAME_KEYS: dict[str, str] = {_name_key(n): n for n in _NAMED_HEX}


def _describe(value: object) -> str:
    """Short description of a rejected value for error messages."""
    if isinstance(value, np.ndarray):
        return f"array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def _is_real(value: object) -> bool:
    """True for real numbers (Python and NumPy), False for bools."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _is_integer(value: object) -> bool:
    """True for integers (Python and NumPy), False for bools."""
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def _finite(value: object, argname: str) -> float:
    """Validate one float component and return it as a Python float."""
    if not _is_real(value):
        raise InvalidArgumentError(
            f"{argname}: expected a finite real number, got {_describe(value)}"
        )
    result = float(value)  # type: ignore[arg-type]
    if not math.isfinite(result):
        raise InvalidArgumentError(f"{argname}: expected a finite real number, got {result!r}")
    return result


def _byte(value: object, argname: str) -> int:
    """Validate one byte component (an int 0..255) and return it as an int."""
    if not _is_integer(value):
        raise InvalidArgumentError(f"{argname}: expected an int in 0..255, got {_describe(value)}")
    result = int(value)  # type: ignore[call-overload]
    if not 0 <= result <= 255:
        raise InvalidArgumentError(f"{argname}: expected an int in 0..255, got {result}")
    return result


def _to_byte(x: float) -> int:
    """Clamp to [0, 1] and round half up to a byte: ``floor(x * 255 + 0.5)``."""
    return math.floor(min(max(x, 0.0), 1.0) * 255.0 + 0.5)


@dataclass(frozen=True, slots=True, repr=False)
class Color:
    """An immutable linear RGBA colour of Python floats.

    Modelled on XNA 4.0's ``Color`` but stored as floats (nominally ``0..1``;
    values outside are allowed for HDR, NaN/Inf are rejected).  It behaves like
    a read-only sequence of four floats (``r, g, b, a = color``,
    ``color[0]``, ``len(color) == 4``) and converts with
    ``numpy.asarray(color)`` to a ``float64`` array of shape ``(4,)``.

    Parameters
    ----------
    r, g, b : float
        Red, green and blue, linear.
    a : float, optional
        Alpha, default ``1.0`` (opaque).

    Raises
    ------
    InvalidArgumentError
        If a component is not a real number (bools are refused) or is NaN or
        infinite.  The message names the component.

    See Also
    --------
    Color.from_any : build a colour from any of the accepted spellings.

    Notes
    -----
    Every XNA named colour is a class attribute in CamelCase and snake_case,
    e.g. ``Color.CornflowerBlue is Color.cornflower_blue``; see
    :meth:`Color.names`.  ``Color.Transparent`` is ``(0, 0, 0, 0)`` as in
    XNA 4.0 (premultiplied transparent black).

    Examples
    --------
    >>> Color(1.0, 0.5, 0.0)
    Color(r=1.0, g=0.5, b=0.0, a=1.0)
    >>> Color.from_any("#ff000080").to_bytes()
    (255, 0, 0, 128)
    >>> Color.CornflowerBlue.to_bytes()
    (100, 149, 237, 255)
    """

    r: float
    g: float
    b: float
    a: float = 1.0

    # Make NumPy defer binary operators (``np.float32(2) * color``) to Color
    # instead of converting the colour to an array; ``np.asarray`` still works.
    __array_ufunc__: ClassVar[None] = None

    def __post_init__(self) -> None:
        for field in ("r", "g", "b", "a"):
            object.__setattr__(self, field, _finite(getattr(self, field), field))

    # ------------------------------------------------------------------ #
    # Constructors
    # ------------------------------------------------------------------ #
    @classmethod
    def from_any(cls, value: object, argname: str = "color") -> Color:
        """Build a colour from any accepted spelling.

        Parameters
        ----------
        value : object
            One of:

            * a :class:`Color` (returned as is);
            * a sequence of 3 or 4 real numbers (floats, linear; alpha defaults
              to 1.0);
            * a NumPy array of shape ``(3,)`` or ``(4,)``.  An integer array
              (any integer dtype, e.g. a ``uint8`` pixel read back from an
              RGBA8 target) is read as bytes ``0..255``, as is a
              ``bytes``/``bytearray`` of length 3 or 4; a float array is read
              as floats;
            * a hex string ``"#rrggbb"`` / ``"#rrggbbaa"`` (the ``#`` is
              optional);
            * a colour name, CamelCase or snake_case, case-insensitive
              (``"CornflowerBlue"``, ``"cornflower_blue"``);
            * an ``int``: an XNA packed value (R in the low byte, A in the
              high byte), see :meth:`from_packed`.
        argname : str, optional
            Name of the argument, used in error messages (default ``"color"``).

        Returns
        -------
        Color

        Raises
        ------
        InvalidArgumentError
            If `value` is none of the above or is malformed; the message names
            `argname`, what was expected and what was given.

        Examples
        --------
        >>> Color.from_any((1, 0, 0)) == Color.Red
        True
        >>> Color.from_any("cornflower_blue") == Color.CornflowerBlue
        True
        >>> Color.from_any(0xFF0000FF) == Color.Red
        True
        """
        if isinstance(value, Color):
            return value
        if isinstance(value, str):
            return cls._from_string(value, argname)
        if isinstance(value, (bool, np.bool_)):
            raise InvalidArgumentError(
                f"{argname}: expected {_EXPECTED_ANY}, got {_describe(value)}"
            )
        if _is_integer(value):
            return cls._from_packed(value, argname)
        if isinstance(value, (bytes, bytearray, memoryview)):
            data = bytes(value)
            if len(data) not in (3, 4):
                raise InvalidArgumentError(
                    f"{argname}: expected 3 or 4 bytes, got {len(data)} bytes"
                )
            return cls._from_byte_seq(tuple(data), argname)
        if isinstance(value, np.ndarray):
            return cls._from_array(value, argname)
        if isinstance(value, Sequence):
            if len(value) not in (3, 4):
                raise InvalidArgumentError(
                    f"{argname}: expected 3 or 4 components, got "
                    f"{type(value).__name__} of length {len(value)}"
                )
            comps = [_finite(v, f"{argname}[{i}]") for i, v in enumerate(value)]
            return cls(*comps)
        raise InvalidArgumentError(f"{argname}: expected {_EXPECTED_ANY}, got {_describe(value)}")

    @classmethod
    def from_packed(cls, packed: int) -> Color:
        """Build a colour from an XNA ``PackedValue`` (uint32).

        Parameters
        ----------
        packed : int
            ``0 .. 0xFFFFFFFF`` with R in the least significant byte, then G,
            B, and A in the most significant byte (``0xAABBGGRR``).

        Returns
        -------
        Color
            Components are exactly ``byte / 255``.

        Raises
        ------
        InvalidArgumentError
            If `packed` is not an int or is out of range.

        Examples
        --------
        >>> Color.from_packed(0xFF0000FF) == Color.Red
        True
        """
        return cls._from_packed(packed, "packed")

    @classmethod
    def from_hex(cls, text: str) -> Color:
        """Build a colour from ``"#rrggbb"`` or ``"#rrggbbaa"``.

        Parameters
        ----------
        text : str
            Six or eight hex digits, optionally prefixed by ``#``; case and
            surrounding whitespace are ignored.  Alpha defaults to ``ff``.

        Returns
        -------
        Color

        Raises
        ------
        InvalidArgumentError
            If `text` is not such a string.

        Examples
        --------
        >>> Color.from_hex("#6495ED") == Color.CornflowerBlue
        True
        """
        return cls._from_hex(text, "text")

    @overload
    @classmethod
    def from_bytes(cls, r: Sequence[int] | npt.NDArray[Any], /) -> Color: ...

    @overload
    @classmethod
    def from_bytes(cls, r: int, g: int, b: int, a: int = 255, /) -> Color: ...

    @classmethod
    def from_bytes(
        cls,
        r: int | Sequence[int] | npt.NDArray[Any],
        g: int | None = None,
        b: int | None = None,
        a: int = 255,
        /,
    ) -> Color:
        """Build a colour from bytes ``0..255`` (each component is ``byte / 255``).

        Call either as ``from_bytes(r, g, b[, a])`` with ints, or as
        ``from_bytes(seq)`` with one sequence/array of 3 or 4 ints (alpha
        defaults to 255).

        Parameters
        ----------
        r : int or sequence of int
            Red byte, or the whole colour as a sequence of 3 or 4 bytes.
        g, b : int, optional
            Green and blue bytes (required when `r` is an int).
        a : int, optional
            Alpha byte, default 255.

        Returns
        -------
        Color

        Raises
        ------
        InvalidArgumentError
            If a component is not an int in ``0..255`` or the arguments are
            mixed up.

        Examples
        --------
        >>> Color.from_bytes(100, 149, 237) == Color.CornflowerBlue
        True
        >>> Color.from_bytes((255, 0, 0, 128)).to_bytes()
        (255, 0, 0, 128)
        """
        if g is None and b is None:
            if isinstance(r, str):
                raise InvalidArgumentError(
                    f"r: expected an int or a sequence of 3 or 4 ints, got {_describe(r)}"
                )
            if isinstance(r, np.ndarray):
                if r.ndim != 1 or r.shape[0] not in (3, 4):
                    raise InvalidArgumentError(
                        f"bytes: expected 3 or 4 components, got shape {r.shape}"
                    )
                return cls._from_byte_seq(tuple(r.tolist()), "bytes")
            if isinstance(r, (Sequence, bytearray, memoryview)):
                seq = tuple(r)
                if len(seq) not in (3, 4):
                    raise InvalidArgumentError(
                        f"bytes: expected 3 or 4 components, got "
                        f"{type(r).__name__} of length {len(seq)}"
                    )
                return cls._from_byte_seq(seq, "bytes")
            raise InvalidArgumentError(
                "from_bytes: expected (r, g, b[, a]) ints or one sequence of 3 or 4 "
                f"ints, got only r={_describe(r)}"
            )
        if g is None or b is None:
            raise InvalidArgumentError(
                "from_bytes: expected (r, g, b[, a]) ints or one sequence of 3 or 4 "
                f"ints, got g={g!r}, b={b!r}"
            )
        return cls._from_byte_seq((r, g, b, a), "")

    @classmethod
    def named(cls, name: str) -> Color:
        """Look up an XNA named colour.

        Parameters
        ----------
        name : str
            CamelCase (``"CornflowerBlue"``) or snake_case
            (``"cornflower_blue"``); case, underscores, hyphens and spaces are
            ignored.

        Returns
        -------
        Color

        Raises
        ------
        InvalidArgumentError
            If there is no such colour (the message suggests close names).

        Examples
        --------
        >>> Color.named("cornflower_blue") is Color.CornflowerBlue
        True
        """
        return cls._named(name, "name")

    @staticmethod
    def names() -> tuple[str, ...]:
        """All named colours, CamelCase, ``"Transparent"`` first then A..Z.

        Returns
        -------
        tuple of str
            141 names (XNA 4.0's 140 web colours plus ``Transparent``).
        """
        return tuple(_NAMED_HEX)

    # ------------------------------------------------------------------ #
    # Conversions
    # ------------------------------------------------------------------ #
    def to_bytes(self) -> tuple[int, int, int, int]:
        """The colour as four bytes ``(r, g, b, a)``.

        Each component is clamped to ``[0, 1]`` and rounded half up:
        ``floor(x * 255 + 0.5)``.  Exact inverse of :meth:`from_bytes`.

        Returns
        -------
        tuple of 4 int
            Each in ``0..255``.
        """
        return (_to_byte(self.r), _to_byte(self.g), _to_byte(self.b), _to_byte(self.a))

    @property
    def packed_value(self) -> int:
        """XNA ``PackedValue``: ``0xAABBGGRR`` (R in the low byte), from :meth:`to_bytes`."""
        r, g, b, a = self.to_bytes()
        return r | (g << 8) | (b << 16) | (a << 24)

    def to_hex(self, alpha: bool = True) -> str:
        """The colour as a lowercase hex string.

        Parameters
        ----------
        alpha : bool, optional
            ``True`` (default) gives ``"#rrggbbaa"``, ``False`` ``"#rrggbb"``.

        Returns
        -------
        str
        """
        r, g, b, a = self.to_bytes()
        text = f"#{r:02x}{g:02x}{b:02x}"
        return text + f"{a:02x}" if alpha else text

    def to_vector3(self) -> npt.NDArray[np.float64]:
        """``(r, g, b)`` as a vector.

        Returns
        -------
        numpy.ndarray
            A new ``float64`` array of shape ``(3,)``.
        """
        return np.array([self.r, self.g, self.b], dtype=np.float64)

    def to_vector4(self) -> npt.NDArray[np.float64]:
        """``(r, g, b, a)`` as a vector.

        Returns
        -------
        numpy.ndarray
            A new ``float64`` array of shape ``(4,)``.
        """
        return np.array([self.r, self.g, self.b, self.a], dtype=np.float64)

    @property
    def rgb(self) -> tuple[float, float, float]:
        """``(r, g, b)`` as a tuple of floats."""
        return (self.r, self.g, self.b)

    # ------------------------------------------------------------------ #
    # Operations
    # ------------------------------------------------------------------ #
    @staticmethod
    def lerp(a: object, b: object, t: float) -> Color:
        """Linear interpolation between two colours, like XNA's ``Color.Lerp``.

        Computed on floats without rounding as ``a * (1 - t) + b * t`` per
        component, so ``t == 0`` gives `a` and ``t == 1`` gives `b` exactly.

        Parameters
        ----------
        a, b : Color or colour-like
            End points; anything :meth:`from_any` accepts.
        t : float
            Interpolation amount, clamped to ``[0, 1]`` as XNA does.

        Returns
        -------
        Color

        Raises
        ------
        InvalidArgumentError
            If `a` or `b` is not a colour or `t` is not a finite real number.
        """
        ca = Color.from_any(a, "a")
        cb = Color.from_any(b, "b")
        tt = min(max(_finite(t, "t"), 0.0), 1.0)
        s = 1.0 - tt
        return Color(
            ca.r * s + cb.r * tt,
            ca.g * s + cb.g * tt,
            ca.b * s + cb.b * tt,
            ca.a * s + cb.a * tt,
        )

    def premultiplied(self) -> Color:
        """Premultiply by alpha: ``Color(r*a, g*a, b*a, a)``.

        This is what XNA's ``Color.FromNonPremultiplied`` does to its input.

        Returns
        -------
        Color
            A new colour; alpha unchanged.
        """
        a = self.a
        return Color(self.r * a, self.g * a, self.b * a, a)

    def with_alpha(self, a: float) -> Color:
        """The same RGB with alpha replaced by `a` (not premultiplied).

        Parameters
        ----------
        a : float
            The new alpha, a finite real number (not clamped).

        Returns
        -------
        Color
            A new colour.

        Raises
        ------
        InvalidArgumentError
            If `a` is not a finite real number.
        """
        return Color(self.r, self.g, self.b, _finite(a, "a"))

    def __mul__(self, scale: object) -> Color:
        """Scale all four components (XNA's ``Color * float``), no clamping."""
        if not _is_real(scale):
            return NotImplemented
        s = _finite(scale, "scale")
        return Color(self.r * s, self.g * s, self.b * s, self.a * s)

    __rmul__ = __mul__

    # ------------------------------------------------------------------ #
    # Sequence / NumPy protocol
    # ------------------------------------------------------------------ #
    def __iter__(self) -> Iterator[float]:
        return iter((self.r, self.g, self.b, self.a))

    def __len__(self) -> int:
        return 4

    @overload
    def __getitem__(self, index: int) -> float: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[float, ...]: ...

    def __getitem__(self, index: int | slice) -> float | tuple[float, ...]:
        return (self.r, self.g, self.b, self.a)[index]

    def __array__(
        self, dtype: npt.DTypeLike | None = None, copy: bool | None = None
    ) -> npt.NDArray[Any]:
        """``numpy.asarray(color)``: a new array of shape ``(4,)``, ``float64`` by default.

        A colour has no buffer to share, so the result is always a fresh
        array whatever `copy` asks for.
        """
        return np.array(
            [self.r, self.g, self.b, self.a], dtype=np.float64 if dtype is None else dtype
        )

    def __repr__(self) -> str:
        return f"Color(r={self.r!r}, g={self.g!r}, b={self.b!r}, a={self.a!r})"

    # ------------------------------------------------------------------ #
    # Internal helpers (take the argument name used in messages)
    # ------------------------------------------------------------------ #
    @classmethod
    def _from_byte_seq(cls, values: Sequence[object], argname: str) -> Color:
        names = (
            [f"{argname}[{i}]" for i in range(len(values))] if argname else ["r", "g", "b", "a"]
        )
        comps = [_byte(v, n) for v, n in zip(values, names, strict=True)]
        if len(comps) == 3:
            comps.append(255)
        return cls(comps[0] / 255, comps[1] / 255, comps[2] / 255, comps[3] / 255)

    @classmethod
    def _from_packed(cls, packed: object, argname: str) -> Color:
        if not _is_integer(packed):
            raise InvalidArgumentError(
                f"{argname}: expected an int in 0..0xFFFFFFFF, got {_describe(packed)}"
            )
        value = int(packed)  # type: ignore[call-overload]
        if not 0 <= value <= _UINT32_MAX:
            shown = f"{value:#x}" if value > 0 else str(value)
            raise InvalidArgumentError(
                f"{argname}: expected a packed uint32 in 0..0xFFFFFFFF, got {shown}"
            )
        return cls(
            (value & 0xFF) / 255,
            ((value >> 8) & 0xFF) / 255,
            ((value >> 16) & 0xFF) / 255,
            ((value >> 24) & 0xFF) / 255,
        )

    @classmethod
    def _from_hex(cls, text: object, argname: str) -> Color:
        if not isinstance(text, str):
            raise InvalidArgumentError(
                f"{argname}: expected a '#rrggbb' or '#rrggbbaa' hex string, got {_describe(text)}"
            )
        digits = text.strip()
        if digits.startswith("#"):
            digits = digits[1:]
        if len(digits) not in (6, 8) or not set(digits) <= _HEX_DIGITS:
            raise InvalidArgumentError(
                f"{argname}: expected a '#rrggbb' or '#rrggbbaa' hex string, got {text!r}"
            )
        comps = [int(digits[i : i + 2], 16) for i in range(0, len(digits), 2)]
        return cls._from_byte_seq(comps, argname)

    @classmethod
    def _named(cls, name: object, argname: str) -> Color:
        if not isinstance(name, str):
            raise InvalidArgumentError(f"{argname}: expected a colour name, got {_describe(name)}")
        camel = _NAME_KEYS.get(_name_key(name))
        if camel is None:
            close = difflib.get_close_matches(_name_key(name), list(_NAME_KEYS), n=3)
            hint = (
                f"; did you mean {', '.join(repr(_NAME_KEYS[k]) for k in close)}?"
                if close
                else "; see Color.names()"
            )
            raise InvalidArgumentError(
                f"{argname}: expected a colour name, got unknown name {name!r}{hint}"
            )
        result = getattr(cls, camel)
        assert isinstance(result, Color)
        return result

    @classmethod
    def _from_string(cls, text: str, argname: str) -> Color:
        stripped = text.strip()
        if stripped.startswith("#"):
            return cls._from_hex(stripped, argname)
        if _name_key(stripped) in _NAME_KEYS:
            return cls._named(stripped, argname)
        if len(stripped) in (6, 8) and set(stripped) <= _HEX_DIGITS:
            return cls._from_hex(stripped, argname)
        close = difflib.get_close_matches(_name_key(stripped), list(_NAME_KEYS), n=3)
        hint = (
            f"; did you mean {', '.join(repr(_NAME_KEYS[k]) for k in close)}?" if close else ""
        )
        raise InvalidArgumentError(
            f"{argname}: expected a '#rrggbb' / '#rrggbbaa' hex string or a colour name, "
            f"got {text!r}{hint}"
        )

    @classmethod
    def _from_array(cls, arr: npt.NDArray[Any], argname: str) -> Color:
        if arr.shape not in ((3,), (4,)):
            raise InvalidArgumentError(
                f"{argname}: expected 3 or 4 components, got shape {arr.shape}"
            )
        if arr.dtype.kind in "iu":  # integer-typed: bytes 0..255 (docs/CONVENTIONS.md, "Input values")
            return cls._from_byte_seq(arr.tolist(), argname)
        if arr.dtype.kind not in "iuf":
            raise InvalidArgumentError(
                f"{argname}: expected a real (int or float) array, got dtype {arr.dtype}"
            )
        comps = [_finite(float(v), f"{argname}[{i}]") for i, v in enumerate(arr.tolist())]
        return cls(*comps)


def _install_named_colours() -> None:
    """Attach every named colour as ``Color.CamelCase`` and ``Color.snake_case``."""
    for camel, hex_text in _NAMED_HEX.items():
        colour = Color._from_hex(hex_text, camel)
        for attr in (camel, _snake(camel)):
            if attr in Color.__dict__:
                raise RuntimeError(f"named colour {attr!r} would shadow Color.{attr}")
            setattr(Color, attr, colour)


_install_named_colours()
