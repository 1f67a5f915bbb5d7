"""Smooth vertex normals from face normals: the steps of :meth:`Mesh.compute_vertex_normals`.

Split out of ``shadelab/mesh.py`` (issue 11): the weight of each face at each of its corners
(:func:`corner_weights`), their weighted sum per vertex (:func:`accumulate_corners`), its unit
direction (:func:`unit_sums`) and the fallback for vertices with no usable direction
(:func:`fallback_normals`).  Pure numpy, float64; :mod:`shadelab.creases` sums per split vertex with
the same steps.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .mesh_validate import normalize_rows

__all__ = ["FALLBACK_NORMAL", "face_corners", "cross_and_degenerate", "corner_weights", "accumulate_corners",
           "unit_sums", "fallback_normals", "vertex_normals"]

#: The last-resort normal of :meth:`Mesh.compute_vertex_normals`.
FALLBACK_NORMAL: tuple[float, float, float] = (0.0, 0.0, 1.0)


def face_corners(
    positions: NDArray[np.float32], indices: NDArray[np.uint32]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Float64 corners ``p0`` and the edge vectors ``e1 = p1 - p0``, ``e2 = p2 - p0`` of every face.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        The vertex positions.
    indices : ndarray, shape (M, 3)
        The faces' vertex indices.

    Returns
    -------
    p0, e1, e2 : ndarray, shape (M, 3)
        The first corners and the two edges leaving them, float64.
    """
    p0 = positions[indices[:, 0]].astype(np.float64)
    e1 = positions[indices[:, 1]].astype(np.float64) - p0
    e2 = positions[indices[:, 2]].astype(np.float64) - p0
    return p0, e1, e2


