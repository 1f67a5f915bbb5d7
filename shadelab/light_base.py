"""The base of every light and material: validated fields with a change counter, and the light-type protocol.

:class:`Light` is what BasicEffect, the reference and the scene files ask of a light type
(:mod:`shadelab.lights` holds the registered types); :class:`Material` the surface's reflectances.
Every setter validates its value (a clear :class:`InvalidArgumentError` before any GL call) and
bumps the object's ``version`` only on a real change; effects compare versions to know what to
re-upload.
"""

from __future__ import annotations

import pickle
from typing import Any, Sequence

import numpy as np

from ._validate import as_f4, color3, finite_float, unknown_attribute
from .errors import InvalidArgumentError

__all__ = ["Light", "Material", "light_mask"]

class _Versioned:
    """Attribute storage with validation and a change counter."""

    _fields: dict[str, Any] = {}

    def __init__(self, **kwargs: Any) -> None:
        object.__setattr__(self, "version", 0)
        unknown = set(kwargs) - set(self._fields)
        if unknown:
            raise InvalidArgumentError(
                f"{type(self).__name__}: unknown argument(s) {sorted(unknown)}; expected some of {sorted(self._fields)}"
            )
        for name in self._fields:
            object.__setattr__(self, name, None)
        object.__setattr__(self, "_initialising", True)
        for name, default in self._fields.items():
            setattr(self, name, kwargs.get(name, default))
        object.__setattr__(self, "_initialising", False)
        self._check()
        object.__setattr__(self, "version", 0)

    def _check(self) -> None:
        """Cross-field checks (after every set)."""

    def _validate(self, name: str, value: Any) -> Any:
        raise NotImplementedError

    def __setattr__(self, name: str, value: Any) -> None:
        if name not in self._fields:
            raise unknown_attribute(self, name, self._fields)
        v = self._validate(name, value)
        old = self.__dict__[name]
        if old != v:
            object.__setattr__(self, name, v)  # plain instance attribute: reads are direct
            if self._initialising:
                return
            try:
                self._check()
            except InvalidArgumentError:
                object.__setattr__(self, name, old)
                raise
            object.__setattr__(self, "version", self.version + 1)

    def __getattr__(self, name: str) -> Any:
        if name in type(self)._fields:
            return self.__dict__[name]
        if name.startswith("__"):  # copy/pickle probe dunders: plain AttributeError
            raise AttributeError(name)
        raise unknown_attribute(self, name, type(self)._fields)

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self._fields}

    def field_key(self) -> tuple[tuple[tuple[str, Any], ...], bytes]:
        """The fields as ``(name, value)`` pairs and their values pickled, made again after each change.

        Every field's value is immutable (numbers, strings, tuples) and every change of one counts in
        ``version``, so the pair made at a version holds until the next; a frame's shadow plan keys its
        maps by it (:class:`~shadelab.shadow_cache.ShadowPlanCache`).

        Returns
        -------
        tuple
            ``(tuple(self.as_dict().items()), pickle.dumps(tuple(self.as_dict().values()), 5))``.
        """
        hit = self.__dict__.get("_field_key")
        if hit is not None and hit[0] == self.version:
            return hit[1]
        items = tuple(self.as_dict().items())
        out = (items, pickle.dumps(tuple(v for _, v in items), 5))
        object.__setattr__(self, "_field_key", (self.version, out))
        return out

    def copy(self):
        return type(self)(**self.as_dict())

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and self.as_dict() == other.as_dict()  # type: ignore[attr-defined]

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.as_dict().items())
        return f"{type(self).__name__}({args})"


