"""The shadow plan cache (shadelab.shadow_cache.ShadowPlanCache): a cached frame's shadow plan is the one made afresh.

A renderer keeps the light matrices and receiver uniforms of recent frames and takes them again where a
frame's inputs are those of a recent one.  Here random scenes (directional, spot and point lights with and
without fitted bounds and ranges, worlds, cameras, recentred meshes, casters and receivers switched
on and off) go through sequences of frames, each changing one input or none, and every frame's plan
through one cache is held to the plan made without one: every float64 matrix, hence every float32 one
uploaded, byte for byte, and every uniform's bytes.  Then each part of the cache's keys on its own: a
receiver's lights changed in place, replaced by new ones at the same version, moved between its lists; the
frame's scene lights; a light's fields; the context's texture limit; a new mesh at a dead one's id (each
test fails when its part of the key is left out).
"""

from __future__ import annotations

import numpy as np
import pytest

import shadelab as s
from shadelab.effects import TargetFormat
from shadelab.plan import plan_frame
from shadelab.shadow_cache import ShadowPlanCache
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
            assert c.clip_f32 == d.clip_f32 == b"".join(x.astype(np.float32).tobytes()   # what the depth pass uploads
                                                        for x in (c.face_clip or (c.to_light_clip,)))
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


def _lit(light, **kw):
    e = s.BasicEffect(lighting_enabled=True, shading="phong", **kw)
    e.directional_light0 = light
    return e


def _frames_match(draws, cam, steps, lights=None):
    """Plan each frame through one cache and afresh after each step (a callable changing an input)."""
    cache, fmt = ShadowPlanCache(), TargetFormat()
    for step in (lambda: None, *steps):
        step()
        _same(plan_frame(draws, cam, fmt, size=SIZE, shadow_cache=cache, lights=lights).shadows,
              plan_frame(draws, cam, fmt, size=SIZE, lights=lights).shadows)


def _two_draws():
    sun = s.DirectionalLight(direction=(-0.3, -1.0, -0.2), cast_shadows=True, shadow_map_size=64)
    floor, ball = _lit(sun), _lit(sun)
    floor.world, ball.world = rotation_x(-90), translation((0.0, 1.0, 0.0))
    cam = s.Camera(eye=(2.0, 3.0, 5.0), target=(0.0, 0.5, 0.0))
    return [(MESHES[0], floor), (MESHES[1], ball)], sun, cam


def test_a_receivers_slots_follow_its_lights_changed_in_place():
    """The slots of an effect are kept by its lights' versions: a light switched to cast, or off, in place."""
    draws, sun, cam = _two_draws()
    spot = s.SpotLight(position=(0.0, 4.0, 0.0), direction=(0.0, -1.0, 0.0), cutoff=40.0, shadow_map_size=64)
    draws[1][1].spot_lights = [spot]
    _frames_match(draws, cam, [lambda: setattr(spot, "cast_shadows", True),     # a second map for draw 1
                               lambda: setattr(sun, "enabled", False),          # its first slot goes
                               lambda: setattr(sun, "enabled", True),
                               lambda: setattr(spot, "cast_shadows", False)])


def test_a_receivers_slots_follow_its_lights_replaced():
    """... and by the lights' identities: a new light at the same version, in a slot or a list changed in place."""
    draws, sun, cam = _two_draws()
    e = draws[1][1]
    lamp = s.PointLight(position=(1.0, 3.0, 0.0), cast_shadows=True, shadow_map_size=64)
    _frames_match(draws, cam, [
        lambda: setattr(e, "directional_light1", s.DirectionalLight(direction=(0.2, -1.0, 0.1),
                                                                    cast_shadows=True, shadow_map_size=64)),
        lambda: e.point_lights.append(lamp),                                 # the effect's own list, in place
        lambda: e.point_lights.__setitem__(0, s.PointLight(position=(-1.0, 3.0, 0.0), cast_shadows=True,
                                                           shadow_map_size=64)),
        lambda: setattr(e, "directional_light1", s.DirectionalLight())])      # version 0 again, casting no more


