"""Driver models: what the float64 reference needs to know of the GL implementation it is held to.

GL leaves some rasterisation and texturing details to the implementation.  The
reference (:func:`shadelab.reference.render_reference`) models them through one
:class:`DriverModel` instance, chosen where the reference is called
(``render_reference(..., driver=...)``):

* :data:`LLVMPIPE` -- Mesa's llvmpipe, measured (docs/LIGHTING.md section 4,
  docs/COLOR.md section 6): the reference agrees with it to float32 rounding on
  interior pixels, bit-exact for unorm8 texture filtering.
* :data:`GENERIC` -- any other driver: GL's rules with float64 texture weights,
  exact log2 and a guard band; comparisons against it use tolerances
  (:attr:`DriverModel.tolerance`, docs/HARD_CASES.md).

A second measured driver is one more instance (and a name in
:data:`DRIVERS` for :func:`detect_driver`).  Every modelled driver computes
derivatives (the level of detail) once per 2x2 pixel quad, as GL implementations do.

GL-free: no moderngl import.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Any

from ..errors import InvalidArgumentError

__all__ = ["DriverModel", "LLVMPIPE", "GENERIC", "DRIVERS", "detect_driver", "as_driver", "MSAA4_STANDARD"]

#: The standard 4x MSAA sample points within a pixel, (column, row) from its top-left corner.
MSAA4_STANDARD = ((0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875))


@dataclass(frozen=True)
class DriverModel:
    """One GL implementation's choices, as the reference models them.

    Attributes
    ----------
    name : str
        Shown in reports (``shadelab verify``).
    renderer_match : tuple of str
        Lower-case substrings of ``GL_RENDERER`` that select this model in :func:`detect_driver`.
    subpixel_bits : int or None
        Vertex snapping for coverage and facing (llvmpipe: 8, 1/256 pixel); None: exact float64 edges.
    texture_filter_bits : int or None
        Bilinear filtering of unorm8 textures in b-bit fixed point (llvmpipe: 8); None: float64 weights.
    msaa4_positions : tuple of 4 (x, y)
        The 4x MSAA sample points within a pixel, from its top-left corner.
    fast_lod_log2 : bool
        The level of detail's log2 as exponent + (mantissa - 1) (llvmpipe); False: exact log2.
    level_mix_bits : int or None
        Trilinear mix of unorm8 levels in b-bit fixed point (llvmpipe: 8); None: float64.
    clip_xy_at_viewport : bool
        Clip x and y at the viewport (llvmpipe: no guard band); False: only near, far and w > 0.
    exact : bool
        Measured: interior pixels agree to float32 rounding (bytes: within the documented codes).
    tolerance : float
        The least interior threshold (0..1 units) a comparison against this model should use.
    """

    name: str
    renderer_match: tuple[str, ...] = ()
    subpixel_bits: int | None = 8
    texture_filter_bits: int | None = 8
    msaa4_positions: tuple[tuple[float, float], ...] = MSAA4_STANDARD
    fast_lod_log2: bool = True
    level_mix_bits: int | None = 8
    clip_xy_at_viewport: bool = True
    exact: bool = True
    tolerance: float = 0.0

    def __post_init__(self) -> None:
        for k in ("subpixel_bits", "texture_filter_bits", "level_mix_bits"):
            v = getattr(self, k)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 16):
                raise InvalidArgumentError(f"{k}: expected an integer in 0..16 or None, got {v!r}")
        pos = self.msaa4_positions
        if len(pos) != 4 or any(len(p) != 2 or not all(0.0 <= float(c) < 1.0 for c in p) for p in pos):
            raise InvalidArgumentError(f"msaa4_positions: expected 4 (x, y) points in [0, 1), got {pos!r}")


#: Mesa's llvmpipe (measured on this project's machines).
LLVMPIPE = DriverModel("llvmpipe", renderer_match=("llvmpipe",))

#: Any driver not measured: GL's rules, float weights, a guard band; compared with tolerances.
GENERIC = DriverModel("generic", subpixel_bits=8, texture_filter_bits=None, fast_lod_log2=False,
                      level_mix_bits=None, clip_xy_at_viewport=False, exact=False, tolerance=4 / 255)

#: The measured models :func:`detect_driver` picks from.
DRIVERS: tuple[DriverModel, ...] = (LLVMPIPE,)


def detect_driver(renderer: str | None) -> DriverModel:
    """The model for a ``GL_RENDERER`` string.

    The first of :data:`DRIVERS` whose ``renderer_match`` occurs in it, else :data:`GENERIC` (also for None).

    Parameters
    ----------
    renderer : str or None
        A ``GL_RENDERER`` string (case does not matter).

    Returns
    -------
    DriverModel
        The matching model, or :data:`GENERIC`.
    """
    low = (renderer or "").lower()
    for d in DRIVERS:
        if any(m in low for m in d.renderer_match):
            return d
    return GENERIC


def _last_renderer() -> str | None:
    """GL_RENDERER of the newest context shadelab made in this process, or None (read, never imported)."""
    context = sys.modules.get("shadelab.gl.context")
    seen = getattr(context, "RENDERERS_SEEN", None)
    return seen[0] if seen else None


def as_driver(driver: Any = None, name: str = "driver") -> DriverModel:
    """The :class:`DriverModel` for ``driver``.

    A DriverModel as is; a ``GL_RENDERER`` string, or anything with a ``.renderer`` (a
    :class:`~shadelab.ContextInfo`, a :class:`~shadelab.Frame`), through :func:`detect_driver`;
    None: the renderer of the last GL context shadelab created in this process, or
    :data:`LLVMPIPE` when none was (the reference is measured against it).

    Parameters
    ----------
    driver : DriverModel, str, object or None
        What to model: a model, a ``GL_RENDERER`` string, an object with ``.renderer`` or
        ``.info.renderer``, or None.
    name : str
        The argument's name in the error message.

    Returns
    -------
    DriverModel
        The model.

    Raises
    ------
    InvalidArgumentError
        If ``driver`` is none of those.
    """
    if isinstance(driver, DriverModel):
        return driver
    if driver is None:
        last = _last_renderer()
        return LLVMPIPE if last is None else detect_driver(last)
    if isinstance(driver, str):
        return detect_driver(driver)
    r = getattr(driver, "renderer", None)
    if isinstance(r, str):
        return detect_driver(r)
    r = getattr(getattr(driver, "info", None), "renderer", None)
    if isinstance(r, str):
        return detect_driver(r)
    raise InvalidArgumentError(
        f"{name}: expected a shadelab.reference.drivers.DriverModel, a GL_RENDERER string or an object with "
        f".renderer, got {type(driver).__name__}")
