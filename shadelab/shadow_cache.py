"""The shadow plan cache: the light matrices and receiver uniforms of recent frames, by their exact inputs.

:func:`shadelab.shadows.plan_shadows` takes one (a :class:`~shadelab.Renderer` keeps one per
renderer): a frame whose inputs are those of a recent frame -- the same meshes, world matrices,
views and lights at the same values -- takes the arrays that frame computed, which the same code
would compute again (tests/test_shadow_plan_cache.py holds every cached plan to the plan made
afresh, byte for byte).  This module imports no GL.
"""

from __future__ import annotations

import weakref
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .shadows import (
    CUBE_FACES,
    ShadowCaster,
    ShadowFrame,
    ShadowMapPlan,
    ShadowReceiver,
    check_map_size,
    map_plan,
    receiver_plan,
    shadow_slots,
    world_bytes,
    world_corners,
)

__all__ = ["ShadowPlanCache", "view_bytes"]

_F = NDArray[np.float64]
_EYE4 = np.eye(4)


def view_bytes(d: Any) -> bytes:
    """The bytes of a planned draw's float64 view matrix (the identity where it has none)."""
    return np.asarray(d.view if d.view is not None else _EYE4, dtype=np.float64).tobytes()


def _rebuilt(kind: str, light: Any, view: Any, proj: Any, mats: Sequence[tuple],
             casters: Sequence[Any]) -> ShadowMapPlan:
    """The map of a cached entry: its matrices, this frame's light and casters (the same meshes)."""
    cs = tuple(_frozen(ShadowCaster, _CASTER, (d.index, d.mesh, *m)) for d, m in zip(casters, mats, strict=True))
    return _frozen(ShadowMapPlan, _MAP, (kind, light, light.shadow_map_size, view, proj, light.shadow_bias,
                                         light.shadow_slope_bias, light.normal_offset, light.shadow_filter,
                                         light.shadow_pcf_size, cs, CUBE_FACES if kind == "point" else ()))


_CASTER = tuple(ShadowCaster.__dataclass_fields__)
_MAP = tuple(ShadowMapPlan.__dataclass_fields__)


def _frozen(cls: type, names: tuple[str, ...], values: tuple) -> Any:
    """``cls(*values)`` for a frozen dataclass given every field (no ``__post_init__``), without the ``__init__``.

    Its one ``object.__setattr__`` per field is most of a rebuilt map's cost; the instance is the same.
    """
    obj: Any = object.__new__(cls)
    obj.__dict__.update(zip(names, values, strict=True))
    return obj


