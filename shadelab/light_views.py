"""Lights in view space, float64: what BasicEffect uploads and the reference shades with.

Each light type of :mod:`shadelab.lights` places itself here (``Light.placed``): a frozen
record in view space whose ``add_to`` is that light's term of the reference's ``shade``
(its reference twin: the same functions, names and guards as ``shaders/chunks/lights/*.glsl``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from .lights import DirectionalLight, PointLight, SpotLight

__all__ = ["ViewDirectionalLight", "ViewPointLight", "ViewSpotLight", "ViewHemisphereLight", "LightingState",
           "view_direction", "view_position"]


_F = NDArray[np.float64]


def _add_terms(acc: Any, sp: Any, scale: Any, N: Any, L: Any, V: Any, rec: Any, m: Any, spec: bool,
               blinn: bool, P: Any = None, vis: Any = None) -> tuple[Any, Any]:
    """The reference's ``add_light`` for one light: into ``acc`` (and the separate specular ``sp`` when given).

    ``vis`` (the shadow hook: ``vis(P, N, L)`` -> (n,) visibility) scales diffuse and specular.
    """
    from . import reference as ref

    v = None if vis is None else np.asarray(vis(P, N, L), dtype=np.float64).reshape(-1, 1)
    la, ld, ls = rec.ambient_color, rec.diffuse_color, rec.specular_color
    if sp is None:
        return ref.add_light(acc, scale, N, L, V, la, ld, ls, m, spec, blinn, v), None
    acc = ref.add_light(acc, scale, N, L, V, la, ld, ls, m, False, blinn, v)
    if spec:
        s = ref.specular_term(N, L, V, m.specular_power, blinn) * np.asarray(ls) * m.specular
        sp = sp + scale * (s if v is None else v * s)
    return acc, sp


def view_direction(direction: Any, view: _F) -> _F:
    """A world direction in view space, unit length: ``normalize(d @ view[:3, :3])`` (float64).

    In Python floats (it runs per light and frame of a moving camera; numpy's per-call cost on
    3-vectors is most of the work otherwise): the same products, summed in the same order.
    """
    x, y, z = direction
    x, y, z = float(x), float(y), float(z)
    m = max(abs(x), abs(y), abs(z))
    if m > 0.0 and not 1e-30 < m < 1e30:  # a direction of 1e300 would overflow the norm (1e-300 underflow it)
        x, y, z = x / m, y / m, z / m
    r0, r1, r2, _ = view.tolist()
    vx = x * r0[0] + y * r1[0] + z * r2[0]
    vy = x * r0[1] + y * r1[1] + z * r2[1]
    vz = x * r0[2] + y * r1[2] + z * r2[2]
    n = math.sqrt(vx * vx + vy * vy + vz * vz)
    if n > 0:
        vx, vy, vz = vx / n, vy / n, vz / n
    return np.array((vx, vy, vz))


def view_position(position: Any, view: _F) -> _F:
    """A world point in view space: ``([p, 1] @ view)[:3]`` (float64)."""
    return (np.append(np.asarray(position, dtype=np.float64), 1.0) @ view)[:3]


def _a3(v: Any) -> _F:
    return np.asarray(v, dtype=np.float64).reshape(3)


@dataclass(frozen=True)
class ViewDirectionalLight:
    """A :class:`~shadelab.lights.DirectionalLight` in view space (float64).

    Parameters
    ----------
    direction : ndarray
        The unit view-space direction the light travels along.
    ambient_color, diffuse_color, specular_color : ndarray
        L_a, L_d, L_s.
    """

    direction: _F          # unit, view space, the way the light travels
    ambient_color: _F
    diffuse_color: _F
    specular_color: _F

    @classmethod
    def of(cls, light: DirectionalLight, view: _F) -> "ViewDirectionalLight":
        """``light`` placed with the float64 view matrix ``view``.

        Parameters
        ----------
        light : Light
            The light.
        view : ndarray
            The float64 (4, 4) view matrix (row-vector convention).

        Returns
        -------
        object
            The record.
        """
        return cls.placed(light, view_direction(light.direction, view))

    @classmethod
    def placed(cls, light: DirectionalLight, direction: _F) -> "ViewDirectionalLight":
        """``light`` with its view-space ``direction`` (:func:`view_direction`) already computed.

        Parameters
        ----------
        light : DirectionalLight
            The light (its colours).
        direction : ndarray
            Its unit view-space direction.

        Returns
        -------
        ViewDirectionalLight
            The record.
        """
        return cls(direction, _a3(light.ambient_color), _a3(light.diffuse_color), _a3(light.specular_color))

    def add_to(self, acc: _F, sp: Any, P: _F, N: _F, V: _F, m: Any, spec: bool, blinn: bool,
               vis: Any = None) -> tuple[_F, Any]:
        """Add the light's term of the reference's ``shade`` (``add_light`` with L = -direction).

        Parameters
        ----------
        acc : ndarray
            The colour so far, (n, 3).
        sp : ndarray or None
            The separate specular so far (``shade_parts``), or None to add specular into ``acc``.
        P, N, V : ndarray
            View-space points, unit normals and view vectors, (n, 3).
        m : ShadeMaterial
            The material at the points.
        spec, blinn : bool
            Specular computed at all; Blinn (else Phong) specular.
        vis : callable, optional
            The light's shadow visibility ``vis(P, N, L)`` -> (n,) in [0, 1] (the reference's hook,
            :mod:`shadelab.reference.shadowmap`); None: unshadowed.

        Returns
        -------
        tuple
            The new ``(acc, sp)``.
        """
        one = np.ones(P.shape[:-1] + (1,))
        L = np.broadcast_to(-self.direction, P.shape)
        return _add_terms(acc, sp, one, N, L, V, self, m, spec, blinn, P, vis)


@dataclass(frozen=True)
class ViewPointLight:
    """A :class:`~shadelab.lights.PointLight` in view space (float64).

    Parameters
    ----------
    position : ndarray
        The view-space position.
    ambient_color, diffuse_color, specular_color : ndarray
        L_a, L_d, L_s.
    attenuation : ndarray
        (k0, k1, k2).
    """

    position: _F           # view space
    ambient_color: _F
    diffuse_color: _F
    specular_color: _F
    attenuation: _F        # (k0, k1, k2)

    @classmethod
    def of(cls, light: PointLight, view: _F) -> "ViewPointLight":
        """``light`` placed with the float64 view matrix ``view``.

        Parameters
        ----------
        light : Light
            The light.
        view : ndarray
            The float64 (4, 4) view matrix (row-vector convention).

        Returns
        -------
        object
            The record.
        """
        return cls.placed(light, view_position(light.position, view))

    @classmethod
    def placed(cls, light: PointLight, position: _F) -> "ViewPointLight":
        """``light`` with its view-space ``position`` (:func:`view_position`) already computed.

        Parameters
        ----------
        light : PointLight
            The light (its colours and attenuation).
        position : ndarray
            Its view-space position.

        Returns
        -------
        ViewPointLight
            The record.
        """
        return cls(position, _a3(light.ambient_color), _a3(light.diffuse_color), _a3(light.specular_color),
                   _a3(light.attenuation))

    def add_to(self, acc: _F, sp: Any, P: _F, N: _F, V: _F, m: Any, spec: bool, blinn: bool,
               vis: Any = None) -> tuple[_F, Any]:
        """Add the light's term of the reference's ``shade``: ``add_light`` scaled by the attenuation.

        Parameters
        ----------
        acc : ndarray
            The colour so far, (n, 3).
        sp : ndarray or None
            The separate specular so far (``shade_parts``), or None to add specular into ``acc``.
        P, N, V : ndarray
            View-space points, unit normals and view vectors, (n, 3).
        m : ShadeMaterial
            The material at the points.
        spec, blinn : bool
            Specular computed at all; Blinn (else Phong) specular.
        vis : callable, optional
            The light's shadow visibility ``vis(P, N, L)`` -> (n,) in [0, 1] (the reference's hook,
            :mod:`shadelab.reference.shadowmap`); None: unshadowed.

        Returns
        -------
        tuple
            The new ``(acc, sp)``.
        """
        from . import reference as ref

        L, d = ref.light_vector(self.position, P, N)
        return _add_terms(acc, sp, self._scale(ref, L, d), N, L, V, self, m, spec, blinn, P, vis)

    def _scale(self, ref: Any, L: _F, d: _F) -> _F:
        return ref.attenuation_factor(self.attenuation, d)


@dataclass(frozen=True)
class ViewSpotLight(ViewPointLight):
    """A :class:`~shadelab.lights.SpotLight` in view space (float64).

    Parameters
    ----------
    position : ndarray
        The view-space position.
    ambient_color, diffuse_color, specular_color : ndarray
        L_a, L_d, L_s.
    attenuation : ndarray
        (k0, k1, k2).
    direction : ndarray
        The unit view-space spot axis.
    cos_cutoff, cos_inner : float
        Cosines of the outer and inner cone half-angles (-1: no cone; <= cos_cutoff: a hard edge).
    exponent : float
        The spot exponent.
    """

    direction: _F = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    cos_cutoff: float = -1.0
    cos_inner: float = -2.0
    exponent: float = 0.0

    @classmethod
    def of(cls, light: PointLight, view: _F) -> "ViewSpotLight":
        """``light`` placed with the float64 view matrix ``view``.

        Parameters
        ----------
        light : Light
            The light.
        view : ndarray
            The float64 (4, 4) view matrix (row-vector convention).

        Returns
        -------
        object
            The record.
        """
        return cls.placed_spot(light, view_position(light.position, view), view_direction(light.direction, view))  # type: ignore[arg-type]

    @classmethod
    def placed_spot(cls, light: SpotLight, position: _F, direction: _F) -> "ViewSpotLight":
        """``light`` with its view-space position and direction already computed.

        Parameters
        ----------
        light : SpotLight
            The light (its colours, attenuation and cone).
        position, direction : ndarray
            Its view-space position and unit axis.

        Returns
        -------
        ViewSpotLight
            The record.
        """
        return cls(position, _a3(light.ambient_color), _a3(light.diffuse_color), _a3(light.specular_color),
                   _a3(light.attenuation), direction, float(light.cos_cutoff), float(light.cos_inner),
                   float(light.exponent))

    def _scale(self, ref: Any, L: _F, d: _F) -> _F:
        return ref.attenuation_factor(self.attenuation, d) * ref.spot_factor(self, L)


@dataclass(frozen=True)
class ViewHemisphereLight:
    """A :class:`HemisphereLight` in view space (float64)."""

    up: _F                 # unit, view space
    sky_color: _F
    ground_color: _F

    def add_to(self, acc: _F, sp: Any, P: _F, N: _F, V: _F, m: Any, spec: bool, blinn: bool,
               vis: Any = None) -> tuple[_F, Any]:
        """The reference term: ``acc + mix(ground, sky, 0.5 + 0.5 N.up) (x) M_a`` (GLSL's ``mix``).

        Parameters and returns as :meth:`ViewDirectionalLight.add_to`; ``sp`` is returned unchanged.
        """
        t = 0.5 + 0.5 * (np.asarray(N, dtype=np.float64) * self.up).sum(axis=-1, keepdims=True)
        return acc + (self.ground_color * (1.0 - t) + self.sky_color * t) * m.ambient, sp


@dataclass(frozen=True)
class LightingState:
    """Everything ``shade`` needs besides the material: view-space lights and switches.

    Parameters
    ----------
    ambient_light_color : ndarray
        A_global.
    lights : tuple
        The view-space records of every light, grouped by type in the order of
        :data:`~shadelab.lights.LIGHT_TYPES` (the order the shader adds their terms in).
    specular_enabled, specular_blinn, local_viewer : bool
        The variant's specular switches.
    visibility : tuple, optional
        Aligned with ``lights``: None or the light's shadow visibility ``vis(P, N, L)`` -> (n,)
        (:mod:`shadelab.reference.shadowmap`); empty: no light shadowed.
    """

    ambient_light_color: _F
    lights: tuple = ()
    specular_enabled: bool = True
    specular_blinn: bool = True
    local_viewer: bool = True
    visibility: tuple = ()   # per record: None or its shadow hook vis(P, N, L) -> (n,); () none shadowed

    @property
    def dir_lights(self) -> tuple:
        """The directional lights' records."""
        return tuple(r for r in self.lights if type(r) is ViewDirectionalLight)

    @property
    def point_lights(self) -> tuple:
        """The point lights' records."""
        return tuple(r for r in self.lights if type(r) is ViewPointLight)

    @property
    def spot_lights(self) -> tuple:
        """The spot lights' records."""
        return tuple(r for r in self.lights if type(r) is ViewSpotLight)


#: ``v`` as a float64 3-vector, by its public name (the light classes use it).
a3 = _a3
