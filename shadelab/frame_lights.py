"""Scene lights: the lights of a frame, which light every lit draw of it.

``Renderer.render(draws, lights=[...])``, ``render_reference(..., lights=[...])``,
``render_analytic(..., lights=[...])`` and a scene's ``Scene.lights`` (``[[lights]]`` in a
scene file) give a frame lights of any registered type (:data:`~shadelab.lights.LIGHT_TYPES`)
that shine on every draw whose effect has lighting on, on top of the effect's own lights.
:func:`frame_lights` checks them once per frame (:func:`shadelab.plan.plan_frame` calls it) and
makes the :class:`FrameLights` every draw of the frame is prepared with.

How they combine with an effect's own lights (docs/LIGHTING.md, "Scene lights"):

- a draw's lights of each type are the effect's enabled lights of that type, in its slot order
  (``directional_light0..2``, then ``point_lights`` / ``spot_lights``, then ``lights``), followed
  by the frame's enabled lights of that type in the order given; so a frame whose lights are
  what each effect would otherwise hold in ``lights`` draws the same variant with the same
  uniforms (bit-identical);
- the limit of :data:`~shadelab.lights.MAX_LIGHTS_PER_TYPE` lights of a type holds per draw, for
  the effect's and the frame's together (and the frame's alone: checked before any draw);
- an effect with ``lighting_enabled`` False stays unlit, and one that takes no scene lights
  (``Effect.takes_scene_lights`` False: the HLSL ports, an effect of your own) is refused in a
  frame that has some, naming the draw;
- a light object may not be both an effect's and the frame's (it would shine twice).

Packed once per frame: a scene light's view-space record (``Light.placed``) and its
view-dependent uniform bytes (``Light.pack_view``) are made once per frame and view
(:meth:`FrameLights.view_form`) and shared by every draw it lights; each draw only names them
with its slot (``point_lights[2].position``).  Its colour uniforms are per draw, as an effect's
own lights' are (premultiplied by the draw's material), and kept with the effect's variant
between frames.

This module imports no GL.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

from .errors import InvalidArgumentError, LimitExceededError
from .lights import LIGHT_TYPES, MAX_LIGHTS_PER_TYPE, Light

__all__ = ["FrameLights", "frame_lights", "combine_groups"]

#: View-space forms a :class:`FrameLights` keeps (one per light and view of a frame).
_MAX_FORMS = 256


@dataclass(eq=False)
class FrameLights:
    """A frame's scene lights, checked, with their view-space forms made once per view.

    Parameters
    ----------
    lights : tuple of Light
        The lights as given (disabled ones too).
    groups : tuple of (type, tuple of Light)
        The enabled lights of each registered type that has some, in registry order.
    key : tuple
        ``(light, light.version)`` of every given light: what a draw's cached variant is keyed by.
    names : dict
        ``id(light)`` -> ``"lights[j]"``, its place in the list (error messages name it).
    """

    lights: tuple[Light, ...]
    groups: tuple[tuple[type[Light], tuple[Light, ...]], ...]
    key: tuple
    names: dict[int, str]
    _forms: dict[Any, tuple[Any, dict[str, bytes]]] = field(default_factory=dict, repr=False)

    def __contains__(self, light: object) -> bool:
        """Whether ``light`` (this very object) is one of the frame's lights."""
        return id(light) in self.names

    def view_form(self, light: Light, kind: type[Light], view: Any, view_key: Any) -> tuple[Any, dict[str, bytes]]:
        """``light``'s view-space record and its view uniforms, made once per frame and view.

        Parameters
        ----------
        light : Light
            One of the frame's lights.
        kind : type
            The light type it shines as (its registered type).
        view : ndarray
            The float64 (4, 4) view matrix of the draw.
        view_key : bytes
            An identity of ``view`` (its bytes).

        Returns
        -------
        record : object
            ``light.placed(view, view_key, kind)``, the record the reference shades with.
        uniforms : dict of str to bytes
            What ``kind.pack_view`` writes, by the field name after the slot prefix
            (``{"position": ...}``).

        Raises
        ------
        InvalidArgumentError
            When the light's view-space position does not fit a float32 (naming ``lights[j]``).
        """
        k = (view_key, kind, id(light))
        hit = self._forms.get(k)
        if hit is None:
            if len(self._forms) >= _MAX_FORMS:   # a FrameLights kept across many frames: the old views go
                self._forms.clear()
            rec = light.placed(view, view_key, kind)
            prefix = self.names[id(light)] + "."
            packed: dict[str, bytes] = {}
            kind.pack_view(light, packed, prefix, rec)   # its errors name lights[j]
            hit = (rec, {name[len(prefix):]: b for name, b in packed.items()})
            self._forms[k] = hit
        return hit


