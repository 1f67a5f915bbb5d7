"""Checking and parsing the values a :class:`~shadelab.Color` is made from.

Split out of ``shadelab/color.py`` (issue 11): one component (a finite float, a byte), and whole
colours as ``(r, g, b, a)`` float tuples from bytes, a packed uint32, a hex string or an array.
Every failure is an :class:`~shadelab.errors.InvalidArgumentError` naming the argument, what was
expected and what was given.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from .color_names import NAME_KEYS, name_key
from .errors import InvalidArgumentError

__all__ = [
    "HEX_DIGITS", "UINT32_MAX", "describe", "is_real", "is_integer", "finite", "byte", "to_byte",
    "rgba_from_bytes", "rgba_from_packed", "rgba_from_hex", "is_bare_hex", "camel_name", "unknown_string",
    "rgba_from_array",
]

#: The characters of a hex colour.
HEX_DIGITS = frozenset("0123456789abcdefABCDEF")
#: The largest packed colour.
UINT32_MAX = 0xFFFFFFFF

RGBA = tuple[float, float, float, float]


def describe(value: object) -> str:
    """Short description of a rejected value for error messages."""
    if isinstance(value, np.ndarray):
        return f"array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{type(value).__name__} {text}"


def is_real(value: object) -> bool:
    """True for real numbers (Python and NumPy), False for bools."""
    if type(value) is float or type(value) is int:  # the common case, without the ABCs' checks
        return True
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def is_integer(value: object) -> bool:
    """True for integers (Python and NumPy), False for bools."""
    if type(value) is int:  # the common case (a bool's type is bool), without the ABCs' checks
        return True
    return isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))


def finite(value: object, argname: str) -> float:
    """Validate one float component and return it as a Python float."""
    if not is_real(value):
        raise InvalidArgumentError(
            f"{argname}: expected a finite real number, got {describe(value)}"
        )
    result = float(value)  # type: ignore[arg-type]
    if not math.isfinite(result):
        raise InvalidArgumentError(f"{argname}: expected a finite real number, got {result!r}")
    return result


def byte(value: object, argname: str) -> int:
    """Validate one byte component (an int 0..255) and return it as an int."""
    if not is_integer(value):
        raise InvalidArgumentError(f"{argname}: expected an int in 0..255, got {describe(value)}")
    result = int(value)  # type: ignore[call-overload]
    if not 0 <= result <= 255:
        raise InvalidArgumentError(f"{argname}: expected an int in 0..255, got {result}")
    return result


def to_byte(x: float) -> int:
    """Clamp to [0, 1] and round half up to a byte: ``floor(x * 255 + 0.5)``."""
    return math.floor(min(max(x, 0.0), 1.0) * 255.0 + 0.5)


def rgba_from_bytes(values: Sequence[object], argname: str) -> RGBA:
    """3 or 4 bytes (alpha 255 when absent) as floats ``byte / 255``."""
    names = (
        [f"{argname}[{i}]" for i in range(len(values))] if argname else ["r", "g", "b", "a"]
    )
    comps = [byte(v, n) for v, n in zip(values, names, strict=True)]
    if len(comps) == 3:
        comps.append(255)
    return (comps[0] / 255, comps[1] / 255, comps[2] / 255, comps[3] / 255)


def rgba_from_packed(packed: object, argname: str) -> RGBA:
    """A packed uint32 (XNA's ``PackedValue``: red in the low byte) as floats."""
    if not is_integer(packed):
        raise InvalidArgumentError(
            f"{argname}: expected an int in 0..0xFFFFFFFF, got {describe(packed)}"
        )
    value = int(packed)  # type: ignore[call-overload]
    if not 0 <= value <= UINT32_MAX:
        shown = f"{value:#x}" if value > 0 else str(value)
        raise InvalidArgumentError(
            f"{argname}: expected a packed uint32 in 0..0xFFFFFFFF, got {shown}"
        )
    return (
        (value & 0xFF) / 255,
        ((value >> 8) & 0xFF) / 255,
        ((value >> 16) & 0xFF) / 255,
        ((value >> 24) & 0xFF) / 255,
    )


def rgba_from_hex(text: object, argname: str) -> RGBA:
    """A ``'#rrggbb'`` or ``'#rrggbbaa'`` string (the ``#`` optional) as floats."""
    if not isinstance(text, str):
        raise InvalidArgumentError(
            f"{argname}: expected a '#rrggbb' or '#rrggbbaa' hex string, got {describe(text)}"
        )
    digits = text.strip()
    if digits.startswith("#"):
        digits = digits[1:]
    if len(digits) not in (6, 8) or not set(digits) <= HEX_DIGITS:
        raise InvalidArgumentError(
            f"{argname}: expected a '#rrggbb' or '#rrggbbaa' hex string, got {text!r}"
        )
    comps = [int(digits[i : i + 2], 16) for i in range(0, len(digits), 2)]
    return rgba_from_bytes(comps, argname)


def is_bare_hex(text: str) -> bool:
    """Whether *text* is 6 or 8 hex digits without a ``#``."""
    return len(text) in (6, 8) and set(text) <= HEX_DIGITS


def camel_name(name: object, argname: str) -> str:
    """The CamelCase name of a named colour (any case, ``_``, ``-`` and spaces ignored)."""
    if not isinstance(name, str):
        raise InvalidArgumentError(f"{argname}: expected a colour name, got {describe(name)}")
    camel = NAME_KEYS.get(name_key(name))
    if camel is None:
        import difflib  # only for an unknown name

        close = difflib.get_close_matches(name_key(name), list(NAME_KEYS), n=3)
        hint = (
            f"; did you mean {', '.join(repr(NAME_KEYS[k]) for k in close)}?"
            if close
            else "; see Color.names()"
        )
        raise InvalidArgumentError(
            f"{argname}: expected a colour name, got unknown name {name!r}{hint}"
        )
    return camel


def unknown_string(text: str, argname: str) -> InvalidArgumentError:
    """The error for a string that is neither a hex colour nor a colour name (close names suggested)."""
    import difflib  # only for an unknown name

    stripped = text.strip()
    close = difflib.get_close_matches(name_key(stripped), list(NAME_KEYS), n=3)
    hint = (
        f"; did you mean {', '.join(repr(NAME_KEYS[k]) for k in close)}?" if close else ""
    )
    return InvalidArgumentError(
        f"{argname}: expected a '#rrggbb' / '#rrggbbaa' hex string or a colour name, "
        f"got {text!r}{hint}"
    )


def rgba_from_array(arr: npt.NDArray[Any], argname: str) -> tuple[float, ...]:
    """A (3,) or (4,) array: integer-typed as bytes, float-typed as finite floats."""
    if arr.shape not in ((3,), (4,)):
        raise InvalidArgumentError(
            f"{argname}: expected 3 or 4 components, got shape {arr.shape}"
        )
    if arr.dtype.kind in "iu":  # integer-typed: bytes 0..255 (docs/CONVENTIONS.md, "Input values")
        return rgba_from_bytes(arr.tolist(), argname)
    if arr.dtype.kind not in "iuf":
        raise InvalidArgumentError(
            f"{argname}: expected a real (int or float) array, got dtype {arr.dtype}"
        )
    return tuple(finite(float(v), f"{argname}[{i}]") for i, v in enumerate(arr.tolist()))