class Light(_Versioned):
    """A light type: everything BasicEffect, the reference and the scene files ask of one.

    Each subclass registered with :func:`register_light_type` owns

    - its float64 view-space form: :meth:`placed` returns a frozen record (``View*Light``)
      whose ``add_to`` is the light's term of the reference's ``shade`` (its reference twin);
    - its uniforms: :meth:`pack_colors` (what does not move with the view, multiplied by the
      material's colours in float64 when the variant is premultiplied) and :meth:`pack_view`;
    - its shader chunk :attr:`glsl_chunk` (the uniform array ``glsl_array[count_define]`` and
      ``void glsl_function(inout vec3 acc, vec3 P, vec3 N, vec3 V, Material m)``) and its
      term switches (:meth:`term_defines`);
    - its scene-file form: the ``type`` :attr:`type_name` and the validated fields of ``_fields``.
    """

    #: registry key and the scene file's ``type`` of an entry of ``lights``
    type_name: str = ""
    #: the GLSL uniform array, its length define and the chunk declaring both (under ``shaders/``)
    glsl_array: str = ""
    count_define: str = ""
    glsl_chunk: str = ""
    glsl_function: str = ""
    #: uniform components one light of this type costs (for the GL limit check)
    uniform_components: int = 0
    #: the term switches :meth:`term_defines` emits (0 where lighting is off)
    term_switches: tuple[str, ...] = ()
    #: the view-space record class :meth:`placed` returns
    view_class: type = object

    def placed(self, view: Any, view_key: Any = None, kind: "type[Light] | None" = None) -> Any:
        """The light in view space (float64), the record the reference shades with.

        Parameters
        ----------
        view : ndarray
            The frame's float64 (4, 4) view matrix (row-vector convention).
        view_key : hashable, optional
            An identity of ``view`` (its bytes): the record is then computed once per
            frame and light state, however many draws use the light.
        kind : type, optional
            The light type whose form to take (an effect's slot type: a SpotLight in
            ``point_lights`` shines as a point light); default ``type(self)``.

        Returns
        -------
        object
            An instance of :attr:`view_class`.
        """
        cls = type(self) if kind is None else kind
        if view_key is None:
            return cls._place(self, view)
        key = (cls, view_key, self.version)
        hit = self.__dict__.get("_placed")
        if hit is not None and hit[0] == key:
            return hit[1]
        rec = cls._place(self, view)
        object.__setattr__(self, "_placed", (key, rec))
        return rec

    def _place(self, view: Any) -> Any:
        raise NotImplementedError

    def takes_part(self, m_amb: bool) -> bool:
        """Whether this (enabled) light is in the variant at all; ``m_amb``: the lit materials' M_a is not black."""
        return True

    def shows_specular(self) -> bool:
        """Whether the light has a specular term that is not black.

        Returns
        -------
        bool
            ``any(specular_color)``.
        """
        return any(self.specular_color)

    def pack_colors(self, u: dict, prefix: str, ma: Any, md: Any, ms: Any) -> None:
        """Write the uniforms that do not move with the view into ``u``.

        Parameters
        ----------
        u : dict
            Uniform name -> float32 bytes.
        prefix : str
            ``"<glsl_array>[i]."``.
        ma, md, ms : array_like
            The material's ambient, diffuse and specular colours the light colours are
            multiplied by in float64 (ones when the variant is not premultiplied).
        """
        u[prefix + "ambient_color"] = as_f4(np.multiply(self.ambient_color, ma))
        u[prefix + "diffuse_color"] = as_f4(np.multiply(self.diffuse_color, md))
        u[prefix + "specular_color"] = as_f4(np.multiply(self.specular_color, ms))

    def pack_view(self, u: dict, prefix: str, record: Any) -> None:
        """Write the uniforms that move with the view (``record``: :meth:`placed`) into ``u``.

        Parameters
        ----------
        u : dict
            Uniform name -> float32 bytes.
        prefix : str
            ``"<glsl_array>[i]."``.
        record : object
            This light's view-space record.
        """

    @classmethod
    def term_defines(cls, lights: Sequence[Any], m_amb: bool, spec: bool) -> dict[str, int]:
        """The term switches of the variant for ``lights`` (this type's, in slot order).

        Parameters
        ----------
        lights : sequence of Light
            The enabled lights of this type that take part.
        m_amb : bool
            The lit materials' ambient colour is not black.
        spec : bool
            The variant computes specular at all.

        Returns
        -------
        dict
            Define name -> value, for each of :attr:`term_switches`.
        """
        return {}


def light_mask(lights: Sequence[Any], test: Any) -> int:
    """Bit i set where ``test(lights[i])``: one light slot of a type.

    Parameters
    ----------
    lights : sequence of Light
        The lights of one type, in slot order.
    test : callable
        Light -> bool.

    Returns
    -------
    int
        The mask.
    """
    return sum(1 << i for i, light in enumerate(lights) if test(light))


class Material(_Versioned):
    """Surface reflectances (linear RGB) and specular power ("sharpness").

    ``ambient_color=None`` folds M_a to M_d as BasicEffect does (and then a
    vertex colour replaces both); ``alpha`` in [0, 1]; ``specular_power`` >= 0
    (0 gives a constant specular of 1 on the lit side, OpenGL's limit).
    Defaults are BasicEffect's: white diffuse, black emissive, white specular,
    power 16, alpha 1.

    Parameters
    ----------
    **kwargs
        Initial values of the fields, by name; others keep their defaults.
        The fields: the four colours (``diffuse_color`` ...), ``specular_power``, ``alpha``.

    Raises
    ------
    InvalidArgumentError
        When a keyword names no field or its value is not valid for it.
    """

    _fields = {
        "diffuse_color": (1.0, 1.0, 1.0),
        "ambient_color": None,
        "specular_color": (1.0, 1.0, 1.0),
        "emissive_color": (0.0, 0.0, 0.0),
        "specular_power": 16.0,
        "alpha": 1.0,
    }

    def _validate(self, name: str, value: Any) -> Any:
        if name == "specular_power":
            return finite_float("specular_power", value, lo=0.0)
        if name == "alpha":
            return finite_float("alpha", value, lo=0.0, hi=1.0)
        if name == "ambient_color" and value is None:
            return None
        return color3(name, value)

    @property
    def effective_ambient(self) -> tuple[float, float, float]:
        """M_a: the ambient colour, or the diffuse colour when none is set."""
        return self.diffuse_color if self.ambient_color is None else self.ambient_color
