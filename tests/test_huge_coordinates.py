"""Huge coordinates: meshes far from (0, 0, 0) keep their precision.

A mesh whose bounding-box centre is more than ``RECENTER_RATIO`` times its
extent from the origin is stored as a float64 ``origin`` plus float32 offsets;
the renderer folds the origin into world*view in float64 and the reference
uses the float64 positions.  Expected values come from the same scene at the
origin (a translation of the whole scene changes nothing), never from the code
under test.
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

import shadelab as sl
from shadelab.mesh import RECENTER_RATIO, PrecisionWarning
from shadelab.reference import interior_mask, render_reference, to_uint8
from shadelab.scene import Scene, SceneMesh

pytestmark = pytest.mark.gl

SIZE = (80, 80)
SPHERE = sl.icosphere(3)                       # 642 vertices, radius 1, at the origin
FAR = np.array([1e7, 1e7, 1e7])


def _moved(mesh: sl.Mesh, offset, **kw) -> sl.Mesh:
    return sl.Mesh(mesh.positions.astype(np.float64) + offset, mesh.indices, normals=mesh.normals,
                   texcoords=mesh.texcoords, **kw)


# ----------------------------------------------------------------------------- storage

def test_sphere_at_5e6_keeps_every_vertex():
    # The reproducer: as float32 absolute coordinates 642 vertices kept 5 distinct x.
    far = _moved(SPHERE, (5e6, 4e6, 0.0))
    exact = SPHERE.positions.astype(np.float64) + (5e6, 4e6, 0.0)
    assert len(np.unique(far.absolute_positions[:, 0])) == len(np.unique(SPHERE.positions[:, 0]))
    np.testing.assert_allclose(far.absolute_positions, exact, rtol=0, atol=1e-6)
    assert far.recentered and far.origin.dtype == np.float64
    np.testing.assert_array_equal(far.origin, (5e6, 4e6, 0.0))
    assert np.abs(far.positions).max() <= 1.0 + 1e-6            # the float32 offsets
    lo, hi = far.bounds
    np.testing.assert_allclose(lo, exact.min(axis=0), atol=1e-6)
    np.testing.assert_allclose(hi, exact.max(axis=0), atol=1e-6)
    np.testing.assert_allclose(far.centroid, exact.mean(axis=0), atol=1e-6)


def test_the_rule_and_the_switch():
    tri = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    just_under = tri + (RECENTER_RATIO * 0.99, 0, 0)          # centre ~ 1014 + 0.5, extent 1
    over = tri + (RECENTER_RATIO * 1.01, 0, 0)
    assert not sl.Mesh(tri).recentered and not sl.Mesh(just_under).recentered
    assert sl.Mesh(over).recentered
    # recenter=True always (a non-zero centre), recenter=False never, with a warning where the rule would
    forced = sl.Mesh(tri + (3.0, 0, 0), recenter=True)
    assert forced.recentered
    np.testing.assert_allclose(forced.absolute_positions, tri + (3.0, 0, 0), atol=1e-7)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sl.Mesh(just_under, recenter=False)                   # no precision lost: no warning
    with pytest.warns(PrecisionWarning, match="recenter"):
        plain = sl.Mesh(over, recenter=False)
    assert not plain.recentered
    with pytest.raises(sl.InvalidArgumentError, match="recenter"):
        sl.Mesh(tri, recenter="yes")
    with pytest.raises(sl.InvalidMeshError, match="non-finite"):
        sl.Mesh(over + np.array([[np.nan, 0, 0], [0, 0, 0], [0, 0, 0]]))


def test_derived_meshes_pickles_and_normals_keep_the_origin():
    far = _moved(SPHERE, FAR)
    exact = far.absolute_positions
    for derived in (far.flat(), far.compute_vertex_normals("angle"), far.with_colors((1, 0, 0)),
                    far.without("normal"), pickle.loads(pickle.dumps(far))):
        assert derived.recentered
        np.testing.assert_array_equal(derived.origin, far.origin)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(far)).positions, far.positions)
    # vertex normals at 1e7 are those of the sphere at the origin (float64 on the offsets)
    np.testing.assert_allclose(far.compute_vertex_normals("area").normals,
                               SPHERE.compute_vertex_normals("area").normals, atol=1e-6)
    np.testing.assert_allclose(far.face_normals(), SPHERE.face_normals(), atol=1e-6)
    # transformed: float64 on the absolute positions, re-placed by the rule
    moved = far.transformed(sl.translation(-FAR))
    assert not moved.recentered
    np.testing.assert_allclose(moved.positions, SPHERE.positions, atol=1e-6)
    back = SPHERE.transformed(sl.translation(FAR))
    assert back.recentered
    np.testing.assert_allclose(back.absolute_positions, exact, atol=1e-6)
    # concatenate: one float64 origin for parts at different places
    both = sl.Mesh.concatenate([far, _moved(SPHERE, FAR + (3.0, 0, 0))])
    np.testing.assert_allclose(both.absolute_positions[:642], exact, atol=1e-6)
    np.testing.assert_allclose(both.absolute_positions[642:], exact + (3.0, 0, 0), atol=1e-6)
    mixed = sl.Mesh.concatenate([far, SPHERE])                 # one far, one at 0: no precision to keep
    np.testing.assert_allclose(mixed.absolute_positions[642:], SPHERE.positions, atol=2.0)


def test_scene_file_round_trip_is_exact(tmp_path):
    far = _moved(SPHERE, FAR)
    effect = sl.BasicEffect(shading="phong")
    effect.enable_default_lighting()
    scene = Scene(meshes=[SceneMesh(mesh=far, effect=effect)],
                  camera=sl.Camera(eye=tuple(FAR + (0.0, 0.5, 3.0)), target=tuple(FAR)), size=(32, 32))
    for path in (tmp_path / "s.toml", tmp_path / "s.json"):
        again = Scene.load(scene.save(path))
        m = again.meshes[0].mesh
        np.testing.assert_array_equal(m.origin, far.origin)
        np.testing.assert_array_equal(m.positions, far.positions)
    np.testing.assert_array_equal(Scene.from_dict(scene.to_dict()).render().rgba, scene.render().rgba)


# ----------------------------------------------------------------------------- rendering

def _lit(shading: str, blend: str = "opaque", offset=(0.0, 0.0, 0.0)) -> sl.BasicEffect:
    e = sl.BasicEffect(shading=shading, diffuse_color=(0.8, 0.5, 0.3), specular_power=24.0)
    e.enable_default_lighting()
    light_at = tuple(np.asarray(offset) + (2.0, 1.5, 2.5))
    e.point_lights = [sl.PointLight(position=light_at, diffuse_color=(0.3, 0.3, 0.3))]
    if blend != "opaque":
        e.blend, e.alpha, e.depth_sort = blend, 0.6, "triangles"
    return e


def _camera(offset) -> sl.Camera:
    return sl.Camera(eye=tuple(offset + (0.4, 0.9, 3.0)), target=tuple(offset + (0.0, 0.1, 0.0)), near=0.5, far=10.0)


@pytest.mark.parametrize("case", ("flat", "gouraud", "phong", "blended"))
def test_sphere_at_1e7_renders_as_at_the_origin_and_as_the_reference(make_renderer, case):
    # The hard case: the same sphere, lights and camera at 0 and 1e7 from the origin.
    shading, blend = ("phong", "alpha") if case == "blended" else (case, "opaque")
    r = make_renderer(SIZE, dtype="u1")
    frames, refs = [], []
    for offset in (np.zeros(3), FAR):
        mesh = SPHERE if not offset.any() else _moved(SPHERE, offset)
        e = _lit(shading, blend, offset)
        frames.append(r.render(mesh, e, camera=_camera(offset), clear_color=(0, 0, 0, 1)).rgba.astype(int))
        refs.append(render_reference(mesh, e, SIZE, camera=_camera(offset), clear_color=(0, 0, 0, 1), dtype="u1"))
    near, far = frames
    cov = near[..., 0] > 0
    assert cov.sum() > 1000
    assert np.abs(far - near).max() <= 1, np.argwhere(np.abs(far - near).max(axis=-1) > 1)[:5]
    # interior: one triangle's 3x3 for flat shading (the face colour changes at each edge),
    # else one draw's (away from the silhouette)
    ids = refs[0].triangle_id if shading == "flat" else np.where(np.asarray(refs[0].triangle_id) >= 0, 0, -1)
    inside = interior_mask(ids)
    assert inside.sum() > (40 if shading == "flat" else 800), inside.sum()
    for frame, ref in zip(frames, refs, strict=True):
        diff = np.abs(frame - to_uint8(ref.rgba).astype(int)).max(axis=-1)
        assert diff[inside].max() <= 1
    np.testing.assert_array_equal(to_uint8(refs[0].rgba), to_uint8(refs[1].rgba))


def test_hlsl_specular_effect_at_1e7(make_renderer):
    r = make_renderer(SIZE, dtype="u1")
    out = []
    for offset in (np.zeros(3), FAR):
        mesh = SPHERE if not offset.any() else _moved(SPHERE, offset)
        e = sl.SpecularEffect(diffuse_color=(0.8, 0.5, 0.3), light_direction=(-0.5, -0.6, -0.6), specular_power=24.0)
        out.append(r.render(mesh, e, camera=_camera(offset), clear_color=(0, 0, 0, 1)).rgba.astype(int))
    assert (out[0][..., 0] > 0).sum() > 1000
    assert np.abs(out[1] - out[0]).max() <= 1


def test_two_blended_far_meshes_draw_back_to_front(make_renderer):
    # _draw_order compares the meshes' centres in view space: with origins folded in it
    # must still see which one is nearer (the same picture as at the origin).
    r = make_renderer(SIZE, dtype="u1")
    out = []
    for offset in (np.zeros(3), FAR):
        pairs = []
        for dz, colour in ((0.0, (1, 0, 0)), (-1.5, (0, 0, 1))):
            m = _moved(SPHERE.without("normal"), offset + (0.3 * (dz != 0), 0, dz))
            e = sl.BasicEffect(diffuse_color=colour, alpha=0.5, blend="alpha")
            pairs.append((m, e))
        out.append(r.render(pairs, camera=_camera(offset), clear_color=(0, 0, 0, 1)).rgba.astype(int))
    assert np.abs(out[1] - out[0]).max() <= 1


def test_mesh_load_keeps_a_far_file_exact(tmp_path):
    # The Mesh.load reproducer: an OBJ of the sphere at (5e6, 4e6, 0), read in float64.
    exact = SPHERE.positions.astype(np.float64) + (5e6, 4e6, 0.0)
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in exact.tolist()]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in SPHERE.indices.tolist()]
    path = tmp_path / "far.obj"
    path.write_text("\n".join(lines) + "\n")
    m = sl.Mesh.load(path)
    assert m.recentered and m.n_vertices == 642
    assert len(np.unique(m.absolute_positions[:, 0])) == len(np.unique(SPHERE.positions[:, 0]))
    np.testing.assert_allclose(m.absolute_positions, exact, atol=1e-6)
    with pytest.warns(PrecisionWarning):
        lossy = sl.Mesh.load(path, recenter=False)
    assert len(np.unique(lossy.positions[:, 0])) < 10



def test_an_origin_beyond_float32_is_refused_naming_the_positions(make_renderer):
    # a fuzz case: three positions at 3.5e38 (beyond float32) and no triangles are stored as a
    # float64 origin; folding it into world @ view overflowed the float32 upload (a RuntimeWarning,
    # inf on the GPU) instead of raising an error that names the positions
    mesh = sl.Mesh(positions=np.full((3, 3), 3.5e38), indices=np.zeros((0, 3), np.int64),
                   texcoords=np.zeros((3, 2)))
    assert mesh.recentered
    r = make_renderer(SIZE)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(sl.InvalidArgumentError, match=r"mesh: its positions' origin.*float32"):
            r.render(mesh, sl.BasicEffect(), camera=sl.Camera(eye=(0, 0, 3)))
    assert r.ctx.error == "GL_NO_ERROR"
