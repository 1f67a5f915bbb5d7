"""The course's three HLSL effects, ported to GLSL and usable as :class:`Effect` s.

Each class names its shader pair and computes, per vertex in world space::

    AmbientEffect   (ambient_effect.vert/.frag)   colour = k_a C_a
    DiffuseEffect   (diffuse_effect.vert/.frag)   colour = k_a C_a + max(N.L, 0) C_d
    SpecularEffect  (specular_effect.vert/.frag)  colour = k_a C_a + max(N.L, 0) C_d
                                                         + [N.L > 0] max(R.E, 0)^p k_s C_s

with ``k_a`` = ``ambient_intensity``, ``C_a`` = ``ambient_color``, ``C_d`` =
``diffuse_color``, ``L = -normalize(light_direction)``, ``N`` the world normal
(inverse transpose of ``world``'s 3x3), ``R = reflect(-L, N)``, ``E`` the unit
vector from the vertex to ``eye_position``, ``p`` = ``specular_power``,
``k_s C_s`` = ``specular_intensity * specular_color``; ``p = 0`` gives 1 on the
lit side.  The vertex colour is clamped to [0, 1] (D3D9's COLOR output) unless
the target is a float target that asks for HDR; alpha is 1.

Like the originals they light per vertex and in WORLD space (BasicEffect
lights in view space); the defects of the printed HLSL that the ports fix are
listed in each vertex shader's header comment (``shaders/*_effect.vert``).

Uniforms are the ones the HLSL declares, in snake_case, with the same names in
Python and GLSL (``world``, ``view``, ``projection``, ``ambient_color``,
``ambient_intensity``, ``diffuse_color``, ``light_direction``, ``eye_position``,
``specular_color``, ``specular_intensity``, ``specular_power``) plus the derived
``world_inverse_transpose``.  The HLSL's float4 colours are RGB here (alpha 1,
as the specular effect's ``output.Color.a = 1.0``).

Dirty flags (as BasicEffect's)::

    setter changes value -> raise bit (WORLD, VIEW, PROJECTION, MATERIAL, LIGHT, EYE)
    prepare():  WORLD        -> world bytes; world_inverse_transpose = inv(world[:3,:3]).T
                                (float64, once per change; DiffuseEffect and SpecularEffect)
                VIEW | EYE   -> view bytes; eye_position = inv(view)[3, :3] / inv(view)[3, 3]
                                unless set explicitly (SpecularEffect)
                LIGHT        -> light_direction normalised in float64
                MATERIAL     -> colours, intensities, power
    renderer:   uploads only uniforms whose bytes differ from what that program last received.
"""

from __future__ import annotations

import enum
import math
from dataclasses import replace
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from ._validate import StrictAttributes, as_f4, color3, finite_float, vec3
from .camera import as_matrix
from .effects import Effect, PreparedDraw, TargetFormat, frame_matrix
from .errors import InvalidArgumentError
from .formats import pixel_format
from .gl.glsl import ProgramKey

__all__ = ["AmbientEffect", "DiffuseEffect", "SpecularEffect", "HlslDirtyFlags"]

_IDENTITY = np.eye(4)


class HlslDirtyFlags(enum.Flag):
    """What changed on an HLSL effect since its last ``prepare``."""

    NONE = 0
    WORLD = enum.auto()
    VIEW = enum.auto()
    PROJECTION = enum.auto()
    MATERIAL = enum.auto()
    LIGHT = enum.auto()
    EYE = enum.auto()
    ALL = WORLD | VIEW | PROJECTION | MATERIAL | LIGHT | EYE


def _unit(v: tuple[float, float, float]) -> NDArray[np.float64]:
    """``v`` normalised in float64 without overflow or underflow (v is finite and non-zero)."""
    a = np.asarray(v, dtype=np.float64)
    a = a / np.max(np.abs(a))
    return a / np.linalg.norm(a)


