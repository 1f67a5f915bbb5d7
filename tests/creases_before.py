"""The crease split and weld of main before they were made faster (shadelab/creases.py at abf34f3), kept verbatim.

tests/test_creases_equivalence.py holds the current :mod:`shadelab.creases` to these, bit for bit, on
random and real meshes: the speed-up must not change one vertex, index or normal bit.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from shadelab.mesh_validate import normalize_rows
from shadelab.normals import accumulate_corners, corner_weights, fallback_normals, unit_sums


def _components(n: int, a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.int64]:
    """The smallest node of each node's connected component, for the undirected edges (a, b).

    Union by hooking each edge's larger root onto its smaller one, then pointer jumping until every
    node points at its root; edges already inside one component are dropped each round.  The
    components here are fans around one vertex, so a few rounds suffice.
    """
    label = np.arange(n, dtype=np.int64)
    while len(a):
        ra, rb = label[a], label[b]
        differ = ra != rb
        a, b, ra, rb = a[differ], b[differ], ra[differ], rb[differ]
        if not len(a):
            break
        hi, lo = np.maximum(ra, rb), np.minimum(ra, rb)
        # a root hooked by several edges keeps one of them (any: each points to a smaller root)
        label[hi] = lo
        while True:                      # pointer jumping: label -> label of label
            jumped = label[label]
            if np.array_equal(jumped, label):
                break
            label = jumped
    return label


def crease_groups(indices: NDArray[np.uint32], unit: NDArray[np.float64], degenerate: NDArray[np.bool_],
                  crease_angle: float) -> NDArray[np.int64]:
    """The group (its smallest corner index ``3 f + k``) of every corner, by the crease rule.

    Parameters
    ----------
    indices : ndarray, shape (M, 3)
        The faces' vertex indices.
    unit : ndarray, shape (M, 3)
        The unit face normals (any value for degenerate faces).
    degenerate : ndarray of bool, shape (M,)
        The degenerate faces.
    crease_angle : float
        Degrees in [0, 180].

    Returns
    -------
    ndarray of int64, shape (3 M,)
        Per corner, the smallest corner of its group.
    """
    tri = indices.astype(np.int64)
    m = len(tri)
    corner_vertex = tri.reshape(-1)
    # half-edge (f, k): from corner 3f+k to corner 3f+(k+1)%3, non-degenerate faces only
    start = np.flatnonzero(~np.repeat(degenerate, 3))
    end = start + 1 - 3 * (start % 3 == 2)
    sv, ev = corner_vertex[start], corner_vertex[end]
    key = np.minimum(sv, ev) * (int(corner_vertex.max(initial=0)) + 1) + np.maximum(sv, ev)
    order = np.argsort(key, kind="stable")
    key, start, end, sv = key[order], start[order], end[order], sv[order]
    f = start // 3
    # every pair (i, j), i < j, of half-edges on the same undirected edge
    n = len(key)
    firsts = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]])) if n else np.zeros(0, np.int64)
    size = np.diff(np.append(firsts, n))
    count = np.repeat(firsts + size, size) - np.arange(n) - 1    # partners after i on its edge
    i = np.repeat(np.arange(n), count)
    j = i + 1 + (np.arange(len(i)) - np.repeat(np.cumsum(count) - count, count))
    cos_limit = math.cos(math.radians(crease_angle))
    smooth = np.einsum("ij,ij->i", unit[f[i]], unit[f[j]]) >= cos_limit
    i, j = i[smooth], j[smooth]
    same = sv[i] == sv[j]                              # both half-edges leave the same vertex
    a = np.concatenate([start[i], end[i]])
    b = np.concatenate([np.where(same, start[j], end[j]), np.where(same, end[j], start[j])])
    groups = _components(3 * m, a, b)
    # degenerate corners join the first group at their vertex (if there is one)
    dcorner = np.flatnonzero(np.repeat(degenerate, 3))
    if len(dcorner):
        nv = int(corner_vertex.max()) + 1
        good = np.flatnonzero(~np.repeat(degenerate, 3))
        first = np.full(nv, -1, dtype=np.int64)
        verts, at = np.unique(corner_vertex[good], return_index=True)     # each vertex's first good corner
        first[verts] = groups[good[at]]
        to = first[corner_vertex[dcorner]]
        has = to >= 0
        groups[dcorner[has]] = to[has]
        lone = dcorner[~has]
        if len(lone):   # a vertex only degenerate faces use: one group per vertex, its first corner
            verts, at = np.unique(corner_vertex[lone], return_index=True)
            first[verts] = lone[at]
            groups[lone] = first[corner_vertex[lone]]
    return groups


def creased_normals(positions: NDArray[np.float32], indices: NDArray[np.uint32], cross: NDArray[np.float64],
                    degenerate: NDArray[np.bool_], e1: NDArray[np.float64], e2: NDArray[np.float64],
                    weighting: str, crease_angle: float
                    ) -> tuple[NDArray[np.int64], NDArray[np.uint32], NDArray[np.float64]]:
    """Split vertices at sharp edges: (source vertex of each new vertex, new indices, new unit normals).

    New vertices are ordered by their source vertex, then by their group's first corner; a vertex
    no face uses is kept (with the fallback normal), so a mesh without sharp edges keeps its order.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        The vertex positions.
    indices : ndarray, shape (M, 3)
        The faces' vertex indices.
    cross : ndarray, shape (M, 3)
        The faces' raw cross products.
    degenerate : ndarray of bool, shape (M,)
        The degenerate faces.
    e1, e2 : ndarray, shape (M, 3)
        The edges ``p1 - p0`` and ``p2 - p0``.
    weighting : {"mean", "area", "angle"}
        How a group's faces are weighted (:func:`~shadelab.normals.corner_weights`).
    crease_angle : float
        Degrees in [0, 180].

    Returns
    -------
    source : ndarray of int64, shape (N',)
        The original vertex each new vertex copies.
    indices : ndarray of uint32, shape (M, 3)
        The faces over the new vertices.
    normals : ndarray, shape (N', 3)
        Unit float64 normals.
    """
    n = len(positions)
    unit = normalize_rows(cross)
    groups = crease_groups(indices, unit, degenerate, crease_angle)
    corner_vertex = indices.reshape(-1).astype(np.int64)
    roots = np.flatnonzero(groups == np.arange(len(groups)))   # a group is named by its smallest corner
    used = np.zeros(n, dtype=bool)
    used[corner_vertex] = True
    unused = np.flatnonzero(~used)
    # one new vertex per group (root corner) and per unused vertex, by (source vertex, root)
    src = np.concatenate([corner_vertex[roots], unused])
    key = np.concatenate([roots, np.full(len(unused), -1, dtype=np.int64)])
    order = np.argsort(src, kind="stable")      # roots ascending: by (source vertex, first corner)
    src, key = src[order], key[order]
    slot = np.full(3 * len(indices), -1, dtype=np.int64)
    is_group = key >= 0
    slot[key[is_group]] = np.flatnonzero(is_group)
    new_index = slot[groups]
    # weighted sums per new vertex, in corner order (degenerate faces weigh 0)
    w3 = np.zeros((len(indices), 3))
    good = ~degenerate
    w3[good] = corner_weights(cross[good], e1[good], e2[good], weighting)
    new_faces = new_index.reshape(-1, 3).astype(np.uint32)
    normals, ok = unit_sums(*accumulate_corners(new_faces, unit, w3, len(src)))
    if not ok.all():
        need = np.zeros(n, dtype=bool)
        need[src[~ok]] = True
        fb = np.zeros((n, 3))
        fb[need] = fallback_normals(positions, need)
        normals[~ok] = fb[src[~ok]]
    return src, new_faces, normals


def weld_keys(positions: NDArray[np.float32], tolerance: float,
              extra: tuple[NDArray[np.float32], ...]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Which vertices :meth:`Mesh.weld` merges: (the first vertex of each merged set, each vertex's set).

    Positions are compared exactly (``tolerance`` 0; -0.0 equals 0.0) or by the point of a grid of
    spacing ``tolerance`` they round to, per axis; ``extra`` attributes (texcoords, colours) exactly.

    Parameters
    ----------
    positions : ndarray, shape (N, 3)
        The float32 positions (offsets from the mesh origin).
    tolerance : float
        The grid spacing; 0 merges exact duplicates only.
    extra : tuple of ndarray
        Attributes that must also be equal, shape (N, k) each.

    Returns
    -------
    first : ndarray of int64, shape (N',)
        The lowest vertex index of each merged set, ascending.
    inverse : ndarray of int64, shape (N,)
        For each vertex, the index of its set in ``first``.
    """
    p = positions.astype(np.float64) + 0.0       # -0.0 -> 0.0
    if tolerance > 0.0:
        p = np.floor(p / tolerance + 0.5)
    table = np.concatenate([p, *(np.asarray(x, dtype=np.float64) + 0.0 for x in extra)], axis=1)
    n = len(table)
    order = np.lexsort(table.T[::-1])              # stable: the lowest index first in each set
    srt = table[order]
    new_set = np.ones(n, dtype=bool)
    new_set[1:] = np.any(srt[1:] != srt[:-1], axis=1)
    set_of_sorted = np.cumsum(new_set) - 1
    first_unsorted = order[new_set]
    inverse = np.empty(n, dtype=np.int64)
    inverse[order] = set_of_sorted
    # renumber the sets by their first vertex, so that a mesh without duplicates keeps its order
    order = np.argsort(first_unsorted, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return first_unsorted[order].astype(np.int64), rank[inverse]
