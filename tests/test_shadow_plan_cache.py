"""The shadow plan cache (shadelab.shadows.ShadowPlanCache): a cached frame's shadow plan is the one computed afresh.

A renderer keeps the light matrices and receiver uniforms of recent frames and takes them again where a
frame's inputs are those of a recent one.  Here random scenes (directional, spot and point lights with and
without fitted bounds and ranges, worlds, cameras, recentred meshes, casters and receivers switched
on and off) go through sequences of frames, each changing one input or none, and every frame's plan
through one cache is held to the plan made without one: every float64 matrix, hence every float32 one
uploaded, byte for byte, and every uniform's bytes.
"""

from __future__ import annotations

import numpy as np
import pytest

import shadelab as s
from shadelab.effects import TargetFormat
from shadelab.plan import plan_frame
from shadelab.shadows import ShadowPlanCache
from shadelab.transforms import rotation_x, rotation_y, scaling, translation

SIZE = (32, 24)
MESHES = (s.plane(6.0, 1), s.uv_sphere(4, 8, 0.5), s.cube(1.0),
          s.Mesh(s.cube(0.5).positions + np.float32(40.0), s.cube(0.5).indices, normals=s.cube(0.5).normals,
                 recenter=True))


def _vec(rng, scale=1.0):
    return tuple(float(x) for x in rng.normal(size=3) * scale)


def _light(rng, kind):
    common = {"cast_shadows": True, "shadow_map_size": int(rng.choice([64, 128, 256])),
              "shadow_bias": float(rng.uniform(0.0, 0.01)), "shadow_slope_bias": float(rng.uniform(0.0, 0.01)),
              "normal_offset": float(rng.uniform(0.0, 0.05)), "shadow_filter": str(rng.choice(["hard", "pcf"]))}
    if kind == "directional":
        d = _vec(rng)
        if rng.random() < 0.3:           # near the Y axis: the basis's other up vector
            d = (float(rng.normal() * 0.05), float(rng.choice([-1.0, 1.0])), float(rng.normal() * 0.05))
        bounds = None
        if rng.random() < 0.3:
            lo = np.array(_vec(rng, 2.0))
            bounds = (tuple(lo), tuple(lo + rng.uniform(0.5, 4.0, 3)))
        return s.DirectionalLight(direction=d, shadow_bounds=bounds, **common)
    pos = tuple(float(x) for x in rng.normal(size=3) * 2.0 + (0.0, 4.0, 0.0))
    rng_ = (float(rng.uniform(0.05, 0.5)), float(rng.uniform(6.0, 20.0))) if rng.random() < 0.3 else None
    if kind == "spot":
        return s.SpotLight(position=pos, direction=tuple(-np.array(pos) + rng.normal(size=3) * 0.5),
                           cutoff=float(rng.uniform(10.0, 80.0)), shadow_range=rng_, **common)
    return s.PointLight(position=pos, shadow_range=rng_, **common)


def _world(rng):
    return (scaling(tuple(rng.uniform(0.5, 2.0, 3))) @ rotation_x(float(rng.uniform(-180, 180)))
            @ rotation_y(float(rng.uniform(-180, 180))) @ translation(_vec(rng, 2.0)))


def _scene(rng):
    lights = [_light(rng, k) for k in rng.choice(["directional", "spot", "point"], size=int(rng.integers(1, 4)))]
    draws = []
    for _ in range(int(rng.integers(2, 5))):
        e = s.BasicEffect(lighting_enabled=True, shading="phong")
        e.directional_light0.enabled = False
        for light in lights:
            if isinstance(light, s.DirectionalLight):
                e.directional_light1 = light
            elif isinstance(light, s.SpotLight):
                e.spot_lights = [*e.spot_lights, light]
            else:
                e.point_lights = [*e.point_lights, light]
        e.world = _world(rng)
        e.casts_shadow = bool(rng.random() < 0.8)
        e.receives_shadow = bool(rng.random() < 0.8)
        draws.append((MESHES[int(rng.integers(len(MESHES)))], e))
    return draws, lights


def _camera(rng):
    return s.Camera(eye=tuple(np.array(_vec(rng, 4.0)) + (0.0, 3.0, 8.0)), target=_vec(rng, 0.5))