def _matrix_prop(attr: str, bit: HlslDirtyFlags, doc: str) -> property:
    name = attr.lstrip("_")

    def get(self: "AmbientEffect") -> NDArray[np.float64]:
        return getattr(self, attr).copy()

    def set_(self: "AmbientEffect", m: Any) -> None:
        # a copy: as_matrix keeps a float64 array of the caller's, which the caller may change in place
        # and set again (kept, it would compare equal to itself and the draw would not move)
        self._set(attr, np.array(as_matrix(name, m)), bit)

    return property(get, set_, doc=doc)


def _prop(attr: str, validate: Callable[[str, Any], Any], bit: HlslDirtyFlags, doc: str) -> property:
    name = attr.lstrip("_")

    def get(self: "AmbientEffect") -> Any:
        return getattr(self, attr)

    def set_(self: "AmbientEffect", v: Any) -> None:
        self._set(attr, validate(name, v), bit)

    return property(get, set_, doc=doc)


def _nonneg(name: str, v: Any) -> float:
    return finite_float(name, v, lo=0.0)


def _direction(name: str, v: Any) -> tuple[float, float, float]:
    return vec3(name, v, nonzero=True)


class AmbientEffect(StrictAttributes, Effect):
    """The course's ambient-only HLSL effect: ``colour = ambient_intensity * ambient_color``.

    Parameters
    ----------
    **kwargs
        Initial values of the properties (see Attributes), by name; an unknown name is refused.

    Attributes
    ----------
    world, view, projection : 4x4, row-vector convention as BasicEffect's (identity)
    ambient_color : RGB >= 0 (1, 1, 1) -- the HLSL ``AmbientColor``
    ambient_intensity : float >= 0 (0.1) -- the HLSL ``AmbientIntensity``

    Raises
    ------
    InvalidArgumentError
        When a keyword names no property or its value is not valid for it.

    Notes
    -----
    The equivalent BasicEffect:
    ``AmbientEffect(ambient_color=c, ambient_intensity=k)`` renders as
    ``BasicEffect(lighting_enabled=True, shading="gouraud", ambient_light_color=k*c)``
    with every light disabled, ``diffuse_color = (1, 1, 1)`` and ``ambient_color``
    None (M_a folds to M_d = 1), emissive 0: BasicEffect's colour is then
    ``emissive + A_global * M_a = k c`` (clamped per vertex the same way).
    Equivalently, diffuse 0 with material ``ambient_color = (1, 1, 1)``.
    """

    shader_name = "ambient_effect"
    _attributes: tuple[str, ...] = ("position",)

    def __init__(self, **kwargs: Any) -> None:
        self._dirty = HlslDirtyFlags.ALL
        self._version = 0
        # A token, not id(self): the renderer keeps the last state it applied, which keeps
        # the token alive, so a later effect can never share it (ids are reused after GC).
        self._token = object()
        self._world = _IDENTITY.copy()
        self._view = _IDENTITY.copy()
        self._projection = _IDENTITY.copy()
        self._ambient_color = (1.0, 1.0, 1.0)
        self._ambient_intensity = 0.1
        self._init_extra()
        self._uniforms: dict[str, bytes] = {}
        self._frame: list[Any] = [None, None, None, None]  # view, its bytes, projection, its bytes last used
        self._prepared: tuple[dict[str, int], PreparedDraw] | None = None
        cls = type(self)
        for k, v in kwargs.items():
            prop = getattr(cls, k, None) if not k.startswith("_") else None
            if not isinstance(prop, property) or prop.fset is None:
                raise InvalidArgumentError(
                    f"{cls.__name__}: unknown property {k!r}; expected some of {sorted(cls.property_names())}")
            setattr(self, k, v)

    def _init_extra(self) -> None:
        pass

    @classmethod
    def property_names(cls) -> list[str]:
        """The settable properties (the HLSL parameters in snake_case)."""
        return [k for k in dir(cls) if not k.startswith("_") and isinstance(getattr(cls, k), property)
                and getattr(cls, k).fset is not None]

    # -- dirty-flag plumbing -------------------------------------------------
    def _set(self, attr: str, value: Any, bit: HlslDirtyFlags) -> None:
        old = getattr(self, attr)
        if isinstance(old, np.ndarray) or isinstance(value, np.ndarray):
            same = isinstance(old, np.ndarray) and isinstance(value, np.ndarray) and np.array_equal(old, value)
        else:
            same = old == value
        if not same:
            object.__setattr__(self, attr, value)
            self._dirty |= bit
            self._version += 1

    @property
    def dirty(self) -> HlslDirtyFlags:
        """Bits raised since the last :meth:`prepare` (for tests and curious users)."""
        return self._dirty

    world = _matrix_prop("_world", HlslDirtyFlags.WORLD, "World matrix (row-vector, 4x4); default identity.")
    view = _matrix_prop("_view", HlslDirtyFlags.VIEW, "View matrix (row-vector, 4x4); default identity.")
    projection = _matrix_prop("_projection", HlslDirtyFlags.PROJECTION,
                              "Projection matrix (row-vector, 4x4); default identity.")
    ambient_color = _prop("_ambient_color", color3, HlslDirtyFlags.MATERIAL,
                          "C_a, linear RGB >= 0 (HLSL AmbientColor); default (1, 1, 1).")
    ambient_intensity = _prop("_ambient_intensity", _nonneg, HlslDirtyFlags.MATERIAL,
                              "k_a >= 0 (HLSL AmbientIntensity); default 0.1.")

    # -- variant ---------------------------------------------------------------
    def defines(self, target: TargetFormat = TargetFormat()) -> dict[str, int]:
        """The ``#define`` switches for ``target`` (the lighting itself has no switches).

        Parameters
        ----------
        target : TargetFormat, optional
            The target format.

        Returns
        -------
        dict of str to int
            ``#define`` name -> value.
        """
        fmt = pixel_format(target.dtype)
        return {
            "CLAMP_VERTEX_COLOR": int(not fmt.keeps_hdr(target.hdr)),
            **fmt.shader_defines(),
        }

    @property
    def variant(self) -> ProgramKey:
        """The program key for an RGBA8 target."""
        return ProgramKey.make(self.shader_name, self.defines())

    # -- uniforms --------------------------------------------------------------
    def _frame_matrices(self, view: Any, projection: Any) -> None:
        """The view / projection this draw uses (None: the effect's own; the properties are not changed).

        A change from those last used raises the bits as setting the property would.
        """
        v = self._view if view is None else frame_matrix("view", view)
        p = self._projection if projection is None else frame_matrix("projection", projection)
        vb, pb = v.tobytes(), p.tobytes()
        if vb != self._frame[1]:
            self._frame[0:2] = [v, vb]
            self._dirty |= HlslDirtyFlags.VIEW
            self._version += 1
        if pb != self._frame[3]:
            self._frame[2:4] = [p, pb]
            self._dirty |= HlslDirtyFlags.PROJECTION
            self._version += 1

    def _update_uniforms(self, dirty: HlslDirtyFlags, u: dict[str, bytes]) -> None:
        if dirty & HlslDirtyFlags.WORLD:
            u["world"] = as_f4(self._world)
        if dirty & HlslDirtyFlags.VIEW:
            u["view"] = as_f4(self._frame[0])
        if dirty & HlslDirtyFlags.PROJECTION:
            u["projection"] = as_f4(self._frame[2])
        if dirty & HlslDirtyFlags.MATERIAL:
            u["ambient_color"] = as_f4(self._ambient_color)
            u["ambient_intensity"] = as_f4([self._ambient_intensity])

    def _derived_eye(self, view: Any = None) -> NDArray[np.float64]:
        # Only the specular effect has an eye position (SpecularEffect overrides this).
        raise NotImplementedError

    def fold_origin(self, p: PreparedDraw, origin: NDArray[np.float64]) -> PreparedDraw:
        """``p`` for a mesh stored relative to the float64 ``origin``.

        These effects light in world space, so the world space the shader sees is
        moved (in float64) to ``s``, the origin's world position: ``world`` keeps
        its 3x3 with no translation, ``view`` becomes ``translation(s) @ view`` and
        ``eye_position`` ``eye - s``.  Every light vector and eye vector is unchanged,
        and no float32 value on the GPU holds the large coordinates.

        Parameters
        ----------
        p : PreparedDraw
            The draw :meth:`prepare` made.
        origin : numpy.ndarray
            The mesh's float64 origin (:attr:`Mesh.origin`), (3,).

        Returns
        -------
        PreparedDraw
            A new draw with the moved matrices and eye.
        """
        s = np.asarray(origin, dtype=np.float64) @ self._world[:3, :3] + self._world[3, :3]
        w = self._world.copy()
        w[3, :3] = 0.0
        view = np.asarray(self._view if self._frame[0] is None else self._frame[0], dtype=np.float64)  # prepare's
        v = view.copy()
        v[3, :3] = s @ v[:3, :3] + v[3, :3]
        u = dict(p.uniforms)
        u["world"] = as_f4(w)
        u["view"] = as_f4(v)
        if "eye_position" in u:
            override = getattr(self, "_eye_override", None)
            eye = np.asarray(override, dtype=np.float64) if override is not None else self._derived_eye(view)
            u["eye_position"] = as_f4(eye - s)
        return replace(p, uniforms=u, state=(p.state, np.asarray(origin).tobytes()))

    def prepare(self, target: TargetFormat = TargetFormat(), glsl_version: int = 330, *,
                view: Any = None, projection: Any = None) -> PreparedDraw:
        """Validate the state, pick the variant and compute the uniforms (no GL calls).

        ``view`` / ``projection``, when given, are used for this draw instead of the
        effect's own (a frame's camera); the effect's properties are not changed.

        Parameters
        ----------
        target : TargetFormat, optional
            The target format the variant is built for.
        glsl_version : int, optional
            The ``#version`` of the shaders.
        view, projection : array_like, optional
            float64 4x4 row-vector matrices for this draw (a frame's camera); None: the effect's own.

        Returns
        -------
        PreparedDraw
            The program key, attributes and uniforms of the draw.

        Raises
        ------
        InvalidArgumentError
            A singular ``world`` (for effects that transform normals) or ``view``
            (when ``eye_position`` is derived from it).
        """
        self._frame_matrices(view, projection)
        defines = self.defines(target)
        cached = self._prepared
        if self._dirty == HlslDirtyFlags.NONE and cached is not None and cached[0] == defines \
                and cached[1].key.glsl_version == glsl_version:
            return cached[1]
        u = dict(self._uniforms)
        self._update_uniforms(self._dirty, u)   # raises before anything is stored
        self._uniforms = u
        self._dirty = HlslDirtyFlags.NONE
        key = ProgramKey.make(self.shader_name, defines, glsl_version)
        p = PreparedDraw(key, self._attributes, dict(u), False, (self._token, self._version))
        self._prepared = (defines, p)
        return p

    def _repr_fields(self) -> str:
        return f"ambient_color={self._ambient_color}, ambient_intensity={self._ambient_intensity:g}"

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._repr_fields()})"