class ShadowPlanCache:
    """The light matrices and receiver uniforms of recent frames, by the exact values they are computed from.

    Given to :func:`~shadelab.shadows.plan_shadows` (a :class:`~shadelab.Renderer` keeps one), a
    map whose kind, light fields (compared as their pickled bytes: ``-0.0`` is not ``0.0``), casters
    and the meshes and float64 world matrices of every caster and receiver are those of a recent
    frame takes that frame's matrices, and a receiver whose view and maps are takes its matrices
    and uniforms: the arrays the same code computed from the same inputs, without the per-frame
    numpy on 4x4s.  Meshes are held by weak reference (an entry of a mesh that died never matches
    again).  A light's fields and their pickled bytes are made once per light ``version``
    (:meth:`~shadelab.light_base.Light.field_key`); a receiver's shadow slots are kept while its
    lights are the same objects at the same versions in the same lists (:meth:`slots`); and a
    frame whose geometry, receivers' slots and views are all those of a recent frame
    (:meth:`frame`) takes its maps' matrices and its receivers as they were, without a key per map
    or receiver.

    Parameters
    ----------
    size : int, optional
        Entries kept of each kind, the least recently used dropped first.
    """

    def __init__(self, size: int = 16) -> None:
        self.size = size
        self.hits = 0                    # maps and receivers taken from the cache (tests, the benchmark)
        self.misses = 0                  # and computed
        self._maps: dict[tuple, tuple] = {}
        self._receivers: dict[tuple, tuple] = {}
        self._slots: dict[int, tuple] = {}   # id(effect) -> (key, the lights held, slots)
        self._frames: dict[tuple, tuple] = {}
        self._serial = 0

    def _get(self, table: dict[tuple, tuple], key: tuple) -> tuple | None:
        hit = table.pop(key, None)
        if hit is not None:
            table[key] = hit             # the most recent last
        return hit

    def _put(self, table: dict[tuple, tuple], key: tuple, value: tuple) -> None:
        table[key] = value
        while len(table) > self.size:
            del table[next(iter(table))]

    def map_plan(self, kind: str, light: Any, geometry: tuple, held: Sequence[Any], corners: list,
                 casters: Sequence[Any]) -> tuple[ShadowMapPlan, int]:
        """The map of ``light`` and the serial of its matrices (a new one whenever they are computed).

        Parameters
        ----------
        kind : str
            ``"directional"``, ``"spot"`` or ``"point"``.
        light : Light
            The light (its fields are part of the key).
        geometry : tuple
            Per draw of ``held``: index, mesh id, caster and receiver flags, world matrix bytes.
        held : sequence of PlannedDraw
            The frame's casters and receivers, in the order given.
        corners : list
            Empty, or the world corners of ``held`` (computed into it on the first miss of the frame).
        casters : sequence of PlannedDraw
            The frame's casters.

        Returns
        -------
        tuple
            The :class:`ShadowMapPlan` and its matrices' serial number.
        """
        key = (kind, type(light).__name__, light.field_key()[1], geometry)
        hit = self._get(self._maps, key)
        if hit is not None and all(r() is d.mesh for r, d in zip(hit[0], held, strict=True)):
            self.hits += 1
            _, serial, view, proj, mats = hit
            return _rebuilt(kind, light, view, proj, mats, casters), serial
        self.misses += 1
        if not corners:
            corners.append(world_corners(held))
        plan = map_plan(kind, light, corners[0], casters)
        self._serial += 1
        self._put(self._maps, key, (tuple(weakref.ref(d.mesh) for d in held), self._serial, plan.view,
                                    plan.projection, tuple((c.to_light_clip, c.to_world, c.face_clip, c.clip_f32)
                                                           for c in plan.casters)))
        return plan, self._serial

    def slots(self, effect: Any, scene: Any) -> tuple[list[tuple[str, int, Any]], tuple[tuple[str, int], ...], int]:
        """A receiving effect's :func:`shadow_slots` of ``effect.light_groups(scene)``, by its lights.

        Kept while every light in each of the effect's light lists and the frame's ``scene`` is the same
        object (held here, so that its id stays its own), in the same place, at the same ``version``:
        the groups are made from those lights' places, types and fields alone (a receiver is lit).
        The effect only finds its entry: equal lists give the same slots, whichever effect holds them.

        Parameters
        ----------
        effect : BasicEffect
            The receiving draw's effect.
        scene : FrameLights or None
            The frame's scene lights.

        Returns
        -------
        tuple
            The slots, their ``(type name, index in its type)`` pairs (:attr:`ShadowReceiver.lights`) and the
            entry's serial number (a new one whenever the slots are made again).
        """
        pl, sl, ll = effect.point_lights, effect.spot_lights, effect.lights
        lights = (*effect.directional_lights, *pl, *sl, *ll, *(() if scene is None else scene.lights))
        try:
            versions: list[int] | None = [x.version for x in lights]
        except AttributeError:      # not a light: light_groups says what (and no entry is made)
            versions = None
        key = (len(pl), len(sl), len(ll), [*map(id, lights)], versions)   # the 3 directional slots, then the lists
        hit = self._slots.get(id(effect))
        if hit is not None and hit[0] == key:
            return hit[2]
        slots = shadow_slots(effect.light_groups(scene))
        self._serial += 1
        out = (slots, tuple((kind, i) for kind, i, _ in slots), self._serial)
        self._slots.pop(id(effect), None)
        self._slots[id(effect)] = (key, lights, out)
        while len(self._slots) > 64 * self.size:     # one per receiving effect: many more than frames kept
            del self._slots[next(iter(self._slots))]
        return out

    def receiver(self, d: Any, maps: Sequence[ShadowMapPlan], idx: Sequence[int],
                 serials: tuple[int, ...]) -> tuple[tuple[_F, ...], dict[str, bytes]]:
        """A receiving draw's matrices to its maps' light spaces and its uniforms, by its view and maps.

        Parameters
        ----------
        d : PlannedDraw
            The receiving draw (its ``view`` is part of the key).
        maps : sequence of ShadowMapPlan
            The frame's maps so far.
        idx : sequence of int
            The draw's slots' maps (indices into ``maps``).
        serials : tuple of int
            Those maps' serial numbers (:meth:`map_plan`).

        Returns
        -------
        tuple
            ``(to_light_clip per slot, uniforms)`` as :class:`ShadowReceiver` holds them.
        """
        key = (view_bytes(d), serials)
        hit = self._get(self._receivers, key)
        if hit is not None:
            self.hits += 1
            return hit[0], hit[1]
        self.misses += 1
        out = receiver_plan(d, maps, idx)
        self._put(self._receivers, key, out)
        return out

    def frame(self, given: Sequence[Any], receiving: Sequence[Any], casters: Sequence[Any],
              max_texture_size: int | None, scene: Any) -> ShadowFrame:
        """The frame's :class:`~shadelab.shadows.ShadowFrame`: a recent frame's when all its inputs are that frame's.

        The key: the geometry of :meth:`map_plan` (every caster's and receiver's index, mesh, flags
        and world matrix), each receiver's slots (the serial of its entry of :meth:`slots`: the
        same lights at the same versions) and view, and ``max_texture_size``.  Otherwise the maps
        and receivers are taken one by one from :meth:`map_plan` and :meth:`receiver`.

        Parameters
        ----------
        given : sequence of PlannedDraw
            The frame's draws in the order given.
        receiving : sequence of PlannedDraw
            Those that receive shadows.
        casters : sequence of PlannedDraw
            Those that cast.
        max_texture_size : int or None
            The context's GL_MAX_TEXTURE_SIZE.
        scene : FrameLights or None
            The frame's scene lights.

        Returns
        -------
        ShadowFrame
            The maps and receivers.

        Raises
        ------
        InvalidArgumentError
            A map larger than the context allows.
        """
        c_at, r_at = {d.index for d in casters}, {d.index for d in receiving}
        held = [d for d in given if d.index in c_at or d.index in r_at]
        geometry = tuple((d.index, id(d.mesh), d.index in c_at, d.index in r_at, world_bytes(d)) for d in held)
        slots = [self.slots(d.effect, scene) for d in receiving]
        key = (max_texture_size, geometry, tuple(e[2] for e in slots), tuple(view_bytes(d) for d in receiving))
        hit = self._get(self._frames, key)
        if hit is not None and all(r() is d.mesh for r, d in zip(hit[0], held, strict=True)):
            _, specs, receivers = hit
            self.hits += len(specs) + len(receivers)
            return ShadowFrame(tuple(_rebuilt(kind, slots[r][0][k][2], view, proj, mats, casters)
                                     for kind, r, k, view, proj, mats in specs), dict(receivers))
        corners: list[Any] = []
        serials: list[int] = []
        maps: list[ShadowMapPlan] = []
        specs = []
        keys: dict[tuple, int] = {}
        out: dict[int, ShadowReceiver] = {}
        for r, d in enumerate(receiving):
            d_slots, names, _ = slots[r]
            idx = []
            for k, (kind, _, light) in enumerate(d_slots):
                lkey = (kind, light.field_key()[0])
                if lkey not in keys:
                    check_map_size(kind, light, max_texture_size)
                    keys[lkey] = len(maps)
                    m, serial = self.map_plan(kind, light, geometry, held, corners, casters)
                    maps.append(m)
                    serials.append(serial)
                    specs.append((kind, r, k, m.view, m.projection,
                                  tuple((c.to_light_clip, c.to_world, c.face_clip, c.clip_f32) for c in m.casters)))
                idx.append(keys[lkey])
            to_clip, uniforms = self.receiver(d, maps, idx, tuple(serials[k] for k in idx))
            out[d.index] = ShadowReceiver(tuple(idx), to_clip, names, uniforms)
        self._put(self._frames, key, (tuple(weakref.ref(d.mesh) for d in held), tuple(specs), out))
        return ShadowFrame(tuple(maps), dict(out))
