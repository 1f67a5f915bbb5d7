"""The float64 lighting twins of the shaders.

One function per GLSL function of ``shaders/chunks/*.glsl``, same names and guards, and the effect state
in view space (materials, lighting state).

The one-to-one table of GLSL functions and these is in ``docs/LIGHTING.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..effects import BasicEffect, TargetFormat
from ..lights import LightingState, ViewSpotLight

__all__ = ["ATTENUATION_MIN_DENOM", "safe_normalize", "guarded_pow", "lambert", "specular_term", "attenuation_factor",
           "smoothstep", "spot_factor", "add_light", "light_vector", "view_vector", "shade", "shade_parts",
           "material_with_color", "fog_visibility", "apply_fog", "ShadeMaterial", "lighting_state", "effect_material"]

_F: TypeAlias = NDArray[np.float64]


#: Same constant as ``ATTENUATION_MIN_DENOM`` in ``shaders/chunks/lighting.glsl``.
ATTENUATION_MIN_DENOM = 1e-6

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

    Parameters
    ----------
    v : array_like
        Vectors, (..., 3).

    Returns
    -------
    numpy.ndarray
        float64 unit vectors, (..., 3); 0 where ``v`` is zero or not finite.
    """
    v = np.asarray(v, dtype=np.float64)
    m = np.max(np.abs(v), axis=-1, keepdims=True)
    bad = ~(m > 0.0) | np.isinf(m)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = v / np.where(bad, 1.0, m)
        out = u / np.sqrt(_dot(u, u))
    return np.where(bad, 0.0, out)