class DiffuseEffect(AmbientEffect):
    """The course's ambient + diffuse HLSL effect, lit per vertex in world space.

    ``colour = ambient_intensity * ambient_color + max(N.L, 0) * diffuse_color``
    with ``L = -normalize(light_direction)`` and ``N`` the unit world normal by
    the inverse transpose of ``world``'s 3x3 (float64 on the CPU, once per change).

    Parameters
    ----------
    **kwargs
        Initial values of the properties (see Attributes), by name; an unknown name is refused.

    Attributes
    ----------
    those of :class:`AmbientEffect`, and
    diffuse_color : RGB >= 0 (1, 1, 1) -- the HLSL ``DiffuseColor`` (light times material)
    light_direction : finite, non-zero 3-vector (0, -1, 0) -- the HLSL
        ``LightDirection``: the way the light travels (from the light into the
        scene), as BasicEffect's; normalised before use

    Raises
    ------
    InvalidArgumentError
        On :meth:`prepare` when ``world`` is singular (normals cannot be transformed).
        Also when a keyword names no property or its value is not valid for it.
        Also when a keyword names no property or its value is not valid for it.

    Notes
    -----
    The equivalent BasicEffect:
    ``BasicEffect(lighting_enabled=True, shading="gouraud")`` with
    ``directional_light0``: ``direction = light_direction``, ``diffuse_color =
    diffuse_color`` (the HLSL DiffuseColor), ``specular_color = (0, 0, 0)``,
    ``ambient_color = (0, 0, 0)``; lights 1 and 2 disabled; material
    ``diffuse_color = (1, 1, 1)``, ``ambient_color`` None (folds to 1), emissive
    0, ``specular_color = (0, 0, 0)``; ``ambient_light_color = ambient_intensity *
    ambient_color``.  Then BasicEffect's ``A_global M_a + max(N.L, 0) L_d M_d``
    is this effect's colour (N.L is the same in world and view space, the view
    being rigid).
    """

    shader_name = "diffuse_effect"
    _attributes = ("position", "normal")

    def _init_extra(self) -> None:
        super()._init_extra()
        self._diffuse_color = (1.0, 1.0, 1.0)
        self._light_direction = (0.0, -1.0, 0.0)

    diffuse_color = _prop("_diffuse_color", color3, HlslDirtyFlags.MATERIAL,
                          "C_d, linear RGB >= 0 (HLSL DiffuseColor); default (1, 1, 1).")
    light_direction = _prop("_light_direction", _direction, HlslDirtyFlags.LIGHT,
                            "The way the light travels (HLSL LightDirection); non-zero, normalised "
                            "when used; default (0, -1, 0).")

    @property
    def world_inverse_transpose(self) -> NDArray[np.float64]:
        """``inv(world[:3, :3]).T`` in float64 (row-vector: ``n_world = n @ this``).

        Raises
        ------
        InvalidArgumentError
            When ``world`` is singular.
        """
        a = self._world[:3, :3]
        det = float(np.linalg.det(a))
        scale = float(np.max(np.abs(a))) ** 3
        if not math.isfinite(det) or scale == 0.0 or abs(det) <= 1e-12 * scale:
            raise InvalidArgumentError(
                f"world: the world matrix is singular (det of its 3x3 = {det:.3g}), so normals cannot be "
                f"transformed; {type(self).__name__} needs an invertible world matrix")
        return np.linalg.inv(a).T

    def _update_uniforms(self, dirty: HlslDirtyFlags, u: dict[str, bytes]) -> None:
        if dirty & HlslDirtyFlags.WORLD:
            u["world_inverse_transpose"] = as_f4(self.world_inverse_transpose)
        super()._update_uniforms(dirty, u)
        if dirty & HlslDirtyFlags.MATERIAL:
            u["diffuse_color"] = as_f4(self._diffuse_color)
        if dirty & HlslDirtyFlags.LIGHT:
            u["light_direction"] = as_f4(_unit(self._light_direction))

    def _repr_fields(self) -> str:
        return (f"{super()._repr_fields()}, diffuse_color={self._diffuse_color}, "
                f"light_direction={self._light_direction}")


