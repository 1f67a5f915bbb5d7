"""Tests of shadelab.mesh and shadelab.primitives (pure numpy, no GL)."""

from __future__ import annotations

import math
import re
import sys

import numpy as np
import pytest

from shadelab import primitives as prim
from shadelab.errors import InvalidArgumentError, InvalidMeshError
from shadelab.mesh import DEGENERATE_RTOL, Mesh

SQRT3 = math.sqrt(3.0)
TRI = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]


def cube8() -> np.ndarray:
    """Eight corners at (+-1, +-1, +-1) in the course's order."""
    return np.array(
        [(-1, -1, 1), (-1, 1, 1), (1, 1, 1), (1, -1, 1), (-1, -1, -1), (-1, 1, -1), (1, 1, -1), (1, -1, -1)],
        np.float64,
    )


def face_data(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Independent float64 face normals (from the winding) and face centroids."""
    p = mesh.positions.astype(np.float64)[mesh.indices.astype(np.int64)]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True), p.mean(axis=1)


def signed_volume(mesh: Mesh) -> float:
    p = mesh.positions.astype(np.float64)[mesh.indices.astype(np.int64)]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


# ==========================================================================
# validation
# ==========================================================================

@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(positions=np.zeros((5, 2))), r"positions: expected shape \(N, 3\), got \(5, 2\)"),
        (dict(positions=np.zeros(9)), r"positions: expected shape \(N, 3\), got \(9,\)"),
        (dict(positions=np.zeros((2, 3, 3))), r"positions: expected shape \(N, 3\), got \(2, 3, 3\)"),
        (dict(positions=np.zeros((5, 3))), r"positions: with indices=None .* multiple of 3, got 5"),
        (dict(positions=[[0, 0, 0], [1, 0]]), r"positions: could not convert to an array"),
        (dict(positions=[["a", "b", "c"]] * 3), r"positions: expected real numbers, got <U1"),
        (dict(positions=np.ones((3, 3), complex)), r"positions: expected real numbers, got complex"),
    ],
)
def test_positions_errors(kwargs, message):
    with pytest.raises(InvalidMeshError, match=message):
        Mesh(**kwargs)


def test_nonfinite_positions_count_and_first_row():
    p = np.zeros((6, 3))
    p[3, 1] = np.nan
    p[4, 0] = np.inf
    with pytest.raises(InvalidMeshError, match=re.escape("positions: 2 non-finite values (first at row 3)")):
        Mesh(p)


def test_float32_overflow_is_reported_not_turned_into_inf():
    p = np.zeros((3, 3))
    p[2, 2] = 1e39  # finite in float64, inf in float32
    with pytest.raises(InvalidMeshError, match=r"positions: 1 values exceed the float32 range .*first at row 2"):
        Mesh(p)


@pytest.mark.parametrize("attr, width", [("normals", 3), ("colors", 4), ("texcoords", 2)])
def test_nonfinite_attributes_rejected(attr, width):
    a = np.zeros((8, width))
    a[5, 0] = np.nan
    with pytest.raises(InvalidMeshError, match=re.escape(f"{attr}: 1 non-finite values (first at row 5)")):
        Mesh(cube8(), [0, 1, 2], **{attr: a})


def test_normals_row_mismatch():
    with pytest.raises(InvalidMeshError, match="normals: expected 8 rows to match positions, got 7"):
        Mesh(cube8(), [0, 1, 2], normals=np.zeros((7, 3)))


@pytest.mark.parametrize(
    "attr, value, message",
    [
        ("normals", np.zeros((8, 2)), r"normals: expected shape \(N, 3\), got \(8, 2\)"),
        ("colors", np.zeros((8, 5)), r"colors: expected shape \(N, 3\) or \(N, 4\), got \(8, 5\)"),
        ("colors", np.zeros((7, 4)), r"colors: expected 8 rows to match positions, got 7"),
        ("texcoords", np.zeros((8, 3)), r"texcoords: expected shape \(N, 2\), got \(8, 3\)"),
        ("texcoords", np.zeros((9, 2)), r"texcoords: expected 8 rows to match positions, got 9"),
    ],
)
def test_attribute_shape_errors(attr, value, message):
    with pytest.raises(InvalidMeshError, match=message):
        Mesh(cube8(), [0, 1, 2], **{attr: value})


@pytest.mark.parametrize(
    "indices, message",
    [
        ([0, 1, 2, 3, 4, 5, 6], r"indices: flat index count 7 is not a multiple of 3"),
        ([[0, 1, 2], [1, 2, 3], [4, 9, 5]], re.escape("indices: value 9 out of range [0, 8) at triangle 2")),
        ([[-1, 1, 2]], r"indices: negative value -1 at triangle 0"),
        (np.array([[0.0, 1.0, 2.0]]), r"indices: expected integers, got float64"),
        (np.array([[True, False, True]]), r"indices: expected integers, got bool"),
        (np.zeros((4, 2), int), r"indices: expected shape \(M, 3\) or \(3M,\), got \(4, 2\)"),
        # would wrap to valid uint32 values if cast before checking:
        (np.array([[0, 1, 2**32]], np.int64), re.escape("indices: value 4294967296 out of range [0, 8) at triangle 0")),
        (np.array([[0, 1, -(2**32) + 1]], np.int64), r"indices: negative value -4294967295 at triangle 0"),
        (np.array([[0, 1, 2**63 + 5]], np.uint64), re.escape("out of range [0, 8) at triangle 0")),
        ([[0, 1, 2], [8, 8, 8]], re.escape("indices: value 8 out of range [0, 8) at triangle 1 (3 out-of-range")),
    ],
)
def test_index_errors(indices, message):
    with pytest.raises(InvalidMeshError, match=message):
        Mesh(cube8(), indices)


def test_errors_are_value_errors_too():
    with pytest.raises(ValueError):
        Mesh(np.zeros((5, 2)))


def test_name_must_be_str():
    with pytest.raises(InvalidArgumentError, match="name: expected a str or None, got int"):
        Mesh(TRI, name=3)


# ==========================================================================
# conversions and immutability
# ==========================================================================

def test_float64_and_noncontiguous_inputs_become_float32_c_contiguous_readonly():
    wide = np.arange(8 * 6, dtype=np.float64).reshape(8, 6)
    positions = wide[:, ::2]  # non-contiguous float64 view
    assert not positions.flags.c_contiguous
    normals = np.asfortranarray(np.tile([0.0, 0.0, 1.0], (8, 1)))
    texcoords = wide[:, 1::3]
    m = Mesh(positions, [0, 1, 2, 3, 4, 5], normals=normals, texcoords=texcoords, colors=np.ones((8, 3)))
    for arr in (m.positions, m.normals, m.colors, m.texcoords):
        assert arr.dtype == np.float32
        assert arr.flags.c_contiguous
        assert not arr.flags.writeable
    np.testing.assert_array_equal(m.positions, positions.astype(np.float32))
    np.testing.assert_array_equal(m.texcoords, texcoords.astype(np.float32))
    assert m.indices.dtype == np.uint32 and m.indices.flags.c_contiguous and not m.indices.flags.writeable
    with pytest.raises(ValueError):
        m.positions[0, 0] = 5.0
    with pytest.raises(ValueError):
        m.indices[0, 0] = 1


def test_stored_arrays_are_copies_and_input_untouched():
    p = np.array(TRI, np.float32)
    idx = np.array([[0, 1, 2]], np.uint32)
    m = Mesh(p, idx)
    assert p.flags.writeable and idx.flags.writeable  # caller's arrays not frozen
    p[0, 0] = 9.0
    idx[0, 0] = 2
    assert m.positions[0, 0] == 0.0 and m.indices[0, 0] == 0


def test_mesh_is_weak_referenceable_and_closed_to_new_attributes():
    import weakref

    m = Mesh(TRI)
    assert weakref.ref(m)() is m  # the renderer caches GL buffers per mesh, weakly
    with pytest.raises(AttributeError):
        m.extra = 1


def test_int64_indices_and_lists_accepted():
    idx64 = np.array([[0, 1, 2], [0, 2, 3]], np.int64)
    m = Mesh(cube8().tolist(), idx64)
    assert m.indices.dtype == np.uint32
    np.testing.assert_array_equal(m.indices, idx64)
    flat = Mesh(cube8(), [0, 1, 2, 0, 2, 3])
    np.testing.assert_array_equal(flat.indices, idx64)
    for dtype in (np.int8, np.uint16, np.int32, np.uint64):
        np.testing.assert_array_equal(Mesh(cube8(), idx64.astype(dtype)).indices, idx64)


def test_triangle_list_without_indices():
    m = Mesh(np.zeros((6, 3)))
    np.testing.assert_array_equal(m.indices, [[0, 1, 2], [3, 4, 5]])
    assert m.n_vertices == 6 and m.n_triangles == 2


def test_colors_rgb_gets_alpha_uint8_scaled_single_colour_broadcast():
    m = Mesh(TRI, colors=[[1, 0, 0], [0, 1, 0], [0, 0, 0.5]])
    np.testing.assert_array_equal(m.colors[:, 3], [1, 1, 1])
    assert m.colors.shape == (3, 4)
    b = Mesh(TRI, colors=np.array([[255, 0, 0, 255], [0, 128, 0, 255], [0, 0, 255, 0]], np.uint8))
    np.testing.assert_allclose(b.colors[1], [0, 128 / 255, 0, 1], rtol=0, atol=1e-7)
    s = Mesh(TRI, colors=(0.25, 0.5, 0.75))
    np.testing.assert_array_equal(s.colors, np.tile([0.25, 0.5, 0.75, 1.0], (3, 1)))


def test_properties_and_repr():
    m = Mesh(cube8(), [[0, 1, 2]], normals=np.ones((8, 3)), colors=np.ones((8, 4)), name="box")
    assert m.attributes == ("position", "normal", "color")
    assert m.has_normals and m.has_colors and not m.has_texcoords
    lo, hi = m.bounds
    np.testing.assert_array_equal(lo, [-1, -1, -1])
    np.testing.assert_array_equal(hi, [1, 1, 1])
    assert repr(m) == "Mesh('box', n_vertices=8, n_triangles=1, attributes=('position', 'normal', 'color'))"
    assert Mesh(TRI).attributes == ("position",)


def test_empty_mesh_allowed():
    for m in (Mesh(np.zeros((0, 3))), Mesh([], []), Mesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64))):
        assert m.n_vertices == 0 and m.n_triangles == 0
        assert m.positions.shape == (0, 3) and m.indices.shape == (0, 3)
        assert m.face_normals().shape == (0, 3)
        assert m.compute_vertex_normals().normals.shape == (0, 3)
        assert m.flat().n_vertices == 0
        np.testing.assert_array_equal(m.bounds[0], [0, 0, 0])
    with pytest.raises(InvalidMeshError, match=re.escape("out of range [0, 0)")):
        Mesh(np.zeros((0, 3)), [0, 0, 0])


# ==========================================================================
# colour cube
# ==========================================================================

def test_color_cube_exact_data():
    m = prim.color_cube()
    np.testing.assert_array_equal(m.positions, cube8().astype(np.float32))
    g = np.float32(128 / 255)
    expected = np.array(
        [
            (1, 1, 1, 1),  # White
            (0, 0, 0, 1),  # Black
            (1, 0, 0, 1),  # Red
            (0, g, 0, 1),  # Green (XNA: 0, 128, 0)
            (0, 0, 1, 1),  # Blue
            (1, 1, 0, 1),  # Yellow
            (0, 1, 1, 1),  # Cyan
            (1, 0, 1, 1),  # Magenta
        ],
        np.float32,
    )
    np.testing.assert_array_equal(m.colors, expected)
    assert m.n_triangles == 12 and not m.has_normals and not m.has_texcoords
    # every face of the cube is covered by exactly two triangles
    n, _ = face_data(m)
    axes = [tuple(np.rint(v).astype(int)) for v in n]
    assert sorted(set(axes)) == sorted(
        [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    )
    assert all(axes.count(a) == 2 for a in set(axes))
    np.testing.assert_allclose(np.abs(n).max(axis=1), 1.0)


def test_color_cube_mean_vertex_normals_are_corner_diagonals():
    m = prim.color_cube().compute_vertex_normals("mean")
    # by hand: each corner touches the three faces with normals (sx,0,0),(0,sy,0),(0,0,sz)
    # equally often, so v_n = normalize((sx, sy, sz)) = (+-1, +-1, +-1) / sqrt(3)
    expected = np.array(
        [(-1, -1, 1), (-1, 1, 1), (1, 1, 1), (1, -1, 1), (-1, -1, -1), (-1, 1, -1), (1, 1, -1), (1, -1, -1)]
    ) / SQRT3
    np.testing.assert_allclose(m.normals, expected, atol=1e-7)
    np.testing.assert_allclose(prim.color_cube().compute_vertex_normals("angle").normals, expected, atol=1e-7)


# ==========================================================================
# primitives: orientation, normals, counts, parameters
# ==========================================================================

CONVEX = {
    "color_cube": prim.color_cube,
    "cube": prim.cube,
    "cube_small": lambda: prim.cube(0.5),
    "uv_sphere": prim.uv_sphere,
    "uv_sphere_min": lambda: prim.uv_sphere(2, 3),
    "uv_sphere_odd": lambda: prim.uv_sphere(5, 7, radius=2.5),
    "icosphere0": lambda: prim.icosphere(0),
    "icosphere3": lambda: prim.icosphere(3, radius=0.5),
}
ALL = {**CONVEX, "plane": lambda: prim.plane(3.0, 4), "torus": prim.torus, "torus2": lambda: prim.torus(2.0, 0.5, 9, 5)}


@pytest.mark.parametrize("name", list(CONVEX))
def test_convex_primitives_wind_ccw_outward(name):
    m = CONVEX[name]()
    assert not m.degenerate_faces().any()
    n, c = face_data(m)
    assert (np.einsum("ij,ij->i", n, c) > 0).all()  # winding normal points away from the centre
    assert signed_volume(m) > 0
    np.testing.assert_allclose(m.face_normals(), n, atol=1e-12)


@pytest.mark.parametrize("name", [k for k in ALL if k != "color_cube"])
def test_vertex_normals_on_the_winding_side(name):
    m = ALL[name]()
    n, _ = face_data(m)
    for k in range(3):
        vn = m.normals.astype(np.float64)[m.indices[:, k]]
        assert (np.einsum("ij,ij->i", vn, n) > 0).all()
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0, atol=1e-6)


@pytest.mark.parametrize("name", [k for k in ALL if k not in ("color_cube", "plane")])
def test_closed_primitives(name):
    m = ALL[name]()
    # a closed surface's area vectors sum to zero
    total = m.face_normals(normalize=False).sum(axis=0)
    assert np.abs(total).max() < 1e-5 * m.face_areas().sum()


@pytest.mark.parametrize("mesh, radius", [(prim.uv_sphere(), 1.0), (prim.uv_sphere(7, 11, 3.0), 3.0),
                                          (prim.icosphere(2), 1.0), (prim.icosphere(4, 0.25), 0.25)])
def test_sphere_normals_are_unit_and_analytic(mesh, radius):
    p = mesh.positions.astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(mesh.normals.astype(np.float64), axis=1), 1.0, atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), radius, rtol=1e-6)
    np.testing.assert_allclose(mesh.normals, p / radius, atol=1e-6)


def test_sphere_volumes_approach_the_ball():
    ball = 4.0 / 3.0 * math.pi
    assert 0.99 * ball < signed_volume(prim.uv_sphere(64, 128)) < ball
    assert 0.99 * ball < signed_volume(prim.icosphere(4)) < ball


def test_uv_sphere_counts_fans_and_uv():
    st, sl = 6, 10
    m = prim.uv_sphere(st, sl)
    assert m.n_vertices == (st - 1) * (sl + 1) + 2 * sl
    assert m.n_triangles == 2 * sl * (st - 1)
    # one triangle per slice touches each pole
    p = m.positions
    touches_top = (p[m.indices][..., 1] == 1.0).any(axis=1)
    touches_bottom = (p[m.indices][..., 1] == -1.0).any(axis=1)
    assert touches_top.sum() == sl and touches_bottom.sum() == sl
    assert not m.degenerate_faces().any()
    assert m.texcoords.min() >= 0.0 and m.texcoords.max() <= 1.0
    assert m.texcoords[:, 1][p[:, 1] == 1.0].tolist() == [1.0] * sl


def test_icosphere_counts_and_shared_vertices():
    for k in range(4):
        m = prim.icosphere(k)
        assert m.n_vertices == 10 * 4**k + 2 and m.n_triangles == 20 * 4**k
        assert len(np.unique(m.positions, axis=0)) == m.n_vertices  # midpoints shared
        assert not m.has_texcoords


def test_cube_24_vertices_face_normals_uv():
    m = prim.cube(3.0)
    assert m.n_vertices == 24 and m.n_triangles == 12
    np.testing.assert_array_equal(np.abs(m.positions), 1.5)
    n, _ = face_data(m)
    for k in range(3):
        np.testing.assert_allclose(m.normals[m.indices[:, k]], n, atol=1e-7)
    assert sorted(map(tuple, np.unique(m.texcoords, axis=0).tolist())) == [(0, 0), (0, 1), (1, 0), (1, 1)]


def test_plane_xy_facing_plus_z():
    m = prim.plane(4.0, 3)
    assert m.n_vertices == 16 and m.n_triangles == 18
    np.testing.assert_array_equal(m.positions[:, 2], 0.0)
    np.testing.assert_allclose(m.bounds[0], [-2, -2, 0])
    np.testing.assert_allclose(m.bounds[1], [2, 2, 0])
    np.testing.assert_allclose(m.face_normals(), np.tile([0, 0, 1], (18, 1)), atol=1e-12)
    np.testing.assert_array_equal(m.normals, np.tile([0, 0, 1], (16, 1)))
    np.testing.assert_allclose(m.texcoords, (m.positions[:, :2] + 2.0) / 4.0, atol=1e-7)


def test_torus_outward_and_analytic_normals():
    big, small = 1.5, 0.4
    m = prim.torus(big, small, 24, 12)
    assert m.n_vertices == 25 * 13 and m.n_triangles == 2 * 24 * 12
    p = m.positions.astype(np.float64)
    ring = p.copy()
    ring[:, 1] = 0.0
    tube_centre = big * ring / np.linalg.norm(ring, axis=1, keepdims=True)
    np.testing.assert_allclose(m.normals, (p - tube_centre) / small, atol=1e-6)
    n, c = face_data(m)
    cring = c.copy()
    cring[:, 1] = 0.0
    ccentre = big * cring / np.linalg.norm(cring, axis=1, keepdims=True)
    assert (np.einsum("ij,ij->i", n, c - ccentre) > 0).all()
    assert signed_volume(m) > 0


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: prim.uv_sphere(stacks=1), r"stacks: expected an integer >= 2, got 1"),
        (lambda: prim.uv_sphere(slices=2), r"slices: expected an integer >= 3, got 2"),
        (lambda: prim.uv_sphere(stacks=2.5), r"stacks: expected an integer >= 2, got 2.5"),
        (lambda: prim.uv_sphere(stacks=True), r"stacks: expected an integer >= 2, got True"),
        (lambda: prim.uv_sphere(radius=0), r"radius: expected a finite number > 0, got 0.0"),
        (lambda: prim.uv_sphere(radius=float("nan")), r"radius: expected a finite number > 0, got nan"),
        (lambda: prim.icosphere(subdivisions=-1), r"subdivisions: expected an integer in \[0, 7\], got -1"),
        (lambda: prim.icosphere(subdivisions=8), r"subdivisions: expected an integer in \[0, 7\], got 8"),
        (lambda: prim.icosphere(radius=float("inf")), r"radius: expected a finite number > 0, got inf"),
        (lambda: prim.cube(size=-1), r"size: expected a finite number > 0, got -1.0"),
        (lambda: prim.cube(size="big"), r"size: expected a finite number > 0, got 'big'"),
        (lambda: prim.plane(segments=0), r"segments: expected an integer >= 1, got 0"),
        (lambda: prim.torus(minor_radius=1.0), r"minor_radius: expected less than major_radius"),
        (lambda: prim.torus(major_segments=2), r"major_segments: expected an integer >= 3, got 2"),
        (lambda: prim.torus(minor_segments=2), r"minor_segments: expected an integer >= 3, got 2"),
        (lambda: prim.torus(major_radius=-1), r"major_radius: expected a finite number > 0, got -1.0"),
    ],
)
def test_primitive_parameter_errors(call, message):
    with pytest.raises(InvalidArgumentError, match=message):
        call()


def test_numpy_integers_accepted_as_counts():
    assert prim.uv_sphere(np.int64(3), np.int32(4)).n_triangles == 2 * 4 * 2


# ==========================================================================
# face normals, degeneracy, vertex normals
# ==========================================================================

def corner_mesh() -> Mesh:
    """Vertex 0 shared by a big face (normal +z, area 50, angle 90 deg at 0)
    and a small face (normal +y, area 0.5, angle 45 deg at 0)."""
    p = [(0, 0, 0), (10, 0, 0), (0, 10, 0), (0, 0, 1), (1, 0, 1)]
    return Mesh(p, [[0, 1, 2], [0, 3, 4]])


def test_weightings_differ_where_they_should():
    m = corner_mesh()
    np.testing.assert_allclose(m.face_normals(), [(0, 0, 1), (0, 1, 0)], atol=1e-15)
    np.testing.assert_allclose(m.face_areas(), [50.0, 0.5])
    mean = m.compute_vertex_normals("mean").normals[0]
    area = m.compute_vertex_normals("area").normals[0]
    angle = m.compute_vertex_normals("angle").normals[0]
    # by hand: mean (z + y)/|..|; area (100 z + 1 y)/|..|; angle (pi/2 z + pi/4 y)/|..| = (2z + y)/sqrt(5)
    np.testing.assert_allclose(mean, np.array([0, 1, 1]) / math.sqrt(2), atol=1e-7)
    np.testing.assert_allclose(area, np.array([0, 1, 100]) / math.sqrt(10001), atol=1e-7)
    np.testing.assert_allclose(angle, np.array([0, 1, 2]) / math.sqrt(5), atol=1e-7)


def test_default_weighting_is_mean_and_bad_name_rejected():
    m = corner_mesh()
    np.testing.assert_array_equal(m.compute_vertex_normals().normals, m.compute_vertex_normals("mean").normals)
    with pytest.raises(InvalidArgumentError, match=r"weighting: expected one of 'mean', 'area', 'angle', got 'median'"):
        m.compute_vertex_normals("median")


def test_compute_vertex_normals_returns_new_mesh_sharing_arrays():
    m = prim.color_cube()
    v = m.compute_vertex_normals()
    assert not m.has_normals and v.has_normals
    assert v.positions is m.positions and v.indices is m.indices and v.colors is m.colors
    assert v.normals.dtype == np.float32 and not v.normals.flags.writeable


def degenerate_extension() -> tuple[Mesh, Mesh, float]:
    """The colour cube, and the same cube with degenerate faces glued onto its corners."""
    base = prim.color_cube()
    extra = np.array(
        [
            (1.0, 0.0, 1.0),              # 8: midpoint of the edge 2-3 -> collinear face (2, 8, 3)
            (-1.0, 0.0, 1.0 + 2e-7),      # 9: just off the edge 0-1 -> a ~1e-7 sliver (0, 9, 1)
            (0.5, 0.5, 0.5),              # 10: used only by a repeated-vertex face
        ]
    )
    positions = np.concatenate([base.positions, extra])
    faces = np.concatenate(
        [base.indices.astype(np.int64), [(2, 8, 3), (0, 9, 1), (5, 5, 6), (10, 10, 4), (7, 7, 7)]]
    )
    ext = Mesh(positions, faces, colors=np.ones((11, 4)))
    p = ext.positions.astype(np.float64)
    e1, e2 = p[9] - p[0], p[1] - p[0]
    sliver_ratio = np.linalg.norm(np.cross(e1, e2)) / np.dot(e2, e2)  # height / longest edge
    return base, ext, float(sliver_ratio)


def test_degenerate_faces_mask():
    _, ext, ratio = degenerate_extension()
    assert 5e-8 < ratio < 5e-7  # a genuine (non-zero) sliver of relative height ~1e-7
    mask = ext.degenerate_faces()
    assert mask.tolist() == [False] * 12 + [True] * 5
    fn = ext.face_normals()
    np.testing.assert_array_equal(fn[12:], 0.0)
    np.testing.assert_array_equal(ext.face_normals(normalize=False)[12:], 0.0)
    # a thin but honest triangle (height 1e-3 of its edge) is not degenerate
    thin = Mesh([(0, 0, 0), (1, 0, 0), (0.5, 1e-3, 0)])
    assert not thin.degenerate_faces().any()
    np.testing.assert_allclose(thin.face_normals(), [(0, 0, 1)], atol=1e-9)
    assert thin.degenerate_faces(rtol=1e-2).all()
    assert DEGENERATE_RTOL == 1e-6
    with pytest.raises(InvalidArgumentError, match="rtol: expected a finite number >= 0"):
        thin.degenerate_faces(rtol=-1)


@pytest.mark.parametrize("weighting", ["mean", "area", "angle"])
def test_degenerate_faces_leave_vertex_normals_unchanged(weighting):
    base, ext, _ = degenerate_extension()
    before = base.compute_vertex_normals(weighting).normals
    after = ext.compute_vertex_normals(weighting).normals
    np.testing.assert_allclose(after[:8], before, atol=1e-6)
    assert np.isfinite(after).all()


def test_vertex_normals_unchanged_on_a_sphere_with_degenerate_faces():
    base = prim.icosphere(2).without("normal")
    n = base.n_vertices
    mid = (base.positions[0].astype(np.float64) + base.positions[1]) / 2.0
    ext = Mesh(np.concatenate([base.positions, [mid]]),
               np.concatenate([base.indices, [(0, n, 1), (3, 3, 4), (5, 6, 5)]]))
    for w in ("mean", "area", "angle"):
        np.testing.assert_allclose(
            ext.compute_vertex_normals(w).normals[:n], base.compute_vertex_normals(w).normals, atol=1e-6
        )


def test_all_degenerate_vertex_gets_centroid_fallback():
    _, ext, _ = degenerate_extension()
    normals = ext.compute_vertex_normals().normals.astype(np.float64)
    centroid = ext.positions.astype(np.float64).mean(axis=0)
    for v in (8, 9, 10):  # only degenerate faces use these
        d = ext.positions[v].astype(np.float64) - centroid
        np.testing.assert_allclose(normals[v], d / np.linalg.norm(d), atol=1e-7)


def test_fallback_at_the_centroid_is_plus_z_and_unused_vertices_fall_back():
    p = [(1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0), (0, 0, 0)]  # centroid (0, 0, 0) = vertex 4
    m = Mesh(p, [(0, 1, 2), (0, 2, 3)]).compute_vertex_normals()
    np.testing.assert_array_equal(m.normals[4], [0, 0, 1])
    np.testing.assert_allclose(m.normals[:4], np.tile([0, 0, 1], (4, 1)), atol=1e-7)
    q = Mesh(p + [(0, 0, 6)], [(0, 1, 2)]).compute_vertex_normals()
    # unused vertex 3 (0,-1,0): the centroid is (0, 0, 1) -> direction (0, -1, -1)/sqrt2
    np.testing.assert_allclose(q.normals[3], np.array([0, -1, -1]) / math.sqrt(2), atol=1e-7)


def test_opposite_faces_cancel_and_fall_back():
    p = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (5, 5, 5)]
    m = Mesh(p, [(0, 1, 2), (0, 2, 1)]).compute_vertex_normals()
    centroid = np.array(p, float).mean(axis=0)
    d = np.array(p[0], float) - centroid
    np.testing.assert_allclose(m.normals[0], d / np.linalg.norm(d), atol=1e-7)


def test_far_from_origin_face_normals_stay_accurate():
    off = np.array([1e5, -1e5, 1e5])
    local = np.array([(0, 0, 0), (2, 1, 0), (0, 1, 3)], np.float64)  # exact in float32 after offset
    m = Mesh(local + off)
    np.testing.assert_array_equal(m.absolute_positions - off, local)   # positions: relative to m.origin
    expected = np.cross(local[1], local[2])
    expected /= np.linalg.norm(expected)  # (3, -6, 2) / 7
    np.testing.assert_allclose(m.face_normals()[0], expected, atol=1e-12)
    np.testing.assert_allclose(m.face_areas()[0], 3.5, rtol=1e-12)
    shifted = Mesh(cube8() + off, prim.color_cube().indices).compute_vertex_normals("mean")
    np.testing.assert_allclose(shifted.normals, cube8() / SQRT3, atol=1e-7)


@pytest.mark.slow
def test_million_triangle_sphere_vertex_normals_vectorised():
    m = prim.uv_sphere(708, 708)  # ~1.0M triangles; runs in well under a few seconds
    assert m.n_triangles > 1_000_000
    for w in ("mean", "area", "angle"):
        v = m.compute_vertex_normals(w)
        # skip the split uv seam (each copy sees one side only) and the caps within ~2.5 deg
        # of the poles (slivers there bias "mean" and "area" by O(h))
        u = m.texcoords[:, 0]
        inner = (u > 0) & (u < 1) & (np.abs(m.positions[:, 1]) < 0.999)
        err = np.abs(v.normals[inner] - m.normals[inner]).max()
        assert err < 1e-4


# ==========================================================================
# flat, transformed, with/without, concatenate
# ==========================================================================

def test_flat_counts_normals_and_deindexed_attributes():
    m = prim.color_cube()
    f = m.flat()
    assert f.n_vertices == 36 and f.n_triangles == 12
    np.testing.assert_array_equal(f.indices, np.arange(36).reshape(12, 3))
    np.testing.assert_array_equal(f.positions, m.positions[m.indices.reshape(-1)])
    np.testing.assert_array_equal(f.colors, m.colors[m.indices.reshape(-1)])
    n, _ = face_data(m)
    np.testing.assert_allclose(f.normals, np.repeat(n, 3, axis=0), atol=1e-7)
    first = m.flat(first_vertex_color=True)
    np.testing.assert_array_equal(first.colors, np.repeat(m.colors[m.indices[:, 0]], 3, axis=0))
    t = prim.cube().flat()
    assert t.has_texcoords and t.n_vertices == 36
    np.testing.assert_array_equal(t.texcoords, prim.cube().texcoords[prim.cube().indices.reshape(-1)])


def test_flat_degenerate_faces_keep_zero_normal():
    _, ext, _ = degenerate_extension()
    f = ext.flat()
    np.testing.assert_array_equal(f.normals[36:], 0.0)
    assert np.isfinite(f.normals).all()


def test_transformed_nonuniform_scale_gives_ellipsoid_normals():
    a, b, c = 2.0, 1.0, 0.5
    sphere = prim.uv_sphere(12, 24)
    e = sphere.transformed(np.diag([a, b, c, 1.0]))
    p = e.positions.astype(np.float64)
    np.testing.assert_allclose(p, sphere.positions.astype(np.float64) * [a, b, c], atol=1e-6)
    grad = p / np.array([a * a, b * b, c * c])  # analytic ellipsoid normal: grad of x2/a2+y2/b2+z2/c2
    np.testing.assert_allclose(e.normals, grad / np.linalg.norm(grad, axis=1, keepdims=True), atol=1e-6)
    # the naive  n @ M3  would be wrong here
    naive = sphere.normals.astype(np.float64) * [a, b, c]
    naive /= np.linalg.norm(naive, axis=1, keepdims=True)
    assert np.abs(naive - e.normals).max() > 0.1


def test_transformed_translation_rotation_and_mirror():
    m = prim.icosphere(1)
    t = np.eye(4)
    t[3, :3] = (5, -2, 1)  # row-vector convention: translation in the last row
    moved = m.transformed(t)
    np.testing.assert_allclose(moved.positions, m.positions + np.float32([5, -2, 1]), atol=1e-6)
    np.testing.assert_array_equal(moved.normals, m.normals)
    rot = np.eye(4)
    rot[:2, :2] = [[0, 1], [-1, 0]]  # row vector: (1,0,0) @ R -> (0,1,0)
    r = m.transformed(rot)
    np.testing.assert_allclose(r.positions, m.positions @ rot[:3, :3].astype(np.float32), atol=1e-6)
    np.testing.assert_allclose(r.normals, m.normals @ rot[:3, :3].astype(np.float32), atol=1e-6)
    mirror = m.transformed(np.diag([-1.0, 1, 1, 1]))
    np.testing.assert_allclose(mirror.normals[:, 0], -m.normals[:, 0], atol=1e-7)
    assert signed_volume(mirror) > 0  # winding flipped back to CCW outside
    n, c = face_data(mirror)
    assert (np.einsum("ij,ij->i", n, c) > 0).all()
    assert signed_volume(m.transformed(np.diag([-1.0, 1, 1, 1]), flip_winding=False)) < 0


def test_transformed_singular_and_bad_matrices():
    m = prim.icosphere(1)
    flat = m.transformed(np.diag([1.0, 1.0, 0.0, 1.0]))
    assert np.isfinite(flat.normals).all()
    sign = np.sign(m.normals[:, 2])
    keep = np.abs(m.normals[:, 2]) > 1e-3
    np.testing.assert_allclose(flat.normals[keep], np.outer(sign[keep], [0, 0, 1]), atol=1e-6)
    with pytest.raises(InvalidArgumentError, match=r"matrix: expected a 4x4 matrix, got shape \(3, 3\)"):
        m.transformed(np.eye(3))
    with pytest.raises(InvalidArgumentError, match="matrix: expected finite values"):
        m.transformed(np.full((4, 4), np.nan))
    proj = np.eye(4)
    proj[2, 3] = -1.0
    with pytest.raises(InvalidArgumentError, match=r"matrix: expected an affine matrix .*last column"):
        m.transformed(proj)


def test_with_and_without():
    m = prim.cube()
    c = m.with_colors((1, 0, 0))
    assert c.attributes == ("position", "normal", "color", "texcoord")
    assert c.positions is m.positions
    assert m.without("normal", "texcoords").attributes == ("position",)
    assert m.without("color").attributes == m.attributes
    n = m.with_normals(-m.normals)
    np.testing.assert_array_equal(n.normals, -m.normals)
    with pytest.raises(InvalidMeshError, match="normals: expected 24 rows to match positions, got 3"):
        m.with_normals(np.zeros((3, 3)))
    with pytest.raises(InvalidMeshError, match="colors: expected 24 rows to match positions, got 2"):
        m.with_colors(np.zeros((2, 3)))
    with pytest.raises(InvalidArgumentError, match="attr: expected one of"):
        m.without("weight")
    with pytest.raises(InvalidArgumentError, match="'position' cannot be removed"):
        m.without("position")


def test_concatenate_and_merged():
    a = prim.color_cube()
    shift = np.eye(4)
    shift[3, :3] = (3.0, 0.0, 0.0)
    b = prim.color_cube().transformed(shift)
    ab = a.merged(b)
    assert ab.n_vertices == 16 and ab.n_triangles == 24
    np.testing.assert_array_equal(ab.indices[12:], a.indices + 8)
    np.testing.assert_array_equal(ab.colors, np.concatenate([a.colors, b.colors]))
    three = Mesh.concatenate([a, a, a], name="three")
    assert three.n_triangles == 36 and three.indices.max() == 23 and three.name == "three"
    empty = Mesh.concatenate([])
    assert empty.n_vertices == 0
    with pytest.raises(InvalidMeshError, match=r"meshes: mesh 1 has attributes .*differing: \['normal'\]"):
        Mesh.concatenate([a, a.compute_vertex_normals()])
    with pytest.raises(InvalidArgumentError, match="meshes: item 1 is a str, not a Mesh"):
        Mesh.concatenate([a, "cube"])


# ==========================================================================
# trimesh
# ==========================================================================

def test_load_without_trimesh_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "trimesh", None)  # makes `import trimesh` fail
    with pytest.raises(ImportError,
                       match=re.escape("Mesh.load needs the optional 'mesh' extra: pip install 'shadelab[mesh]'")):
        Mesh.load(tmp_path / "x.obj")


OBJ = """\
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
vt 0 0
vt 1 0
vt 0 1
vt 1 1
vn 0 0 1
f 1/1/1 2/2/1 4/4/1
f 1/1/1 4/4/1 3/3/1
"""

PLY = """\
ply
format ascii 1.0
element vertex 3
property float x
property float y
property float z
property uchar red
property uchar green
property uchar blue
element face 1
property list uchar int vertex_indices
end_header
0 0 0 255 0 0
1 0 0 0 128 0
0 1 0 0 0 255
3 0 1 2
"""


def test_load_obj_with_normals_and_uv(tmp_path):
    pytest.importorskip("trimesh")
    path = tmp_path / "quad.obj"
    path.write_text(OBJ)
    m = Mesh.load(path)
    assert m.name == "quad.obj"
    assert m.n_vertices == 4 and m.n_triangles == 2
    assert m.has_normals and m.has_texcoords
    np.testing.assert_allclose(m.normals, np.tile([0, 0, 1], (4, 1)))
    # positions/uv come out paired as in the file (whatever order trimesh uses)
    np.testing.assert_allclose(m.texcoords, m.positions[:, :2])
    np.testing.assert_allclose(m.face_normals(), np.tile([0, 0, 1], (2, 1)), atol=1e-12)
    plain = tmp_path / "plain.obj"
    plain.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    p = Mesh.load(plain)
    assert p.attributes == ("position",)  # trimesh's computed normals are not pulled in
    with pytest.raises(FileNotFoundError):
        Mesh.load(tmp_path / "missing.obj")


def test_load_ply_colours_and_from_trimesh(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    path = tmp_path / "tri.ply"
    path.write_text(PLY)
    m = Mesh.load(path)
    np.testing.assert_allclose(m.colors, [(1, 0, 0, 1), (0, 128 / 255, 0, 1), (0, 0, 1, 1)], atol=1e-7)
    tm = trimesh.Trimesh(vertices=cube8(), faces=prim.color_cube().indices, process=False)
    fm = Mesh.from_trimesh(tm)
    np.testing.assert_array_equal(fm.positions, prim.color_cube().positions)
    np.testing.assert_array_equal(fm.indices, prim.color_cube().indices)
    assert not fm.has_normals
    tm.vertex_normals = cube8() / SQRT3
    np.testing.assert_allclose(Mesh.from_trimesh(tm).normals, cube8() / SQRT3, atol=1e-7)
    with pytest.raises(InvalidArgumentError, match="tm: expected a trimesh.Trimesh, got int"):
        Mesh.from_trimesh(3)
