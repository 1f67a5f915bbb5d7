"""Small argument validators shared by the public classes (errors name the argument).

The input rule (written once, in ``docs/CONVENTIONS.md`` under "Input values")
is implemented here and every validator of the API goes through it:

* a **number** is an ``int``, a ``float`` or a NumPy real scalar / 0-d array;
  ``bool`` is not a number and a **string is never a number** (``'45'`` is
  refused, not parsed);
* a **flag** is ``True`` / ``False`` (or ``np.bool_``); ``1`` and ``'yes'`` are refused;
* an **array** of numbers (a vector, a matrix) holds only numbers, by the same rule;
* a **colour** given as an integer NumPy array (any integer dtype) is bytes
  ``0..255`` (divided by 255), everywhere; given as plain Python numbers it
  is linear 0..1 floats, and all-integer components above 1 (``[255, 128, 0]``)
  warn that they look like 0..255;
* messages print plain numbers (``0.0``, never ``np.float64(0.0)``).
"""

from __future__ import annotations

import math
import numbers
import os
import sys
import warnings
from contextlib import contextmanager
from contextvars import ContextVar
from types import FrameType
from typing import Any, ClassVar, Iterator

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidArgumentError

__all__ = ["finite_float", "vec3", "color3", "choice", "flag", "draw_pairs", "number_array", "show",
           "is_number", "not_a_number", "integer_typed", "bytes_to_unit", "StrictAttributes", "unknown_attribute",
           "F32_MAX", "MAX_COLOR", "f32_range"]


# ----------------------------------------------------------------------------- the input rule

def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return type(v)(_plain(x) for x in v) if type(v) in (list, tuple) else [_plain(x) for x in v]
    return v


def show(value: object) -> str:
    """A value as an error message prints it: plain numbers, short, never a NumPy scalar repr."""
    if isinstance(value, np.ndarray) and value.size > 16:
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    if isinstance(value, (list, tuple)) and len(value) > 16:
        return f"a {type(value).__name__} of length {len(value)}"
    text = repr(_plain(value))
    return text if len(text) <= 80 else text[:77] + "..."


def is_number(value: object) -> bool:
    """The rule's number: int, float, NumPy real scalar or 0-d array; never bool, never str."""
    if isinstance(value, numbers.Real):
        return not isinstance(value, (bool, np.bool_))
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"


def _has_string(value: object) -> bool:
    if isinstance(value, (str, bytes)):
        return True
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "USO" and any(isinstance(x, (str, bytes)) for x in value.flat)
    if isinstance(value, (list, tuple)):
        return any(_has_string(x) for x in value)
    return False


def _why(value: object) -> str:
    if _has_string(value):
        return " (strings are never numbers)"
    if (isinstance(value, (bool, np.bool_)) or (isinstance(value, np.ndarray) and value.dtype.kind == "b")
            or (isinstance(value, (list, tuple)) and any(isinstance(x, (bool, np.bool_)) for x in value))):
        return " (bools are not numbers)"
    return ""


def not_a_number(name: str, what: str, value: object) -> InvalidArgumentError:
    return InvalidArgumentError(f"{name}: expected {what}, got {show(value)}{_why(value)}")


#: The largest float32.  Every number of the API reaches the GPU as float32, so a finite
#: float64 beyond it (1e300) would arrive as inf: validators refuse it instead.
F32_MAX = float(np.finfo(np.float32).max)
#: The largest colour component (HDR above 1 is allowed): with at most 8 lights of each type
#: and the attenuation capped at 1e6 (the shaders' ATTENUATION_MIN_DENOM), lit sums and
#: products of such colours stay far inside the float32 range (no inf, no inf * 0 = NaN).
MAX_COLOR = 1e9


def f32_range(name: str, a: ArrayLike, what: str = "values") -> None:
    """Raise unless every entry of the float64 array ``a`` fits a float32 (|v| <= F32_MAX)."""
    m = float(np.max(np.abs(a))) if np.size(a) else 0.0
    if not m <= F32_MAX:
        raise InvalidArgumentError(
            f"{name}: expected {what} within the float32 range (|v| <= {F32_MAX:.4g}), got |v| up to {m:.4g}")


