"""A float64 NumPy reference of BasicEffect's pipeline, independent of GL.

This module answers "is the GPU image right?" (DESIGN.md section 4): it
implements the SAME algorithm as ``shaders/basic_effect.*`` and
``shaders/chunks/*.glsl`` -- same mesh, same shading mode, same lighting
equation, pixel centres, perspective-correct interpolation, depth test -- in
float64, so that the GPU image minus the reference image is float32 rounding
(the *implementation error*).  It also ray-casts exact analytic surfaces
(sphere, ellipsoid, plane, box) lit per pixel with the very same
:func:`shade`, the "exact surface" that tessellation, Gouraud vs Phong and
MSAA are measured against (the *model error*).

The lighting contract and the one-to-one table of GLSL functions and the
Python functions below is in ``docs/LIGHTING.md``; the conventions in
``docs/CONVENTIONS.md``.

Pipeline of :func:`render_reference` (GL semantics, as llvmpipe implements them)::

    vertex      P_view = [p, 1] @ (world @ view)      (world @ view folded in float64)
                p_clip = [P_view, 1] @ projection       N_view = n @ inv(WV3).T
    clip        Sutherland-Hodgman in homogeneous space against z >= -w (near),
                z <= w (far), w >= eps and a wide x/y guard band; attributes are
                linear in clip space; the polygon is fanned into triangles
    viewport    x_win = (x_ndc + 1) W / 2, y_win = (1 - y_ndc) H / 2: the shaders
                negate clip y so that framebuffer row 0 is the image's TOP row;
                depth = z_ndc / 2 + 1/2
    raster      pixel centres (i + 1/2, j + 1/2); vertices snapped to 1/2**8 pixel
                (``subpixel_bits``, as llvmpipe); edge functions evaluated exactly;
                a centre on an edge belongs to a left or "bottom" edge in GL's window
                coordinates (framebuffer rows, y growing down the image), so an edge
                shared by two triangles is covered exactly once; no face culling
    interp      screen barycentrics from the unsnapped vertices, then perspective
                correct (lambda_i / w_i, normalised); depth screen-linear
    depth test  LESS against the cleared 1.0, in draw and triangle order (ties: earlier wins)
    shading     flat: the triangle's FIRST vertex lit with the float64 face normal
                gouraud: lit per vertex, clamped to [0, 1] unless CLAMP_VERTEX_COLOR is 0
                phong: lit per pixel with the interpolated normal, renormalised
    fog         on the interpolated view depth -P.z;  output clamp: [0, 1] (u1),
                +-65504 (f2), none (f4)

Examples
--------
>>> import shadelab as s
>>> from shadelab.reference import render_reference, render_analytic, analytic_sphere
>>> e = s.BasicEffect(lighting_enabled=True, shading="phong")
>>> ref = render_reference(s.uv_sphere(16, 32), e, (64, 64), camera=s.Camera(eye=(0, 0, 3)))
>>> exact = render_analytic(analytic_sphere((0, 0, 0), 1.0), e, (64, 64), camera=s.Camera(eye=(0, 0, 3)))
>>> ref.rgba.shape, exact.normals.shape
((64, 64, 4), (64, 64, 3))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .camera import Camera
from .effects import BasicEffect, TargetFormat
from ._validate import draw_pairs
from .errors import InvalidArgumentError
from .lights import SpotLight
from .mesh import Mesh
from .target import DTYPES, check_size

__all__ = [
    # GLSL twins (chunks/lighting.glsl, chunks/structures.glsl, chunks/fog.glsl)
    "ATTENUATION_MIN_DENOM",
    "HALF_MAX",
    "safe_normalize",
    "guarded_pow",
    "lambert",
    "specular_term",
    "attenuation_factor",
    "smoothstep",
    "spot_factor",
    "add_light",
    "light_vector",
    "view_vector",
    "shade",
    "material_with_color",
    "fog_visibility",
    "apply_fog",
    # state
    "ShadeMaterial",
    "ViewDirectionalLight",
    "ViewPointLight",
    "ViewSpotLight",
    "LightingState",
    "lighting_state",
    "effect_material",
    # rendering
    "ReferenceFrame",
    "render_reference",
    "to_uint8",
    "output_clamp",
    "interior_mask",
    # analytic
    "AnalyticSurface",
    "analytic_sphere",
    "analytic_ellipsoid",
    "analytic_plane",
    "analytic_box",
    "render_analytic",
]

#: Same constant as ``ATTENUATION_MIN_DENOM`` in ``shaders/chunks/lighting.glsl``.
ATTENUATION_MIN_DENOM = 1e-6
#: Largest finite float16; a half-float target saturates there (HALF_FLOAT_OUTPUT).
HALF_MAX = 65504.0
#: Sub-pixel precision of llvmpipe's rasteriser (FIXED_ORDER): vertices snap to 1/256 pixel.
SUBPIXEL_BITS = 8

_F = NDArray[np.float64]


def _dot(a: _F, b: _F) -> _F:
    """Row-wise dot product over the last axis, keeping it (..., 1)."""
    return np.sum(a * b, axis=-1, keepdims=True)


# =============================================================================
# The lighting equation: one function per GLSL function, same names and guards.
# All take arrays of points: vectors (..., 3), scalars (..., 1) or broadcastable.
# =============================================================================

def safe_normalize(v: ArrayLike) -> _F:
    """``safe_normalize`` of lighting.glsl: v / |v|, robust to 1e-20 and 1e20, 0 for a zero vector.

    Divides by the largest component first (so |v|^2 neither under- nor
    overflows) and returns 0 -- not NaN -- where that component is 0, NaN or
    infinite.
    """
    v = np.asarray(v, dtype=np.float64)
    m = np.max(np.abs(v), axis=-1, keepdims=True)
    bad = ~(m > 0.0) | np.isinf(m)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = v / np.where(bad, 1.0, m)
        out = u / np.sqrt(_dot(u, u))
    return np.where(bad, 0.0, out)


def guarded_pow(x: ArrayLike, p: ArrayLike) -> _F:
    """``guarded_pow``: max(x, 0)^p with p = 0 giving 1 (OpenGL's limit; pow(0, 0) is undefined in GLSL)."""
    x = np.asarray(x, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r = np.power(np.maximum(x, 0.0), p)
    return np.where(p == 0.0, 1.0, r)


def lambert(N: _F, L: _F) -> _F:
    """``lambert``: max(N.L, 0)."""
    return np.maximum(_dot(N, L), 0.0)


def specular_term(N: _F, L: _F, V: _F, p: ArrayLike, blinn: bool = True) -> _F:
    """``specular_term``: s(p) on the lit side only ([N.L > 0]), else 0.

    Blinn (SPECULAR_BLINN): H = (L + V) / |L + V|, s = max(N.H, 0)^p; a zero
    half vector (L = -V) gives 0.  Phong: R = reflect(-L, N) = 2 (N.L) N - L,
    s = max(R.V, 0)^p.  p = 0 gives 1 (guarded_pow).
    """
    nl = _dot(N, L)
    lit = nl > 0.0
    if blinn:
        h = L + V
        hh = _dot(h, h)
        ok = hh > 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            hn = h / np.sqrt(np.where(ok, hh, 1.0))
        s = np.where(ok, guarded_pow(_dot(N, hn), p), 0.0)
    else:
        I = -L
        R = I - 2.0 * _dot(N, I) * N  # GLSL reflect(I, N) = I - 2 dot(N, I) N
        s = guarded_pow(_dot(R, V), p)
    return np.where(lit, s, 0.0)


def attenuation_factor(k: ArrayLike, d: ArrayLike) -> _F:
    """``attenuation_factor``: 1 / max(k0 + k1 d + k2 d^2, ATTENUATION_MIN_DENOM)."""
    k = np.asarray(k, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    return 1.0 / np.maximum(k[0] + k[1] * d + k[2] * d * d, ATTENUATION_MIN_DENOM)


def smoothstep(e0: float, e1: float, x: ArrayLike) -> _F:
    """GLSL ``smoothstep``: t = clamp((x - e0) / (e1 - e0), 0, 1), t^2 (3 - 2 t)."""
    x = np.asarray(x, dtype=np.float64)
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def spot_factor(s: "ViewSpotLight", L: _F) -> _F:
    """``spot_factor``: OpenGL's spot cone with an optional smooth inner cone.

    1 for cutoff 180 (cos_cutoff <= -1); 0 outside the cone (c = -L.axis <
    cos_cutoff); inside max(c, 0)^exponent, times smoothstep(cos_cutoff,
    cos_inner, c) when an inner cone is set (cos_inner > cos_cutoff).
    """
    shape = L.shape[:-1] + (1,)
    if s.cos_cutoff <= -1.0:
        return np.ones(shape)
    c = _dot(-L, s.direction)
    f = guarded_pow(c, s.exponent)
    if s.cos_inner > s.cos_cutoff:
        f = f * smoothstep(s.cos_cutoff, s.cos_inner, c)
    return np.where(c < s.cos_cutoff, 0.0, f)


def add_light(acc: _F, scale: _F, N: _F, L: _F, V: _F, la: _F, ld: _F, ls: _F,
              m: "ShadeMaterial", specular_enabled: bool, blinn: bool) -> _F:
    """``add_light``: acc + scale (L_a M_a + lambert L_d M_d [+ s(p) L_s M_s]); returns the new acc."""
    c = np.asarray(la) * m.ambient + lambert(N, L) * np.asarray(ld) * m.diffuse
    if specular_enabled:
        c = c + specular_term(N, L, V, m.specular_power, blinn) * np.asarray(ls) * m.specular
    return acc + scale * c


def light_vector(light_pos: ArrayLike, P: _F, N: _F) -> tuple[_F, _F]:
    """``light_vector``: (L, d) towards a positional light; a light on the surface (d = 0) gives L = N."""
    toL = np.asarray(light_pos, dtype=np.float64) - P
    d = np.sqrt(_dot(toL, toL))
    L = safe_normalize(toL)
    return np.where(_dot(L, L) > 0.0, L, N), d


def view_vector(P: _F, N: _F, local_viewer: bool = True) -> _F:
    """``view_vector``: towards the eye (LOCAL_VIEWER; N when P is the eye) or +Z (infinite viewer)."""
    if local_viewer:
        V = safe_normalize(-P)
        return np.where(_dot(V, V) > 0.0, V, N)
    return np.broadcast_to(np.array([0.0, 0.0, 1.0]), np.shape(P)).copy()


def shade(P: ArrayLike, N: ArrayLike, m: "ShadeMaterial", state: "LightingState") -> _F:
    """``shade``: the full equation at view-space points P (n, 3) with unit (or zero) normals N.

    colour = M_e + A (x) M_a + sum_i att_i spot_i (L_a,i M_a + max(N.L_i, 0) L_d,i M_d
                                                   + [N.L_i > 0] s_i(p) L_s,i M_s)
    """
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64)
    one = np.ones(P.shape[:-1] + (1,))
    acc = m.emissive + np.asarray(state.ambient_light_color) * m.ambient + np.zeros_like(P)
    V = view_vector(P, N, state.local_viewer)
    spec, blinn = state.specular_enabled, state.specular_blinn
    for l in state.dir_lights:
        acc = add_light(acc, one, N, np.broadcast_to(-l.direction, P.shape), V,
                        l.ambient_color, l.diffuse_color, l.specular_color, m, spec, blinn)
    for l in state.point_lights:
        L, d = light_vector(l.position, P, N)
        acc = add_light(acc, attenuation_factor(l.attenuation, d), N, L, V,
                        l.ambient_color, l.diffuse_color, l.specular_color, m, spec, blinn)
    for l in state.spot_lights:
        L, d = light_vector(l.position, P, N)
        scale = attenuation_factor(l.attenuation, d) * spot_factor(l, L)
        acc = add_light(acc, scale, N, L, V, l.ambient_color, l.diffuse_color, l.specular_color, m, spec, blinn)
    return acc


def material_with_color(m: "ShadeMaterial", vc: ArrayLike | None, mode: int) -> "ShadeMaterial":
    """``material_with_color`` of structures.glsl for VERTEX_COLOR_ENABLED = ``mode``.

    mode 0: the material as is.  mode >= 1: diffuse *= vc.rgb, alpha *= vc.a;
    mode 1 also sets ambient := diffuse (the material has no ambient colour of
    its own, BasicEffect's folding), mode 2 keeps the material's ambient.
    """
    if not mode or vc is None:
        return m
    vc = np.asarray(vc, dtype=np.float64)
    diffuse = m.diffuse * vc[..., :3]
    alpha = m.alpha * vc[..., 3:4]
    ambient = diffuse if mode == 1 else m.ambient
    return ShadeMaterial(m.emissive, ambient, diffuse, m.specular, m.specular_power, alpha)


def fog_visibility(z: ArrayLike, mode: int, start: float, end: float, density: float) -> _F:
    """``fog_visibility`` of fog.glsl: f in [0, 1] at view depth z = -P.z (mode 1 linear, 2 exp, 3 exp2)."""
    z = np.asarray(z, dtype=np.float64)
    if mode == 1:
        if end == start:
            return np.where(z < start, 1.0, 0.0)
        return np.clip((end - z) / (end - start), 0.0, 1.0)
    if mode == 2:
        with np.errstate(over="ignore"):
            return np.clip(np.exp(-density * z), 0.0, 1.0)
    if mode == 3:
        t = density * z
        return np.clip(np.exp(-t * t), 0.0, 1.0)
    return np.ones_like(z)


def apply_fog(rgb: _F, z: _F, mode: int, color: ArrayLike, start: float, end: float, density: float) -> _F:
    """``mix(fog_color, rgb, f)`` = fog_color (1 - f) + rgb f (the fragment stage, FOG_MODE > 0)."""
    if not mode:
        return rgb
    f = fog_visibility(z, mode, start, end, density)
    return np.asarray(color, dtype=np.float64) * (1.0 - f) + rgb * f


# =============================================================================
# Effect state in view space (what effects.py uploads, kept in float64)
# =============================================================================

@dataclass(frozen=True)
class ShadeMaterial:
    """The GLSL ``Material`` struct; fields broadcast against the points ((n, 3) / (n, 1) or constants)."""

    emissive: Any
    ambient: Any
    diffuse: Any
    specular: Any
    specular_power: Any
    alpha: Any


@dataclass(frozen=True)
class ViewDirectionalLight:
    direction: _F          # unit, view space, the way the light travels
    ambient_color: _F
    diffuse_color: _F
    specular_color: _F


@dataclass(frozen=True)
class ViewPointLight:
    position: _F           # view space
    ambient_color: _F
    diffuse_color: _F
    specular_color: _F
    attenuation: _F        # (k0, k1, k2)


@dataclass(frozen=True)
class ViewSpotLight(ViewPointLight):
    direction: _F = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    cos_cutoff: float = -1.0
    cos_inner: float = -2.0
    exponent: float = 0.0


@dataclass(frozen=True)
class LightingState:
    """Everything ``shade`` needs besides the material: view-space lights and switches."""

    ambient_light_color: _F
    dir_lights: tuple[ViewDirectionalLight, ...] = ()
    point_lights: tuple[ViewPointLight, ...] = ()
    spot_lights: tuple[ViewSpotLight, ...] = ()
    specular_enabled: bool = True
    specular_blinn: bool = True
    local_viewer: bool = True


def _a3(v: Any) -> _F:
    return np.asarray(v, dtype=np.float64).reshape(3)


def lighting_state(effect: BasicEffect, target: TargetFormat = TargetFormat()) -> LightingState:
    """The view-space lights and specular switches of ``effect`` (as effects.py uploads them, in float64).

    Directions: ``normalize(d @ view[:3, :3])``; positions: ``[p, 1] @ view``.
    The switches come from :meth:`BasicEffect.defines` (SPECULAR_ENABLED,
    SPECULAR_BLINN, LOCAL_VIEWER), so specular that cannot show is skipped
    exactly as the GPU variant skips it.
    """
    defs = effect.defines(target)
    d, p, s = effect.active_lights()
    view = np.asarray(effect.view, dtype=np.float64)
    v3 = view[:3, :3]

    def to_dir(vec: Any) -> _F:
        v = _a3(vec) @ v3
        n = np.linalg.norm(v)
        return v / n if n > 0 else v

    def to_pos(pos: Any) -> _F:
        return (np.append(_a3(pos), 1.0) @ view)[:3]

    dirs = tuple(ViewDirectionalLight(to_dir(l.direction), _a3(l.ambient_color), _a3(l.diffuse_color),
                                      _a3(l.specular_color)) for l in d)
    points = tuple(ViewPointLight(to_pos(l.position), _a3(l.ambient_color), _a3(l.diffuse_color),
                                  _a3(l.specular_color), _a3(l.attenuation)) for l in p)
    spots = tuple(ViewSpotLight(to_pos(l.position), _a3(l.ambient_color), _a3(l.diffuse_color),
                                _a3(l.specular_color), _a3(l.attenuation), to_dir(l.direction),
                                float(l.cos_cutoff), float(l.cos_inner), float(l.exponent))
                  for l in s if isinstance(l, SpotLight))
    return LightingState(_a3(effect.ambient_light_color), dirs, points, spots,
                         bool(defs["SPECULAR_ENABLED"]), bool(defs["SPECULAR_BLINN"]), bool(defs["LOCAL_VIEWER"]))


def effect_material(effect: BasicEffect) -> ShadeMaterial:
    """The ``material`` uniform of a lit variant: M_a is the effective ambient (M_d when unset)."""
    m = effect.material
    return ShadeMaterial(_a3(m.emissive_color), _a3(m.effective_ambient), _a3(m.diffuse_color),
                         _a3(m.specular_color), float(m.specular_power), float(m.alpha))


def _normal_matrix(wv: _F) -> _F:
    """inv(world_view[:3, :3]).T, with effects.py's singularity check (a clear error, not NaN)."""
    a = wv[:3, :3]
    det = float(np.linalg.det(a))
    scale = float(np.max(np.abs(a))) ** 3
    if not math.isfinite(det) or scale == 0.0 or abs(det) <= 1e-12 * scale:
        raise InvalidArgumentError(
            "world: the world matrix is singular (det of world*view's 3x3 = "
            f"{det:.3g}), so normals cannot be transformed; lighting needs an invertible world matrix")
    return np.linalg.inv(a).T


def _unit_rows_f64(n: ArrayLike) -> _F:
    """Normalise rows in float64, robust to tiny/huge rows, zero rows stay zero (as the renderer's upload)."""
    return safe_normalize(np.asarray(n, dtype=np.float64))


# =============================================================================
# Output
# =============================================================================

def output_clamp(rgba: ArrayLike, dtype: str) -> _F:
    """What the target stores (before quantisation): [0, 1] for u1, +-65504 for f2, as is for f4."""
    a = np.asarray(rgba, dtype=np.float64)
    if dtype == "u1":
        return np.clip(np.nan_to_num(a, nan=0.0), 0.0, 1.0)
    if dtype == "f2":
        return np.clip(a, -HALF_MAX, HALF_MAX)
    return a


def to_uint8(rgba: Any) -> NDArray[np.uint8]:
    """Quantise to RGBA8: clamp to [0, 1], ``floor(x * 255 + 0.5)`` (NaN -> 0).  Accepts a ReferenceFrame."""
    if isinstance(rgba, ReferenceFrame):
        rgba = rgba.rgba
    a = np.asarray(rgba)
    if a.dtype == np.uint8:
        return a
    a = np.nan_to_num(a.astype(np.float64), nan=0.0)
    return np.floor(np.clip(a, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


@dataclass
class ReferenceFrame:
    """The result of :func:`render_reference` / :func:`render_analytic` (all arrays top-left origin).

    Attributes
    ----------
    rgba : (H, W, 4) float64
        Colour as the target would store it (clamped per ``dtype``, not quantised;
        see :meth:`to_uint8`); the clear colour where nothing was drawn.
    depth : (H, W) float64
        Window depth ``z_ndc / 2 + 1/2`` of the visible surface, 1.0 where empty.
    coverage : (H, W) bool
        Pixel centre covered.
    triangle_id : (H, W) int64
        Visible triangle (numbered over all draws in order; for analytic
        scenes the surface index), -1 where empty.
    draw_id : (H, W) int64
        Index of the (mesh, effect) / (surface, effect) pair, -1 where empty.
    normals : (H, W, 3) float64
        View-space unit shading normal (phong: interpolated and renormalised;
        gouraud: the same, for information; flat: the face normal; analytic: exact).
    position : (H, W, 3) float64
        View-space position of the visible point (NaN where empty).
    linear_depth : (H, W) float64
        View depth ``-P.z`` (the fog distance), ``inf`` where empty.
    barycentrics : (H, W, 3) float64 or None
        Perspective-correct barycentrics w.r.t. the visible triangle's vertices.
    coverage_fraction : (H, W) float64 or None
        Analytic scenes with ``supersample > 1``: fraction of sub-samples hit.
    """

    rgba: _F
    depth: _F
    coverage: NDArray[np.bool_]
    triangle_id: NDArray[np.int64]
    draw_id: NDArray[np.int64]
    normals: _F
    position: _F
    linear_depth: _F
    dtype: str = "f4"
    barycentrics: _F | None = None
    coverage_fraction: _F | None = None

    @property
    def size(self) -> tuple[int, int]:
        h, w = self.depth.shape
        return (w, h)

    def to_uint8(self) -> NDArray[np.uint8]:
        """The RGBA8 image the GPU would store (``floor(x * 255 + 0.5)``)."""
        return to_uint8(self.rgba)


def interior_mask(triangle_id: NDArray[np.integer], depth: NDArray | None = None,
                  depth_jump: float | None = None) -> NDArray[np.bool_]:
    """Pixels whose whole 3x3 neighbourhood is covered by one triangle id (away from edges and silhouettes).

    With ``depth`` and ``depth_jump`` also drops pixels whose 3x3 neighbourhood
    spans more than ``depth_jump`` of window depth (depth discontinuities,
    e.g. in analytic scenes where the id is constant).  Border pixels are never interior.
    """
    t = np.asarray(triangle_id)
    h, w = t.shape
    ok = np.zeros((h, w), dtype=bool)
    if h < 3 or w < 3:
        return ok
    c = t[1:-1, 1:-1]
    inner = c >= 0
    lo = hi = None
    if depth is not None and depth_jump is not None:
        d = np.asarray(depth, dtype=np.float64)
        lo = d[1:-1, 1:-1].copy()
        hi = lo.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            nb = t[1 + dy:h - 1 + dy, 1 + dx:w - 1 + dx]
            inner &= nb == c
            if lo is not None:
                dn = d[1 + dy:h - 1 + dy, 1 + dx:w - 1 + dx]
                lo = np.minimum(lo, dn)
                hi = np.maximum(hi, dn)
    if lo is not None:
        inner &= (hi - lo) <= depth_jump
    ok[1:-1, 1:-1] = inner
    return ok


# =============================================================================
# Mesh rendering
# =============================================================================

def _draw_pairs(mesh: Any, effect: Any) -> list[tuple[Any, BasicEffect]]:
    pairs = draw_pairs(mesh, effect, single=object, effect_hint="a BasicEffect")
    for i, (_, e) in enumerate(pairs):
        if not isinstance(e, BasicEffect):
            raise InvalidArgumentError(
                f"draws[{i}] effect: the reference implements BasicEffect, got {type(e).__name__}")
    return pairs


def _check_common(size: Any, dtype: str) -> tuple[int, int]:
    if size is None:
        raise InvalidArgumentError("size: expected (width, height), got None")
    w, h = check_size(size)
    if dtype not in DTYPES:
        raise InvalidArgumentError(f"dtype: expected one of {', '.join(map(repr, DTYPES))}, got {dtype!r}")
    return w, h


def _apply_camera(camera: Camera | None, effects: Sequence[BasicEffect], w: int, h: int) -> None:
    if camera is None:
        return
    if not isinstance(camera, Camera):
        raise InvalidArgumentError(f"camera: expected a shadelab.Camera, got {type(camera).__name__}")
    view = camera.view
    proj = camera.projection_for(w / h)
    for e in effects:
        e.view = view
        e.projection = proj


def _clear_rgba(clear_color: Any) -> _F:
    from .color import Color

    try:
        return np.asarray(tuple(Color.from_any(clear_color, argname="clear_color")), dtype=np.float64)
    except TypeError:
        raise InvalidArgumentError(f"clear_color: expected a colour, got {clear_color!r}") from None


def _clip_planes(w: int, h: int) -> _F:
    """Rows a with a . (x, y, z, w) >= 0 inside: near, far and a wide x/y guard band.

    GL clips only where it must; clipping x/y far outside the viewport (the
    guard band, |x|, |y| <= g w) does not change which pixels are covered but
    keeps window coordinates within ~ +-2**13 px, where the snapped edge
    functions are exact in float64.  (A w >= eps plane is added by
    :func:`_plane_values` / :func:`_clip_polygon`.)
    """
    g = 1.0 + 2.0 ** 14 / max(w, h)
    return np.array([
        [0.0, 0.0, 1.0, 1.0],     # z >= -w  (near)
        [0.0, 0.0, -1.0, 1.0],    # z <= w   (far)
        [-1.0, 0.0, 0.0, g],      # x <= g w
        [1.0, 0.0, 0.0, g],       # x >= -g w
        [0.0, -1.0, 0.0, g],      # y <= g w
        [0.0, 1.0, 0.0, g],       # y >= -g w
    ])


_W_EPS = 1e-12


def _plane_values(planes: _F, clip: _F) -> _F:
    """(n, P) signed distances; an extra column for w >= eps."""
    v = clip @ planes.T
    return np.concatenate([v, (clip[:, 3] - _W_EPS)[:, None]], axis=1)


def _clip_polygon(clip3: _F, planes: _F) -> list[_F]:
    """Sutherland-Hodgman of one triangle; returns fan triangles as (3, 3) weight matrices over its vertices."""
    poly = [np.eye(3)[i] for i in range(3)]  # weights over the 3 original vertices
    for k in range(planes.shape[0] + 1):
        if not poly:
            break
        def f(wt: _F) -> float:
            c = wt @ clip3
            return float(c @ planes[k]) if k < planes.shape[0] else float(c[3] - _W_EPS)
        vals = [f(p) for p in poly]
        out: list[_F] = []
        n = len(poly)
        for i in range(n):
            a, b = poly[i], poly[(i + 1) % n]
            fa, fb = vals[i], vals[(i + 1) % n]
            if fa >= 0.0:
                out.append(a)
            if (fa >= 0.0) != (fb >= 0.0):
                t = fa / (fa - fb)
                out.append(a + t * (b - a))
        poly = out
    if len(poly) < 3:
        return []
    return [np.stack([poly[0], poly[i], poly[i + 1]]) for i in range(1, len(poly) - 1)]


@dataclass
class _Tris:
    """Rasterisable triangles: window positions and their map back to source triangles."""

    src: NDArray[np.int64]          # global source triangle id
    weights: _F                     # (T, 3, 3): clipped vertex k = weights[k] @ source vertices
    xy: _F                          # (T, 3, 2) window coordinates, y up, unsnapped
    z: _F                           # (T, 3) window depth
    w: _F                           # (T, 3) clip w


def _setup_triangles(clip: _F, tri: NDArray[np.int64], src: NDArray[np.int64], W: int, H: int) -> _Tris:
    """Clip in homogeneous space and map to the viewport."""
    planes = _clip_planes(W, H)
    vals = _plane_values(planes, clip)                      # (V, P+1)
    tv = vals[tri]                                          # (T, 3, P+1)
    inside = np.all(tv >= 0.0, axis=(1, 2))
    out_all = np.any(np.all(tv < 0.0, axis=1), axis=1)
    partial = ~inside & ~out_all
    eye = np.broadcast_to(np.eye(3), (int(inside.sum()), 3, 3))
    weights = [eye]
    srcs = [src[inside]]
    corner = [tri[inside]]
    for t_i in np.flatnonzero(partial):
        pieces = _clip_polygon(clip[tri[t_i]], planes)
        for pw in pieces:
            weights.append(pw[None])
            srcs.append(src[t_i:t_i + 1])
            corner.append(tri[t_i:t_i + 1])
    wts = np.concatenate(weights) if weights else np.zeros((0, 3, 3))
    cidx = np.concatenate(corner) if corner else np.zeros((0, 3), np.int64)
    c = np.einsum("tkj,tjc->tkc", wts, clip[cidx])          # (T, 3, 4)
    wc = c[..., 3]
    ndc = c[..., :3] / wc[..., None]
    # framebuffer rows run from the image top (shaders/chunks/framebuffer.glsl negates clip y)
    xy = np.stack([(ndc[..., 0] + 1.0) * (W / 2.0), (1.0 - ndc[..., 1]) * (H / 2.0)], axis=-1)
    z = ndc[..., 2] * 0.5 + 0.5
    return _Tris(np.concatenate(srcs) if srcs else np.zeros(0, np.int64), wts, xy, z, wc)


def _edge_owner(dx: _F, dy: _F) -> NDArray[np.bool_]:
    """Tie rule for a pixel centre exactly on an edge of a counter-clockwise (y-up) triangle.

    The edge owns it when it is a left edge (going down, dy < 0) or a bottom
    edge (horizontal, going right): llvmpipe's rule in GL window coordinates,
    i.e. the top-left rule of the top-left-origin image.
    """
    return (dy < 0.0) | ((dy == 0.0) & (dx > 0.0))


def _rasterize(tris: _Tris, W: int, H: int, subpixel_bits: int | None,
               chunk_pixels: int = 1 << 21) -> tuple[NDArray[np.int64], _F]:
    """Depth-tested coverage: per pixel (flat index, y-up rows) the winning triangle (-1) and its depth."""
    npx = W * H
    best_t = np.full(npx, -1, dtype=np.int64)
    best_z = np.full(npx, np.inf)
    T = len(tris.src)
    if T == 0:
        return best_t, best_z
    if subpixel_bits is None:
        X = tris.xy
        unit = 1.0
    else:
        unit = float(1 << subpixel_bits)
        X = np.round(tris.xy * unit)               # snapped, in sub-pixel units (exact integers in float64)
    x0, y0 = X[:, 0, 0], X[:, 0, 1]
    x1, y1 = X[:, 1, 0], X[:, 1, 1]
    x2, y2 = X[:, 2, 0], X[:, 2, 1]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
    sgn = np.sign(area)
    # bounding box in pixel indices whose centres may be inside
    lo = X.min(axis=1) / unit
    hi = X.max(axis=1) / unit
    ix0 = np.clip(np.ceil(lo[:, 0] - 0.5), 0, W).astype(np.int64)
    ix1 = np.clip(np.floor(hi[:, 0] - 0.5), -1, W - 1).astype(np.int64)
    iy0 = np.clip(np.ceil(lo[:, 1] - 0.5), 0, H).astype(np.int64)
    iy1 = np.clip(np.floor(hi[:, 1] - 0.5), -1, H - 1).astype(np.int64)
    nx = np.maximum(ix1 - ix0 + 1, 0)
    ny = np.maximum(iy1 - iy0 + 1, 0)
    count = np.where(area != 0.0, nx * ny, 0)
    # screen-linear depth plane from the unsnapped vertices
    xs, zs = tris.xy, tris.z
    a_u = ((xs[:, 1, 0] - xs[:, 0, 0]) * (xs[:, 2, 1] - xs[:, 0, 1])
           - (xs[:, 2, 0] - xs[:, 0, 0]) * (xs[:, 1, 1] - xs[:, 0, 1]))
    # edges k: v_k -> v_{k+1}; owner on the counter-clockwise orientation
    ex = [x1 - x0, x2 - x1, x0 - x2]
    ey = [y1 - y0, y2 - y1, y0 - y2]
    owner = [_edge_owner(sgn * ex[k], sgn * ey[k]) for k in range(3)]
    vx = [x0, x1, x2]
    vy = [y0, y1, y2]

    # work records (triangle, first row, rows), in triangle order; a bounding box larger than a
    # chunk is split into bands of rows so that no chunk holds more than ~chunk_pixels candidates
    order = np.flatnonzero(count > 0)
    rows_per = np.maximum(1, chunk_pixels // np.maximum(nx[order], 1))
    nbands = -(-ny[order] // rows_per)
    rec_t = np.repeat(order, nbands)
    band = np.arange(len(rec_t)) - np.repeat(np.cumsum(nbands) - nbands, nbands)
    rp = np.repeat(rows_per, nbands)
    rec_y0 = iy0[rec_t] + band * rp
    rec_ny = np.minimum(rp, iy1[rec_t] - rec_y0 + 1)
    rec_cnt = nx[rec_t] * rec_ny
    csum = np.cumsum(rec_cnt)
    start = 0
    while start < len(rec_t):
        base = csum[start - 1] if start else 0
        stop = int(np.searchsorted(csum, base + chunk_pixels, side="right"))
        stop = max(stop, start + 1)
        cnt = rec_cnt[start:stop]
        r_i = np.repeat(np.arange(start, stop), cnt)
        t = rec_t[r_i]
        offs = np.repeat(np.cumsum(cnt) - cnt, cnt)
        local = np.arange(len(t)) - offs
        px = ix0[t] + local % nx[t]
        py = rec_y0[r_i] + local // nx[t]
        cx = (px + 0.5) * unit
        cy = (py + 0.5) * unit
        ok = np.ones(len(t), dtype=bool)
        for k in range(3):
            e = sgn[t] * (ex[k][t] * (cy - vy[k][t]) - ey[k][t] * (cx - vx[k][t]))
            ok &= (e > 0.0) | ((e == 0.0) & owner[k][t])
        t, px, py = t[ok], px[ok], py[ok]
        if len(t):
            z = _screen_interp(xs[t], zs[t], a_u[t], px + 0.5, py + 0.5, X[t] / unit, area[t] / unit ** 2)
            pix = py * W + px
            # nearest per pixel, ties to the earliest triangle (depth test LESS in draw order)
            srt = np.lexsort((t, z, pix))
            pix_s = pix[srt]
            first = np.ones(len(srt), dtype=bool)
            first[1:] = pix_s[1:] != pix_s[:-1]
            sel = srt[first]
            p_sel, z_sel, t_sel = pix[sel], z[sel], t[sel]
            win = z_sel < best_z[p_sel]
            best_z[p_sel[win]] = z_sel[win]
            best_t[p_sel[win]] = t_sel[win]
        start = stop
    return best_t, best_z


def _screen_bary(xs: _F, a_u: _F, px: _F, py: _F, xs_snap: _F, a_snap: _F) -> _F:
    """Screen-space barycentrics (n, 3) at (px, py) from the unsnapped vertices (snapped if those are degenerate)."""
    use = np.where(np.abs(a_u) > 0.0, 1.0, 0.0)[:, None, None]
    v = xs * use + xs_snap * (1.0 - use)
    a = np.where(np.abs(a_u) > 0.0, a_u, a_snap)
    lam = np.empty((len(px), 3))
    for k in range(3):
        a0 = v[:, (k + 1) % 3]
        a1 = v[:, (k + 2) % 3]
        # edge opposite vertex k, oriented so that lambda_k = E / area
        lam[:, k] = ((a1[:, 0] - a0[:, 0]) * (py - a0[:, 1]) - (a1[:, 1] - a0[:, 1]) * (px - a0[:, 0])) / a
    return lam


def _screen_interp(xs: _F, vals: _F, a_u: _F, px: _F, py: _F, xs_snap: _F, a_snap: _F) -> _F:
    lam = _screen_bary(xs, a_u, px, py, xs_snap, a_snap)
    return np.sum(lam * vals, axis=1)


@dataclass
class _DrawData:
    mesh: Mesh
    effect: BasicEffect
    defines: dict
    tri: NDArray[np.int64]
    P: _F                 # (V, 3) view-space positions
    clip: _F              # (V, 4)
    normal_view: _F | None = None   # (V, 3) unnormalised view normals (GLSL world_view_normal * in_normal)
    face_normal_view: _F | None = None  # (T, 3) flat: safe_normalize(nmat-applied face normal)
    colors: _F | None = None        # (V, 4)
    vertex_rgba: _F | None = None   # (V, 4) gouraud / unlit colour
    flat_rgba: _F | None = None     # (T, 4) flat colour (first vertex)


def _prepare_draw(mesh: Mesh, effect: BasicEffect, target: TargetFormat, index: int) -> _DrawData:
    if not isinstance(mesh, Mesh):
        raise InvalidArgumentError(f"draws[{index}] mesh: expected a shadelab.Mesh, got {type(mesh).__name__}")
    defs = effect.defines(target)
    lit = bool(defs["LIGHTING_ENABLED"])
    flat = bool(defs["FLAT_SHADING"])
    vc_mode = int(defs["VERTEX_COLOR_ENABLED"])
    if vc_mode and not mesh.has_colors:
        raise InvalidArgumentError(
            f"draws[{index}] mesh: vertex_color_enabled needs vertex colours and {mesh!r} has none")
    if lit and not flat and not mesh.has_normals:
        raise InvalidArgumentError(
            f"draws[{index}] mesh: lighting needs vertex normals and {mesh!r} has none; "
            "use mesh.compute_vertex_normals() or shading='flat'")
    wv = np.asarray(effect.world, dtype=np.float64) @ np.asarray(effect.view, dtype=np.float64)
    proj = np.asarray(effect.projection, dtype=np.float64)
    pos = mesh.positions.astype(np.float64)
    P4 = np.concatenate([pos, np.ones((len(pos), 1))], axis=1) @ wv
    clip = P4 @ proj
    d = _DrawData(mesh, effect, defs, mesh.indices.astype(np.int64), P4[:, :3], clip)
    vc = mesh.colors.astype(np.float64) if (vc_mode and mesh.has_colors) else None
    d.colors = vc
    mat = effect.material
    if not lit:
        # XNA: unlit colour = (diffuse + emissive) * vertex colour
        base = np.append(_a3(mat.diffuse_color) + _a3(mat.emissive_color), float(mat.alpha))
        vr = np.broadcast_to(base, (len(pos), 4)).copy()
        if vc is not None:
            vr = vr * vc
        d.vertex_rgba = vr
        if flat:
            d.flat_rgba = vr[d.tri[:, 0]] if len(d.tri) else np.zeros((0, 4))
        return d
    nmat = _normal_matrix(wv)
    state = lighting_state(effect, target)
    m = effect_material(effect)
    clamp = bool(defs["CLAMP_VERTEX_COLOR"])
    if flat:
        # de-indexed mesh with float64 unit face normals, first vertex provoking
        fn = mesh.face_normals(True)
        N = safe_normalize(fn @ nmat)
        d.face_normal_view = N
        i0 = d.tri[:, 0]
        mm = material_with_color(m, None if vc is None else vc[i0], vc_mode)
        c = shade(d.P[i0], N, mm, state)
        if clamp:
            c = np.clip(c, 0.0, 1.0)
        alpha = np.broadcast_to(np.asarray(mm.alpha, dtype=np.float64), (len(i0), 1))
        d.flat_rgba = np.concatenate([c, alpha], axis=1)
        return d
    n_unit = _unit_rows_f64(mesh.normals)
    d.normal_view = n_unit @ nmat
    if not defs["PER_PIXEL_LIGHTING"]:
        mm = material_with_color(m, vc, vc_mode)
        c = shade(d.P, safe_normalize(d.normal_view), mm, state)
        if clamp:
            c = np.clip(c, 0.0, 1.0)
        alpha = np.broadcast_to(np.asarray(mm.alpha, dtype=np.float64), (len(pos), 1))
        d.vertex_rgba = np.concatenate([c, alpha], axis=1)
    return d


def render_reference(mesh: Mesh | Sequence[tuple[Mesh, BasicEffect]], effect: BasicEffect | None = None,
                     size: tuple[int, int] | None = None, *, camera: Camera | None = None,
                     clear_color: Any = (0.0, 0.0, 0.0, 0.0), dtype: str = "f4", hdr: bool = False,
                     subpixel_bits: int | None = SUBPIXEL_BITS) -> ReferenceFrame:
    """Render like :meth:`Renderer.render`, in float64 NumPy (no GL).

    Parameters
    ----------
    mesh, effect
        A :class:`Mesh` and a :class:`BasicEffect`, or a list of (mesh, effect)
        pairs (``effect=None``) drawn in order with the depth test:
        ``render_reference(pairs, size=(w, h))``.
    size : (width, height)
        Required.
    camera : Camera, optional
        Sets each effect's ``view`` and ``projection`` (for the aspect
        ``width / height``), as the renderer does.
    clear_color : colour
        Where nothing is drawn (clamped per ``dtype`` like everything else).
    dtype, hdr
        The target: ``"u1"`` clamps to [0, 1], ``"f2"`` to +-65504, ``"f4"``
        not at all; ``hdr`` on a float target keeps Gouraud vertex colours
        above 1 (CLAMP_VERTEX_COLOR 0).
    subpixel_bits : int or None
        Vertex snapping for coverage (8: llvmpipe's 1/256 pixel); None for
        exact float64 edges.  Interpolation always uses the unsnapped vertices.

    Returns
    -------
    ReferenceFrame
    """
    W, H = _check_common(size, dtype)
    pairs = _draw_pairs(mesh, effect)
    _apply_camera(camera, [e for _, e in pairs], W, H)
    clear = output_clamp(_clear_rgba(clear_color), dtype)
    target = TargetFormat(dtype, bool(hdr))
    draws = [_prepare_draw(m, e, target, i) for i, (m, e) in enumerate(pairs)]

    # one triangle list over all draws, in draw order
    offs = np.cumsum([0] + [len(d.tri) for d in draws])
    vbase = np.cumsum([0] + [len(d.P) for d in draws])
    if draws:
        clip = np.concatenate([d.clip for d in draws]) if vbase[-1] else np.zeros((0, 4))
        tri = np.concatenate([d.tri + vbase[i] for i, d in enumerate(draws)]) if offs[-1] else np.zeros((0, 3), np.int64)
    else:
        clip, tri = np.zeros((0, 4)), np.zeros((0, 3), np.int64)
    src = np.arange(len(tri), dtype=np.int64)
    tris = _setup_triangles(clip, tri, src, W, H)
    best_t, best_z = _rasterize(tris, W, H, subpixel_bits)

    npx = W * H
    rgba = np.broadcast_to(clear, (npx, 4)).copy()
    depth = np.ones(npx)
    tri_id = np.full(npx, -1, dtype=np.int64)
    draw_id = np.full(npx, -1, dtype=np.int64)
    normals = np.zeros((npx, 3))
    position = np.full((npx, 3), np.nan)
    lin = np.full(npx, np.inf)
    bary_out = np.zeros((npx, 3))

    pix = np.flatnonzero(best_t >= 0)
    if len(pix):
        t = best_t[pix]
        px = (pix % W) + 0.5
        py = (pix // W) + 0.5
        unit = 1.0 if subpixel_bits is None else float(1 << subpixel_bits)
        Xs = tris.xy[t] if subpixel_bits is None else np.round(tris.xy[t] * unit) / unit
        a_s = ((Xs[:, 1, 0] - Xs[:, 0, 0]) * (Xs[:, 2, 1] - Xs[:, 0, 1])
               - (Xs[:, 2, 0] - Xs[:, 0, 0]) * (Xs[:, 1, 1] - Xs[:, 0, 1]))
        xs = tris.xy[t]
        a_u = ((xs[:, 1, 0] - xs[:, 0, 0]) * (xs[:, 2, 1] - xs[:, 0, 1])
               - (xs[:, 2, 0] - xs[:, 0, 0]) * (xs[:, 1, 1] - xs[:, 0, 1]))
        lam = _screen_bary(xs, a_u, px, py, Xs, a_s)
        q = lam / tris.w[t]
        b = q / np.sum(q, axis=1, keepdims=True)                  # perspective-correct, clipped triangle
        B = np.einsum("nk,nkj->nj", b, tris.weights[t])           # w.r.t. the source triangle's vertices
        g = tris.src[t]
        depth[pix] = best_z[pix]
        tri_id[pix] = g
        d_of = np.searchsorted(offs, g, side="right") - 1
        draw_id[pix] = d_of
        bary_out[pix] = B
        for di, d in enumerate(draws):
            sel = d_of == di
            if not sel.any():
                continue
            ppix = pix[sel]
            lt = g[sel] - offs[di]
            Bs = B[sel]
            idx = d.tri[lt]
            c, n, P = _shade_pixels(d, lt, idx, Bs, target)
            rgba[ppix] = c
            normals[ppix] = n
            position[ppix] = P
            lin[ppix] = -P[:, 2]
        rgba[pix] = output_clamp(rgba[pix], dtype)

    def img(a: NDArray, ch: int | None = None) -> NDArray:
        a = a.reshape(H, W) if ch is None else a.reshape(H, W, ch)
        return np.ascontiguousarray(a)   # framebuffer rows are already top-left origin

    return ReferenceFrame(img(rgba, 4), img(depth), img(tri_id >= 0), img(tri_id), img(draw_id),
                          img(normals, 3), img(position, 3), img(lin), dtype, img(bary_out, 3))


def _interp(vals: _F, idx: NDArray[np.int64], B: _F) -> _F:
    return np.einsum("nj,njc->nc", B, vals[idx])


def _shade_pixels(d: _DrawData, lt: NDArray[np.int64], idx: NDArray[np.int64], B: _F,
                  target: TargetFormat) -> tuple[_F, _F, _F]:
    """Fragment stage for one draw's pixels: (rgba (n, 4), normal (n, 3), view position (n, 3))."""
    defs = d.defines
    e = d.effect
    P = _interp(d.P, idx, B)
    if d.normal_view is not None:
        N = safe_normalize(_interp(d.normal_view, idx, B))
    elif d.face_normal_view is not None:
        N = d.face_normal_view[lt]
    else:
        N = np.zeros_like(P)
    if defs["FLAT_SHADING"]:
        c = d.flat_rgba[lt].copy()
    elif defs["LIGHTING_ENABLED"] and defs["PER_PIXEL_LIGHTING"]:
        vc = _interp(d.colors, idx, B) if d.colors is not None else None
        mm = material_with_color(effect_material(e), vc, int(defs["VERTEX_COLOR_ENABLED"]))
        rgb = shade(P, N, mm, lighting_state(e, target))
        alpha = np.broadcast_to(np.asarray(mm.alpha, dtype=np.float64), (len(P), 1))
        c = np.concatenate([rgb, alpha], axis=1)
    else:
        c = _interp(d.vertex_rgba, idx, B)
    c = _fragment_tail(c, -P[:, 2:3], e, defs)
    return c, N, P


def _fragment_tail(c: _F, z: _F, e: BasicEffect, defs: dict) -> _F:
    """Fog on the view depth, then the half-float saturation (basic_effect.frag)."""
    mode = int(defs["FOG_MODE"])
    if mode:
        c = c.copy()
        c[:, :3] = apply_fog(c[:, :3], z, mode, e.fog_color, e.fog_start, e.fog_end, e.fog_density)
    if defs["HALF_FLOAT_OUTPUT"]:
        c = np.clip(c, -HALF_MAX, HALF_MAX)
    return c


# =============================================================================
# Analytic surfaces, ray-cast in float64
# =============================================================================

@dataclass(frozen=True)
class AnalyticSurface:
    """An exact surface in object space (placed by the effect's ``world`` like a mesh).

    kind "ellipsoid" (``center``, ``radii``), "plane" (``center`` = a point,
    ``normal``, optional rectangle ``half_extents`` along ``u_axis`` /
    ``v_axis``), "box" (``center``, ``half_extents``, axis-aligned).  Normals
    point outwards (plane: along ``normal``) and are never flipped towards the
    viewer, like the GPU path (no two-sided lighting).
    """

    kind: str
    center: _F
    radii: _F | None = None
    normal: _F | None = None
    half_extents: _F | None = None
    u_axis: _F | None = None
    v_axis: _F | None = None

    def intersect(self, o: _F, d: _F, t_min: float = 0.0, t_max: float = 1.0) -> tuple[_F, _F]:
        """First hit of rays o + t d (object space) with t in [t_min, t_max]: (t (n,) inf where none, normal (n, 3))."""
        n = len(o)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.kind == "ellipsoid":
                q = (o - self.center) / self.radii
                e = d / self.radii
                a = np.sum(e * e, axis=1)
                b = np.sum(q * e, axis=1)                    # half of the linear coefficient
                c = np.sum(q * q, axis=1) - 1.0
                disc = b * b - a * c
                ok = disc >= 0.0
                sq = np.sqrt(np.where(ok, disc, 0.0))
                # stable roots: t = (-b -+ sq) / a, computed as c / (-b +- sq) where that avoids cancellation
                qq = -(b + np.copysign(sq, b))
                r1 = qq / a
                r2 = c / qq
                t_lo = np.minimum(r1, r2)
                t_hi = np.maximum(r1, r2)
                t = np.where(ok & (t_lo >= t_min) & (t_lo <= t_max), t_lo,
                             np.where(ok & (t_hi >= t_min) & (t_hi <= t_max), t_hi, np.inf))
                hit = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
                nrm = (hit - self.center) / (self.radii * self.radii)
                return t, nrm
            if self.kind == "plane":
                nn = self.normal
                den = d @ nn
                t = ((self.center - o) @ nn) / den
                ok = np.isfinite(t) & (t >= t_min) & (t <= t_max)
                if self.half_extents is not None:
                    hit = o + np.where(ok, t, 0.0)[:, None] * d
                    rel = hit - self.center
                    ok &= (np.abs(rel @ self.u_axis) <= self.half_extents[0])
                    ok &= (np.abs(rel @ self.v_axis) <= self.half_extents[1])
                return np.where(ok, t, np.inf), np.broadcast_to(nn, (n, 3)).copy()
            if self.kind == "box":
                lo = self.center - self.half_extents
                hi = self.center + self.half_extents
                t1 = (lo - o) / d
                t2 = (hi - o) / d
                tn = np.minimum(t1, t2)
                tf = np.maximum(t1, t2)
                t_enter = np.max(tn, axis=1)
                t_exit = np.min(tf, axis=1)
                ax_in = np.argmax(tn, axis=1)
                ax_out = np.argmin(tf, axis=1)
                valid = t_enter <= t_exit
                use_in = valid & (t_enter >= t_min) & (t_enter <= t_max)
                use_out = valid & ~use_in & (t_exit >= t_min) & (t_exit <= t_max)
                t = np.where(use_in, t_enter, np.where(use_out, t_exit, np.inf))
                rows = np.arange(n)
                nrm = np.zeros((n, 3))
                sd = np.sign(d)
                nrm[rows, ax_in] = np.where(use_in, -sd[rows, ax_in], 0.0)
                nrm[rows[use_out], ax_out[use_out]] = sd[rows[use_out], ax_out[use_out]]
                return t, nrm
        raise InvalidArgumentError(f"AnalyticSurface.kind: unknown {self.kind!r}")


def _vec(name: str, v: Any, positive: bool = False, nonzero: bool = False) -> _F:
    a = np.asarray(v, dtype=np.float64)
    if a.shape == ():
        a = np.full(3, float(a))
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InvalidArgumentError(f"{name}: expected 3 finite numbers, got {v!r}")
    if positive and not np.all(a > 0):
        raise InvalidArgumentError(f"{name}: expected all > 0, got {a.tolist()}")
    if nonzero and not np.any(a != 0):
        raise InvalidArgumentError(f"{name}: expected a non-zero vector, got {a.tolist()}")
    return a


def analytic_sphere(center: ArrayLike = (0.0, 0.0, 0.0), radius: float = 1.0) -> AnalyticSurface:
    """The exact sphere |x - center| = radius (the limit of :func:`shadelab.uv_sphere`)."""
    r = float(radius)
    if not (math.isfinite(r) and r > 0):
        raise InvalidArgumentError(f"radius: expected a finite number > 0, got {radius!r}")
    return AnalyticSurface("ellipsoid", _vec("center", center), radii=np.full(3, r))


def analytic_ellipsoid(center: ArrayLike, radii: ArrayLike) -> AnalyticSurface:
    """The axis-aligned ellipsoid sum(((x - c) / r)^2) = 1 with exact normals (x - c) / r^2.

    Equivalent to a unit sphere under the world scale ``diag(radii)``; either
    way the normals are exact (the GPU path uses the inverse transpose).
    """
    return AnalyticSurface("ellipsoid", _vec("center", center), radii=_vec("radii", radii, positive=True))


def analytic_plane(point: ArrayLike = (0.0, 0.0, 0.0), normal: ArrayLike = (0.0, 0.0, 1.0),
                   half_extents: tuple[float, float] | None = None) -> AnalyticSurface:
    """The plane through ``point`` with unit ``normal``; optionally the rectangle |u.r| <= hu, |v.r| <= hv.

    Axes: u = normalize(up x n) with up = +Y (or -Z when n is parallel to Y),
    v = n x u; for n = +Z that is u = +X, v = +Y, so
    ``analytic_plane((0, 0, 0), (0, 0, 1), (1, 1))`` is the exact
    :func:`shadelab.plane` of size 2.
    """
    p = _vec("point", point)
    n = _vec("normal", normal, nonzero=True)
    n = n / np.linalg.norm(n)
    up = np.array([0.0, 1.0, 0.0])
    if np.linalg.norm(np.cross(up, n)) < 1e-9:
        up = np.array([0.0, 0.0, -1.0])
    u = np.cross(up, n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    he = None
    if half_extents is not None:
        he = np.asarray(half_extents, dtype=np.float64)
        if he.shape != (2,) or not np.all(np.isfinite(he)) or not np.all(he > 0):
            raise InvalidArgumentError(f"half_extents: expected 2 finite numbers > 0, got {half_extents!r}")
    return AnalyticSurface("plane", p, normal=n, half_extents=he, u_axis=u, v_axis=v)


def analytic_box(center: ArrayLike = (0.0, 0.0, 0.0), half_extents: ArrayLike = (1.0, 1.0, 1.0)) -> AnalyticSurface:
    """The axis-aligned box |x - c|_i <= h_i (the exact :func:`shadelab.cube` for h = 1 if it spans +-1)."""
    return AnalyticSurface("box", _vec("center", center), half_extents=_vec("half_extents", half_extents, positive=True))


def _pixel_rays(proj: _F, W: int, H: int, sx: _F, sy: _F) -> tuple[_F, _F]:
    """View-space rays through window points (sx, sy) (y up): origin on the near plane, far - near as direction."""
    x = 2.0 * sx / W - 1.0
    y = 2.0 * sy / H - 1.0
    inv = np.linalg.inv(proj)
    one = np.ones_like(x)
    near = np.stack([x, y, -one, one], axis=1) @ inv
    far = np.stack([x, y, one, one], axis=1) @ inv
    near = near[:, :3] / near[:, 3:4]
    far = far[:, :3] / far[:, 3:4]
    return near, far - near


def _cast(pairs: list[tuple[AnalyticSurface, BasicEffect]], W: int, H: int, sx: _F, sy: _F,
          target: TargetFormat, clear: _F, dtype: str) -> dict[str, _F]:
    n = len(sx)
    best_z = np.full(n, np.inf)
    out = {"rgba": np.broadcast_to(clear, (n, 4)).copy(), "depth": np.ones(n), "id": np.full(n, -1, np.int64),
           "normal": np.zeros((n, 3)), "P": np.full((n, 3), np.nan)}
    for k, (surf, e) in enumerate(pairs):
        defs = e.defines(target)
        wv = np.asarray(e.world, dtype=np.float64) @ np.asarray(e.view, dtype=np.float64)
        proj = np.asarray(e.projection, dtype=np.float64)
        nmat = _normal_matrix(wv)       # also: a singular world cannot place an analytic surface
        o_v, d_v = _pixel_rays(proj, W, H, sx, sy)
        inv_wv = np.linalg.inv(wv)
        o_o = np.concatenate([o_v, np.ones((n, 1))], axis=1) @ inv_wv
        d_o = np.concatenate([d_v, np.zeros((n, 1))], axis=1) @ inv_wv
        t, n_obj = surf.intersect(o_o[:, :3] / o_o[:, 3:4], d_o[:, :3])
        hit = np.isfinite(t)
        P = o_v + np.where(hit, t, 0.0)[:, None] * d_v
        clip = np.concatenate([P, np.ones((n, 1))], axis=1) @ proj
        with np.errstate(divide="ignore", invalid="ignore"):
            z = clip[:, 2] / clip[:, 3] * 0.5 + 0.5
        win = hit & (z < best_z)
        if not win.any():
            continue
        best_z[win] = z[win]
        Pw = P[win]
        if defs["LIGHTING_ENABLED"]:
            N = safe_normalize(n_obj[win] @ nmat)
            m = effect_material(e)
            rgb = shade(Pw, N, m, lighting_state(e, target))
            c = np.concatenate([rgb, np.full((len(Pw), 1), m.alpha)], axis=1)
        else:
            N = safe_normalize(n_obj[win] @ nmat)
            mat = e.material
            base = np.append(_a3(mat.diffuse_color) + _a3(mat.emissive_color), float(mat.alpha))
            c = np.broadcast_to(base, (len(Pw), 4)).copy()
        c = _fragment_tail(c, -Pw[:, 2:3], e, defs)
        out["rgba"][win] = output_clamp(c, dtype)
        out["depth"][win] = z[win]
        out["id"][win] = k
        out["normal"][win] = N
        out["P"][win] = Pw
    return out


def render_analytic(surface: AnalyticSurface | Sequence[tuple[AnalyticSurface, BasicEffect]],
                    effect: BasicEffect | None = None, size: tuple[int, int] | None = None, *,
                    camera: Camera | None = None, clear_color: Any = (0.0, 0.0, 0.0, 0.0),
                    dtype: str = "f4", hdr: bool = False, supersample: int = 1) -> ReferenceFrame:
    """Ray-cast exact surfaces in float64 and light every hit per pixel with :func:`shade`.

    One ray per pixel centre (through the same projection, so ``depth`` is
    the window depth of the exact hit point); the effect's ``shading`` is
    ignored (the exact surface is lit per pixel with its exact normal).
    Rays span the near to far plane: a surface cut by the near plane shows
    its inside, as the clipped GPU mesh does.  ``supersample = s`` averages
    an s x s grid of rays per pixel for ``rgba`` (after the target's clamp,
    like an MSAA resolve) and fills ``coverage_fraction``; depth, normals and
    coverage stay those of the centre ray.  Analytic surfaces have no vertex
    colours (the material is used as is).
    """
    W, H = _check_common(size, dtype)
    if isinstance(surface, AnalyticSurface):
        if effect is None:
            raise InvalidArgumentError("effect: expected a BasicEffect, got None")
        pairs = [(surface, effect)]
    else:
        pairs = [tuple(p) for p in surface]  # type: ignore[misc]
    for i, (s, e) in enumerate(pairs):
        if not isinstance(s, AnalyticSurface):
            raise InvalidArgumentError(f"surfaces[{i}]: expected an AnalyticSurface, got {type(s).__name__}")
        if not isinstance(e, BasicEffect):
            raise InvalidArgumentError(f"surfaces[{i}] effect: expected a BasicEffect, got {type(e).__name__}")
    ss = int(supersample)
    if ss < 1:
        raise InvalidArgumentError(f"supersample: expected an integer >= 1, got {supersample!r}")
    _apply_camera(camera, [e for _, e in pairs], W, H)
    clear = output_clamp(_clear_rgba(clear_color), dtype)
    target = TargetFormat(dtype, bool(hdr))
    jy, jx = np.divmod(np.arange(W * H), W)
    c = _cast(pairs, W, H, jx + 0.5, jy + 0.5, target, clear, dtype)
    frac = None
    rgba = c["rgba"]
    if ss > 1:
        acc = np.zeros((W * H, 4))
        hits = np.zeros(W * H)
        for a in range(ss):
            for b in range(ss):
                s_ = _cast(pairs, W, H, jx + (b + 0.5) / ss, jy + (a + 0.5) / ss, target, clear, dtype)
                acc += s_["rgba"]
                hits += s_["id"] >= 0
        rgba = acc / (ss * ss)
        frac = hits / (ss * ss)

    def img(a: NDArray, ch: int | None = None) -> NDArray:
        a = a.reshape(H, W) if ch is None else a.reshape(H, W, ch)
        return np.ascontiguousarray(a[::-1])

    ids = c["id"]
    lin = np.where(ids >= 0, -c["P"][:, 2], np.inf)
    return ReferenceFrame(img(rgba, 4), img(c["depth"]), img(ids >= 0), img(ids), img(ids.copy()),
                          img(c["normal"], 3), img(c["P"], 3), img(lin), dtype, None,
                          None if frac is None else img(frac))
