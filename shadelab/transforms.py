"""Model transforms as 4x4 row-vector matrices (``p' = [p, 1] @ M``; see docs/CONVENTIONS.md).

Rotations are right-handed: a positive angle turns counter-clockwise when
looking from the positive axis towards the origin.  Compose left to right in
the order applied: ``scaling(s) @ rotation_y(30) @ translation(t)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_float, vec3

__all__ = ["translation", "scaling", "rotation_x", "rotation_y", "rotation_z", "rotation"]


def translation(offset: ArrayLike) -> NDArray[np.float64]:
    """Translate by ``offset``.

    Parameters
    ----------
    offset : array_like
        The (x, y, z) offset, finite.

    Returns
    -------
    numpy.ndarray
        The float64 (4, 4) row-vector matrix, ``offset`` in its last row.

    Raises
    ------
    InvalidArgumentError
        When ``offset`` is not three finite numbers.
    """
    m = np.eye(4)
    m[3, :3] = vec3("offset", offset)
    return m


def scaling(factors: ArrayLike | float) -> NDArray[np.float64]:
    """Scale by one factor or per axis (negative mirrors; zero gives a singular matrix).

    Parameters
    ----------
    factors : float or array_like
        One factor for all three axes, or an (x, y, z) triple; finite.

    Returns
    -------
    numpy.ndarray
        The float64 (4, 4) diagonal matrix.

    Raises
    ------
    InvalidArgumentError
        When ``factors`` is not a finite number or three of them.
    """
    if np.ndim(factors) == 0:
        f = finite_float("factors", factors)
        s = (f, f, f)
    else:
        s = vec3("factors", factors)
    return np.diag([*s, 1.0])


def _rot(axis: int, degrees: float) -> NDArray[np.float64]:
    a = math.radians(finite_float("degrees", degrees))
    c, s = math.cos(a), math.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m = np.eye(4)
    # column-vector R has R[i,i]=c, R[i,j]=-s, R[j,i]=s, R[j,j]=c; the row-vector form is its transpose
    m[i, i], m[j, j] = c, c
    m[i, j], m[j, i] = s, -s
    return m


def rotation_x(degrees: float) -> NDArray[np.float64]:
    """Rotate about the X axis (right-handed, counter-clockwise seen from +X).

    Parameters
    ----------
    degrees : float
        The angle in degrees, finite.

    Returns
    -------
    numpy.ndarray
        The float64 (4, 4) row-vector matrix.

    Raises
    ------
    InvalidArgumentError
        When ``degrees`` is not a finite number.
    """
    return _rot(0, degrees)


def rotation_y(degrees: float) -> NDArray[np.float64]:
    """Rotate about the Y axis (right-handed, counter-clockwise seen from +Y).

    Parameters
    ----------
    degrees : float
        The angle in degrees, finite.

    Returns
    -------
    numpy.ndarray
        The float64 (4, 4) row-vector matrix.

    Raises
    ------
    InvalidArgumentError
        When ``degrees`` is not a finite number.
    """
    return _rot(1, degrees)


def rotation_z(degrees: float) -> NDArray[np.float64]:
    """Rotate about the Z axis (right-handed, counter-clockwise seen from +Z).

    Parameters
    ----------
    degrees : float
        The angle in degrees, finite.

    Returns
    -------
    numpy.ndarray
        The float64 (4, 4) row-vector matrix.

    Raises
    ------
    InvalidArgumentError
        When ``degrees`` is not a finite number.
    """
    return _rot(2, degrees)


def rotation(axis: ArrayLike, degrees: float) -> NDArray[np.float64]:
    """Rotation about an arbitrary axis (Rodrigues), row-vector form.

    Parameters
    ----------
    axis : array_like
        The (x, y, z) axis, finite and non-zero; its length does not matter.
    degrees : float
        The angle in degrees, right-handed about ``axis``.

    Returns
    -------
    numpy.ndarray
        The float64 (4, 4) row-vector matrix.

    Raises
    ------
    InvalidArgumentError
        When ``axis`` is not a finite non-zero vector or ``degrees`` not a finite number.
    """
    k = np.asarray(vec3("axis", axis, nonzero=True))
    k = k / np.max(np.abs(k))  # first: the norm of a 1e300 axis would overflow
    k = k / np.linalg.norm(k)
    a = math.radians(finite_float("degrees", degrees))
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    R = np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * (K @ K)
    m = np.eye(4)
    m[:3, :3] = R.T
    return m
