"""The frame plan (shadelab.plan): one place that decides a frame, GL-free, for both executors."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import shadelab as sl
from shadelab.effects import TargetFormat
from shadelab.errors import InvalidArgumentError
from shadelab.hlsl_effects import SpecularEffect
from shadelab.plan import GL, REFERENCE, pair_draws, plan_frame
from shadelab.reference import render_reference

CAM = sl.Camera(eye=(0.5, 1.0, 4.0), fov_y=40.0, near=0.5, far=20.0)


def test_plan_imports_without_moderngl():
    # shadelab/__init__ opens contexts (moderngl); the plan and every module it imports must not need it:
    # the package is entered without running its __init__, with moderngl blocked
    pkg = str(Path(sl.__file__).parent)
    code = (
        "import sys, types\n"
        "sys.modules['moderngl'] = None  # any import of it fails\n"
        f"pkg = types.ModuleType('shadelab'); pkg.__path__ = [{pkg!r}]; sys.modules['shadelab'] = pkg\n"
        "import numpy as np\n"
        "from shadelab.plan import plan_frame\n"
        "from shadelab.effects import BasicEffect, TargetFormat\n"
        "from shadelab.primitives import uv_sphere\n"
        "from shadelab.camera import Camera\n"
        "p = plan_frame([(uv_sphere(4, 8), BasicEffect(lighting_enabled=True))], Camera(), TargetFormat(),"
        " size=(8, 8))\n"
        "assert len(p.draws) == 1 and 'moderngl' not in [m for m in sys.modules if sys.modules[m] is not None]\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def _lit_effect():
    e = sl.BasicEffect(lighting_enabled=True, shading="phong")
    e.point_lights.append(sl.PointLight(position=(1.0, 2.0, 3.0)))
    return e


def test_plan_leaves_the_effects_untouched_and_uses_the_camera():
    e = _lit_effect()
    before_view, before_proj, before_dirty = e.view, e.projection, e.dirty
    plan = plan_frame([(sl.uv_sphere(6, 12), e)], CAM, TargetFormat(), size=(40, 20))
    assert np.array_equal(e.view, before_view) and np.array_equal(e.view, np.eye(4))
    assert np.array_equal(e.projection, before_proj) and np.array_equal(e.projection, np.eye(4))
    assert before_dirty == sl.effects.EffectDirtyFlags.ALL
    d = plan.draws[0]
    assert np.array_equal(d.view, CAM.view)
    assert np.array_equal(d.projection, CAM.projection_for(2.0))
    assert np.array_equal(d.world_view, CAM.view)            # world is the identity
    # the float64 view-space light: the point light's position through the camera's view
    want = (np.array([1.0, 2.0, 3.0, 1.0]) @ CAM.view)[:3]
    assert np.allclose(d.prepared.lighting.point_lights[0].position, want, rtol=0, atol=1e-15)
    # without a camera, the effect's own matrices (the identity here)
    plan2 = plan_frame([(sl.uv_sphere(6, 12), e)], None, TargetFormat(), size=(40, 20))
    assert np.array_equal(plan2.draws[0].view, np.eye(4))
    assert np.allclose(plan2.draws[0].prepared.lighting.point_lights[0].position, [1.0, 2.0, 3.0])


def test_hlsl_effect_planned_with_a_camera_is_untouched():
    e = SpecularEffect()
    plan = plan_frame([(sl.uv_sphere(6, 12), e)], CAM, TargetFormat(), size=(32, 32))
    assert np.array_equal(e.view, np.eye(4)) and np.array_equal(e.projection, np.eye(4))
    u = plan.draws[0].prepared.uniforms
    assert u["view"] == np.asarray(CAM.view, dtype=np.float32).tobytes()
    assert u["eye_position"] == np.asarray(CAM.eye, dtype=np.float32).tobytes()   # derived from the camera
    # and the next frame without a camera goes back to the effect's identity
    u2 = plan_frame([(sl.uv_sphere(6, 12), e)], None, TargetFormat(), size=(32, 32)).draws[0].prepared.uniforms
    assert u2["view"] == np.eye(4, dtype=np.float32).tobytes()


def test_draw_order_opaque_as_given_then_blended_back_to_front():
    near, far, mid = (sl.uv_sphere(4, 8).transformed(sl.translation((0, 0, z))) for z in (1.0, -4.0, -1.0))
    glass = [sl.BasicEffect(blend="alpha", alpha=0.5) for _ in range(2)]
    opaque = [sl.BasicEffect(), sl.BasicEffect()]
    draws = [(near, glass[0]), (mid, opaque[0]), (far, glass[1]), (near, opaque[1])]
    plan = plan_frame(draws, CAM, TargetFormat(), size=(16, 16))
    assert [d.index for d in plan.draws] == [1, 3, 2, 0]
    assert [d.index for d in plan.given] == [0, 1, 2, 3]
    assert [d.index for d in plan.blended] == [2, 0]


def test_clear_colour_is_encoded_for_an_srgb_target():
    plan = plan_frame([], None, TargetFormat("u1", srgb=True), size=(4, 4), clear_color=(0.5, 2.0, -1.0, 1.5))
    # the exact sRGB curve at 0.5: 1.055 * 0.5 ** (1 / 2.4) - 0.055
    assert plan.clear_color == pytest.approx((1.055 * 0.5 ** (1 / 2.4) - 0.055, 1.0, 0.0, 1.0), abs=1e-12)
    assert plan_frame([], None, TargetFormat("f4"), size=(4, 4), clear_color=(0.5, 2.0, -1.0, 1.5)).clear_color \
        == (0.5, 2.0, -1.0, 1.5)


def test_plan_validation_messages_are_the_executors():
    bare = sl.Mesh(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]))
    with pytest.raises(InvalidArgumentError, match="draws\\[0\\] mesh: lighting needs vertex normals"):
        plan_frame([(bare, sl.BasicEffect(lighting_enabled=True))], None, TargetFormat(), size=(4, 4))
    with pytest.raises(InvalidArgumentError, match=r"draws\[0\] effect: the reference implements BasicEffect"):
        plan_frame([(bare, SpecularEffect())], None, TargetFormat(), size=(4, 4), executor=REFERENCE)
    with pytest.raises(InvalidArgumentError, match=r"draws\[0\] effect: expected a shadelab Effect, got str"):
        plan_frame(pair_draws([(bare, "x")], None, GL), None, TargetFormat(), size=(4, 4))
    with pytest.raises(InvalidArgumentError, match=r"camera: expected Camera\(reversed_z=True\) to match "
                                                   r"render_reference\(reversed_z=True\)"):
        plan_frame([], CAM, TargetFormat(), size=(4, 4), reversed_z=True, executor=REFERENCE)


@pytest.mark.gl
def test_render_with_a_camera_leaves_the_effect_untouched(make_renderer):
    r = make_renderer((32, 32))
    mesh = sl.color_cube()
    e = sl.BasicEffect(vertex_color_enabled=True)
    with_cam = r.render(mesh, e, camera=CAM).rgba.copy()
    assert np.array_equal(e.view, np.eye(4)) and np.array_equal(e.projection, np.eye(4))
    # a later frame without a camera draws with the effect's own (identity) matrices, not the camera's
    without = r.render(mesh, e).rgba
    fresh = r.render(mesh, sl.BasicEffect(vertex_color_enabled=True)).rgba
    assert np.array_equal(without, fresh)
    assert not np.array_equal(without, with_cam)
    # and the camera frame is still what a fresh effect draws with that camera
    assert np.array_equal(r.render(mesh, sl.BasicEffect(vertex_color_enabled=True), camera=CAM).rgba, with_cam)


def test_render_reference_with_a_camera_leaves_the_effect_untouched():
    mesh = sl.uv_sphere(6, 12)
    e = _lit_effect()
    a = render_reference(mesh, e, (24, 24), camera=CAM)
    assert np.array_equal(e.view, np.eye(4)) and np.array_equal(e.projection, np.eye(4))
    b = render_reference(mesh, e, (24, 24))
    fresh = render_reference(mesh, _lit_effect(), (24, 24))
    assert np.array_equal(b.rgba, fresh.rgba)
    assert not np.array_equal(a.rgba, b.rgba)


def _fresh_copy(e):
    """An effect in e's state that has never been prepared (no per-frame caches)."""
    f = sl.BasicEffect(lighting_enabled=e.lighting_enabled, shading=e.shading, world=e.world, view=e.view,
                       projection=e.projection, fog_enabled=e.fog_enabled, two_sided=e.two_sided)
    f.material = e.material.copy()
    f.ambient_light_color = e.ambient_light_color
    for i, light in enumerate(e.directional_lights):
        setattr(f, f"directional_light{i}", light.copy())
    f.point_lights = [light.copy() for light in e.point_lights]
    f.spot_lights = [light.copy() for light in e.spot_lights]
    return f