class SpecularEffect(DiffuseEffect):
    """The course's ambient + diffuse + specular HLSL effect (Phong reflection vector).

    ``colour = k_a C_a + max(N.L, 0) C_d + [N.L > 0] max(R.E, 0)^p k_s C_s``, per
    vertex in world space, ``R = reflect(-L, N)``, ``E = normalize(eye_position - P)``
    (``E = N`` for an eye on the surface), ``p = 0`` giving 1 on the lit side.

    Parameters
    ----------
    **kwargs
        Initial values of the properties (see Attributes), by name; an unknown name is refused.

    Attributes
    ----------
    those of :class:`DiffuseEffect`, and
    specular_color : RGB >= 0 (1, 1, 1) -- the HLSL ``SpecularColor``
    specular_intensity : float >= 0 (1) -- the HLSL ``SpecularIntensity``
    specular_power : float >= 0 (16) -- the HLSL ``SpecularPower``
    eye_position : 3-vector or None (None) -- the HLSL ``EyePosition`` in world
        space; None derives it from the inverted view, ``inv(view)[3, :3]``
        (the camera position); reading it returns the value in use.

    Raises
    ------
    InvalidArgumentError
        On :meth:`prepare` for a singular ``world``, or a singular ``view`` while
        ``eye_position`` is derived from it.
        Also when a keyword names no property or its value is not valid for it.
        Also when a keyword names no property or its value is not valid for it.

    Notes
    -----
    The equivalent BasicEffect:
    As :class:`DiffuseEffect`'s, plus ``specular_model="phong"``,
    ``local_viewer=True``, ``directional_light0.specular_color = specular_intensity
    * specular_color``, material ``specular_color = (1, 1, 1)`` and
    ``specular_power = specular_power`` -- with the view's camera position as the
    eye (BasicEffect's view vector is ``-P`` in view space, i.e. towards the
    camera; an overridden ``eye_position`` has no BasicEffect twin).
    """

    shader_name = "specular_effect"

    def _init_extra(self) -> None:
        super()._init_extra()
        self._specular_color = (1.0, 1.0, 1.0)
        self._specular_intensity = 1.0
        self._specular_power = 16.0
        self._eye_override: tuple[float, float, float] | None = None

    specular_color = _prop("_specular_color", color3, HlslDirtyFlags.MATERIAL,
                           "C_s, linear RGB >= 0 (HLSL SpecularColor); default (1, 1, 1).")
    specular_intensity = _prop("_specular_intensity", _nonneg, HlslDirtyFlags.MATERIAL,
                               "k_s >= 0 (HLSL SpecularIntensity); default 1.")
    specular_power = _prop("_specular_power", _nonneg, HlslDirtyFlags.MATERIAL,
                           "p >= 0 (HLSL SpecularPower; 0 gives 1 on the lit side); default 16.")

    @property
    def eye_position(self) -> tuple[float, float, float]:
        """World-space eye (HLSL EyePosition): the override, else the camera of ``view``."""
        if self._eye_override is not None:
            return self._eye_override
        e = self._derived_eye()
        return (float(e[0]), float(e[1]), float(e[2]))

    @eye_position.setter
    def eye_position(self, v: Any) -> None:
        self._set("_eye_override", None if v is None else vec3("eye_position", v), HlslDirtyFlags.EYE)

    def _derived_eye(self, view: Any = None) -> NDArray[np.float64]:
        v = self._view if view is None else view
        det = float(np.linalg.det(v))
        # not the translation: a far camera is not singular
        scale = float(np.max(np.abs(v[:3, :3]))) ** 3 * float(np.max(np.abs(v[:, 3])))
        inv = np.linalg.inv(v) if math.isfinite(det) and scale > 0.0 and abs(det) > 1e-12 * scale else None
        if inv is None or not (abs(inv[3, 3]) > 0.0) or not np.all(np.isfinite(inv)):
            raise InvalidArgumentError(
                f"view: the view matrix is singular (det = {det:.3g}), so eye_position cannot be derived "
                "from it; pass an invertible view or set eye_position")
        return inv[3, :3] / inv[3, 3]

    def _update_uniforms(self, dirty: HlslDirtyFlags, u: dict[str, bytes]) -> None:
        super()._update_uniforms(dirty, u)
        if dirty & HlslDirtyFlags.MATERIAL:
            u["specular_color"] = as_f4(self._specular_color)
            u["specular_intensity"] = as_f4([self._specular_intensity])
            u["specular_power"] = as_f4([self._specular_power])
        if dirty & (HlslDirtyFlags.VIEW | HlslDirtyFlags.EYE):
            eye = self._eye_override if self._eye_override is not None else self._derived_eye(self._frame[0])
            u["eye_position"] = as_f4(eye)

    def _repr_fields(self) -> str:
        return (f"{super()._repr_fields()}, specular_color={self._specular_color}, "
                f"specular_intensity={self._specular_intensity:g}, specular_power={self._specular_power:g}")
