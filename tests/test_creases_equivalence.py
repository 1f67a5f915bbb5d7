"""The faster crease split and weld change nothing: every output bit is what main gave before (abf34f3).

``tests/creases_before.py`` keeps the functions as they were (one sorted int64 edge key, union by
pointer jumping, a lexsort weld); each test runs both on the same input and compares every array
bit for bit (the normals as raw bytes, so even the sign of a zero counts): random triangle soups
(non-manifold edges, duplicate and degenerate faces, isolated vertices), welded grids with random
heights (quantised too, so that faces are exactly coplanar), icospheres with flipped, missing and
repeated faces, pinched vertices (two cones on one apex), fins of 3 to 8 faces on one edge, the
primitives, the example scenes' meshes and files; every crease angle of the brief and angles taken
from the mesh's own face pairs (ties, where the cheaper dots must hand over to einsum's).
"""

from __future__ import annotations

import glob
import math
from pathlib import Path

import creases_before as before
import numpy as np
import pytest

import shadelab as s
from shadelab import creases
from shadelab.mesh import DEGENERATE_RTOL
from shadelab.mesh_validate import normalize_rows
from shadelab.normals import cross_and_degenerate

ROOT = Path(__file__).resolve().parent.parent
ANGLES = (0.0, 1.0, 30.0, 89.9, 90.0, 179.0, 180.0)
WEIGHTINGS = ("mean", "area", "angle")


def same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def exact_angle(d: float) -> float:
    """The crease angle whose ``cos(radians(angle))`` is *d* exactly (or the nearest found): a tie."""
    a = math.degrees(math.acos(min(1.0, max(-1.0, d))))
    for _ in range(200):
        c = math.cos(math.radians(a))
        if c == d or not 0.0 < a < 180.0:
            break
        a = math.nextafter(a, 180.0 if c > d else 0.0)     # the cosine falls as the angle grows
    return min(180.0, max(0.0, a))


def tie_angles(m: s.Mesh, count: int = 4) -> list[float]:
    """Crease angles whose cosine is exactly einsum's dot of some of the mesh's adjacent face pairs."""
    cross, deg, _, _ = cross_and_degenerate(m.positions, m.indices, DEGENERATE_RTOL)
    unit = normalize_rows(cross)
    pairs = creases._edge_pairs(m.indices, deg)
    if not len(pairs.i):
        return []
    dots = np.einsum("ij,ij->i", unit[pairs.i // 3], unit[pairs.j // 3])
    pick = np.random.default_rng(len(dots)).choice(dots, size=min(count, len(dots)), replace=False)
    return [exact_angle(float(d)) for d in pick]


def assert_crease_split_unchanged(m: s.Mesh, angles=ANGLES, weightings=WEIGHTINGS, ties: bool = True) -> None:
    pos, idx = m.positions, m.indices
    cross, deg, e1, e2 = cross_and_degenerate(pos, idx, DEGENERATE_RTOL)
    unit = normalize_rows(cross)
    for angle in (*angles, *(tie_angles(m) if ties else ())):
        groups = creases.crease_groups(idx, unit, deg, angle)
        assert same_bits(groups, before.crease_groups(idx, unit, deg, angle)), angle
        for w in weightings:
            new = creases.creased_normals(pos, idx, cross, deg, e1, e2, w, angle)
            old = before.creased_normals(pos, idx, cross, deg, e1, e2, w, angle)
            for name, a, b in zip(("source", "indices", "normals"), new, old, strict=True):
                assert same_bits(a, b), (name, angle, w)
    # and through the Mesh method: every attribute of the split mesh (texcoords, colours carried along)
    for angle in angles:
        if angle >= 180.0:
            continue
        got = m.compute_vertex_normals(crease_angle=angle)
        src, faces, normals = before.creased_normals(pos, idx, cross, deg, e1, e2, "mean", angle)
        assert same_bits(got.indices, faces) and same_bits(got.normals, normals.astype(np.float32)), angle
        assert same_bits(got.positions, pos[src]), angle
        for attr in ("colors", "texcoords"):
            if getattr(m, attr) is not None:
                assert same_bits(getattr(got, attr), getattr(m, attr)[src]), (attr, angle)


def assert_weld_unchanged(m: s.Mesh, tolerances=(0.0, 1e-6, 1e-3, 0.1, 0.5)) -> None:
    extra = tuple(a for a in (m.texcoords, m.colors) if a is not None)
    for tol in tolerances:
        first, inverse = creases.weld_keys(m.positions, tol, extra)
        old_first, old_inverse = before.weld_keys(m.positions, tol, extra)
        assert same_bits(first, old_first) and same_bits(inverse, old_inverse), tol
        w = m.weld(tol)
        assert same_bits(w.positions, m.positions[old_first]), tol
        assert same_bits(w.indices, old_inverse[m.indices.astype(np.int64)].astype(np.uint32)), tol


# ----------------------------------------------------------------------------- mesh makers

def grid(rng, nx: int, ny: int, amp: float, quant: float | None = None) -> s.Mesh:
    x, y = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 1, ny))
    z = rng.normal(size=x.shape) * amp
    if quant:
        z = np.round(z / quant) * quant
    ids = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = ids[:-1, :-1].ravel(), ids[:-1, 1:].ravel(), ids[1:, :-1].ravel(), ids[1:, 1:].ravel()
    tri = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    uv = np.stack([x, y], -1).reshape(-1, 2)
    return s.Mesh(np.stack([x, y, z], -1).reshape(-1, 3), tri, texcoords=uv)


