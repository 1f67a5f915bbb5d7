"""Primitive meshes: the course's colour cube, cube, spheres, plane and torus.

Every primitive is centred on the origin, winds its triangles
counter-clockwise seen from outside and carries outward unit normals
(``docs/CONVENTIONS.md``); smooth primitives use the exact analytic normal
(computed in float64, stored float32), not one averaged from faces.  +Y is
up.  Texture coordinates ``(u, v)`` have ``v`` up (``v = 0`` at the bottom of
the image, the OpenGL/OBJ convention) and ``u`` increasing to the right seen
from outside, so textures are not mirrored.
"""

from __future__ import annotations

import math
import operator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import is_number, not_a_number, show
from .errors import InvalidArgumentError, LimitExceededError
from .mesh import Mesh

__all__ = [
    "XNA_COLORS",
    "color_cube",
    "cube",
    "uv_sphere",
    "icosphere",
    "plane",
    "torus",
    "MAX_PRIMITIVE_VERTICES",
]

#: The most vertices ``plane``, ``uv_sphere`` and ``torus`` build (2**24, a 4096 x 4096 grid): their
#: float64 construction arrays are then about 2 GB; beyond it NumPy's ``MemoryError`` (or the
#: system's out-of-memory killer) answered, not an error naming the counts.
MAX_PRIMITIVE_VERTICES = 2**24

#: The XNA ``Color`` values the colour cube uses, as bytes (XNA's ``Color.Green``
#: is (0, 128, 0), not (0, 255, 0)).
XNA_COLORS: dict[str, tuple[int, int, int, int]] = {
    "White": (255, 255, 255, 255),
    "Black": (0, 0, 0, 255),
    "Red": (255, 0, 0, 255),
    "Green": (0, 128, 0, 255),
    "Blue": (0, 0, 255, 255),
    "Yellow": (255, 255, 0, 255),
    "Cyan": (0, 255, 255, 255),
    "Magenta": (255, 0, 255, 255),
}


# --------------------------------------------------------------------------
# parameter validation
# --------------------------------------------------------------------------

