"""The alpha test of :class:`~shadelab.effects.BasicEffect` (``alpha_cutoff``, glTF's alphaMode MASK).

Which alpha, and the rule (``docs/COLOR.md``, "Alpha test")::

    a = M_alpha x vertex alpha x texel alpha     the fragment's alpha after the texture and the
                                                 vertex colour, before fog, the target's clamps,
                                                 the premultiplication and blending
    a <  alpha_cutoff  -> the fragment is discarded (no colour, no depth, no sample of MSAA)
    a >= alpha_cutoff  -> it is drawn as without the test (its alpha unchanged)

so ``a == alpha_cutoff`` is kept (glTF: "greater than or equal ... fully opaque"), a cutoff
of 0 keeps every fragment and 1 keeps only alpha 1.  The GPU compares float32 values (the
cutoff rounded to float32), the float64 reference the float64 ones: a fragment whose alpha
is within :data:`ALPHA_KNIFE` of its cutoff may fall on either side (``docs/HARD_CASES.md``);
the reference takes values within :data:`ALPHA_EQUAL` (float32 rounding of the inputs) as equal.

The switch is the define ``ALPHA_TEST`` and the uniform ``alpha_cutoff``, both present only
when ``alpha_cutoff`` is not None: an effect without it has exactly the defines, program key
and uniforms it had before the test existed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._validate import finite_float

__all__ = ["ALPHA_KNIFE", "ALPHA_EQUAL", "alpha_cutoff_arg", "alpha_test_defines", "alpha_test_uniforms"]

#: Fragments whose float64 alpha is within this of the cutoff are alpha-test knife edges: float32
#: rounding of the product (and of the cutoff) may discard or keep them on the GPU.
ALPHA_KNIFE = 2.0 ** -16
#: The float64 reference discards where ``a < alpha_cutoff - ALPHA_EQUAL``: an alpha equal to the cutoff
#: up to float32 rounding of their inputs is kept, as the GPU keeps it (a vertex alpha of 0.7 is
#: float32(0.7) in the mesh, the cutoff float32(0.7) in the uniform, a material alpha float64 in the
#: reference; a constant interpolated with barycentrics that sum to 1 only within float64 rounding).
ALPHA_EQUAL = 2.0 ** -23


def alpha_cutoff_arg(value: Any) -> float | None:
    """Validate ``alpha_cutoff``: None (no alpha test) or a number in [0, 1].

    Parameters
    ----------
    value : None or float
        The cutoff.

    Returns
    -------
    float or None
        The cutoff as a float, or None.

    Raises
    ------
    InvalidArgumentError
        A NaN, a value outside [0, 1], a bool or a string (naming ``alpha_cutoff``).
    """
    if value is None:
        return None
    return finite_float("alpha_cutoff", value, lo=0.0, hi=1.0)


def alpha_test_defines(cutoff: float | None) -> dict[str, int]:
    """``{"ALPHA_TEST": 1}`` when there is a cutoff, else nothing (the variant as without the test).

    Parameters
    ----------
    cutoff : float or None
        ``BasicEffect.alpha_cutoff``.

    Returns
    -------
    dict
        Define name -> value.
    """
    return {} if cutoff is None else {"ALPHA_TEST": 1}


def alpha_test_uniforms(u: dict[str, bytes], cutoff: float | None) -> None:
    """Write the ``alpha_cutoff`` uniform (float32) into ``u`` when there is a cutoff.

    Parameters
    ----------
    u : dict
        Uniform name -> float32 bytes.
    cutoff : float or None
        ``BasicEffect.alpha_cutoff``.
    """
    if cutoff is not None:
        u["alpha_cutoff"] = np.float32(cutoff).tobytes()
