"""What an effect hands a renderer: the draw it prepared, the target it draws into, its dirty bits.

GL-free: :class:`PreparedDraw` is computed by :meth:`Effect.prepare` before any GL call and
read by both the GL renderer and the float64 reference.
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import F32_MAX, as_f4
from .camera import as_matrix
from .errors import InvalidArgumentError
from .formats import U1, PixelFormat, pixel_format
from .gl.glsl import ProgramKey

__all__ = ["EffectDirtyFlags", "TargetFormat", "PreparedDraw", "Effect", "frame_matrix", "derive_matrices"]


class EffectDirtyFlags(enum.Flag):
    """What changed since an effect's last prepare (XNA's EffectDirtyFlags)."""

    NONE = 0
    WORLD_VIEW = enum.auto()
    PROJECTION = enum.auto()
    ALL = WORLD_VIEW | PROJECTION


@dataclass(frozen=True)
class TargetFormat:
    """What the effect needs to know of the target it draws into."""

    dtype: str = U1.name
    hdr: bool = False
    srgb: bool = False  # encode the output with the sRGB curve (SRGB_OUTPUT)

    @property
    def format(self) -> PixelFormat:
        """The :class:`~shadelab.formats.PixelFormat` of ``dtype``."""
        return pixel_format(self.dtype)


@dataclass
class PreparedDraw:
    """Everything a renderer needs for one draw, computed before any GL call."""

    key: ProgramKey
    attributes: tuple[str, ...]  # mesh attributes the variant reads, e.g. ("position", "normal")
    uniforms: dict[str, bytes]
    flat: bool  # draw the de-indexed mesh with face normals
    state: tuple  # changes whenever any uniform may have changed
    textures: tuple = ()  # (unit, Texture) pairs to bind for this draw
    cull: str = "none"  # one of CULL_MODES
    blend: str = "opaque"  # one of BLEND_MODES
    depth_sort: str = "object"  # one of DEPTH_SORTS (blended draws only)
    mirrored: bool = False  # det(world @ view) < 0: the front faces wind clockwise on screen
    world_view: Any = None  # float64 4x4 (row-vector), for sorting blended draws by depth
    defines: dict | None = None  # the variant's switches (BasicEffect), for the reference
    _lighting: Any = field(default=None, repr=False)  # a LightingState, or a callable making it on first use
    normal_matrix: Any = None  # float64 inv(world_view[:3, :3]).T of a lit BasicEffect draw (unscaled)

    @property
    def lighting(self) -> Any:
        """The float64 view-space lights (:class:`~shadelab.lights.LightingState`) of a lit draw.

        None for other draws.
        """
        lt = self._lighting
        if callable(lt):
            lt = self._lighting = lt()
        return lt


def frame_matrix(name: str, m: Any) -> NDArray[np.float64]:
    """A frame's view or projection for :meth:`Effect.prepare`.

    Parameters
    ----------
    name : str
        The argument's name, for errors.
    m : array_like
        A float64 (4, 4) array (the camera's, taken as is) or anything
        :func:`~shadelab.camera.as_matrix` accepts.

    Returns
    -------
    ndarray
        The float64 (4, 4) matrix.
    """
    if type(m) is np.ndarray and m.dtype == np.float64 and m.shape == (4, 4):
        return m
    return as_matrix(name, m)


_ALL = EffectDirtyFlags.ALL.value
_WORLD_VIEW = EffectDirtyFlags.WORLD_VIEW.value
_PROJECTION = EffectDirtyFlags.PROJECTION.value


@dataclass(eq=False)
class _StaticDraw:
    """What :meth:`BasicEffect.prepare` keeps between frames whose only change is the matrices."""

    key: tuple                 # BasicEffect._static_key
    defines: dict[str, int]
    lights: tuple              # the variant's (light type, lights) groups: light_groups()
    lit: bool
    uniforms: dict[str, bytes]  # material, fog, texture unit, light colours
    textures: tuple
    state: tuple               # the upload state without the matrix counter
    program_key: ProgramKey
    attributes: tuple[str, ...]
    flat: bool
    limit_ok: int | None = None  # the uniform limit check_uniform_limits last passed for this state


class Effect:
    """Base class: an effect names its shader files and derives defines and uniforms."""

    #: stem of the shader files under ``shaders/`` (``basic_effect`` -> basic_effect.vert/.frag)
    shader_name: str = ""
    #: whether the effect's shaders draw the output buffers (normal, object_id, triangle_id:
    #: ``chunks/outputs.glsl``, :mod:`shadelab.outputs`)
    draws_outputs: bool = False

    #: whether a frame's scene lights light this effect's draws (``prepare(lights=...)``,
    #: :mod:`shadelab.frame_lights`); a frame with scene lights refuses an effect without them
    takes_scene_lights = False

    #: 4x4 view and projection matrices (row-vector); every effect has them.  A frame's
    #: camera (``Renderer.render(camera=...)``) overrides them for that frame only
    #: (:meth:`prepare`'s ``view`` / ``projection``).  Declared here for typing only.
    view: Any
    projection: Any

    def prepare(self, target: TargetFormat, glsl_version: int = 330, *, view: Any = None,
                projection: Any = None) -> PreparedDraw:
        """Everything one draw needs, without GL.

        Parameters
        ----------
        target : TargetFormat
            The target the draw renders into.
        glsl_version : int
            The GLSL version to compile for.
        view, projection : ndarray, optional
            Float64 (4, 4) matrices replacing the effect's own for this draw (its
            properties are left untouched).

        Returns
        -------
        PreparedDraw
            The draw.

        Raises
        ------
        NotImplementedError
            Always: each effect class implements it.
        """
        raise NotImplementedError

    def fold_origin(self, p: PreparedDraw, origin: NDArray[np.float64]) -> PreparedDraw:
        """``p`` for a mesh stored relative to the float64 ``origin`` (``Mesh.origin``).

        ``world_view`` becomes ``translation(origin) @ world @ view``, composed in
        float64 (the translations of a mesh and a camera both far from 0 cancel
        there, not in float32 on the GPU).  The 3x3, so the normal matrix, is unchanged.

        Parameters
        ----------
        p : PreparedDraw
            The draw this effect prepared.
        origin : ndarray
            The mesh's float64 origin.

        Returns
        -------
        PreparedDraw
            A copy of ``p`` with the folded ``world_view``.

        Raises
        ------
        InvalidArgumentError
            If the effect's draw has no ``world_view`` to fold the origin into.
        """
        if p.world_view is None or "world_view" not in p.uniforms:
            raise InvalidArgumentError(
                f"mesh: it is stored relative to an origin (Mesh.recentered) and {type(self).__name__} "
                "cannot fold one into its matrices; build the mesh with recenter=False")
        wv = np.array(p.world_view, dtype=np.float64)
        wv[3, :3] = np.asarray(origin, dtype=np.float64) @ wv[:3, :3] + wv[3, :3]
        _check_f32(wv, "mesh: its positions' origin, moved by world @ view, has entries beyond the float32 "
                   "range the GPU computes in; move the mesh toward 0 or the camera eye nearer")
        u = dict(p.uniforms)
        u["world_view"] = as_f4(wv)
        return replace(p, uniforms=u, world_view=wv, state=(p.state, np.asarray(origin).tobytes()))


def derive_matrices(c: dict[str, Any], world: NDArray[np.float64], dirty: int) -> dict[str, Any]:
    """Refresh the cached world-view, normal matrix and projection bytes where ``dirty`` says.

    The world-view's 3x3 is inverted in Python floats (its cofactors over its determinant), which
    is what ``np.linalg.inv(a).T`` computes to within float64 rounding, for a fraction of numpy's
    per-call cost on a 3x3 (this runs every frame of a moving world or camera).

    Parameters
    ----------
    c : dict
        The effect's cache: ``view`` and ``projection_matrix`` (float64) in, the derived entries out.
    world : ndarray
        The effect's float64 (4, 4) world matrix.
    dirty : int
        :class:`EffectDirtyFlags` bits raised since the last prepare.

    Returns
    -------
    dict
        ``c``.
    """
    if dirty & _WORLD_VIEW or "world_view" not in c:
        wv = world @ c["view"]
        rows = wv.tolist()
        flat = rows[0] + rows[1] + rows[2] + rows[3]
        for x in flat:
            if not -F32_MAX <= x <= F32_MAX:   # inf and NaN fail too
                _check_f32(wv, "world: world @ view (the world matrix and the camera's view) has entries beyond "
                           "the float32 range the GPU computes in; scale the world down or move the camera "
                           "eye nearer")
        c["world_view"] = wv
        c["world_view_bytes"] = _pack16(*flat)
        c["normal_error"] = None
        c["normal_matrix"] = None
        (a00, a01, a02, _), (a10, a11, a12, _), (a20, a21, a22, _) = rows[0], rows[1], rows[2]
        c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
        det = a00 * c00 + a01 * c01 + a02 * c02      # _det3's expansion along the first row
        c["mirrored"] = bool(det < 0.0)
        scale = max(abs(a00), abs(a01), abs(a02), abs(a10), abs(a11), abs(a12), abs(a20), abs(a21), abs(a22)) ** 3
        if not math.isfinite(det) or scale == 0.0 or abs(det) <= 1e-12 * scale:
            c["normal_bytes"] = None
            c["normal_error"] = (
                "world: the world matrix is singular (det of world*view's 3x3 = "
                f"{det:.3g}), so normals cannot be transformed; lighting needs an invertible world matrix"
            )
        else:
            # inv(a).T = cofactor(a) / det(a)
            nm = (c00 / det, c01 / det, c02 / det,
                  (a02 * a21 - a01 * a22) / det, (a00 * a22 - a02 * a20) / det, (a01 * a20 - a00 * a21) / det,
                  (a01 * a12 - a02 * a11) / det, (a02 * a10 - a00 * a12) / det, (a00 * a11 - a01 * a10) / det)
            c["normal_matrix"] = np.array(nm).reshape(3, 3)
            # scale to a largest entry of 1: directions are unchanged and the
            # shader's normalize never sees tiny or huge vectors
            m = max(map(abs, nm))
            c["normal_bytes"] = _pack9(*[x / m for x in nm])
    if dirty & _PROJECTION or "projection" not in c:
        _check_f32(c["projection_matrix"], "projection: the projection matrix (camera fov_y, near, far, "
                   "aspect or ortho_height) has entries beyond the float32 range the GPU computes in")
        c["projection"] = as_f4(c["projection_matrix"])
    return c


# float32 bytes of 16 / 9 Python floats, as numpy's astype(float32) rounds them (the values are
# checked to fit a float32 first: struct refuses a value that would overflow)
_pack16 = struct.Struct("=16f").pack
_pack9 = struct.Struct("=9f").pack


def _check_f32(a: Any, message: str) -> None:
    """Raise ``message`` unless every entry of the float64 array ``a`` fits a float32 (no inf on the GPU)."""
    m = float(abs(a).max())
    if not m <= F32_MAX:
        raise InvalidArgumentError(f"{message} (|v| up to {m:.4g} > {F32_MAX:.4g})")


#: The per-variant static part of a prepared draw, by its public name (effects.py builds it).
StaticDraw = _StaticDraw