def cross_and_degenerate(
    positions: NDArray[np.float32], indices: NDArray[np.uint32], rtol: float
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
    """Raw cross products, the degenerate mask (``|c| <= rtol * L_max**2``), and the edges e1, e2 (float64).

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        The vertex positions.
    indices : ndarray, shape (M, 3)
        The faces' vertex indices.
    rtol : float
        The degeneracy threshold (checked by the caller).

    Returns
    -------
    cross : ndarray, shape (M, 3)
        ``(p1 - p0) x (p2 - p0)``.
    degenerate : ndarray of bool, shape (M,)
        The degenerate faces.
    e1, e2 : ndarray, shape (M, 3)
        The edges ``p1 - p0`` and ``p2 - p0``.
    """
    _, e1, e2 = face_corners(positions, indices)
    cross = np.cross(e1, e2)
    c2 = np.einsum("ij,ij->i", cross, cross)
    e3 = e2 - e1
    lmax2 = np.maximum.reduce(
        [np.einsum("ij,ij->i", e, e) for e in (e1, e2, e3)]
    ) if len(e1) else np.zeros(0)
    # |c| <= rtol * L^2  <=>  |c|^2 <= rtol^2 * L^4  (also catches |c| == 0)
    degenerate = (c2 <= (rtol * lmax2) ** 2) | (c2 == 0.0)
    return cross, degenerate, e1, e2


def corner_weights(
    cross: NDArray[np.float64], e1: NDArray[np.float64], e2: NDArray[np.float64], weighting: str
) -> NDArray[np.float64]:
    """The weight of each face at each of its three corners, (M, 3).

    Parameters
    ----------
    cross : ndarray, shape (M, 3)
        The faces' raw cross products ``(p1 - p0) x (p2 - p0)``.
    e1, e2 : ndarray, shape (M, 3)
        The edges ``p1 - p0`` and ``p2 - p0``.
    weighting : {"mean", "area", "angle"}
        1 per face, ``|cross|`` (twice the area), or the interior angle at the corner.

    Returns
    -------
    ndarray, shape (M, 3)
        The weights, float64.
    """
    if weighting == "mean":
        return np.ones((len(cross), 3))
    if weighting == "area":
        return np.repeat(np.linalg.norm(cross, axis=1)[:, None], 3, axis=1)
    c = np.linalg.norm(cross, axis=1)  # angle
    e3 = e2 - e1  # p2 - p1
    dots = np.stack(
        [
            np.einsum("ij,ij->i", e1, e2),     # at p0: (p1-p0).(p2-p0)
            -np.einsum("ij,ij->i", e1, e3),    # at p1: (p0-p1).(p2-p1)
            np.einsum("ij,ij->i", e2, e3),     # at p2: (p0-p2).(p1-p2)
        ],
        axis=1,
    )
    return np.arctan2(c[:, None], dots)


def accumulate_corners(
    tri: NDArray[np.uint32], unit: NDArray[np.float64], w3: NDArray[np.float64], n: int
) -> tuple[NDArray[np.float64], NDArray[Any]]:
    """Sum the weighted unit face normals per vertex (``np.bincount``, no Python loop per vertex).

    Parameters
    ----------
    tri : ndarray, shape (M, 3)
        The faces' vertex indices.
    unit : ndarray, shape (M, 3)
        The unit face normals.
    w3 : ndarray, shape (M, 3)
        The weight of each face at each corner (:func:`corner_weights`).
    n : int
        The number of vertices.

    Returns
    -------
    acc : ndarray, shape (n, 3)
        The weighted sums.
    total : ndarray, shape (n,)
        The sums of the weights' magnitudes (the scale of the vanishing test).
    """
    flat_idx = tri.reshape(-1).astype(np.intp)
    weights = w3.reshape(-1)  # per corner, same order as flat_idx
    acc = np.empty((n, 3))
    for k in range(3):
        acc[:, k] = np.bincount(flat_idx, weights=weights * np.repeat(unit[:, k], 3), minlength=n)
    total = np.bincount(flat_idx, weights=np.abs(weights), minlength=n)
    return acc, total


def unit_sums(acc: NDArray[np.float64], total: NDArray[Any]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The weighted sums made unit where they do not vanish (``|acc| > 1e-10 total``), zero elsewhere.

    Parameters
    ----------
    acc : ndarray, shape (n, 3)
        The weighted sums of unit face normals (:func:`accumulate_corners`).
    total : ndarray, shape (n,)
        The sums of the weights' magnitudes.

    Returns
    -------
    normals : ndarray, shape (n, 3)
        ``acc / |acc|`` where it holds, 0 elsewhere (float64).
    ok : ndarray of bool, shape (n,)
        Where it holds (the others want :func:`fallback_normals`).
    """
    length = np.linalg.norm(acc, axis=1)
    ok = length > 1e-10 * total
    if ok.all():        # the usual case: one division, no masked copies (the same quotients)
        return acc / length[:, None], ok
    normals = np.zeros((len(acc), 3))
    normals[ok] = acc[ok] / length[ok, None]
    return normals, ok


def fallback_normals(positions: NDArray[np.float32], which: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Unit vectors from the centroid to the vertices *which* (:data:`FALLBACK_NORMAL` on the centroid).

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        All vertex positions (the centroid is their mean).
    which : ndarray of bool, shape (N,)
        The vertices that need a fallback.

    Returns
    -------
    ndarray, shape (count of which, 3)
        The fallback normals, float64.
    """
    d = positions[which].astype(np.float64) - positions.mean(axis=0, dtype=np.float64)
    length = np.linalg.norm(d, axis=1)
    out = np.tile(np.asarray(FALLBACK_NORMAL, np.float64), (len(d), 1))
    good = length > np.finfo(np.float64).tiny
    out[good] = d[good] / length[good, None]
    return out


def vertex_normals(
    positions: NDArray[np.float32],
    indices: NDArray[np.uint32],
    cross: NDArray[np.float64],
    degenerate: NDArray[np.bool_],
    e1: NDArray[np.float64],
    e2: NDArray[np.float64],
    weighting: str,
) -> NDArray[np.float64]:
    """Unit vertex normals, float64: the non-degenerate faces' weighted sum, or the fallback.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        The vertex positions.
    indices : ndarray, shape (M, 3)
        The faces' vertex indices.
    cross : ndarray, shape (M, 3)
        The faces' raw cross products.
    degenerate : ndarray of bool, shape (M,)
        The degenerate faces (skipped).
    e1, e2 : ndarray, shape (M, 3)
        The edges ``p1 - p0`` and ``p2 - p0``.
    weighting : {"mean", "area", "angle"}
        How adjacent faces are weighted (:func:`corner_weights`).

    Returns
    -------
    ndarray, shape (N, 3)
        The normals (see :meth:`Mesh.compute_vertex_normals` for the rule).
    """
    n = len(positions)
    keep = ~degenerate
    cross, e1, e2 = cross[keep], e1[keep], e2[keep]
    acc, total = accumulate_corners(indices[keep], normalize_rows(cross), corner_weights(cross, e1, e2, weighting), n)
    normals, ok = unit_sums(acc, total)
    if not ok.all():
        normals[~ok] = fallback_normals(positions, ~ok)
    return normals