def _int(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    want = f"an integer >= {lo}" if hi is None else f"an integer in [{lo}, {hi}]"
    if isinstance(value, bool):
        raise InvalidArgumentError(f"{name}: expected {want}, got {show(value)}")
    try:
        v = operator.index(value)
    except TypeError:
        raise InvalidArgumentError(f"{name}: expected {want}, got {show(value)}") from None
    if v < lo or (hi is not None and v > hi):
        raise InvalidArgumentError(f"{name}: expected {want}, got {v}")
    return v


def _vertex_budget(names: str, call: str, n: int) -> None:
    if n > MAX_PRIMITIVE_VERTICES:
        raise LimitExceededError(f"{names}: {call} has {n} vertices; at most "
                                 f"MAX_PRIMITIVE_VERTICES={MAX_PRIMITIVE_VERTICES}")


def _positive(name: str, value: Any) -> float:
    if not is_number(value):
        raise not_a_number(name, "a finite number > 0", value)
    v = float(value)  # type: ignore[arg-type]
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidArgumentError(f"{name}: expected a finite number > 0, got {v}")
    return v


def _grid_indices(rows: int, cols: int, row_len: int, first: int = 0) -> NDArray[np.int64]:
    """Two CCW triangles per cell of a vertex grid.

    Vertex ``(r, c)`` has index ``first + r * row_len + c``.  Seen from the
    front, column ``c`` grows to the right and row ``r`` grows *upwards*, so
    the cell's corners are BL ``(r, c)``, BR ``(r, c+1)``, TR ``(r+1, c+1)``,
    TL ``(r+1, c)`` and its triangles ``(BL, BR, TR)`` and ``(BL, TR, TL)``.
    """
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    bl = first + r * row_len + c
    br = bl + 1
    tl = bl + row_len
    tr = tl + 1
    return np.stack([np.stack([bl, br, tr], -1), np.stack([bl, tr, tl], -1)], axis=2).reshape(-1, 3)


# --------------------------------------------------------------------------
# the colour cube
# --------------------------------------------------------------------------

def color_cube() -> Mesh:
    """The course's colour cube: 8 shared vertices at (+-1, +-1, +-1), no normals.

    Vertices and colours exactly as the XNA demo (``VertexPositionColor``):

    ===  ===============  =========  ===========================
    #    position         colour     RGBA (XNA bytes / 255)
    ===  ===============  =========  ===========================
    0    (-1, -1,  1)     White      (1, 1, 1, 1)
    1    (-1,  1,  1)     Black      (0, 0, 0, 1)
    2    ( 1,  1,  1)     Red        (1, 0, 0, 1)
    3    ( 1, -1,  1)     Green      (0, 128/255, 0, 1)
    4    (-1, -1, -1)     Blue       (0, 0, 1, 1)
    5    (-1,  1, -1)     Yellow     (1, 1, 0, 1)
    6    ( 1,  1, -1)     Cyan       (0, 1, 1, 1)
    7    ( 1, -1, -1)     Magenta    (1, 0, 1, 1)
    ===  ===============  =========  ===========================

    12 triangles, counter-clockwise seen from outside.  Each face is split
    along the diagonal that joins its two "even" corners (0, 2, 5, 7: an even
    number of negative coordinates), so every corner lies in the same number
    of triangles of each of its three faces.  The course's mean vertex normal
    (:meth:`Mesh.compute_vertex_normals`) of corner ``p`` is therefore exactly
    ``p / sqrt(3)``, as for the ideal cube.

    Returns
    -------
    Mesh
        The mesh named ``"color_cube"``: 8 vertices with colours, 12 triangles, no normals.
    """
    positions = [
        (-1.0, -1.0, 1.0),
        (-1.0, 1.0, 1.0),
        (1.0, 1.0, 1.0),
        (1.0, -1.0, 1.0),
        (-1.0, -1.0, -1.0),
        (-1.0, 1.0, -1.0),
        (1.0, 1.0, -1.0),
        (1.0, -1.0, -1.0),
    ]
    names = ["White", "Black", "Red", "Green", "Blue", "Yellow", "Cyan", "Magenta"]
    colors = np.array([XNA_COLORS[n] for n in names], np.float64) / 255.0
    indices = [
        (0, 3, 2), (0, 2, 1),  # +Z
        (5, 6, 7), (5, 7, 4),  # -Z
        (7, 6, 2), (7, 2, 3),  # +X
        (0, 1, 5), (0, 5, 4),  # -X
        (2, 6, 5), (2, 5, 1),  # +Y
        (7, 3, 0), (7, 0, 4),  # -Y
    ]
    return Mesh(positions, indices, colors=colors, name="color_cube")


# --------------------------------------------------------------------------
# cube and plane
# --------------------------------------------------------------------------

# (normal, right, up) of each face seen from outside: right x up = normal.
_CUBE_FACES = [
    ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    ((0, 1, 0), (1, 0, 0), (0, 0, -1)),
    ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    ((0, 0, -1), (-1, 0, 0), (0, 1, 0)),
]


def cube(size: float = 2.0) -> Mesh:
    """An axis-aligned cube of edge *size* with flat faces.

    24 vertices (4 per face, in the face order +X, -X, +Y, -Y, +Z, -Z), each
    with its face's outward normal; uv ``(0, 0) .. (1, 1)`` per face, ``u``
    to the right and ``v`` up seen from outside (the side faces' up is +Y,
    the top's is -Z, the bottom's +Z); 12 CCW triangles.

    Parameters
    ----------
    size : float, optional
        The edge length, finite and > 0.

    Returns
    -------
    Mesh
        The mesh named ``"cube"`` (24 vertices with normals and uv, 12 triangles).

    Raises
    ------
    InvalidArgumentError
        If *size* is not a finite number > 0.
    """
    h = _positive("size", size) / 2.0
    corners = np.array([(-1, -1), (1, -1), (1, 1), (-1, 1)], np.float64)  # BL BR TR TL
    uv = (corners + 1.0) / 2.0
    pos, nrm, tex, idx = [], [], [], []
    for f, (n, right, up) in enumerate(_CUBE_FACES):
        n_, r_, u_ = (np.array(v, np.float64) for v in (n, right, up))
        pos.append(h * (n_ + corners[:, :1] * r_ + corners[:, 1:] * u_))
        nrm.append(np.tile(n_, (4, 1)))
        tex.append(uv)
        b = 4 * f
        idx += [(b, b + 1, b + 2), (b, b + 2, b + 3)]
    return Mesh(np.concatenate(pos), idx, normals=np.concatenate(nrm), texcoords=np.concatenate(tex), name="cube")


def plane(size: float = 2.0, segments: int = 1) -> Mesh:
    """A square in the XY plane (z = 0) facing +Z, towards the default camera.

    It spans ``[-size/2, size/2]`` in x and y, split into ``segments x
    segments`` cells of two CCW triangles: ``(segments + 1)**2`` vertices,
    ``2 * segments**2`` triangles, normals ``(0, 0, 1)``, uv
    ``((x + size/2) / size, (y + size/2) / size)``.

    Parameters
    ----------
    size : float, optional
        The edge length, finite and > 0.
    segments : int, optional
        The cells per side, >= 1.

    Returns
    -------
    Mesh
        The mesh named ``"plane"``, with normals and uv.

    Raises
    ------
    InvalidArgumentError
        If *size* is not a finite number > 0 or *segments* an integer >= 1.
    """
    s = _positive("size", size)
    n = _int("segments", segments, 1)
    _vertex_budget("segments", f"plane(segments={n})", (n + 1) ** 2)
    t = np.linspace(0.0, 1.0, n + 1)
    v, u = np.meshgrid(t, t, indexing="ij")  # row = y (up), column = x (right)
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    pos = np.zeros((uv.shape[0], 3))
    pos[:, :2] = (uv - 0.5) * s
    nrm = np.tile((0.0, 0.0, 1.0), (uv.shape[0], 1))
    return Mesh(pos, _grid_indices(n, n, n + 1), normals=nrm, texcoords=uv, name="plane")


# --------------------------------------------------------------------------
# spheres and torus
# --------------------------------------------------------------------------

def uv_sphere(stacks: int = 16, slices: int = 32, radius: float = 1.0) -> Mesh:
    """A latitude/longitude sphere around the Y axis with exact normals.

    Ring ``i`` (``i = 1 .. stacks-1``) sits at polar angle ``theta_i = pi * i /
    stacks`` from +Y and vertex ``j`` of a ring at longitude ``phi_j = 2 pi j
    / slices``::

        n = (sin(theta) cos(phi), cos(theta), -sin(theta) sin(phi)),  p = radius * n

    so ``normal = position / radius`` exactly (n is computed in float64).
    uv: ``u = j / slices`` (a duplicated seam column ``j = slices`` carries
    ``u = 1``), ``v = 1 - i / stacks``.

    The poles are triangle fans: each pole has one vertex per slice (at
    ``u = (j + 1/2) / slices``), so the first and last stack have exactly one
    non-degenerate triangle per slice; the stacks between have two.

    Counts: ``(stacks - 1) * (slices + 1) + 2 * slices`` vertices and
    ``2 * slices * (stacks - 1)`` triangles.

    The seam and pole vertices are split for the texture coordinates, so
    :meth:`Mesh.compute_vertex_normals` on this mesh would crease there; the
    analytic normals it comes with do not.

    Parameters
    ----------
    stacks : int, optional
        The rings from pole to pole, >= 2.
    slices : int, optional
        The segments around the Y axis, >= 3.
    radius : float, optional
        The radius, finite and > 0.

    Returns
    -------
    Mesh
        The mesh named ``"uv_sphere"``, with exact normals and uv.

    Raises
    ------
    InvalidArgumentError
        Unless ``stacks >= 2``, ``slices >= 3`` and *radius* is a finite number > 0.
    """
    st = _int("stacks", stacks, 2)
    sl = _int("slices", slices, 3)
    r = _positive("radius", radius)
    _vertex_budget("stacks, slices", f"uv_sphere(stacks={st}, slices={sl})", (st - 1) * (sl + 1) + 2 * sl)

    i = np.arange(1, st)
    j = np.arange(sl + 1)
    theta = np.pi * i / st
    phi = 2.0 * np.pi * (j % sl) / sl  # the seam column repeats j = 0 bit for bit
    ti, pj = np.meshgrid(theta, phi, indexing="ij")
    rings = np.stack(
        [np.sin(ti) * np.cos(pj), np.cos(ti), -np.sin(ti) * np.sin(pj)], axis=-1
    ).reshape(-1, 3)
    ring_uv = np.stack(
        np.broadcast_arrays(j[None, :] / sl, 1.0 - i[:, None] / st), axis=-1
    ).reshape(-1, 2).astype(np.float64)

    pole_u = (np.arange(sl) + 0.5) / sl
    top = np.tile((0.0, 1.0, 0.0), (sl, 1))
    bottom = np.tile((0.0, -1.0, 0.0), (sl, 1))
    unit = np.concatenate([top, rings, bottom])
    uv = np.concatenate(
        [np.stack([pole_u, np.ones(sl)], 1), ring_uv, np.stack([pole_u, np.zeros(sl)], 1)]
    )

    row = sl + 1
    first_ring = sl
    last_ring = sl + (st - 2) * row
    bottom0 = sl + (st - 1) * row
    js = np.arange(sl)
    # Seen from outside, phi grows to the right and theta downwards.
    top_fan = np.stack([first_ring + js, first_ring + js + 1, js], 1)
    bottom_fan = np.stack([bottom0 + js, last_ring + js + 1, last_ring + js], 1)
    # Between the fans: ring r is the top edge of a quad row, ring r + 1 its bottom edge.
    body: list[NDArray[np.int64]] = []
    if st > 2:
        r_, c_ = np.meshgrid(np.arange(st - 2), js, indexing="ij")
        tl = first_ring + r_ * row + c_
        tr = tl + 1
        bl = tl + row
        br = bl + 1
        body = [np.stack([np.stack([bl, br, tr], -1), np.stack([bl, tr, tl], -1)], axis=2).reshape(-1, 3)]
    indices = np.concatenate([top_fan, *body, bottom_fan])
    return Mesh(r * unit, indices, normals=unit, texcoords=uv, name="uv_sphere")


_PHI = (1.0 + math.sqrt(5.0)) / 2.0
_ICO_VERTICES = np.array(
    [
        (-1, _PHI, 0), (1, _PHI, 0), (-1, -_PHI, 0), (1, -_PHI, 0),
        (0, -1, _PHI), (0, 1, _PHI), (0, -1, -_PHI), (0, 1, -_PHI),
        (_PHI, 0, -1), (_PHI, 0, 1), (-_PHI, 0, -1), (-_PHI, 0, 1),
    ],
    np.float64,
)
_ICO_FACES = np.array(
    [
        (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
        (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
        (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
        (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
    ],
    np.int64,
)


def icosphere(subdivisions: int = 2, radius: float = 1.0) -> Mesh:
    """A geodesic sphere: an icosahedron split ``subdivisions`` times.

    Each step splits every triangle into four at its edge midpoints (shared
    between neighbours) and projects the new vertices onto the unit sphere:
    ``10 * 4**k + 2`` vertices, ``20 * 4**k`` triangles.  Normals are the
    exact unit positions (float64, stored float32); positions are ``radius``
    times them.  No texture coordinates (a seam would need split vertices).

    Parameters
    ----------
    subdivisions : int, optional
        How many times the icosahedron is split, 0 to 7.
    radius : float, optional
        The radius, finite and > 0.

    Returns
    -------
    Mesh
        The mesh named ``"icosphere"``, with exact normals and no uv.

    Raises
    ------
    InvalidArgumentError
        Unless *subdivisions* is an integer in [0, 7] and *radius* a finite number > 0.
    """
    k = _int("subdivisions", subdivisions, 0, 7)
    r = _positive("radius", radius)
    verts = _ICO_VERTICES / np.linalg.norm(_ICO_VERTICES, axis=1, keepdims=True)
    faces = _ICO_FACES.copy()
    # Orient every base face outwards (CCW seen from outside).
    cross = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    inward = np.einsum("ij,ij->i", cross, verts[faces].sum(axis=1)) < 0
    faces[inward] = faces[inward][:, [0, 2, 1]]
    for _ in range(k):
        edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mid = verts[unique].sum(axis=1)
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = (len(verts) + inverse.reshape(-1)).reshape(-1, 3)  # midpoints of (ab, bc, ca)
        a, b, c = faces.T
        ab, bc, ca = m.T
        faces = np.stack(
            [
                np.stack([a, ab, ca], 1),
                np.stack([b, bc, ab], 1),
                np.stack([c, ca, bc], 1),
                np.stack([ab, bc, ca], 1),
            ],
            axis=1,
        ).reshape(-1, 3)
        verts = np.concatenate([verts, mid])
    return Mesh(r * verts, faces, normals=verts, name="icosphere")


def torus(
    major_radius: float = 1.0,
    minor_radius: float = 0.3,
    major_segments: int = 32,
    minor_segments: int = 16,
) -> Mesh:
    """A ring torus around the Y axis (lying in the XZ plane) with exact normals.

    With ``phi`` the angle around the Y axis and ``psi`` the angle around
    the tube (``psi = 0`` on the outer equator, ``pi/2`` on top)::

        d = (cos(phi), 0, -sin(phi))
        n = cos(psi) * d + sin(psi) * (0, 1, 0)
        p = major_radius * d + minor_radius * n

    ``phi_j = 2 pi j / major_segments``, ``psi_i = 2 pi i / minor_segments``;
    seams are duplicated, giving ``(major_segments + 1) * (minor_segments +
    1)`` vertices and ``2 * major_segments * minor_segments`` triangles; uv
    ``(j / major_segments, i / minor_segments)``.

    Parameters
    ----------
    major_radius : float, optional
        The distance from the Y axis to the centre of the tube.
    minor_radius : float, optional
        The tube's radius, > 0 and < ``major_radius``.
    major_segments : int, optional
        The segments around the Y axis, >= 3.
    minor_segments : int, optional
        The segments around the tube, >= 3.

    Returns
    -------
    Mesh
        The mesh named ``"torus"``, with exact normals and uv.

    Raises
    ------
    InvalidArgumentError
        Unless ``0 < minor_radius < major_radius`` (finite) and both segment
        counts are integers >= 3.
    """
    big = _positive("major_radius", major_radius)
    small = _positive("minor_radius", minor_radius)
    if small >= big:
        raise InvalidArgumentError(
            f"minor_radius: expected less than major_radius ({big}) for a ring torus, got {small}"
        )
    nj = _int("major_segments", major_segments, 3)
    ni = _int("minor_segments", minor_segments, 3)
    _vertex_budget("major_segments, minor_segments", f"torus(major_segments={nj}, minor_segments={ni})",
                   (nj + 1) * (ni + 1))
    i = np.arange(ni + 1)
    j = np.arange(nj + 1)
    psi = 2.0 * np.pi * (i % ni) / ni
    phi = 2.0 * np.pi * (j % nj) / nj
    ps, ph = np.meshgrid(psi, phi, indexing="ij")  # row = psi (up), column = phi (right)
    d = np.stack([np.cos(ph), np.zeros_like(ph), -np.sin(ph)], axis=-1)
    n = np.cos(ps)[..., None] * d + np.sin(ps)[..., None] * np.array([0.0, 1.0, 0.0])
    p = big * d + small * n
    uv = np.stack(np.broadcast_arrays(j[None, :] / nj, i[:, None] / ni), axis=-1)
    return Mesh(
        p.reshape(-1, 3),
        _grid_indices(ni, nj, nj + 1),
        normals=n.reshape(-1, 3),
        texcoords=uv.reshape(-1, 2).astype(np.float64),
        name="torus",
    )