def soup(rng) -> s.Mesh:
    """Random faces over few vertices: non-manifold edges, duplicate faces, repeated indices, unused vertices."""
    nv = int(rng.integers(3, 24))
    idx = rng.integers(0, nv, size=(int(rng.integers(1, 70)), 3))
    pos = rng.normal(size=(nv + int(rng.integers(0, 4)), 3))
    colors = rng.random((len(pos), 4)).astype(np.float32)
    return s.Mesh(pos, idx, colors=colors)


def damaged_sphere(rng) -> s.Mesh:
    """An icosphere with some faces flipped, some removed (holes), a few repeated and degenerate ones added."""
    m = s.icosphere(int(rng.integers(0, 3)))
    idx = m.indices.astype(np.int64)
    f = rng.random(len(idx))
    idx[f < 0.1] = idx[f < 0.1][:, [0, 2, 1]]
    idx = idx[f > 0.06]
    mid = len(m.positions)
    pos = np.concatenate([m.positions, (m.positions[:1] + m.positions[1:2]) / 2])     # collinear with 0 and 1
    idx = np.concatenate([idx, idx[:2], [[0, 0, 1], [2, 3, 2], [0, mid, 1]]])
    return s.Mesh(pos, idx)


def pinched(k: int, gap: bool = False) -> s.Mesh:
    """Two cones of k faces sharing only their apex (vertex 0): a vertex of two fans, each closed or open."""
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    ring = np.stack([np.cos(t), np.sin(t), np.ones(k)], 1)
    pos = np.concatenate([[[0, 0, 0]], ring, ring * [1, 1, -1], [[3, 3, 3]]])        # + an isolated vertex
    top = [[0, 1 + i, 1 + (i + 1) % k] for i in range(k - int(gap))]
    bottom = [[0, 1 + k + (i + 1) % k, 1 + k + i] for i in range(k)]
    return s.Mesh(pos, top + bottom)


def fins(rng, count: int) -> s.Mesh:
    """count faces on the edge (0, 1), either winding, plus a duplicate: a non-manifold edge."""
    pos = np.concatenate([[[0, 0, 0], [1, 0, 0]], rng.normal(size=(count, 3))])
    idx = [[0, 1, 2 + i] if i % 2 else [1, 0, 2 + i] for i in range(count)] + [[0, 1, 2]]
    return s.Mesh(pos, idx)


def cylinder() -> s.Mesh:
    trimesh = pytest.importorskip("trimesh")
    return s.Mesh.from_trimesh(trimesh.creation.cylinder(radius=1.0, height=2.0, sections=24))


# ----------------------------------------------------------------------------- the crease split