def finite_float(name: str, value: object, *, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False) -> float:
    """A finite float, optionally in [lo, hi] (or (lo, hi] with ``lo_open``)."""
    if type(value) is float or type(value) is int or is_number(value):
        v = float(value)  # type: ignore[arg-type]
    else:
        raise not_a_number(name, "a number", value)
    if not math.isfinite(v):
        raise InvalidArgumentError(f"{name}: expected a finite number, got {v}")
    if abs(v) > F32_MAX:
        raise InvalidArgumentError(
            f"{name}: expected a number within the float32 range (|v| <= {F32_MAX:.4g}), got {v:g}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise InvalidArgumentError(f"{name}: expected {'>' if lo_open else '>='} {lo:g}, got {v:g}")
    if hi is not None and v > hi:
        raise InvalidArgumentError(f"{name}: expected <= {hi:g}, got {v:g}")
    return v


def number_array(name: str, value: object, what: str = "numbers") -> np.ndarray:
    """``value`` as a float64 array, by the rule: only numbers (no strings, no bools), else a clear error."""
    t = type(value)
    if t is tuple or t is list:  # the common case, a few plain floats: no further checks needed
        for x in value:  # type: ignore[attr-defined]
            if type(x) is not float and type(x) is not int:
                break
        else:
            return np.array(value, dtype=np.float64)
    elif t is np.ndarray and value.dtype == np.float64:  # type: ignore[attr-defined]
        return value  # type: ignore[return-value]
    if isinstance(value, (list, tuple)) and len(value) <= 16 and any(
            isinstance(x, (bool, np.bool_, str, bytes)) for x in value):
        raise not_a_number(name, what, value)
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):  # ragged lists, odd objects
        raise not_a_number(name, what, value) from None
    kind = a.dtype.kind
    if kind == "f":
        return a if a.dtype == np.float64 else a.astype(np.float64)
    if kind in "iu":
        return a.astype(np.float64)
    if kind == "O" and all(is_number(x) for x in a.flat):
        return a.astype(np.float64)
    raise not_a_number(name, what, value)


