"""Hard edges: vertex normals split at a crease angle, and welding duplicate positions.

The steps of :meth:`Mesh.compute_vertex_normals` with ``crease_angle`` and of :meth:`Mesh.weld`
(``shadelab/mesh_ops.py``).  Pure numpy, vectorised (no Python loop per vertex or face).

Crease rule.  Two non-degenerate faces that share an edge (the same two vertex indices) are
*smooth* across it when the angle between their unit face normals is at most ``crease_angle``
(``n_f . n_g >= cos(crease_angle)``, in float64).  At each vertex, the corners of its faces
that are joined through smooth edges around it form one group; each group becomes one vertex
(a copy of the original, every attribute but the normal kept) whose normal is the weighted sum
of its faces' unit normals (the weighting of :func:`shadelab.normals.corner_weights`).  So a
vertex on a sharp edge is split, one copy per side; an edge of 3 or more faces (non-manifold)
joins every pair of them within the angle; corners joined only through a shared vertex (a
"bowtie") stay apart.  A degenerate face takes no part in the test: its corners join the first
group at the same vertex (so adding degenerate faces splits nothing), or keep the vertex with
the fallback normal when no other face uses it.

How (``docs/BENCHMARKS.md``, "Hard edges").  The half-edges are paired by one numpy sort of int64
values packing the edge's two vertices, the half-edge's direction and its position (distinct values,
so the plain sort is the stable order); the face pairs' dots are taken cheaply and only the pairs
within rounding of the limit are decided by ``np.einsum``'s own float64 dot.  When every pair is
smooth and the mesh is an edge-manifold wound one way (open or closed), a walk round each vertex's fan
proves that nothing splits, and the mesh keeps its vertices and faces without building the groups.
Otherwise the groups are the connected components of the corners joined by the smooth pairs (union
with pointer jumping).  Weld buckets the vertex rows by a 64-bit hash of their values and compares
rows within the buckets.  The outcome is exactly the rule's: the same vertices, faces and normals, bit
for bit, as the plain implementation kept in ``tests/creases_before.py``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ._validate import finite_float
from .mesh_validate import normalize_rows
from .normals import accumulate_corners, corner_weights, fallback_normals, unit_sums

__all__ = ["crease_angle_arg", "tolerance_arg", "crease_groups", "creased_normals", "weld_keys"]

#: The longest walk around one vertex's fan that :func:`creased_normals` takes to prove it unsplit
#: (a vertex of more corners leaves the proof to the general path).
_MAX_WALK = 4096


def crease_angle_arg(value: Any) -> float | None:
    """Validate ``crease_angle``: None (smooth) or a number of degrees in [0, 180].

    Parameters
    ----------
    value : None or float
        The angle in degrees.

    Returns
    -------
    float or None
        The angle.

    Raises
    ------
    InvalidArgumentError
        A NaN, a value outside [0, 180], a bool or a string, naming ``crease_angle``.
    """
    if value is None:
        return None
    return finite_float("crease_angle", value, lo=0.0, hi=180.0)


def tolerance_arg(value: Any) -> float:
    """Validate ``tolerance`` of :meth:`Mesh.weld`: a finite number >= 0.

    Parameters
    ----------
    value : float
        The grid spacing (0: exact duplicates only).

    Returns
    -------
    float
        The tolerance.

    Raises
    ------
    InvalidArgumentError
        A NaN, inf, a negative number, a bool or a string, naming ``tolerance``.
    """
    return finite_float("tolerance", value, lo=0.0)


def _stable_order(key: NDArray[np.int64], bound: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """``(order, key[order])``: the stable ascending order of non-negative int64 keys below *bound*.

    Each key is packed with its index into one int64 and the packed values sorted (numpy's SIMD sort;
    the values are distinct, so any sort gives the stable order), about 5x faster than a stable
    argsort; keys too wide to pack take the stable argsort.
    """
    n = len(key)
    shift = max(n - 1, 0).bit_length()
    if max(bound - 1, 0).bit_length() + shift <= 63:
        packed = (key << shift) | np.arange(n, dtype=np.int64)
        packed.sort()
        return packed & ((1 << shift) - 1), packed >> shift
    order = np.argsort(key, kind="stable")
    return order, key[order]


class _EdgePairs(NamedTuple):
    """Every pair of good half-edges on one undirected edge; a half-edge is named by its start corner."""

    i: NDArray[np.signedinteger]        # the pair's first half-edge (in the sorted order of the edge keys)
    j: NDArray[np.signedinteger]        # and its second
    ni: NDArray[np.signedinteger]       # their end corners (the next corner of the face)
    nj: NDArray[np.signedinteger]
    same: NDArray[np.bool_]             # both run the same way (leave the same vertex)
    single: NDArray[np.signedinteger]   # the half-edges alone on their edge (a boundary)
    multi: bool                         # some edge has 3 or more half-edges (non-manifold)


def _next_corner(c: NDArray[np.signedinteger]) -> NDArray[np.signedinteger]:
    """The corner after *c* in its face, ``3 f + (k + 1) % 3``, of *c*'s dtype (numpy's remainder is slow)."""
    last = c - 3 * (c // 3) == 2
    out = c + 1
    out[last] -= 3
    return out


def _edge_pairs(indices: NDArray[np.uint32], degenerate: NDArray[np.bool_]) -> _EdgePairs:
    """The half-edges of the non-degenerate faces paired by their undirected edge (one packed sort)."""
    m = len(indices)
    itype = np.int32 if 3 * m < 2**31 else np.int64
    cv = indices.reshape(-1)
    ev = np.concatenate((indices[:, 1:], indices[:, :1]), axis=1).reshape(-1)   # half-edge c runs cv[c] -> ev[c]
    lo, hi, forward = np.minimum(cv, ev), np.maximum(cv, ev), cv < ev
    start = None
    if degenerate.any():
        start = np.flatnonzero(~np.repeat(degenerate, 3)).astype(itype)
        lo, hi, forward = lo[start], hi[start], forward[start]
    n = len(lo)
    shift, width = max(n - 1, 0).bit_length(), int(cv.max(initial=0)).bit_length()
    if 2 * width + 1 + shift <= 63:
        # (lo, hi, way, position) in one int64: a plain sort of distinct values is the stable order
        packed = lo.astype(np.int64)
        packed <<= width
        packed |= hi
        packed <<= 1
        packed |= forward
        packed <<= shift
        packed |= np.arange(n, dtype=np.int64)
        packed.sort()
        order = (packed & ((1 << shift) - 1)).astype(itype)
        packed >>= shift
        way = (packed & 1).astype(bool)
        packed >>= 1
        change = packed[1:] != packed[:-1]
    else:
        order = np.lexsort((hi, lo)).astype(itype)
        slo, shi, way = lo[order], hi[order], forward[order]
        change = (slo[1:] != slo[:-1]) | (shi[1:] != shi[:-1])
    corner = order if start is None else start[order]
    if n % 2 == 0 and not change[0::2].any() and change[1::2].all():
        # the common case: every edge has exactly two half-edges, adjacent in the sorted order
        i, j = np.ascontiguousarray(corner[0::2]), np.ascontiguousarray(corner[1::2])
        same = way[0::2] == way[1::2]
        single, multi = np.zeros(0, itype), False
    else:
        firsts = np.flatnonzero(np.concatenate([[True], change])) if n else np.zeros(0, np.int64)
        size = np.diff(np.append(firsts, n))
        count = np.repeat(firsts + size, size) - np.arange(n) - 1    # partners after i on its edge
        at = np.repeat(np.arange(n), count)
        to = at + 1 + (np.arange(len(at)) - np.repeat(np.cumsum(count) - count, count))
        i, j, same = corner[at], corner[to], way[at] == way[to]
        single, multi = corner[firsts[size == 1]], bool(np.any(size > 2))
    return _EdgePairs(i, j, _next_corner(i), _next_corner(j), same, single, multi)


def _smooth_pairs(unit: NDArray[np.float64], pairs: _EdgePairs, crease_angle: float) -> NDArray[np.bool_]:
    """Whether each pair's faces are smooth: ``n_f . n_g >= cos(crease_angle)``, the dot as ``np.einsum``'s.

    Cheaper dots decide the pairs far from the limit: float32 ones (within 3e-7 of the float64 dot)
    those farther than 1e-5 from it, float64 ones of the gathered columns (within 1e-15 of einsum's,
    whatever the order of summation) those farther than 1e-12; the rest are decided by the same
    ``np.einsum`` call on their rows.  So every outcome is einsum's, bit for bit.
    """
    cos_limit = math.cos(math.radians(crease_angle))
    fi, fj = pairs.i // 3, pairs.j // 3

    def dots(dtype: type, gi: NDArray[np.signedinteger], gj: NDArray[np.signedinteger]) -> NDArray[np.floating]:
        col: list[NDArray[Any]] = [np.ascontiguousarray(unit[:, k], dtype=dtype) for k in range(3)]
        dot = np.take(col[0], gi) * np.take(col[0], gj)
        dot += np.take(col[1], gi) * np.take(col[1], gj)
        dot += np.take(col[2], gi) * np.take(col[2], gj)
        return dot

    d32 = dots(np.float32, fi, fj)
    smooth = d32 >= np.float32(cos_limit + 1e-5)
    todo = np.flatnonzero((d32 > np.float32(cos_limit - 1e-5)) & ~smooth)
    if len(todo):
        d64 = dots(np.float64, fi[todo], fj[todo])
        yes = d64 >= cos_limit + 1e-12
        smooth[todo[yes]] = True
        todo = todo[(d64 > cos_limit - 1e-12) & ~yes]
        if len(todo):
            smooth[todo] = np.einsum("ij,ij->i", unit[fi[todo]], unit[fj[todo]]) >= cos_limit
    return smooth


def _one_fan_per_vertex(indices: NDArray[np.uint32], degenerate: NDArray[np.bool_], pairs: _EdgePairs) -> bool:
    """Whether, all pairs being smooth, every vertex's good corners form one group (nothing to split).

    Decided (True) only for consistently wound edge-manifold meshes (open or closed): each edge has one
    or two half-edges, two running opposite ways.  Then ``sigma(c)``, the corner at c's vertex in the face
    across c's outgoing edge, is a one-to-one map within each vertex's corners, and the corners it links
    are the pairs' joins there.  Walking it from one corner of each vertex (one whose incoming edge is a
    boundary, where there is one) through ``k - 1`` steps, ``k`` the vertex's good corners, without
    meeting a boundary or coming back to the start visits all ``k``: they are one group.  A vertex of
    two fans or more (a pinch, a bowtie) fails: its walk ends or closes before ``k``.  False also for
    any other mesh and for a walk longer than ``_MAX_WALK`` (then the general path decides).
    """
    if pairs.multi or pairs.same.any():
        return False
    cv = indices.reshape(-1)
    itype = pairs.i.dtype
    sigma = np.empty(len(cv), dtype=itype)    # read only at good corners: each is an i, a j or a single
    sigma[pairs.i] = pairs.nj
    sigma[pairs.j] = pairs.ni
    sigma[pairs.single] = -1
    nv = int(cv.max(initial=0)) + 1
    rep = np.full(nv, -1, dtype=itype)
    if degenerate.any():
        good = np.flatnonzero(~np.repeat(degenerate, 3)).astype(itype)
        corners = np.bincount(cv[good], minlength=nv)
        rep[cv[good]] = good                            # any good corner of each vertex
    else:
        corners = np.bincount(cv, minlength=nv)
        rep[cv] = np.arange(len(cv), dtype=itype)
    if len(pairs.single):       # start where a fan starts: at a corner whose incoming edge is a boundary
        entry = _next_corner(pairs.single)
        rep[cv[entry]] = entry
    walk = np.flatnonzero(corners > 1)
    first, k = rep[walk], corners[walk]
    cur, step = first, 1
    while len(cur):                 # step s checks the vertices of more than s corners
        if step > _MAX_WALK:
            return False
        cur = np.take(sigma, cur, mode="clip")          # (past a vertex's walk, clip keeps -1 in range)
        if np.any(((cur < 0) | (cur == first)) & (k > step)):   # a boundary, or back before the k-th corner
            return False
        step += 1
        keep = k > step
        if 2 * np.count_nonzero(keep) <= len(keep):     # drop the finished walks once half are done
            cur, first, k = cur[keep], first[keep], k[keep]
    return True


def _components(n: int, a: NDArray[np.int64], b: NDArray[np.int64]) -> NDArray[np.int64]:
    """The smallest node of each node's connected component, for the undirected edges (a, b).

    Union by hooking each edge's larger root onto its smaller one, then pointer jumping until every
    node points at its root; edges already inside one component are dropped each round.  The
    components here are fans around one vertex, so a few rounds suffice.  int32 labels where they fit
    (half the memory traffic of the gathers).
    """
    dtype = np.int32 if n < 2**31 else np.int64
    label = np.arange(n, dtype=dtype)
    a, b = a.astype(dtype), b.astype(dtype)
    while len(a):
        ra, rb = np.take(label, a), np.take(label, b)
        differ = ra != rb
        if not differ.all():
            a, b, ra, rb = a[differ], b[differ], ra[differ], rb[differ]
        if not len(a):
            break
        # a root hooked by several edges keeps one of them (any: each points to a smaller root)
        label[np.maximum(ra, rb)] = np.minimum(ra, rb)
        while True:                      # pointer jumping: label -> label of label
            jumped = np.take(label, label)
            if np.array_equal(jumped, label):
                break
            label = jumped
    return label.astype(np.int64)


def _first_at(vertex: NDArray[np.int64], corner: NDArray[np.int64], nv: int) -> NDArray[np.int64]:
    """Per vertex, the smallest of the *corner* s at it (-1 where none)."""
    first = np.full(nv, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(first, vertex, corner)
    first[first == np.iinfo(np.int64).max] = -1
    return first


def _groups(indices: NDArray[np.uint32], degenerate: NDArray[np.bool_], pairs: _EdgePairs,
            smooth: NDArray[np.bool_]) -> NDArray[np.int64]:
    """The group of every corner (:func:`crease_groups`) from the pairs and which of them are smooth."""
    corner_vertex = indices.reshape(-1).astype(np.int64)
    i, j, ni, nj, same = (x[smooth] for x in pairs[:5])
    # a smooth pair joins its two faces' corners at each end of the edge (start to start, end to end
    # where both half-edges run the same way; start to end otherwise)
    a = np.concatenate([i, ni])
    b = np.concatenate([np.where(same, j, nj), np.where(same, nj, j)])
    groups = _components(len(corner_vertex), a, b)
    # degenerate corners join the first group at their vertex (if there is one)
    bad = np.repeat(degenerate, 3)
    dcorner = np.flatnonzero(bad)
    if len(dcorner):
        nv = int(corner_vertex.max()) + 1
        good = np.flatnonzero(~bad)
        first = _first_at(corner_vertex[good], good, nv)           # each vertex's first good corner
        has_first = first >= 0
        first[has_first] = groups[first[has_first]]
        to = first[corner_vertex[dcorner]]
        has = to >= 0
        groups[dcorner[has]] = to[has]
        lone = dcorner[~has]
        if len(lone):   # a vertex only degenerate faces use: one group per vertex, its first corner
            groups[lone] = _first_at(corner_vertex[lone], lone, nv)[corner_vertex[lone]]
    return groups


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
    pairs = _edge_pairs(indices, degenerate)
    return _groups(indices, degenerate, pairs, _smooth_pairs(unit, pairs, crease_angle))


def creased_normals(positions: NDArray[np.float32], indices: NDArray[np.uint32], cross: NDArray[np.float64],
                    degenerate: NDArray[np.bool_], e1: NDArray[np.float64], e2: NDArray[np.float64],
                    weighting: str, crease_angle: float
                    ) -> tuple[NDArray[np.int64], NDArray[np.uint32], NDArray[np.float64]]:
    """Split vertices at sharp edges: (source vertex of each new vertex, new indices, new unit normals).

    New vertices are ordered by their source vertex, then by their group's first corner; a vertex
    no face uses is kept (with the fallback normal), so a mesh without sharp edges keeps its order
    (then *indices* itself is returned and *source* is ``arange(N)``, found without building the groups
    when every edge is smooth and each vertex's corners form one fan).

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
    pairs = _edge_pairs(indices, degenerate)
    smooth = _smooth_pairs(unit, pairs, crease_angle)
    if smooth.all() and _one_fan_per_vertex(indices, degenerate, pairs):
        src, new_faces = np.arange(n, dtype=np.int64), indices     # one group per vertex: nothing split
    else:
        src, new_faces = _split(n, indices, _groups(indices, degenerate, pairs, smooth))
    # weighted sums per new vertex, in corner order (degenerate faces weigh 0)
    if degenerate.any():
        w3 = np.zeros((len(indices), 3))
        good = ~degenerate
        w3[good] = corner_weights(cross[good], e1[good], e2[good], weighting)
    else:
        w3 = corner_weights(cross, e1, e2, weighting)
    normals, ok = unit_sums(*accumulate_corners(new_faces, unit, w3, len(src)))
    if not ok.all():
        need = np.zeros(n, dtype=bool)
        need[src[~ok]] = True
        fb = np.zeros((n, 3))
        fb[need] = fallback_normals(positions, need)
        normals[~ok] = fb[src[~ok]]
    return src, new_faces, normals


def _split(n: int, indices: NDArray[np.uint32], groups: NDArray[np.int64]
           ) -> tuple[NDArray[np.int64], NDArray[np.uint32]]:
    """One new vertex per group and per unused vertex, by (source vertex, root): (source, new faces)."""
    corner_vertex = indices.reshape(-1)
    roots = np.flatnonzero(groups == np.arange(len(groups)))   # a group is named by its smallest corner
    src = np.take(corner_vertex, roots).astype(np.int64)
    used = np.zeros(n, dtype=bool)
    used[corner_vertex] = True
    unused = np.flatnonzero(~used)
    if len(unused):         # a vertex no face uses is kept, in its place: a new vertex with no group
        src = np.concatenate([src, unused])
    order, src = _stable_order(src, n)          # roots ascending: by (source vertex, first corner)
    slot = np.empty(len(groups), dtype=np.uint32)         # each root's new vertex
    if len(unused):
        is_group = order < len(roots)
        slot[roots[order[is_group]]] = np.flatnonzero(is_group)
    else:
        slot[np.take(roots, order)] = np.arange(len(order), dtype=np.uint32)
    return src, np.take(slot, groups).reshape(-1, 3)


def _row_hash(table: NDArray[np.float64]) -> NDArray[np.uint64]:
    """A 64-bit mix of each row's float64 bit patterns (equal rows, -0.0 made 0.0, hash equal)."""
    bits = np.ascontiguousarray(table).view(np.uint64)
    h = np.full(len(bits), 0x9E3779B97F4A7C15, dtype=np.uint64)
    for c in range(bits.shape[1]):
        h ^= bits[:, c]
        h *= np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(31)
    h *= np.uint64(0x94D049BB133111EB)
    h ^= h >> np.uint64(29)
    return h


def _exact_sets(table: NDArray[np.float64], rows: NDArray[np.int64], bucket: NDArray[np.int64]) -> NDArray[np.int64]:
    """For *rows* (ascending within each *bucket*), the first row of its set of equal rows in its bucket."""
    order = np.lexsort((*(table[rows, c] for c in range(table.shape[1] - 1, -1, -1)), bucket))   # stable
    srt = table[rows[order]]
    new = np.ones(len(rows), dtype=bool)
    new[1:] = (bucket[order][1:] != bucket[order][:-1]) | np.any(srt[1:] != srt[:-1], axis=1)
    starts = np.flatnonzero(new)
    out = np.empty(len(rows), dtype=np.int64)
    out[order] = rows[order][starts][np.cumsum(new) - 1]
    return out


def weld_keys(positions: NDArray[np.float32], tolerance: float,
              extra: tuple[NDArray[np.float32], ...]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Which vertices :meth:`Mesh.weld` merges: (the first vertex of each merged set, each vertex's set).

    Positions are compared exactly (``tolerance`` 0; -0.0 equals 0.0) or by the point of a grid of
    spacing ``tolerance`` they round to, per axis; ``extra`` attributes (texcoords, colours) exactly.
    The rows are bucketed by a 64-bit hash of their values (one packed sort); rows are then compared
    within each bucket, and the rare bucket that holds different rows is sorted by its values, so the
    sets are exactly those of equal values.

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
        p = np.floor(p / tolerance + 0.5) + 0.0
    table = np.concatenate([p, *(np.asarray(x, dtype=np.float64) + 0.0 for x in extra)], axis=1)
    n = len(table)
    shift = max(n - 1, 0).bit_length()
    # bucket = the hash's top (63 - shift) bits, packed above the row index: sorted, a bucket's rows ascend
    packed = ((_row_hash(table) >> np.uint64(shift + 1)).astype(np.int64) << shift) | np.arange(n, dtype=np.int64)
    packed.sort()
    row, bucket = packed & ((1 << shift) - 1), packed >> shift
    same_bucket = bucket[1:] == bucket[:-1]
    srt = np.take(table, row, axis=0)
    differ = np.any(srt[1:] != srt[:-1], axis=1)
    new = np.ones(n, dtype=bool)
    new[1:] = ~same_bucket
    rep = np.empty(n, dtype=np.int64)             # each row's set's first row
    rep[row] = row[np.flatnonzero(new)][np.cumsum(new) - 1]
    clash = same_bucket & differ                  # different rows with one hash (rare): sort those buckets
    if clash.any():
        run = np.cumsum(new) - 1
        bad = np.zeros(int(run[-1]) + 1, dtype=bool)
        bad[run[1:][clash]] = True
        sel = bad[run]
        rep[row[sel]] = _exact_sets(table, row[sel], run[sel])
    # sets numbered by their first row, so that a mesh without duplicates keeps its order
    is_first = np.zeros(n, dtype=bool)
    is_first[rep] = True
    return np.flatnonzero(is_first).astype(np.int64), (np.cumsum(is_first) - 1)[rep]