@pytest.mark.parametrize("seed", range(12))
def test_random_soups_split_exactly_as_before(seed):
    rng = np.random.default_rng(seed)
    for _ in range(3):
        assert_crease_split_unchanged(soup(rng))


@pytest.mark.parametrize("seed", range(6))
def test_grids_with_random_heights_split_exactly_as_before(seed):
    rng = np.random.default_rng(100 + seed)
    for amp, quant in ((0.0, None), (0.02, None), (0.3, None), (3.0, None), (0.4, 0.2)):
        assert_crease_split_unchanged(grid(rng, int(rng.integers(2, 11)), int(rng.integers(2, 11)), amp, quant))


@pytest.mark.parametrize("seed", range(6))
def test_damaged_spheres_split_exactly_as_before(seed):
    assert_crease_split_unchanged(damaged_sphere(np.random.default_rng(200 + seed)))


@pytest.mark.parametrize("k", [3, 5, 8])
@pytest.mark.parametrize("gap", [False, True])
def test_pinched_vertices_split_exactly_as_before(k, gap):
    assert_crease_split_unchanged(pinched(k, gap))


@pytest.mark.parametrize("count", [3, 4, 8])
def test_non_manifold_fins_split_exactly_as_before(count):
    assert_crease_split_unchanged(fins(np.random.default_rng(count), count))


def test_primitives_split_exactly_as_before():
    for m in (s.icosphere(3), s.torus(), s.cube(), s.cube().without("normal", "texcoord").weld(), s.uv_sphere(),
              s.plane(), s.color_cube(), cylinder()):
        assert_crease_split_unchanged(m)


def test_the_example_scenes_meshes_and_files_split_and_weld_exactly_as_before():
    meshes = [draw[0] for f in sorted(glob.glob(str(ROOT / "examples" / "*.toml"))) for draw in s.Scene.load(f).draws()]
    meshes += [s.Mesh.load(ROOT / "examples" / "assets" / name) for name in ("part.stl", "pair.obj")]
    assert len(meshes) >= 14
    for m in meshes:
        assert_crease_split_unchanged(m, weightings=("mean", "angle"))
        assert_weld_unchanged(m)
        assert_crease_split_unchanged(m.weld(), weightings=("angle",))


def test_a_large_sphere_takes_the_shortcut_and_gives_the_same_bits():
    # icosphere(5): 20,480 faces; nothing split at 30 degrees (found without building groups), all at 0
    assert_crease_split_unchanged(s.icosphere(5), angles=(0.0, 30.0), weightings=("mean",), ties=False)


def test_a_fan_too_long_to_walk_is_left_to_the_general_path_with_the_same_bits(monkeypatch):
    # a disc of 5000 faces round one vertex: more corners than _MAX_WALK steps; and every sphere vertex, at 2
    t = np.linspace(0, 2 * np.pi, 5000, endpoint=False)
    disc = s.Mesh(np.concatenate([[[0, 0, 0]], np.stack([np.cos(t), np.sin(t), 0 * t], 1)]),
                  [[0, 1 + i, 1 + (i + 1) % 5000] for i in range(5000)])
    assert_crease_split_unchanged(disc, angles=(0.0, 30.0), weightings=("mean",), ties=False)
    monkeypatch.setattr(creases, "_MAX_WALK", 2)
    assert_crease_split_unchanged(s.icosphere(2), angles=(0.0, 30.0), weightings=("mean",), ties=False)


