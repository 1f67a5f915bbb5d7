"""``render_reference(..., shadows="exact")``: the ray-cast shadow as a visibility model.

Registered with :func:`~shadelab.reference.shadowmap.register_visibility_model` under ``"exact"``:
each shadow slot of a receiving draw gets ``vis(P, N, L)`` = :func:`~.visibility.light_visibility`
of its light against the triangles of the casters of that slot's map (the same draws the GPU
rasterises into it: ``casts_shadow`` ones), placed in the receiver's view space in float64
(``translation(origin) @ world @ view``).  N and L are not used: the truth depends on the
geometry only (no bias, no normal offset, no filter).  The Occluders of one (map, view) are built
once per frame and shared by the receivers that see them.
"""

from __future__ import annotations

from typing import Any, Callable, TypeAlias

import numpy as np
from numpy.typing import NDArray

from ..light_views import view_direction, view_position
from ..plan import FramePlan, fold_origin
from .drivers import DriverModel
from .shadowmap import register_visibility_model
from .visibility import Occluders, light_visibility, triangles_of

__all__ = ["exact_model", "plan_occluders"]

_F: TypeAlias = NDArray[np.float64]


class _Light:
    """A light's geometry in one view space (what :func:`light_visibility` reads)."""

    def __init__(self, direction: _F | None = None, position: _F | None = None):
        if position is not None:
            self.position = position
        else:
            self.direction = direction


def plan_occluders(plan: FramePlan, map_index: int, view: Any) -> Occluders:
    """The casters of one of the plan's shadow maps as float64 triangles in a view space.

    Parameters
    ----------
    plan : FramePlan
        The frame (its ``shadows``).
    map_index : int
        The map (an index into ``plan.shadows.maps``).
    view : array_like
        The (4, 4) row-vector view matrix of the space wanted (the receiver's).

    Returns
    -------
    Occluders
        The casters' triangles.
    """
    frame = plan.shadows
    assert frame is not None
    v = np.asarray(view, dtype=np.float64)
    tris = []
    for c in frame.maps[map_index].casters:
        world = np.asarray(getattr(plan.given[c.index].effect, "world", np.eye(4)), dtype=np.float64)
        m = fold_origin(c.mesh, world) @ v
        tris.append(triangles_of(c.mesh.positions.astype(np.float64), c.mesh.indices, m))
    return Occluders(np.concatenate(tris) if tris else None)


def _light_in(light: Any, kind: str, view: _F) -> _Light:
    if kind == "directional":
        return _Light(direction=view_direction(light.direction, view))
    return _Light(position=view_position(light.position, view))


def exact_model(plan: FramePlan, driver: DriverModel) -> Callable[[int, int], Any]:
    """The ``"exact"`` visibility model: ``slot_visibility(draw_index, slot) -> vis(P, N, L)``.

    Parameters
    ----------
    plan : FramePlan
        The frame (its ``shadows``: maps, casters, receivers).
    driver : DriverModel
        Unused (the exact shadow does not depend on the GL implementation).

    Returns
    -------
    callable
        ``slot_visibility(draw_index, slot)``.
    """
    frame = plan.shadows
    built: dict[tuple[int, bytes], Occluders] = {}

    def slot_visibility(index: int, slot: int) -> Any:
        assert frame is not None
        rec = frame.receivers[index]
        k = rec.maps[slot]
        pd = plan.given[index]
        view = np.asarray(pd.view if pd.view is not None else np.eye(4), dtype=np.float64)
        key = (k, view.tobytes())
        if key not in built:
            built[key] = plan_occluders(plan, k, view)
        occ = built[key]
        m = frame.maps[k]
        light = _light_in(m.light, m.kind, view)
        return lambda P, N, L: light_visibility(P, occ, light)

    return slot_visibility


register_visibility_model("exact", exact_model)
