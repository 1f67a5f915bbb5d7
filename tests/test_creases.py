"""Hard edges: ``Mesh.compute_vertex_normals(crease_angle=...)`` and ``Mesh.weld(tolerance=...)``.

Expected normals are written here by hand (a cube's faces are the six axes, a cylinder's sides
point away from its axis, its caps along it) or computed here from the positions with
``np.cross``, never by the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import shadelab as s
from shadelab.errors import InvalidArgumentError


def bare_cube() -> s.Mesh:
    """The unit cube's 8 corners, 12 faces (the primitive's triangles, welded, no normals or texcoords)."""
    return s.cube().without("normal", "texcoord").weld()


def cylinder(sections: int = 24) -> s.Mesh:
    trimesh = pytest.importorskip("trimesh")
    return s.Mesh.from_trimesh(trimesh.creation.cylinder(radius=1.0, height=2.0, sections=sections))


def normals_per_position(m: s.Mesh) -> dict[tuple, np.ndarray]:
    """Position -> its distinct normals (rounded to 1e-6)."""
    out: dict[tuple, set] = {}
    for p, n in zip(m.positions.tolist(), m.normals.round(6).tolist(), strict=True):
        out.setdefault(tuple(p), set()).add(tuple(n))
    return {k: np.array(sorted(v)) for k, v in out.items()}


def face_unit_normals(m: s.Mesh) -> np.ndarray:
    p = m.positions.astype(np.float64)[m.indices]
    c = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return c / np.linalg.norm(c, axis=1, keepdims=True)


# ----------------------------------------------------------------------------- crease_angle

@pytest.mark.parametrize("angle", [0.0, 30.0, 89.0])
def test_a_cube_gets_three_normals_per_corner_the_axes_of_its_faces(angle):
    m = bare_cube()
    assert m.n_vertices == 8
    c = m.compute_vertex_normals(crease_angle=angle)
    assert c.n_vertices == 24 and c.n_triangles == 12
    per = normals_per_position(c)
    assert len(per) == 8
    for p, ns in per.items():
        # the three faces at corner p: the axes, signed by the corner's side
        want = sorted(tuple(float(np.sign(p[a])) if i == a else 0.0 for i in range(3)) for a in range(3))
        assert np.array_equal(ns, np.array(want)), p
    # and each corner of each face carries that face's normal
    assert np.allclose(c.normals[c.indices], face_unit_normals(c)[:, None, :], atol=1e-7)


def test_a_cube_with_a_crease_above_90_degrees_stays_smooth():
    m = bare_cube()
    c = m.compute_vertex_normals(crease_angle=91.0)
    assert c.n_vertices == 8
    assert np.array_equal(c.normals, m.compute_vertex_normals().normals)


@pytest.mark.parametrize("weighting", ["mean", "area", "angle"])
def test_crease_180_is_exactly_the_smooth_normals(weighting):
    for m in (bare_cube(), s.icosphere(2), s.torus(), cylinder()):
        a = m.compute_vertex_normals(weighting)
        b = m.compute_vertex_normals(weighting, crease_angle=180)
        assert b.n_vertices == m.n_vertices and np.array_equal(a.normals, b.normals)
        assert np.array_equal(a.indices, b.indices)


def test_without_sharp_edges_nothing_is_split_and_the_normals_are_bit_identical():
    # an icosphere's neighbouring faces are a few degrees apart: crease 30 changes nothing
    m = s.icosphere(3)
    a = m.compute_vertex_normals("angle")
    b = m.compute_vertex_normals("angle", crease_angle=30)
    assert b.n_vertices == m.n_vertices
    assert np.array_equal(a.normals, b.normals) and np.array_equal(a.indices, b.indices)
    assert np.array_equal(a.positions, b.positions)


def test_crease_0_gives_every_face_its_own_normal():
    m = s.icosphere(1)
    c = m.compute_vertex_normals(crease_angle=0)
    assert c.n_vertices == 3 * m.n_triangles     # no two faces of an icosphere are parallel
    assert np.allclose(c.normals[c.indices], face_unit_normals(m)[:, None, :], atol=1e-7)
    # the faces are the same triangles
    assert np.array_equal(c.positions[c.indices], m.positions[m.indices])


def test_a_cylinder_gets_sharp_rims_and_smooth_sides():
    m = cylinder(24)
    c = m.compute_vertex_normals("angle", crease_angle=30)   # sides 15 degrees apart, caps 90
    per = normals_per_position(c)
    rims = cap_centres = 0
    for p, ns in per.items():
        x, y, z = p
        cap = (0.0, 0.0, float(np.sign(z)))
        if math.hypot(x, y) < 1e-6:
            cap_centres += 1
            assert np.array_equal(ns, np.array([cap])), p
            continue
        rims += 1
        side = np.array([x, y, 0.0]) / math.hypot(x, y)     # radial: the side is smooth
        got = sorted(ns.tolist(), key=lambda n: abs(n[2]))
        assert len(got) == 2, p
        assert np.allclose(got[0], side, atol=1e-6) and np.allclose(got[1], cap, atol=1e-6), p
    assert rims == 48 and cap_centres == 2
    # smooth: every side corner has the radial normal of its position (shared by the faces around it)
    side_faces = np.abs(face_unit_normals(c)[:, 2]) < 1e-6
    corner_normals = c.normals[c.indices[side_faces]].reshape(-1, 3)
    corner_pos = c.positions[c.indices[side_faces]].reshape(-1, 3)
    radial = corner_pos.astype(np.float64) * [1, 1, 0]
    assert np.allclose(corner_normals, radial / np.linalg.norm(radial, axis=1, keepdims=True), atol=1e-6)


def test_degenerate_triangles_split_nothing_and_change_no_normal():
    m = bare_cube()
    p = m.positions
    extra = np.array([[0, 1, 1], [2, 2, 5], [0, 0, 0]], dtype=np.uint32)    # repeated vertices
    mid = (p[0] + p[6]) / 2                                                    # collinear
    pos = np.concatenate([p, mid[None]])
    d = s.Mesh(pos, np.concatenate([m.indices, extra, [[0, 8, 6]]]))
    a = s.Mesh(pos, m.indices).compute_vertex_normals(crease_angle=30)
    b = d.compute_vertex_normals(crease_angle=30)
    assert b.n_vertices == a.n_vertices                      # the degenerate corners join existing copies
    assert np.array_equal(b.normals, a.normals) and np.array_equal(b.indices[:12], a.indices)
    assert np.all(np.isfinite(b.normals))


def test_a_vertex_only_degenerate_faces_use_keeps_the_fallback_normal():
    pos = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 5, 5], [6, 6, 6]]
    m = s.Mesh(pos, [[0, 1, 2], [3, 4, 3]])
    c = m.compute_vertex_normals(crease_angle=30)
    assert c.n_vertices == 5
    centroid = np.mean(np.array(pos, dtype=np.float64), axis=0)
    for v in (3, 4):
        want = (np.array(pos[v]) - centroid) / np.linalg.norm(np.array(pos[v]) - centroid)
        assert np.allclose(c.normals[v], want, atol=1e-6)
    assert np.allclose(c.normals[:3], [0, 0, 1])


@pytest.mark.parametrize("kw", [{}, {"crease_angle": 180.0}])
def test_a_fold_whose_normals_cancel_to_rounding_takes_the_fallback_normal(kw):
    # Two faces folded flat onto each other along the edge (0, 2): their unit normals are opposite, so at
    # vertices 0 and 2 they sum to a rounding residue (~1e-17, not exactly 0), below 1e-10 of the weights:
    # those two take the fallback (from the centroid); vertices 1 and 3 keep their own face's normal.
    pos = np.array([[0, 0, 0], [1, 0.5, 0.25], [0.25, 1, 0.75], [5, 2.5, 1.25]], dtype=np.float64)
    m = s.Mesh(pos, [[0, 1, 2], [0, 2, 3]]).compute_vertex_normals("mean", **kw)
    assert m.n_vertices == 4
    d = pos - pos.mean(axis=0)
    np.testing.assert_allclose(m.normals[[0, 2]], d[[0, 2]] / np.linalg.norm(d[[0, 2]], axis=1)[:, None], atol=1e-6)
    face = np.cross(pos[1], pos[2]) / np.linalg.norm(np.cross(pos[1], pos[2]))
    np.testing.assert_allclose(m.normals[[1, 3]], [face, -face], atol=1e-6)


def test_a_non_manifold_edge_joins_the_faces_within_the_angle():
    # three faces on the edge (0, 1): two coplanar ones (z = 0) and a fin standing up (y = 0 plane)
    pos = [[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0], [0.5, 0, 1]]
    m = s.Mesh(pos, [[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    c = m.compute_vertex_normals(crease_angle=30)
    per = normals_per_position(c)
    for v in (0, 1):     # the edge's ends: the plane's normal and the fin's
        assert np.array_equal(per[tuple(map(float, pos[v]))], np.array([(0.0, -1.0, 0.0), (0.0, 0.0, 1.0)]))
    assert c.n_vertices == 7
    # the plane's two faces share their copies of 0 and 1 (smooth across the edge)
    plane = c.indices[:2]
    assert set(plane[0]) & set(plane[1]) and len(set(plane[0]) & set(plane[1])) == 2


def test_a_bowtie_vertex_is_split_below_180_and_kept_at_180():
    pos = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]]
    m = s.Mesh(pos, [[0, 1, 2], [0, 3, 4]])          # two coplanar triangles sharing only vertex 0
    assert m.compute_vertex_normals(crease_angle=179).n_vertices == 6
    assert m.compute_vertex_normals(crease_angle=180).n_vertices == 5


def test_other_attributes_follow_the_split_vertices():
    m = s.cube().without("normal").weld()            # texcoords kept (seams stay apart)
    cols = np.linspace(0, 1, m.n_vertices * 4, dtype=np.float32).reshape(-1, 4)
    m = m.with_colors(cols)
    c = m.compute_vertex_normals(crease_angle=30)
    # every corner still sees its original position, texcoord and colour
    for a in ("positions", "texcoords", "colors"):
        assert np.array_equal(getattr(c, a)[c.indices], getattr(m, a)[m.indices]), a


@pytest.mark.parametrize("value, message", [
    (math.nan, "expected a finite number, got nan"), (-1.0, "expected >= 0"), (180.5, "expected <= 180"),
    (True, "bools are not numbers"), ("30", "strings are never numbers"), (math.inf, "finite"),
])
def test_bad_crease_angles_are_refused_naming_the_argument(value, message):
    with pytest.raises(InvalidArgumentError, match="crease_angle") as exc:
        bare_cube().compute_vertex_normals(crease_angle=value)
    assert message in str(exc.value)


# ----------------------------------------------------------------------------- weld

def test_weld_turns_a_triangle_soup_back_into_the_mesh():
    m = s.icosphere(2)
    soup = m.flat().without("normal")
    assert soup.n_vertices == 3 * m.n_triangles
    w = soup.weld()
    assert w.n_vertices == m.n_vertices and not w.has_normals
    assert np.array_equal(w.positions[w.indices], m.positions[m.indices])   # every corner where it was
    assert len(np.unique(w.positions, axis=0)) == w.n_vertices
    # the welded soup shades like the mesh: the same smooth normals at the same positions
    a = m.compute_vertex_normals()
    b = w.compute_vertex_normals()
    order_a, order_b = np.lexsort(a.positions.T), np.lexsort(b.positions.T)
    assert np.allclose(a.normals[order_a], b.normals[order_b], atol=1e-6)


def test_weld_keeps_texcoord_and_colour_seams_and_drops_normals():
    pos = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    idx = [[0, 1, 2], [3, 4, 5]]
    uv = [[0, 0], [1, 0], [0, 1], [1, 0], [1, 1], [0.5, 1]]      # vertex 5 differs from 2 in uv
    w = s.Mesh(pos, idx, texcoords=uv, normals=[[0, 0, 1]] * 6).weld()
    assert w.n_vertices == 5 and not w.has_normals               # 3 merged into 1; 5 kept apart from 2
    assert np.array_equal(w.indices, [[0, 1, 2], [1, 3, 4]])
    cols = [[1, 0, 0, 1]] * 3 + [[0, 1, 0, 1]] + [[1, 0, 0, 1]] * 2
    w = s.Mesh(pos, idx, colors=cols).weld()
    assert w.n_vertices == 5 and np.array_equal(w.indices, [[0, 1, 2], [3, 4, 2]])


def test_weld_tolerance_merges_near_duplicates_and_0_only_exact_ones():
    pos = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1 + 1e-7, 0, 0], [1, 1, 0], [0, 1 - 1e-7, -0.0]]
    m = s.Mesh(pos, [[0, 1, 2], [3, 4, 5]])
    assert m.weld().n_vertices == 6
    assert m.weld(1e-4).n_vertices == 4
    # -0.0 and 0.0 are one position
    z = s.Mesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-0.0, 0, 0]], [[0, 1, 2], [3, 1, 2]]).weld()
    assert z.n_vertices == 3


@pytest.mark.parametrize("value, message", [
    (math.nan, "finite"), (-1e-6, "expected >= 0"), (math.inf, "finite"), (True, "bools are not numbers"),
    ("0.1", "strings are never numbers"), (None, "expected a number"),
])
def test_bad_weld_tolerances_are_refused_naming_the_argument(value, message):
    with pytest.raises(InvalidArgumentError, match="tolerance") as exc:
        bare_cube().weld(value)
    assert message in str(exc.value)


# ----------------------------------------------------------------------------- scene files

def _stl_cube(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    box = trimesh.creation.box()
    soup = trimesh.Trimesh(box.vertices[box.faces].reshape(-1, 3), np.arange(36).reshape(12, 3), process=False)
    path = tmp_path / "cube.stl"
    soup.export(path)
    return path


def test_a_scene_file_mesh_is_welded_and_creased_30_degrees_by_default(tmp_path):
    _stl_cube(tmp_path)
    soup = s.Scene.loads('[[meshes]]\nfile = "cube.stl"\n', base_dir=tmp_path).draws()[0][0]
    assert soup.n_vertices == 36                   # an STL is a soup: every face on its own
    scene = s.Scene.loads('[[meshes]]\nfile = "cube.stl"\nweld = true\n', base_dir=tmp_path)
    m = scene.draws()[0][0]
    assert m.n_vertices == 24                      # welded to 8, split at the 90-degree edges (default 30)
    assert all(len(ns) == 3 for ns in normals_per_position(m).values())
    smooth = s.Scene.loads('[[meshes]]\nfile = "cube.stl"\nweld = true\ncrease_angle = 180\n',
                           base_dir=tmp_path).draws()[0][0]
    assert smooth.n_vertices == 8
    again = s.Scene.loads(scene.dumps(), base_dir=tmp_path)
    assert again.meshes[0].weld is True and again.meshes[0].crease_angle is None


def test_a_primitive_keeps_its_normals_unless_a_crease_angle_is_given():
    plain = s.Scene.loads('[[meshes]]\nprimitive = "cube"\n').draws()[0][0]
    assert np.array_equal(plain.normals, s.cube().normals)
    scene = s.Scene.loads('[[meshes]]\nprimitive = "torus"\nweld = { tolerance = 1e-6 }\ncrease_angle = 40\n')
    m = scene.draws()[0][0]
    assert m.has_normals
    assert s.Scene.loads(scene.dumps()).meshes[0].weld == 1e-6
    assert s.Scene.loads(scene.dumps()).meshes[0].crease_angle == 40.0


@pytest.mark.parametrize("key, value, message", [
    ("crease_angle", '"30"', r"meshes\[0\]\.crease_angle: expected a number, got '30' \(strings are never numbers\)"),
    ("crease_angle", "200", r"meshes\[0\]\.crease_angle: expected <= 180, got 200"),
    ("crease_angle", "nan", r"meshes\[0\]\.crease_angle: expected a finite number, got nan"),
    ("weld", "1", r"meshes\[0\]\.weld: expected true, false or a table"),
    ("weld", "{ tolerance = -1 }", r"meshes\[0\]\.weld\.tolerance: expected >= 0, got -1"),
    ("weld", "{ tol = 1 }", r"meshes\[0\]\.weld\.tol: unknown key \(expected one of tolerance\)"),
])
def test_bad_crease_and_weld_keys_name_the_key_path(key, value, message):
    with pytest.raises(InvalidArgumentError, match=message):
        s.Scene.loads(f'[[meshes]]\nprimitive = "cube"\n{key} = {value}\n')


def test_crease_angle_with_compute_normals_false_is_refused():
    with pytest.raises(InvalidArgumentError, match="crease_angle: needs computed normals"):
        s.Scene.loads('[[meshes]]\nprimitive = "cube"\ncompute_normals = false\ncrease_angle = 30\n')
