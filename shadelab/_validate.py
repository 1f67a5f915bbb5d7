"""Small argument validators shared by the public classes (errors name the argument)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidArgumentError

__all__ = ["finite_float", "vec3", "color3", "choice", "flag", "draw_pairs"]


def finite_float(name: str, value: object, *, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False) -> float:
    """A finite float, optionally in [lo, hi] (or (lo, hi] with ``lo_open``)."""
    if isinstance(value, bool):
        raise InvalidArgumentError(f"{name}: expected a number, got {value!r}")
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InvalidArgumentError(f"{name}: expected a finite number, got {v}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise InvalidArgumentError(f"{name}: expected {'>' if lo_open else '>='} {lo:g}, got {v:g}")
    if hi is not None and v > hi:
        raise InvalidArgumentError(f"{name}: expected <= {hi:g}, got {v:g}")
    return v


def vec3(name: str, value: object, *, nonzero: bool = False) -> tuple[float, float, float]:
    """Three finite floats (a tuple, so that values compare and hash)."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name}: expected 3 numbers, got {value!r}") from None
    if a.shape == (4,) and hasattr(value, "to_vector3"):
        a = a[:3]
    if a.shape != (3,):
        raise InvalidArgumentError(f"{name}: expected 3 components, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidArgumentError(f"{name}: expected finite values, got {a.tolist()}")
    if nonzero and not np.any(a):
        raise InvalidArgumentError(f"{name}: expected a non-zero vector, got {a.tolist()}")
    return (float(a[0]), float(a[1]), float(a[2]))


def color3(name: str, value: object, *, allow_negative: bool = False) -> tuple[float, float, float]:
    """An RGB colour: a :class:`~shadelab.Color` (alpha dropped), a name, hex, or 3 floats >= 0."""
    if isinstance(value, str) or hasattr(value, "to_vector3"):
        from .color import Color

        try:
            value = Color.from_any(value).to_vector3()
        except InvalidArgumentError as exc:
            raise InvalidArgumentError(f"{name}: {exc}") from None
    c = vec3(name, value)
    if not allow_negative and min(c) < 0.0:
        raise InvalidArgumentError(f"{name}: expected colour components >= 0, got {list(c)}")
    return c


def choice(name: str, value: object, options: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in options:
        raise InvalidArgumentError(f"{name}: expected one of {', '.join(map(repr, options))}, got {value!r}")
    return value


def flag(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidArgumentError(f"{name}: expected True or False, got {value!r}")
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
            pairs.append(tuple(pair))
        return pairs
    if not isinstance(mesh, single):
        raise InvalidArgumentError(
            f"mesh: expected a shadelab.{single.__name__} or a list of (mesh, effect) pairs, got {type(mesh).__name__}")
    if effect is None:
        raise InvalidArgumentError(f"effect: expected {effect_hint}, got None")
    return [(mesh, effect)]