def test_a_receivers_slots_follow_the_frames_scene_lights():
    """... and by the frame's scene lights: one switched to cast in place, then another in its place."""
    draws, sun, cam = _two_draws()
    scene = [s.SpotLight(position=(0.5, 4.0, 0.0), direction=(0.0, -1.0, 0.1), cutoff=35.0, shadow_map_size=64)]
    _frames_match(draws, cam, [lambda: setattr(scene[0], "cast_shadows", True),
                               lambda: scene.__setitem__(0, s.SpotLight(position=(0.5, 4.0, 0.0), cutoff=35.0,
                                                                        direction=(0.1, -1.0, 0.0))),
                               lambda: scene.__setitem__(0, s.SpotLight(position=(0.5, 4.0, 0.0), cutoff=35.0,
                                                                        direction=(0.1, -1.0, 0.0),
                                                                        cast_shadows=True, shadow_map_size=64))],
                   lights=scene)


def test_a_lights_key_follows_its_fields_changed_in_place():
    """A map's light is keyed by its fields at its version: each field the matrices or uniforms read, in place."""
    draws, sun, cam = _two_draws()
    _frames_match(draws, cam, [lambda: setattr(sun, "direction", (0.3, -1.0, -0.2)),
                               lambda: setattr(sun, "shadow_map_size", 128),
                               lambda: setattr(sun, "shadow_bias", 0.01),
                               lambda: setattr(sun, "shadow_filter", "pcf"),
                               lambda: setattr(sun, "shadow_bounds", ((-3.0, -1.0, -3.0), (3.0, 2.0, 3.0)))])


def test_two_equal_lights_share_a_map_through_the_cache():
    """Lights equal in every field (a scene file's copies) share one map, cached or not; one changed: two."""
    draws, sun, cam = _two_draws()
    twin = sun.copy()
    draws[1][1].directional_light0 = twin
    cache, fmt = ShadowPlanCache(), TargetFormat()
    for n in (1, 1, 2):
        if n == 2:
            twin.shadow_bias = 0.02
        cached = plan_frame(draws, cam, fmt, size=SIZE, shadow_cache=cache).shadows
        _same(cached, plan_frame(draws, cam, fmt, size=SIZE).shadows)
        assert len(cached.maps) == n


def test_a_receivers_slots_follow_which_list_holds_a_light():
    """... and by each light's list: a light moved from one list to another, the others' order kept."""
    draws, sun, cam = _two_draws()
    e = draws[1][1]
    odd = s.SpotLight(position=(0.0, 3.0, 1.0), direction=(0.0, -1.0, 0.0))     # shines as a point light there
    lamp = s.PointLight(position=(1.0, 3.0, 0.0), cast_shadows=True, shadow_map_size=64)
    e.point_lights, e.lights = [odd], [lamp]                # lamp: point light 1
    _frames_match(draws, cam, [lambda: (e.point_lights.clear(), e.spot_lights.append(odd))])   # lamp: point 0


def test_a_frame_taken_whole_from_the_cache_still_checks_the_contexts_texture_limit():
    """The frame key holds GL_MAX_TEXTURE_SIZE: the same frame through a smaller context's limit is refused."""
    draws, sun, cam = _two_draws()
    cache, fmt = ShadowPlanCache(), TargetFormat()
    for _ in range(2):
        plan_frame(draws, cam, fmt, size=SIZE, shadow_cache=cache, max_texture_size=64)
    with pytest.raises(s.InvalidArgumentError, match="shadow_map_size: expected at most this context's "
                                                     "GL_MAX_TEXTURE_SIZE=32, got 64"):
        plan_frame(draws, cam, fmt, size=SIZE, shadow_cache=cache, max_texture_size=32)


def test_a_frame_is_taken_whole_only_with_the_very_meshes_it_was_planned_with(monkeypatch):
    """The frame key names meshes by id; a new mesh at a dead one's address (here: every mesh at one id)
    is found out by the entry's weak references, and the frame is planned afresh."""
    import shadelab.shadow_cache as sc

    monkeypatch.setattr(sc, "id", lambda o: 7 if isinstance(o, s.Mesh) else id(o), raising=False)
    draws, sun, cam = _two_draws()
    _frames_match(draws, cam, [lambda: draws.__setitem__(1, (s.uv_sphere(5, 9, 1.2), draws[1][1])),
                               lambda: draws.__setitem__(0, (s.plane(9.0, 1), draws[0][1]))])
