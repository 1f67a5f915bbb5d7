"""BasicEffect's validated properties: matrices, material views and switches.

Every setter validates its value (a clear :class:`~shadelab.errors.InvalidArgumentError`
before any GL call) and raises its :class:`~shadelab.draw.EffectDirtyFlags` bit only on a
real change; :class:`~shadelab.effects.BasicEffect` derives its variant and uniforms from them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import choice, color3, finite_float, flag
from .alpha_test import alpha_cutoff_arg
from .camera import as_matrix
from .draw import EffectDirtyFlags
from .errors import InvalidArgumentError
from .lights import Material
from .texture import Texture

__all__ = ["SHADING_MODES", "SPECULAR_MODELS", "FOG_MODES", "CULL_MODES", "BLEND_MODES", "DEPTH_SORTS",
           "EffectProperties"]

SHADING_MODES = ("flat", "gouraud", "phong")
SPECULAR_MODELS = ("blinn", "phong")
FOG_MODES = ("linear", "exp", "exp2")
#: Face culling: "none" (default; every face drawn), "back" or "front" faces removed.
CULL_MODES = ("none", "back", "front")
#: "opaque" (no blending), "alpha" (straight alpha: rgb SRC_ALPHA, ONE_MINUS_SRC_ALPHA),
#: "premultiplied" (XNA 4's BlendState.AlphaBlend: the shader outputs rgb*alpha,
#: blended ONE, ONE_MINUS_SRC_ALPHA).  Alpha itself always blends ONE, ONE_MINUS_SRC_ALPHA.
BLEND_MODES = ("opaque", "alpha", "premultiplied")
#: How a blended draw is ordered: "object" (default: the draw as a whole, by the view depth of
#: its bounding-box centre; its triangles in index order) or "triangles" (its triangles too,
#: back to front by the view depth of their centroids, re-sorted every frame).
DEPTH_SORTS = ("object", "triangles")
_WORLD_VIEW = EffectDirtyFlags.WORLD_VIEW.value
_PROJECTION = EffectDirtyFlags.PROJECTION.value


class EffectProperties:
    """The properties of :class:`~shadelab.effects.BasicEffect` (a mixin: the effect holds the state)."""

    _dirty: int
    _version: int
    _matrix_version: int
    _world: NDArray[np.float64]
    _view: NDArray[np.float64]
    _projection: NDArray[np.float64]
    _material: Material
    _ambient_light_color: tuple[float, float, float]
    _shading: str | None
    _prefer_per_pixel_lighting: bool
    _casts_shadow = True      # class defaults: an effect made before shadows existed reads these
    _receives_shadow = True
    _alpha_cutoff: float | None = None   # the class default: no alpha test (shadelab.alpha_test)

    # -- dirty-flag plumbing -------------------------------------------------
    def _set(self, attr: str, value: Any, bit: EffectDirtyFlags) -> None:
        old = getattr(self, attr)
        same = np.array_equal(old, value) if isinstance(old, np.ndarray) else old == value
        if not same:
            object.__setattr__(self, attr, value)
            self._dirty |= bit.value
            self._version += 1

    def _set_matrix(self, attr: str, value: NDArray[np.float64], bits: int) -> None:
        """Set a matrix property: its change moves only the matrix state.

        The variant and the other uniforms stay as prepared; ``bits``: EffectDirtyFlags values.
        """
        old = getattr(self, attr)
        if old.tobytes() != value.tobytes():  # (a -0.0 for a 0.0 counts as a change: the same frame again)
            # a copy: ``value`` may be the caller's array (as_matrix keeps a float64 one), which the
            # caller may change in place and set again; kept, it would compare equal to itself
            object.__setattr__(self, attr, value.copy())
            self._dirty |= bits
            self._matrix_version += 1

    @property
    def dirty(self) -> EffectDirtyFlags:
        """Bits raised since the last :meth:`prepare` (for tests and curious users)."""
        return EffectDirtyFlags(self._dirty)

    # -- matrices ------------------------------------------------------------
    @property
    def world(self) -> NDArray[np.float64]:
        """The 4x4 world matrix (row-vector convention; a copy), default identity."""
        return self._world.copy()

    @world.setter
    def world(self, m: Any) -> None:
        self._set_matrix("_world", as_matrix("world", m), _WORLD_VIEW)

    @property
    def view(self) -> NDArray[np.float64]:
        """The 4x4 view matrix (row-vector convention; a copy), default identity."""
        return self._view.copy()

    @view.setter
    def view(self, m: Any) -> None:
        self._set_matrix("_view", as_matrix("view", m), _WORLD_VIEW)

    @property
    def projection(self) -> NDArray[np.float64]:
        """The 4x4 projection matrix (row-vector convention; a copy), default identity."""
        return self._projection.copy()

    @projection.setter
    def projection(self, m: Any) -> None:
        self._set_matrix("_projection", as_matrix("projection", m), _PROJECTION)

    @property
    def material(self) -> Material:
        """The front :class:`Material`; the BasicEffect colour properties are views of it."""
        return self._material

    @material.setter
    def material(self, m: Material) -> None:
        if not isinstance(m, Material):
            raise InvalidArgumentError(f"material: expected a shadelab.Material, got {type(m).__name__}")
        self._material = m

    # -- material views (BasicEffect's colour properties) --------------------
    def _mat_prop(name: str, doc: str):  # type: ignore[misc]
        def get(self):
            return getattr(self.material, name)

        def set_(self, v):
            setattr(self.material, name, v)

        return property(get, set_, doc=doc)

    diffuse_color = _mat_prop("diffuse_color", "M_d (view of material.diffuse_color); default (1, 1, 1).")
    emissive_color = _mat_prop("emissive_color", "M_e (view of material.emissive_color); default (0, 0, 0).")
    specular_color = _mat_prop("specular_color", "M_s (view of material.specular_color); default (1, 1, 1).")
    specular_power = _mat_prop("specular_power", "p (view of material.specular_power); default 16.")
    alpha = _mat_prop("alpha", "Opacity in [0, 1] (view of material.alpha); default 1.")
    ambient_color = _mat_prop("ambient_color", "M_a (None: follows diffuse_color, BasicEffect's folding).")
    del _mat_prop

    @property
    def ambient_light_color(self) -> tuple[float, float, float]:
        """A_global, the global ambient light; default (0, 0, 0)."""
        return self._ambient_light_color

    @ambient_light_color.setter
    def ambient_light_color(self, v: Any) -> None:
        self._set("_ambient_light_color", color3("ambient_light_color", v), EffectDirtyFlags.NONE)

    # -- switches ----------------------------------------------------------------
    def _switch(attr: str, validate, bit=EffectDirtyFlags.NONE, doc: str = ""):  # type: ignore[misc]
        def get(self):
            return getattr(self, attr)

        def set_(self, v):
            self._set(attr, validate(v), bit)

        return property(get, set_, doc=doc)

    lighting_enabled = _switch("_lighting_enabled", lambda v: flag("lighting_enabled", v),
                               EffectDirtyFlags.NONE, "Light with materials and lights (default False).")
    prefer_per_pixel_lighting = _switch("_prefer_per_pixel_lighting", lambda v: flag("prefer_per_pixel_lighting", v),
                                        doc="True means Phong shading when `shading` is None.")
    vertex_color_enabled = _switch("_vertex_color_enabled", lambda v: flag("vertex_color_enabled", v),
                                   doc="Multiply the diffuse (and alpha) by the mesh's vertex colours.")
    specular_model = _switch("_specular_model", lambda v: choice("specular_model", v, SPECULAR_MODELS),
                             doc="'blinn' (half vector; BasicEffect/OpenGL) or 'phong' (reflection vector).")
    local_viewer = _switch("_local_viewer", lambda v: flag("local_viewer", v),
                           doc="True: V towards the eye per point (BasicEffect); False: V = +Z in view space.")
    fog_enabled = _switch("_fog_enabled", lambda v: flag("fog_enabled", v), EffectDirtyFlags.NONE,
                          doc="Blend towards ``fog_color`` with the view depth (default False).")
    fog_mode = _switch("_fog_mode", lambda v: choice("fog_mode", v, FOG_MODES), EffectDirtyFlags.NONE,
                       doc="'linear' (default, BasicEffect's), 'exp' or 'exp2'.")
    fog_start = _switch("_fog_start", lambda v: finite_float("fog_start", v), EffectDirtyFlags.NONE,
                        doc="View depth where the linear fog starts (default 0).")
    fog_end = _switch("_fog_end", lambda v: finite_float("fog_end", v), EffectDirtyFlags.NONE,
                      doc="View depth where the linear fog is complete (default 1).")
    fog_density = _switch("_fog_density", lambda v: finite_float("fog_density", v, lo=0.0), EffectDirtyFlags.NONE,
                          doc="Density of the 'exp' and 'exp2' fogs, >= 0 (default 1).")
    fog_color = _switch("_fog_color", lambda v: color3("fog_color", v), EffectDirtyFlags.NONE,
                        doc="The fog's linear RGB (default (0, 0, 0)).")
    texture_enabled = _switch("_texture_enabled", lambda v: flag("texture_enabled", v),
                              doc="Multiply by `texture` sampled at the mesh's texcoords (default False).")
    texture = _switch("_texture", lambda v: _texture_arg(v), doc="A shadelab.Texture (or None).")
    two_sided = _switch("_two_sided", lambda v: flag("two_sided", v), EffectDirtyFlags.NONE,
                        "Light back faces with the flipped normal and `back_material` (default False).")
    back_material = _switch("_back_material", lambda v: _material_arg("back_material", v), EffectDirtyFlags.NONE,
                            "Material of back faces when two_sided (None: the front material).")
    cull = _switch("_cull", lambda v: choice("cull", v, CULL_MODES),
                   doc="'none' (default), 'back' or 'front': faces to remove (CCW is front, flipped when mirrored).")
    blend = _switch("_blend", lambda v: choice("blend", v, BLEND_MODES),
                    doc="'opaque' (default), 'alpha' (straight) or 'premultiplied' (XNA 4's AlphaBlend).")
    alpha_cutoff = _switch("_alpha_cutoff", alpha_cutoff_arg,
                           doc="None (default: no alpha test) or a number in [0, 1]: fragments whose alpha "
                               "(material x vertex colour x texel) is below it are discarded, equal is kept.")
    depth_sort = _switch("_depth_sort", lambda v: choice("depth_sort", v, DEPTH_SORTS),
                         doc="'object' (default) or 'triangles': also sort a blended draw's triangles back to front.")
    casts_shadow = _switch("_casts_shadow", lambda v: flag("casts_shadow", v), EffectDirtyFlags.NONE,
                           "This draw's mesh casts into the frame's shadow maps (default True; docs/SHADOWS.md).")
    receives_shadow = _switch("_receives_shadow", lambda v: flag("receives_shadow", v), EffectDirtyFlags.NONE,
                              "Its lights' shadow maps darken this draw (default True; docs/SHADOWS.md).")
    del _switch

    @property
    def shading(self) -> str:
        """'flat', 'gouraud' or 'phong' (derived from prefer_per_pixel_lighting until set)."""
        if self._shading is not None:
            return self._shading
        return "phong" if self._prefer_per_pixel_lighting else "gouraud"

    @shading.setter
    def shading(self, v: str | None) -> None:
        self._set("_shading", None if v is None else choice("shading", v, SHADING_MODES), EffectDirtyFlags.NONE)


def _texture_arg(v: Any) -> Texture | None:
    if v is None or isinstance(v, Texture):
        return v
    raise InvalidArgumentError(
        f"texture: expected a shadelab.Texture or None, got {type(v).__name__} "
        "(wrap images, arrays and paths with shadelab.Texture(...))")


def _material_arg(name: str, v: Any) -> Material | None:
    if v is None or isinstance(v, Material):
        return v
    raise InvalidArgumentError(f"{name}: expected a shadelab.Material or None, got {type(v).__name__}")


