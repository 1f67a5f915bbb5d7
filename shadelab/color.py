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

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, overload

import numpy as np
import numpy.typing as npt

from .color_names import NAME_KEYS, NAMED_HEX, name_key, snake_case
from .color_parse import (
    camel_name,
    describe,
    finite,
    is_bare_hex,
    is_integer,
    is_real,
    rgba_from_array,
    rgba_from_bytes,
    rgba_from_hex,
    rgba_from_packed,
    to_byte,
    unknown_string,
)
from .errors import InvalidArgumentError

__all__ = ["Color"]


_EXPECTED_ANY = (
    "a Color, a sequence of 3 or 4 floats, an array of shape (3,) or (4,), "
    "a '#rrggbb' / '#rrggbbaa' hex string, a colour name or a packed uint32 int"
)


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
            object.__setattr__(self, field, finite(getattr(self, field), field))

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
                f"{argname}: expected {_EXPECTED_ANY}, got {describe(value)}"
            )
        if is_integer(value):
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
            comps = [finite(v, f"{argname}[{i}]") for i, v in enumerate(value)]
            return cls(*comps)
        raise InvalidArgumentError(f"{argname}: expected {_EXPECTED_ANY}, got {describe(value)}")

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
                    f"r: expected an int or a sequence of 3 or 4 ints, got {describe(r)}"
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
                f"ints, got only r={describe(r)}"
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
        return tuple(NAMED_HEX)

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
        return (to_byte(self.r), to_byte(self.g), to_byte(self.b), to_byte(self.a))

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
        tt = min(max(finite(t, "t"), 0.0), 1.0)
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
        return Color(self.r, self.g, self.b, finite(a, "a"))

    def __mul__(self, scale: object) -> Color:
        """Scale all four components (XNA's ``Color * float``), no clamping."""
        if not is_real(scale):
            return NotImplemented
        s = finite(scale, "scale")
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
        return cls(*rgba_from_bytes(values, argname))

    @classmethod
    def _from_packed(cls, packed: object, argname: str) -> Color:
        return cls(*rgba_from_packed(packed, argname))

    @classmethod
    def _from_hex(cls, text: object, argname: str) -> Color:
        return cls(*rgba_from_hex(text, argname))

    @classmethod
    def _named(cls, name: object, argname: str) -> Color:
        result = getattr(cls, camel_name(name, argname))
        assert isinstance(result, Color)
        return result

    @classmethod
    def _from_string(cls, text: str, argname: str) -> Color:
        stripped = text.strip()
        if stripped.startswith("#"):
            return cls._from_hex(stripped, argname)
        if name_key(stripped) in NAME_KEYS:
            return cls._named(stripped, argname)
        if is_bare_hex(stripped):
            return cls._from_hex(stripped, argname)
        raise unknown_string(text, argname)

    @classmethod
    def _from_array(cls, arr: npt.NDArray[Any], argname: str) -> Color:
        return cls(*rgba_from_array(arr, argname))


def _install_named_colours() -> None:
    """Attach every named colour as ``Color.CamelCase`` and ``Color.snake_case``."""
    for camel, hex_text in NAMED_HEX.items():
        colour = Color._from_hex(hex_text, camel)
        for attr in (camel, snake_case(camel)):
            if attr in Color.__dict__:
                raise RuntimeError(f"named colour {attr!r} would shadow Color.{attr}")
            setattr(Color, attr, colour)


_install_named_colours()