def _change(rng, draws, lights, cam):
    """One input changed at random (or none: the frame again)."""
    what = int(rng.integers(7))
    if what == 1:
        cam = _camera(rng)
    elif what == 2:
        draws[int(rng.integers(len(draws)))][1].world = _world(rng)
    elif what == 3:
        i = int(rng.integers(len(draws)))
        draws[i] = (MESHES[int(rng.integers(len(MESHES)))], draws[i][1])
    elif what == 4:
        e = draws[int(rng.integers(len(draws)))][1]
        e.casts_shadow = not e.casts_shadow
    elif what == 5:       # a light field the matrices depend on, or one that only the lookup reads
        light = lights[int(rng.integers(len(lights)))]
        field = str(rng.choice(["shadow_bias", "normal_offset", "direction" if hasattr(light, "direction")
                                else "position"]))
        setattr(light, field, _vec(rng) if field in ("direction", "position") else float(rng.uniform(0.0, 0.01)))
    elif what == 6 and isinstance(lights[0], (s.SpotLight, s.PointLight)):
        lights[0].position = tuple(float(x) for x in np.array(lights[0].position) + rng.normal(size=3) * 0.3)
    return draws, cam


def _same(a, b):
    """Two shadow plans hold the same values, array for array, byte for byte."""
    if a is None or b is None:
        assert a is b
        return
    assert len(a.maps) == len(b.maps)
    for m, n in zip(a.maps, b.maps, strict=True):
        assert (m.kind, m.light, m.size, m.bias, m.slope_bias, m.normal_offset, m.filter, m.kernel, m.texels) == \
               (n.kind, n.light, n.size, n.bias, n.slope_bias, n.normal_offset, n.filter, n.kernel, n.texels)
        assert m.view.tobytes() == n.view.tobytes() and m.projection.tobytes() == n.projection.tobytes()
        assert [f.tobytes() for f in m.faces] == [f.tobytes() for f in n.faces]
        assert len(m.casters) == len(n.casters)
        for c, d in zip(m.casters, n.casters, strict=True):
            assert c.index == d.index and c.mesh is d.mesh
            for x, y in ((c.to_light_clip, d.to_light_clip), (c.to_world, d.to_world), *zip(c.face_clip, d.face_clip,
                                                                                             strict=True)):
                assert x.tobytes() == y.tobytes()
                assert x.astype(np.float32).tobytes() == y.astype(np.float32).tobytes()
    assert a.receivers.keys() == b.receivers.keys()
    for k, r in a.receivers.items():
        q = b.receivers[k]
        assert r.maps == q.maps and r.lights == q.lights and r.uniforms == q.uniforms
        assert [x.tobytes() for x in r.to_light_clip] == [x.tobytes() for x in q.to_light_clip]


@pytest.mark.parametrize("seed", range(12))
def test_a_cached_shadow_plan_is_the_plan_made_afresh(seed):
    rng = np.random.default_rng(seed)
    draws, lights = _scene(rng)
    cam = _camera(rng)
    cache = ShadowPlanCache()
    fmt = TargetFormat()
    for _ in range(40):
        draws, cam = _change(rng, draws, lights, cam)
        cached = plan_frame(draws, cam, fmt, size=SIZE, shadow_cache=cache).shadows
        fresh = plan_frame(draws, cam, fmt, size=SIZE).shadows
        _same(cached, fresh)
    assert cache.hits > 20 and cache.misses > 5          # both paths ran


def test_the_cache_holds_meshes_weakly_and_a_new_mesh_is_planned_afresh():
    import gc
    import weakref

    rng = np.random.default_rng(99)
    draws, _ = _scene(rng)
    for _, e in draws:
        e.casts_shadow = e.receives_shadow = True
    cache, fmt, cam = ShadowPlanCache(), TargetFormat(), _camera(rng)
    sphere = s.uv_sphere(5, 9, 0.7)
    draws[0] = (sphere, draws[0][1])
    plan_frame(draws, cam, fmt, size=SIZE, shadow_cache=cache)
    held = weakref.ref(sphere)
    draws[0] = (s.uv_sphere(3, 6, 1.5), draws[0][1])      # another mesh (maybe at the dead one's address)
    del sphere
    gc.collect()
    assert held() is None                                 # the cache does not keep a mesh alive
    misses = cache.misses
    _same(plan_frame(draws, cam, fmt, size=SIZE, shadow_cache=cache).shadows,
          plan_frame(draws, cam, fmt, size=SIZE).shadows)
    assert cache.misses > misses


def test_a_renderer_plans_shadows_through_its_cache(make_renderer):
    rng = np.random.default_rng(7)
    draws, _ = _scene(rng)
    for _, e in draws:
        e.receives_shadow = True
    cam = _camera(rng)
    r = make_renderer(SIZE)
    first = r.render(draws, camera=cam).rgba.copy()
    hits = r._shadow_plans.hits
    np.testing.assert_array_equal(r.render(draws, camera=cam).rgba, first)
    assert r._shadow_plans.hits > hits
    r._shadow_plans = None                                # no cache: the same frame
    np.testing.assert_array_equal(r.render(draws, camera=cam).rgba, first)
