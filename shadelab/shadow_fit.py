"""The light matrices of a directional and a spot light's shadow map, fitted to world points (no GL).

Re-exported by :mod:`shadelab.shadows`, whose frame plan calls them (docs/SHADOWS.md, "Light matrices").
A directional light: a rotation-only view along its direction (up +Y, or +Z within ~8 degrees of Y) and
the orthographic box around the points, widened by 1% of its extent per side.  A spot light: a view
from its position along its axis and a square perspective of field of view ``2 cutoff``, near and
far fitted to the points' depths along the axis (or given).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["directional_light_matrices", "spot_light_matrices"]

_F = NDArray[np.float64]

def _basis(forward: _F) -> _F:
    """A rotation-only row-vector view matrix looking along the unit ``forward``."""
    up = np.array([0.0, 1.0, 0.0]) if abs(forward[1]) < 0.99 else np.array([0.0, 0.0, 1.0])
    z = -forward
    x = np.cross(up, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = x, y, z
    return m


def _unit(v: Any) -> _F:
    a = np.asarray(v, dtype=np.float64)
    a = a / np.max(np.abs(a))
    return a / np.linalg.norm(a)


def directional_light_matrices(direction: Any, points: _F) -> tuple[_F, _F]:
    """``(light_view, light_projection)`` of a directional light fitted to world ``points`` (n, 3).

    Parameters
    ----------
    direction : array_like
        The way the light travels (world).
    points : numpy.ndarray
        The world points to hold (bounding-box corners), (n, 3).

    Returns
    -------
    tuple of numpy.ndarray
        The float64 4x4 row-vector view and orthographic projection.
    """
    from .camera import orthographic

    view = _basis(_unit(direction))
    q = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ view
    lo, hi = q[:, :3].min(axis=0), q[:, :3].max(axis=0)
    ext = hi - lo
    pad = np.maximum(0.01 * ext, 1e-6 * max(float(np.max(np.abs(q[:, :3]))), 1e-30))
    lo, hi = lo - pad, hi + pad
    return view, orthographic(lo[0], hi[0], lo[1], hi[1], -hi[2], -lo[2])


def spot_light_matrices(position: Any, direction: Any, cutoff: float, points: _F,
                        given: tuple[float, float] | None) -> tuple[_F, _F]:
    """``(light_view, light_projection)`` of a spot light: field of view ``2 cutoff``, near / far fitted or given.

    Parameters
    ----------
    position, direction : array_like
        The light's world position and axis.
    cutoff : float
        The cone's half-angle in degrees (< 90).
    points : numpy.ndarray
        The world points to hold, (n, 3).
    given : (near, far) or None
        The light's ``shadow_range``.

    Returns
    -------
    tuple of numpy.ndarray
        The float64 4x4 row-vector view and perspective projection.
    """
    from .camera import perspective

    view = _basis(_unit(direction))
    view[3, :3] = -np.asarray(position, dtype=np.float64) @ view[:3, :3]
    if given is not None:
        near, far = given
    else:
        depth = -(np.concatenate([points, np.ones((len(points), 1))], axis=1) @ view)[:, 2]
        far = max(float(depth.max()) * 1.01, 1e-6) if len(depth) else 1.0
        front = depth[depth > 0.0]
        near = max(float(front.min()) * 0.99 if len(front) else 0.0, far * 1e-4)
        near = min(near, far * 0.5)
    return view, perspective(2.0 * float(cutoff), 1.0, near, far)