def guarded_pow(x: ArrayLike, p: ArrayLike) -> _F:
    """``guarded_pow``: max(x, 0)^p with p = 0 giving 1 (OpenGL's limit; pow(0, 0) is undefined in GLSL).

    Parameters
    ----------
    x : array_like
        Bases (negative ones count as 0).
    p : array_like
        Exponents, broadcast against ``x``.

    Returns
    -------
    numpy.ndarray
        float64 ``max(x, 0) ** p``, 1 where ``p == 0``.
    """
    x = np.asarray(x, dtype=np.float64)
    p = np.asarray(p, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r = np.power(np.maximum(x, 0.0), p)
    return np.where(p == 0.0, 1.0, r)


def lambert(N: _F, L: _F) -> _F:
    """``lambert``: max(N.L, 0).

    Parameters
    ----------
    N : numpy.ndarray
        Unit normals, (..., 3).
    L : numpy.ndarray
        Unit vectors towards the light, (..., 3).

    Returns
    -------
    numpy.ndarray
        (..., 1) float64.
    """
    return np.maximum(_dot(N, L), 0.0)


def specular_term(N: _F, L: _F, V: _F, p: ArrayLike, blinn: bool = True) -> _F:
    """``specular_term``: s(p) on the lit side only ([N.L > 0]), else 0.

    Blinn (SPECULAR_BLINN): H = (L + V) / |L + V|, s = max(N.H, 0)^p; a zero
    half vector (L = -V) gives 0.  Phong: R = reflect(-L, N) = 2 (N.L) N - L,
    s = max(R.V, 0)^p.  p = 0 gives 1 (guarded_pow).

    Parameters
    ----------
    N : numpy.ndarray
        Unit normals, (..., 3).
    L : numpy.ndarray
        Unit vectors towards the light, (..., 3).
    V : numpy.ndarray
        Unit vectors towards the eye, (..., 3).
    p : array_like
        The specular power.
    blinn : bool, optional
        Blinn-Phong (half vector) rather than Phong (reflection vector).

    Returns
    -------
    numpy.ndarray
        (..., 1) float64.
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
        inc = -L
        R = inc - 2.0 * _dot(N, inc) * N  # GLSL reflect(I, N) = I - 2 dot(N, I) N
        s = guarded_pow(_dot(R, V), p)
    return np.where(lit, s, 0.0)


def attenuation_factor(k: ArrayLike, d: ArrayLike) -> _F:
    """``attenuation_factor``: 1 / max(k0 + k1 d + k2 d^2, ATTENUATION_MIN_DENOM).

    Parameters
    ----------
    k : array_like
        The constant, linear and quadratic coefficients (k0, k1, k2).
    d : array_like
        Distances to the light.

    Returns
    -------
    numpy.ndarray
        float64 factors, the shape of ``d``.
    """
    k = np.asarray(k, dtype=np.float64)
    d = np.asarray(d, dtype=np.float64)
    return 1.0 / np.maximum(k[0] + k[1] * d + k[2] * d * d, ATTENUATION_MIN_DENOM)


def smoothstep(e0: float, e1: float, x: ArrayLike) -> _F:
    """GLSL ``smoothstep``: t = clamp((x - e0) / (e1 - e0), 0, 1), t^2 (3 - 2 t).

    Parameters
    ----------
    e0, e1 : float
        The edges (``e0 != e1``).
    x : array_like
        The values.

    Returns
    -------
    numpy.ndarray
        float64 in [0, 1], the shape of ``x``.
    """
    x = np.asarray(x, dtype=np.float64)
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def spot_factor(s: "ViewSpotLight", L: _F) -> _F:
    """``spot_factor``: OpenGL's spot cone with an optional smooth inner cone.

    1 for cutoff 180 (cos_cutoff <= -1); 0 outside the cone (c = -L.axis <
    cos_cutoff); inside max(c, 0)^exponent, times smoothstep(cos_cutoff,
    cos_inner, c) when an inner cone is set (cos_inner > cos_cutoff).

    Parameters
    ----------
    s : ViewSpotLight
        The spot light in view space (unit ``direction``, cosines of the cones, exponent).
    L : numpy.ndarray
        Unit vectors from the points towards the light, (..., 3).

    Returns
    -------
    numpy.ndarray
        (..., 1) float64 factors in [0, 1].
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
              m: "ShadeMaterial", specular_enabled: bool, blinn: bool, visibility: Any = None) -> _F:
    """``add_light``: acc + scale (L_a M_a + lambert L_d M_d [+ s(p) L_s M_s]); returns the new acc.

    Parameters
    ----------
    acc : numpy.ndarray
        The colour so far, (..., 3).
    scale : numpy.ndarray
        Attenuation times spot factor, (..., 1).
    N, L, V : numpy.ndarray
        Unit normal, light and view vectors, (..., 3).
    la, ld, ls : array_like
        The light's ambient, diffuse and specular colours.
    m : ShadeMaterial
        The material.
    specular_enabled : bool
        Whether the specular term is added.
    blinn : bool
        Blinn-Phong rather than Phong.
    visibility : numpy.ndarray, optional
        The light's shadow visibility v, (..., 1) in [0, 1]: it scales the diffuse and
        specular terms, never the ambient one (None: 1).

    Returns
    -------
    numpy.ndarray
        The new ``acc``, (..., 3) float64.
    """
    if visibility is not None:
        c = lambert(N, L) * np.asarray(ld) * m.diffuse
        if specular_enabled:
            c = c + specular_term(N, L, V, m.specular_power, blinn) * np.asarray(ls) * m.specular
        return acc + scale * (np.asarray(la) * m.ambient + visibility * c)
    c = np.asarray(la) * m.ambient + lambert(N, L) * np.asarray(ld) * m.diffuse
    if specular_enabled:
        c = c + specular_term(N, L, V, m.specular_power, blinn) * np.asarray(ls) * m.specular
    return acc + scale * c


def light_vector(light_pos: ArrayLike, P: _F, N: _F) -> tuple[_F, _F]:
    """``light_vector``: (L, d) towards a positional light; a light on the surface (d = 0) gives L = N.

    Parameters
    ----------
    light_pos : array_like
        The light's view-space position (3,).
    P : numpy.ndarray
        View-space points, (..., 3).
    N : numpy.ndarray
        Their unit normals, (..., 3).

    Returns
    -------
    L : numpy.ndarray
        Unit vectors towards the light, (..., 3).
    d : numpy.ndarray
        Distances to it, (..., 1).
    """
    toL = np.asarray(light_pos, dtype=np.float64) - P
    d = np.sqrt(_dot(toL, toL))
    L = safe_normalize(toL)
    return np.where(_dot(L, L) > 0.0, L, N), d


def view_vector(P: _F, N: _F, local_viewer: bool = True) -> _F:
    """``view_vector``: towards the eye (LOCAL_VIEWER; N when P is the eye) or +Z (infinite viewer).

    Parameters
    ----------
    P : numpy.ndarray
        View-space points, (..., 3).
    N : numpy.ndarray
        Their unit normals, (..., 3).
    local_viewer : bool, optional
        Towards the eye at the origin (True) or along +Z.

    Returns
    -------
    numpy.ndarray
        Unit vectors, (..., 3) float64.
    """
    if local_viewer:
        V = safe_normalize(-P)
        return np.where(_dot(V, V) > 0.0, V, N)
    return np.broadcast_to(np.array([0.0, 0.0, 1.0]), np.shape(P)).copy()


