"""A point light's shadow cube, decided without GL: its six faces, the face rule, its matrices.

A :class:`~shadelab.PointLight` with ``cast_shadows=True`` draws six 90-degree perspective views
from its position, one per axis direction, into ONE ``GL_DEPTH_COMPONENT32F`` 2D texture of
``6 n x n`` texels (an atlas: face ``f`` holds texel columns ``f n .. f n + n - 1``), read with
``texelFetch`` like the directional and spot maps, so a cube takes one texture unit and counts
as one map against :data:`~shadelab.shadows.MAX_SHADOW_MAPS`.

Light space is the world's axes with the origin at the light: ``q = p_world - position``.  Face
``f`` looks along axis ``f // 2`` (``+`` for even ``f``, ``-`` for odd), with eye coordinates
``(sc, tc, -ma)`` (:data:`CUBE_FACES`, row-vector rotations ``q @ R_f``, each of determinant +1)::

    face  0 (+X): ma =  x, sc = -z, tc = -y      face 3 (-Y): ma = -y, sc =  x, tc = -z
    face  1 (-X): ma = -x, sc =  z, tc = -y      face 4 (+Z): ma =  z, sc =  x, tc = -y
    face  2 (+Y): ma =  y, sc =  x, tc =  z      face 5 (-Z): ma = -z, sc = -x, tc = -y

The face rule (GPU and reference alike): the major axis of ``|q|``, ties to the earlier axis
(``|x| >= |y|`` and ``|x| >= |z|``: X; else ``|y| >= |z|``: Y; else Z), its sign ``q_a >= 0``:
the ``+`` face (``-0`` counts as ``+``).  A point at the light (``ma = 0``) is lit.  Every face has
the projection :func:`cube_projection` (``x_ndc = sc / ma``, ``y_ndc = tc / ma``, window depth
``((B - A ma) / ma) / 2 + 1/2`` with ``A``, ``B`` its elements ``[2, 2]`` and ``[3, 2]``); the stored
depth and the bias are in that window depth.  ``near`` and ``far`` are distances along the face's
axis: ``ma``, the light-space L-infinity distance ``max(|x|, |y|, |z|)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["CUBE_FACES", "POINT_NEAR_FRACTION", "cube_projection", "cube_face", "face_coordinates",
           "point_light_matrices"]

_F = NDArray[np.float64]


def _rot(sc: tuple, tc: tuple, ma: tuple) -> _F:
    """A 4x4 row-vector matrix whose columns pick (sc, tc, -ma) from light-space q."""
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2] = sc, tc, -np.asarray(ma, dtype=np.float64)
    return m


#: The six faces: light space (world axes, origin at the light) -> the face's eye space, row-vector.
CUBE_FACES: tuple[_F, ...] = (
    _rot((0, 0, -1), (0, -1, 0), (1, 0, 0)),     # +X
    _rot((0, 0, 1), (0, -1, 0), (-1, 0, 0)),     # -X
    _rot((1, 0, 0), (0, 0, 1), (0, 1, 0)),       # +Y
    _rot((1, 0, 0), (0, 0, -1), (0, -1, 0)),     # -Y
    _rot((1, 0, 0), (0, -1, 0), (0, 0, 1)),      # +Z
    _rot((-1, 0, 0), (0, -1, 0), (0, 0, -1)),    # -Z
)
#: A fitted range's least near plane, as a fraction of its far plane (docs/SHADOWS.md).
POINT_NEAR_FRACTION = 0.1


def cube_projection(near: float, far: float) -> _F:
    """The faces' projection: a square 90-degree perspective, written exactly (``x_clip = x_e``, ``y_clip = y_e``).

    Parameters
    ----------
    near, far : float
        The near and far planes along the face's axis, ``0 < near < far``.

    Returns
    -------
    numpy.ndarray
        The float64 4x4 row-vector projection.
    """
    p = np.zeros((4, 4))
    p[0, 0] = p[1, 1] = 1.0
    p[2, 2] = -(far + near) / (far - near)
    p[3, 2] = -2.0 * far * near / (far - near)
    p[2, 3] = -1.0
    return p


def cube_face(q: Any) -> NDArray[np.int64]:
    """The face of each light-space point by the face rule (module docstring): (n,) in 0..5.

    Parameters
    ----------
    q : array_like
        (n, 3) light-space points.

    Returns
    -------
    numpy.ndarray
        (n,) int64 face indices.
    """
    q = np.asarray(q, dtype=np.float64)
    a = np.abs(q)
    axis = np.where((a[:, 0] >= a[:, 1]) & (a[:, 0] >= a[:, 2]), 0, np.where(a[:, 1] >= a[:, 2], 1, 2))
    neg = q[np.arange(len(q)), axis] < 0.0
    return 2 * axis + neg.astype(np.int64)


def face_coordinates(q: Any, face: Any) -> tuple[_F, _F, _F]:
    """``(sc, tc, ma)`` of light-space points on the given faces (module docstring's table).

    Parameters
    ----------
    q : array_like
        (n, 3) light-space points.
    face : array_like
        (n,) their faces.

    Returns
    -------
    tuple of numpy.ndarray
        ``sc``, ``tc``, ``ma``, each (n,).
    """
    q = np.asarray(q, dtype=np.float64)
    f = np.asarray(face)
    x, y, z = q[:, 0], q[:, 1], q[:, 2]
    sc = np.select([f == 0, f == 1, f == 2, f == 3, f == 4], [-z, z, x, x, x], -x)
    tc = np.select([f == 2, f == 3], [z, -z], -y)
    ma = np.select([f == 0, f == 1, f == 2, f == 3, f == 4], [x, -x, y, -y, z], -z)
    return sc, tc, ma


def _box_distance(p: _F, lo: _F, hi: _F) -> float:
    """The L-infinity distance from p to the box [lo, hi] (0 inside)."""
    return float(np.max(np.maximum(np.maximum(lo - p, p - hi), 0.0)))


def point_light_matrices(position: Any, points: _F, caster_boxes: list[tuple[_F, _F]],
                         given: tuple[float, float] | None) -> tuple[_F, _F, float, float]:
    """``(light_view, face projection, near, far)`` of a point light's cube.

    ``light_view`` is the translation by ``-position`` (world -> light space).  Fitted (``given``
    None): far = 1.01 x the largest L-infinity distance from the light to ``points`` (at least 1e-6),
    near = 0.99 x the L-infinity distance to the nearest caster box, at least ``far *``
    :data:`POINT_NEAR_FRACTION` and at most ``far / 2``.

    Parameters
    ----------
    position : array_like
        The light's world position.
    points : numpy.ndarray
        (n, 3) world points to hold (bounding-box corners of casters and receivers).
    caster_boxes : list of (lo, hi)
        The casters' world bounding boxes.
    given : (near, far) or None
        The light's ``shadow_range``.

    Returns
    -------
    tuple
        The float64 4x4 view, the float64 4x4 projection, near, far.
    """
    pos = np.asarray(position, dtype=np.float64)
    view = np.eye(4)
    view[3, :3] = -pos
    if given is not None:
        near, far = given
    else:
        d = np.max(np.abs(points - pos), axis=1) if len(points) else np.ones(1)
        far = max(float(d.max()) * 1.01, 1e-6)
        d0 = min((_box_distance(pos, lo, hi) for lo, hi in caster_boxes), default=0.0)
        near = min(max(0.99 * d0, far * POINT_NEAR_FRACTION), far * 0.5)
    return view, cube_projection(near, far), float(near), float(far)