def frame_lights(lights: Any, argname: str = "lights") -> FrameLights | None:
    """Check a frame's scene lights; None where there are none (the frame is drawn as without them).

    Parameters
    ----------
    lights : sequence of Light, FrameLights or None
        Lights of registered types (:data:`~shadelab.lights.LIGHT_TYPES`); a
        :class:`FrameLights` is returned as it is.
    argname : str, optional
        What the messages call the argument.

    Returns
    -------
    FrameLights or None
        None for None or an empty sequence.

    Raises
    ------
    InvalidArgumentError
        When ``lights`` is not a list or tuple of lights of registered types (naming ``lights[j]``).
    LimitExceededError
        When more than MAX_LIGHTS_PER_TYPE of them of one type are enabled.
    """
    if lights is None or isinstance(lights, FrameLights):
        return lights
    if not isinstance(lights, (list, tuple)):
        raise InvalidArgumentError(f"{argname}: expected a list of shadelab lights (one of "
                                   f"{', '.join(c.__name__ for c in LIGHT_TYPES.values())}), "
                                   f"got {type(lights).__name__}")
    if not lights:
        return None
    groups: dict[type[Light], list[Light]] = {cls: [] for cls in LIGHT_TYPES.values()}
    names: dict[int, str] = {}
    for j, light in enumerate(lights):
        cls = LIGHT_TYPES.get(getattr(type(light), "type_name", ""))
        if not isinstance(light, Light) or cls is None:
            raise InvalidArgumentError(f"{argname}[{j}]: expected a light of a registered type "
                                       f"{sorted(LIGHT_TYPES)} (DirectionalLight, PointLight, ...), "
                                       f"got {type(light).__name__}")
        if id(light) in names:
            raise InvalidArgumentError(f"{argname}[{j}]: the same light object as {names[id(light)]} "
                                       "(it would shine twice); give each light once")
        names[id(light)] = f"{argname}[{j}]"
        if light.enabled:
            groups[cls].append(light)
    for cls, lst in groups.items():
        if len(lst) > MAX_LIGHTS_PER_TYPE:
            raise LimitExceededError(f"{argname}: at most MAX_LIGHTS_PER_TYPE={MAX_LIGHTS_PER_TYPE} enabled "
                                     f"{cls.type_name} lights per frame, got {len(lst)}")
    return FrameLights(tuple(lights), tuple((cls, tuple(lst)) for cls, lst in groups.items() if lst),
                       tuple((light, light.version) for light in lights), names)


def combine_groups(own: Sequence[tuple[type[Light], list[Light]]],
                   scene: FrameLights | None) -> tuple[tuple[type[Light], list[Light]], ...]:
    """An effect's enabled lights per type with the frame's appended after them, the limit checked.

    Parameters
    ----------
    own : sequence of (type, list of Light)
        The effect's own groups, one per registered type (``BasicEffect.light_groups``).
    scene : FrameLights or None
        The frame's lights.

    Returns
    -------
    tuple of (type, list of Light)
        One pair per registered type: the effect's lights, then the frame's.

    Raises
    ------
    InvalidArgumentError
        When one of the effect's lights is also one of the frame's.
    LimitExceededError
        When a type has more than MAX_LIGHTS_PER_TYPE lights of both together.
    """
    if scene is None:
        return tuple(own)
    extra = dict(scene.groups)
    out = []
    for cls, lst in own:
        for light in lst:
            if light in scene:
                raise InvalidArgumentError(f"lights: {scene.names[id(light)]} is also one of the effect's own "
                                           f"{cls.type_name} lights (it would shine twice); give it to the "
                                           "effect or to the frame, not both")
        more = extra.get(cls, ())
        if len(lst) + len(more) > MAX_LIGHTS_PER_TYPE:
            raise LimitExceededError(
                f"lights: the effect's {len(lst)} enabled {cls.type_name} lights and the frame's {len(more)} "
                f"make {len(lst) + len(more)}, more than MAX_LIGHTS_PER_TYPE={MAX_LIGHTS_PER_TYPE} per draw")
        out.append((cls, [*lst, *more]))
    return tuple(out)