def shade(P: ArrayLike, N: ArrayLike, m: "ShadeMaterial", state: "LightingState") -> _F:
    """``shade``: the full equation at view-space points P (n, 3) with unit (or zero) normals N.

    colour = M_e + A (x) M_a + sum_i att_i spot_i (L_a,i M_a + max(N.L_i, 0) L_d,i M_d
                                                   + [N.L_i > 0] s_i(p) L_s,i M_s)
             + sum_h mix(G_h, S_h, 0.5 + 0.5 N.up_h) (x) M_a     (hemisphere lights)

    Parameters
    ----------
    P : array_like
        View-space points, (n, 3).
    N : array_like
        Their unit (or zero) normals, (n, 3).
    m : ShadeMaterial
        The material (fields broadcast against the points).
    state : LightingState
        The view-space lights and specular switches (:func:`lighting_state`).

    Returns
    -------
    numpy.ndarray
        The colour, (n, 3) float64 (not clamped).
    """
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64)
    acc = m.emissive + np.asarray(state.ambient_light_color) * m.ambient + np.zeros_like(P)
    V = view_vector(P, N, state.local_viewer)
    spec, blinn = state.specular_enabled, state.specular_blinn
    vis = state.visibility or (None,) * len(state.lights)   # the per-light shadow hook (reference/shadowmap.py)
    for rec, v in zip(state.lights, vis, strict=True):  # each light type's term (its record's add_to: lights.py)
        acc, _ = rec.add_to(acc, None, P, N, V, m, spec, blinn, v)
    return acc


def shade_parts(P: ArrayLike, N: ArrayLike, m: "ShadeMaterial", state: "LightingState") -> tuple[_F, _F]:
    """``shade`` under SEPARATE_SPECULAR (TEXTURE_ENABLED with specular): (primary, specular).

    primary = M_e + A (x) M_a + sum_i att_i spot_i (L_a,i M_a + max(N.L_i, 0) L_d,i M_d)
    specular = sum_i att_i spot_i [N.L_i > 0] s_i(p) L_s,i M_s   (``shade_specular`` in lighting.glsl)

    The texel multiplies the primary colour only; the specular is added after it.

    Parameters
    ----------
    P : array_like
        View-space points, (n, 3).
    N : array_like
        Their unit (or zero) normals, (n, 3).
    m : ShadeMaterial
        The material (fields broadcast against the points).
    state : LightingState
        The view-space lights and specular switches (:func:`lighting_state`).

    Returns
    -------
    primary : numpy.ndarray
        Emissive, ambient and diffuse terms, (n, 3) float64.
    specular : numpy.ndarray
        The specular terms, (n, 3) float64.
    """
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64)
    acc = m.emissive + np.asarray(state.ambient_light_color) * m.ambient + np.zeros_like(P)
    spec = np.zeros_like(P)
    V = view_vector(P, N, state.local_viewer)
    vis = state.visibility or (None,) * len(state.lights)
    for rec, v in zip(state.lights, vis, strict=True):
        acc, spec = rec.add_to(acc, spec, P, N, V, m, state.specular_enabled, state.specular_blinn, v)
    return acc, spec


def material_with_color(m: "ShadeMaterial", vc: ArrayLike | None, mode: int) -> "ShadeMaterial":
    """``material_with_color`` of structures.glsl for VERTEX_COLOR_ENABLED = ``mode``.

    mode 0: the material as is.  mode >= 1: diffuse *= vc.rgb, alpha *= vc.a;
    mode 1 also sets ambient := diffuse (the material has no ambient colour of
    its own, BasicEffect's folding), mode 2 keeps the material's ambient.

    Parameters
    ----------
    m : ShadeMaterial
        The material.
    vc : array_like or None
        Vertex colours, (n, 4); None leaves ``m`` as is.
    mode : int
        VERTEX_COLOR_ENABLED: 0 off, 1 with ambient := diffuse, 2 keeping the material's ambient.

    Returns
    -------
    ShadeMaterial
        ``m`` itself, or a new material with per-point fields.
    """
    if not mode or vc is None:
        return m
    vc = np.asarray(vc, dtype=np.float64)
    diffuse = m.diffuse * vc[..., :3]
    alpha = m.alpha * vc[..., 3:4]
    ambient = diffuse if mode == 1 else m.ambient
    return ShadeMaterial(m.emissive, ambient, diffuse, m.specular, m.specular_power, alpha)