def vec3(name: str, value: object, *, nonzero: bool = False) -> tuple[float, float, float]:
    """Three finite floats (a tuple, so that values compare and hash)."""
    a = number_array(name, value, "3 numbers")
    if a.shape == (4,) and hasattr(value, "to_vector3"):
        a = a[:3]
    if a.shape != (3,):
        raise InvalidArgumentError(f"{name}: expected 3 components, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidArgumentError(f"{name}: expected finite values, got {a.tolist()}")
    if not nonzero:  # a direction (nonzero) is only normalised (in float64, scaled first): any magnitude will do
        f32_range(name, a)
    if nonzero and not np.any(a):
        raise InvalidArgumentError(f"{name}: expected a non-zero vector, got {a.tolist()}")
    return (float(a[0]), float(a[1]), float(a[2]))


def integer_typed(value: object) -> bool:
    """Whether ``value`` is integer-typed input by the rule.

    That is an integer NumPy array, or (nested) sequences of integer NumPy arrays / scalars.  Plain Python
    ints are numbers, not bytes.
    """
    while isinstance(value, (list, tuple)) and len(value) > 0:
        value = value[0]
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "iu"
    return isinstance(value, np.integer)


def bytes_to_unit(name: str, value: object) -> np.ndarray:
    """An integer-typed colour (the rule: bytes 0..255) as float64 ``byte / 255``."""
    a = np.asarray(value)
    if a.size and (a.min() < 0 or a.max() > 255):
        raise InvalidArgumentError(
            f"{name}: an integer-typed colour ({a.dtype}) is read as bytes 0..255, got values in "
            f"[{_plain(a.min())}, {_plain(a.max())}]; give floats 0..1 for other ranges")
    return a.astype(np.float64) / 255.0


def _in_package(filename: str, here: str) -> bool:
    """Whether ``filename`` is a module of shadelab (its subpackages too; the installed demos are user code)."""
    d = os.path.dirname(filename)
    return d == here or (d.startswith(here + os.sep) and not d.startswith(os.path.join(here, "_demos")))


def _user_stacklevel() -> int:
    """The stacklevel of the first frame outside shadelab (so a warning points at the user's line)."""
    here = os.path.dirname(os.path.abspath(__file__))  # the package folder, subpackages included
    f: FrameType | None = sys._getframe(1)
    level = 1
    while f is not None and _in_package(os.path.abspath(f.f_code.co_filename), here):
        f, level = f.f_back, level + 1
    return level


_ARGUMENT_PATH: ContextVar[str | None] = ContextVar("shadelab_argument_path", default=None)


@contextmanager
def argument_path(path: str) -> Iterator[None]:
    """Within the block, warnings name ``path`` (a scene key path) instead of the bare argument."""
    token = _ARGUMENT_PATH.set(path)
    try:
        yield
    finally:
        _ARGUMENT_PATH.reset(token)


def warn_if_bytes_like(name: str, value: object) -> None:
    """Warn when plain Python integers with a component above 1 look like a 0..255 colour."""
    if (isinstance(value, (list, tuple)) and len(value) == 3
            and all(type(x) is int for x in value) and max(value) > 1):
        name = _ARGUMENT_PATH.get() or name
        warnings.warn(
            f"{name}: {show(value)} are integers above 1, which look like a 0..255 colour; colours are "
            f"linear floats 0..1 (divide by 255, or pass a uint8 NumPy array, which is read as bytes)",
            UserWarning, stacklevel=_user_stacklevel())


def color3(name: str, value: object, *, allow_negative: bool = False) -> tuple[float, float, float]:
    """An RGB colour: a :class:`~shadelab.Color` (alpha dropped), a name, hex, or 3 floats >= 0.

    Integer-typed input (an integer NumPy array) is bytes 0..255; plain Python
    integers above 1 warn (see the module docstring).
    """
    t = type(value)
    seq: Any = value
    if (t is tuple or t is list) and len(seq) == 3 and type(seq[0]) is float \
            and type(seq[1]) is float and type(seq[2]) is float:
        pass  # the common case, three plain floats: neither bytes nor bytes-like
    elif isinstance(value, str) or hasattr(value, "to_vector3"):
        from .color import Color

        try:
            value = Color.from_any(value).to_vector3()
        except InvalidArgumentError as exc:
            raise InvalidArgumentError(f"{name}: {exc}") from None
    elif integer_typed(value):
        ints = np.asarray(value)
        if ints.shape != (3,):
            raise InvalidArgumentError(f"{name}: expected 3 components, got shape {ints.shape}")
        value = bytes_to_unit(name, ints)
    else:
        warn_if_bytes_like(name, value)
    c = vec3(name, value)
    if not allow_negative and min(c) < 0.0:
        raise InvalidArgumentError(f"{name}: expected colour components >= 0, got {list(c)}")
    if max(abs(x) for x in c) > MAX_COLOR:
        raise InvalidArgumentError(f"{name}: expected colour components <= {MAX_COLOR:g}, got {list(c)}")
    return c


def plain_rgba(value: object) -> tuple[float, float, float, float] | None:
    """A tuple of 3 or 4 finite plain floats as 4 floats (alpha 1.0 when absent), else None.

    What :meth:`shadelab.Color.from_any` makes of such a tuple, without importing :mod:`shadelab.color`
    (its class and 141 named colours are ~5 ms of a cold start): the usual clear colour.  Anything
    else (names, hex, ints, arrays, a NaN) is None, for ``Color.from_any`` to convert or refuse.
    """
    if type(value) is not tuple or not 3 <= len(value) <= 4:
        return None
    for v in value:
        if type(v) is not float or not math.isfinite(v):
            return None
    return (value[0], value[1], value[2], value[3] if len(value) == 4 else 1.0)


def choice(name: str, value: object, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        raise InvalidArgumentError(f"{name}: expected one of {', '.join(map(repr, options))}, got {show(value)}")
    return value


def flag(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidArgumentError(f"{name}: expected True or False, got {show(value)}")
    return bool(value)


def as_f4(a: ArrayLike) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float32).tobytes()


def draw_pairs(mesh: object, effect: object, *, single: type, effect_hint: str) -> list[tuple]:
    """``(mesh, effect)`` or a list of such pairs, as a list of pairs (pairing errors only).

    ``single`` is the type a lone first argument must have; the callers check
    the types inside the pairs themselves.
    """
    if isinstance(mesh, (list, tuple)):
        if effect is not None:
            raise InvalidArgumentError("effect: pass either (mesh, effect) or a list of (mesh, effect) pairs, not both")
        pairs = []
        for i, pair in enumerate(mesh):
            if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
                raise InvalidArgumentError(f"draws[{i}]: expected a (mesh, effect) pair, got {type(pair).__name__}")
            pairs.append(pair if isinstance(pair, tuple) else tuple(pair))   # a SceneDraw keeps what it carries
        return pairs
    if not isinstance(mesh, single):
        raise InvalidArgumentError(
            f"mesh: expected a shadelab.{single.__name__} or a list of (mesh, effect) pairs, got {type(mesh).__name__}")
    if effect is None:
        raise InvalidArgumentError(f"effect: expected {effect_hint}, got None")
    return [(mesh, effect)]


# ----------------------------------------------------------------------------- attributes

def unknown_attribute(obj: object, name: str, known: "Any") -> AttributeError:
    """The AttributeError for setting ``name``, which ``obj``'s class does not define, with a did-you-mean."""
    cls = type(obj).__name__
    import difflib  # only for a misspelt name: ~7 ms of a cold start otherwise

    close = difflib.get_close_matches(name, sorted(known), n=1, cutoff=0.6)
    hint = f"; did you mean {close[0]!r}?" if close else f" (settable: {', '.join(sorted(known))})"
    err = AttributeError(f"{cls} has no attribute {name!r}{hint}")
    err.name, err.obj = name, obj
    return err


_set = object.__setattr__


class StrictAttributes:
    """Setting an attribute the class does not define raises :class:`AttributeError` with a did-you-mean.

    So ``effect.prefer_per_pixel_ligthing = True`` fails instead of being
    stored where nothing reads it.  Settable public names are the class's
    properties that have a setter and the names annotated at class level
    (dataclass fields, declared instance attributes), through the MRO; names
    starting with ``_`` are the library's own and always settable.  The
    check is one set lookup per assignment (see ``_settable``).
    """

    __slots__ = ()
    _settable: ClassVar[frozenset[str]] = frozenset()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        names: set[str] = set()
        for klass in cls.__mro__:
            names.update(k for k in vars(klass).get("__annotations__", {}) if not k.startswith("_"))
            for k, v in vars(klass).items():
                if not k.startswith("_") and isinstance(v, property) and v.fset is not None:
                    names.add(k)
        cls._settable = frozenset(names)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in self._settable or name[0] == "_":
            _set(self, name, value)
        elif hasattr(type(self), name):
            _set(self, name, value)  # a read-only property or a method: Python's own error
        else:
            raise unknown_attribute(self, name, self._settable)
