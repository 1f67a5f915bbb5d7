"""What the shadow tests share: a lit Phong effect, the GPU held to the map model, the four frames of a hard case.

Used by tests/test_shadows.py, test_point_shadows.py, test_shadow_hard_cases.py and
test_point_shadow_hard_cases.py (each keeps its own scene, lights and camera).
"""

from __future__ import annotations

import numpy as np

import shadelab as s
from shadelab.reference import interior_mask, render_reference


def shadow_effect(world, color, dirs=(), spots=(), points=None, ambient=0.15, **kw):
    """A lit Phong BasicEffect: directional light 0 off, then ``dirs`` in slots 0.., ``spots``, ``points``."""
    e = s.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=color,
                      ambient_light_color=(ambient, ambient, ambient), **kw)
    e.directional_light0.enabled = False
    for i, light in enumerate(dirs):
        setattr(e, f"directional_light{i}", light)
    e.spot_lights = list(spots)
    if points is not None:
        e.point_lights = list(points)
    e.world = world
    return e


def held(make_renderer, draws, size, camera):
    """The GPU (RGBA8) against the map model: (diff, inner, ref, shadowed).

    ``diff`` the per-pixel largest channel difference, ``inner`` the interior pixels that are not shadow
    knife edges, ``ref`` the model's ReferenceFrame, ``shadowed`` the pixels darker than the unshadowed
    reference by more than 8/255.
    """
    r = make_renderer(size)
    gpu = r.render(draws, camera=camera).rgba.astype(np.int64)
    ref = render_reference(draws, size=size, camera=camera, dtype="u1")
    want = ref.to_uint8().astype(np.int64)
    none = render_reference(draws, size=size, camera=camera, dtype="u1", shadows="none").to_uint8()
    shadowed = np.abs(none.astype(np.int64) - want).max(axis=2) > 8
    inner = interior_mask(ref.triangle_id) & ~ref.shadow_knife
    diff = np.abs(gpu - want).max(axis=2)
    return diff, inner, ref, shadowed


def frames(r, draws, cam, size, samples=0):
    """GPU (uint8), the map model, the exact shadow and the unshadowed reference."""
    gpu = r.render(draws, camera=cam).rgba
    model = render_reference(draws, size=size, camera=cam, dtype="u1", samples=samples)
    exact = render_reference(draws, size=size, camera=cam, dtype="u1", shadows="exact", samples=samples)
    none = render_reference(draws, size=size, camera=cam, dtype="u1", shadows="none", samples=samples)
    return gpu, model, exact, none


def held_to_model(gpu, model):
    """Interior, non-knife pixels of the GPU image within 1 LSB of the model; returns those pixels (a mask)."""
    inner = interior_mask(model.triangle_id) & ~model.shadow_knife
    diff = np.abs(gpu.astype(np.int64) - model.to_uint8().astype(np.int64)).max(axis=2)
    assert diff[inner].max() <= 1, f"{int((diff[inner] > 1).sum())} interior pixels off the model"
    return inner


def dark(frame_u8, none):
    """Pixels darker than the unshadowed reference by more than 8/255 (a shadow is drawn there)."""
    return (none.to_uint8()[..., :3].astype(np.int64) - frame_u8[..., :3].astype(np.int64)).max(axis=2) > 8


def world_positions(frame, cam):
    """The world-space point seen at each pixel of ``frame`` (its view-space ``position``), (H, W, 3)."""
    P = frame.position.reshape(-1, 3)
    W = np.concatenate([P, np.ones((len(P), 1))], axis=1) @ np.linalg.inv(cam.view)
    return W[:, :3].reshape(frame.position.shape)