def test_the_one_fan_test_says_which_meshes_have_nothing_to_split():
    # expected by construction: closed spheres and open grids have one fan per vertex, a pinched apex two
    def one_fan(m):
        cross, deg, _, _ = cross_and_degenerate(m.positions, m.indices, DEGENERATE_RTOL)
        return creases._one_fan_per_vertex(m.indices, deg, creases._edge_pairs(m.indices, deg))
    assert one_fan(s.icosphere(2)) and one_fan(s.torus()) and one_fan(grid(np.random.default_rng(0), 5, 4, 0.0))
    assert not one_fan(pinched(5)) and not one_fan(pinched(5, gap=True))
    for gap in (False, True):       # every edge smooth at 179 degrees, yet the apex gets one copy per cone
        assert pinched(5, gap).compute_vertex_normals(crease_angle=179).n_vertices == pinched(5, gap).n_vertices + 1
    flipped = s.icosphere(1)
    flipped = s.Mesh(flipped.positions, np.concatenate([flipped.indices[:1, [0, 2, 1]], flipped.indices[1:]]))
    assert not one_fan(flipped)                     # inconsistent winding: left to the general path
    assert not one_fan(fins(np.random.default_rng(0), 3))
    # a bowtie of two open fans in one plane: smooth everywhere, still two groups at the shared vertex
    bowtie = s.Mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]], [[0, 1, 2], [0, 3, 4]])
    assert not one_fan(bowtie)
    assert bowtie.compute_vertex_normals(crease_angle=179).n_vertices == 6


def test_pairs_exactly_at_the_limit_are_decided_by_einsums_dot():
    # random unit normals; each crease angle puts cos(angle) exactly on one pair's einsum dot (smooth: >=)
    # or one float above it (sharp).  The cheaper dots (float32, then float64 columns summed in another
    # order) are off by an ulp on about a third of these: only einsum's own dot gives einsum's outcome.
    rng = np.random.default_rng(11)
    unit = normalize_rows(rng.normal(size=(400, 3)))
    i, j = np.arange(0, 400, 2) * 3, np.arange(1, 400, 2) * 3
    none = np.zeros(0, dtype=np.int64)
    pairs = creases._EdgePairs(i, j, i + 1, j + 1, np.zeros(len(i), dtype=bool), none, False)
    dots = np.einsum("ij,ij->i", unit[i // 3], unit[j // 3])
    hits = 0
    for k in range(len(i)):
        angle = exact_angle(float(dots[k]))
        limit = math.cos(math.radians(angle))
        hits += limit == dots[k]
        for a in (angle, math.nextafter(angle, 0.0)):          # at the tie, and a hair sharper
            want = dots >= math.cos(math.radians(a))            # the rule as main wrote it
            assert np.array_equal(creases._smooth_pairs(unit, pairs, a), want), (k, a)
    assert hits >= len(i) // 4        # many ties are exact (near 90 degrees the cosine's float steps are finer)


# ----------------------------------------------------------------------------- weld

@pytest.mark.parametrize("seed", range(6))
def test_random_welds_merge_exactly_as_before(seed):
    rng = np.random.default_rng(300 + seed)
    m = s.icosphere(int(rng.integers(0, 4)))
    flat = m.flat().without("normal")
    # near-duplicates, -0.0 against 0.0, a seam in the texcoords and colours
    pos = flat.positions + rng.choice([0.0, 1e-7, -1e-7], size=flat.positions.shape).astype(np.float32)
    pos[rng.random(len(pos)) < 0.1] *= 0.0
    pos[rng.random(len(pos)) < 0.05] = -0.0
    uv = np.round(rng.random((len(pos), 2)) * 2).astype(np.float32) / 2
    col = np.round(rng.random((len(pos), 4))).astype(np.float32)
    for mesh in (s.Mesh(pos, flat.indices), s.Mesh(pos, flat.indices, texcoords=uv, colors=col)):
        assert_weld_unchanged(mesh)


def test_weld_with_a_colliding_hash_still_merges_exactly(monkeypatch):
    # every row in a handful of hash buckets: the buckets holding different rows are sorted by value
    rng = np.random.default_rng(7)
    flat = s.icosphere(2).flat().without("normal")
    m = s.Mesh(flat.positions, flat.indices, colors=np.round(rng.random((flat.n_vertices, 4))).astype(np.float32))
    real = creases._row_hash
    monkeypatch.setattr(creases, "_row_hash", lambda table: real(table) % np.uint64(5))
    assert_weld_unchanged(m)
    monkeypatch.setattr(creases, "_row_hash", lambda table: np.zeros(len(table), dtype=np.uint64))
    assert_weld_unchanged(m)
    assert m.weld().n_vertices < m.n_vertices