def test_prepare_frame_after_frame_matches_a_fresh_effect():
    # the per-frame path keeps the variant and the non-matrix uniforms between frames: every
    # frame's uniforms, variant and view-space lights must be those of an effect prepared once
    rng = np.random.default_rng(7)
    e = _lit_effect()
    e.spot_lights.append(sl.SpotLight(position=(0.0, 3.0, 0.0), direction=(0, -1, 0), cutoff=30.0))
    e.directional_light1.enabled = True
    fmt = TargetFormat("u1")
    for step in range(40):
        kind = step % 5
        if kind == 0:
            e.world = sl.rotation((rng.normal(), rng.normal(), 1.0), float(rng.uniform(0, 360)))
        elif kind == 1:
            e.point_lights[0].diffuse_color = tuple(rng.uniform(0, 1, 3))
        elif kind == 2:
            e.material.specular_power = float(rng.uniform(1, 64))
        elif kind == 3 and step < 20:
            e.point_lights.append(sl.PointLight(position=tuple(rng.normal(size=3))))
        elif kind == 4:
            e.fog_enabled = not e.fog_enabled
        cam = sl.Camera(eye=tuple(rng.normal(size=3) * 3 + (0, 0, 6)))
        view, proj = cam.view, cam.projection_for(1.0)
        p = e.prepare(fmt, view=view, projection=proj)
        q = _fresh_copy(e).prepare(fmt, view=view, projection=proj)
        assert p.key == q.key, step
        assert p.uniforms == q.uniforms, step
        assert len(p.lighting.point_lights) == len(e.point_lights)
        for a, b in zip(p.lighting.point_lights, q.lighting.point_lights, strict=True):
            assert np.array_equal(a.position, b.position) and np.array_equal(a.diffuse_color, b.diffuse_color)
        assert np.array_equal(p.lighting.spot_lights[0].direction, q.lighting.spot_lights[0].direction)
        # the effect's own matrices were never touched by the frames' camera
        assert np.array_equal(e.view, np.eye(4))
        # the same frame again: the prepared draw as it was
        assert e.prepare(fmt, view=view, projection=proj) is p


def test_one_effect_drawn_into_a_linear_then_an_srgb_target_then_linear_again():
    """The prepared draw kept between frames is per target: sRGB output is a different variant."""
    m = sl.uv_sphere()
    cam = sl.Camera(eye=(0, 0, 3))

    def effect():
        e = sl.BasicEffect()
        e.enable_default_lighting()
        return e

    shared = effect()
    with sl.Renderer((16, 16)) as lin, sl.Renderer((16, 16), srgb=True) as srgb:
        first = lin.render(m, shared, camera=cam).rgba
        encoded = srgb.render(m, shared, camera=cam).rgba
        again = lin.render(m, shared, camera=cam).rgba
        np.testing.assert_array_equal(encoded, srgb.render(m, effect(), camera=cam).rgba)
        np.testing.assert_array_equal(first, lin.render(m, effect(), camera=cam).rgba)
    np.testing.assert_array_equal(again, first)
    assert (encoded[8, 8, :3] > first[8, 8, :3]).all()  # the sRGB curve brightens a mid-grey lit pixel