def fog_visibility(z: ArrayLike, mode: int, start: float, end: float, density: float) -> _F:
    """``fog_visibility`` of fog.glsl: f in [0, 1] at view depth z = -P.z (mode 1 linear, 2 exp, 3 exp2).

    Parameters
    ----------
    z : array_like
        View depths ``-P.z``.
    mode : int
        0 none, 1 linear, 2 exp, 3 exp2.
    start, end : float
        The linear fog's range.
    density : float
        The exponential fogs' density.

    Returns
    -------
    numpy.ndarray
        float64 visibility ``f`` in [0, 1], the shape of ``z`` (1 without fog).
    """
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
    """``mix(fog_color, rgb, f)`` = fog_color (1 - f) + rgb f (the fragment stage, FOG_MODE > 0).

    Parameters
    ----------
    rgb : numpy.ndarray
        Colours, (..., 3).
    z : numpy.ndarray
        View depths ``-P.z``, (..., 1).
    mode : int
        0 none, 1 linear, 2 exp, 3 exp2.
    color : array_like
        The fog colour (3,).
    start, end : float
        The linear fog's range.
    density : float
        The exponential fogs' density.

    Returns
    -------
    numpy.ndarray
        The fogged colours, (..., 3) float64 (``rgb`` itself without fog).
    """
    if not mode:
        return rgb
    f = fog_visibility(z, mode, start, end, density)
    return np.asarray(color, dtype=np.float64) * (1.0 - f) + rgb * f


# =============================================================================
# Effect state in view space (what effects.py uploads, kept in float64)
# =============================================================================

@dataclass(frozen=True)
class ShadeMaterial:
    """The GLSL ``Material`` struct; fields broadcast against the points ((n, 3) / (n, 1) or constants).

    Attributes
    ----------
    emissive, ambient, diffuse, specular : array_like
        The colours M_e, M_a, M_d, M_s: (3,) or per point (n, 3).
    specular_power : array_like
        The exponent p.
    alpha : array_like
        The opacity: a number or per point (n, 1).
    """

    emissive: Any
    ambient: Any
    diffuse: Any
    specular: Any
    specular_power: Any
    alpha: Any


def _a3(v: Any) -> _F:
    return np.asarray(v, dtype=np.float64).reshape(3)


#: ``v`` as a float64 3-vector (the shading and analytic passes use it too).
a3 = _a3


def lighting_state(effect: BasicEffect, target: TargetFormat = TargetFormat()) -> LightingState:
    """The view-space lights and specular switches of ``effect`` with its own ``view``.

    In float64, as effects.py uploads them (:meth:`BasicEffect.view_lighting`).

    Directions: ``normalize(d @ view[:3, :3])``; positions: ``[p, 1] @ view``.
    The switches come from :meth:`BasicEffect.defines` (SPECULAR_ENABLED,
    SPECULAR_BLINN, LOCAL_VIEWER), so specular that cannot show is skipped
    exactly as the GPU variant skips it.

    Parameters
    ----------
    effect : BasicEffect
        The effect (its ``view`` places the lights).
    target : TargetFormat, optional
        The target the variant is for (its defines decide the switches).

    Returns
    -------
    LightingState
        The float64 view-space lights, global ambient and switches.
    """
    return effect.view_lighting(target)


def effect_material(effect: BasicEffect, back: bool = False) -> ShadeMaterial:
    """The ``material`` uniform of a lit variant: M_a is the effective ambient (M_d when unset).

    ``back=True``: the ``back_material`` uniform of a two-sided variant (the
    effect's ``back_material``, or the front material when that is None).

    Parameters
    ----------
    effect : BasicEffect
        The effect.
    back : bool, optional
        The back material of a two-sided variant instead of the front one.

    Returns
    -------
    ShadeMaterial
        (3,) float64 colours, float power and alpha.
    """
    m = effect.material
    if back and effect.back_material is not None:
        m = effect.back_material
    return ShadeMaterial(_a3(m.emissive_color), _a3(m.effective_ambient), _a3(m.diffuse_color),
                         _a3(m.specular_color), float(m.specular_power), float(m.alpha))


