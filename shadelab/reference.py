"""A float64 NumPy reference of BasicEffect's pipeline, independent of GL.

This module answers "is the GPU image right?" (docs/LIGHTING.md section 4): it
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

Pipeline of :func:`render_reference` (GL semantics, as llvmpipe implements them; what GL leaves
to the implementation is the ``driver`` model, :mod:`shadelab.drivers`)::

    vertex      P_view = [p, 1] @ (world @ view)      (world @ view folded in float64)
                p_clip = [P_view, 1] @ projection       N_view = n @ inv(WV3).T
    clip        Sutherland-Hodgman in homogeneous space against z >= -w (near),
                z <= w (far), w >= eps and x/y at the viewport (llvmpipe: no guard
                band; ``DriverModel.clip_xy_at_viewport``); attributes are
                linear in clip space; the polygon is fanned into triangles
    viewport    x_win = (x_ndc + 1) W / 2, y_win = (1 - y_ndc) H / 2: the shaders
                negate clip y so that framebuffer row 0 is the image's TOP row;
                depth = z_ndc / 2 + 1/2
    faces       front = (signed area of the snapped window triangle < 0) XOR
                (det(world @ view)[:3, :3] < 0): GL's front face is "cw" in the
                y-negated framebuffer, "ccw" for a mirroring world*view (renderer.py);
                cull "back" / "front" drops those triangles before the depth test
    raster      pixel centres (i + 1/2, j + 1/2); vertices snapped to 1/2**8 pixel
                (``subpixel_bits``, as llvmpipe); edge functions evaluated exactly;
                a centre on an edge belongs to a left or "bottom" edge in GL's window
                coordinates (framebuffer rows, y growing down the image), so an edge
                shared by two triangles is covered exactly once
    interp      screen barycentrics from the unsnapped vertices, then perspective
                correct (lambda_i / w_i, normalised); depth screen-linear
    order       opaque draws first, in the order given, depth test LESS against the
                cleared 1.0 with depth writes (ties: earlier wins); then the blended
                draws (blend "alpha" / "premultiplied") back to front by the view depth
                of their mesh's bounding-box centre (stable), each fragment depth-tested
                against the opaque depth, no depth writes, blended in triangle order
                (depth_sort "triangles": centroids' view depth, farthest first, stable)
    shading     flat: the triangle's FIRST vertex lit with the float64 face normal
                gouraud: lit per vertex, clamped to [0, 1] unless CLAMP_VERTEX_COLOR is 0
                phong: lit per pixel with the interpolated normal, renormalised
                two-sided: back faces lit with -N and the back material (per vertex:
                both sides lit and clamped at the vertex, picked per pixel)
                textured + specular: primary (emissive + ambient + diffuse) and
                specular apart (each clamped per vertex), colour = primary x texel + specular
    texture     at the interpolated texcoord: nearest / bilinear at texel centres
                (s = u W - 1/2), repeat / clamp / mirrored-repeat, sRGB texels decoded
                before filtering; unorm8 bilinear in llvmpipe's 8-bit fixed point
                (``texture_filter_bits``); mipmaps as glGenerateMipmap builds them and one
                level of detail per 2x2 quad from its texcoord differences, as llvmpipe does;
                premultiplied texels made straight after filtering (rgb / a, 0 where a = 0)
    tail        fog on the interpolated view depth -P.z; f2: +-65504; sRGB target:
                rgb = encode(clamp(rgb)), alpha clamped; premultiplied: rgb *= alpha
    output      straight / premultiplied "over" on the target: u1 clamps to [0, 1] and
                (with blended draws) quantises floor(255 x + 1/2) after every blend, as
                the GPU stores each result in RGBA8; f2 +-65504, stored rounded toward zero;
                f4 as is
    msaa        samples=4: coverage, depth test and blending per sample at llvmpipe's 4x
                points, shading once per pixel at its centre, the samples averaged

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
import weakref
from dataclasses import dataclass, replace
from typing import Any, Sequence, TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .camera import Camera
from .effects import BasicEffect, TargetFormat
from .errors import InvalidArgumentError
from .lights import LightingState, ViewDirectionalLight, ViewPointLight, ViewSpotLight
from .mesh import Mesh
from .plan import REFERENCE, FramePlan, PlannedDraw, blend_depth, camera_matrices, encode_clear, fold_origin, pair_draws, plan_frame
from .plan import draw_order as _plan_order
from .plan import triangle_order as _triangle_order
from .drivers import LLVMPIPE, DriverModel, as_driver
from .formats import HALF_MAX, pixel_format, quantize_u8, to_half
from .target import check_size
from .texture import Texture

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
    "shade_parts",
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
    "draw_order",
    "blend_over",
    # textures
    "TEXTURE_FILTER_BITS",
    "texture_texels",
    "sample_texture",
    "texel_knife_edges",
    "MSAA4_POSITIONS",
    "triangle_order",
    "sample_texture_mipmapped",
    "mip_chain",
    "fast_log2",
    "to_half",
    "unpremultiply",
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
#: Sub-pixel precision of llvmpipe's rasteriser (FIXED_ORDER): vertices snap to 1/256 pixel
#: (``LLVMPIPE.subpixel_bits``; the driver model is :mod:`shadelab.drivers`).
SUBPIXEL_BITS = LLVMPIPE.subpixel_bits
#: Bilinear filtering of unorm8 (non-sRGB) textures in llvmpipe's fixed point: texel-space
#: coordinates rounded to 1/2**8 texel, each lerp ``x + (((y - x) w + 128) >> 8)`` on 8-bit
#: codes, the result an 8-bit code (measured bit-exact on llvmpipe; None: float64 weights).
TEXTURE_FILTER_BITS = LLVMPIPE.texture_filter_bits

_F: TypeAlias = NDArray[np.float64]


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
             + sum_h mix(G_h, S_h, 0.5 + 0.5 N.up_h) (x) M_a     (hemisphere lights)
    """
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64)
    acc = m.emissive + np.asarray(state.ambient_light_color) * m.ambient + np.zeros_like(P)
    V = view_vector(P, N, state.local_viewer)
    spec, blinn = state.specular_enabled, state.specular_blinn
    for rec in state.lights:   # each light type's term (its view record's add_to: shadelab/lights.py)
        acc, _ = rec.add_to(acc, None, P, N, V, m, spec, blinn)
    return acc


def shade_parts(P: ArrayLike, N: ArrayLike, m: "ShadeMaterial", state: "LightingState") -> tuple[_F, _F]:
    """``shade`` under SEPARATE_SPECULAR (TEXTURE_ENABLED with specular): (primary, specular).

    primary = M_e + A (x) M_a + sum_i att_i spot_i (L_a,i M_a + max(N.L_i, 0) L_d,i M_d)
    specular = sum_i att_i spot_i [N.L_i > 0] s_i(p) L_s,i M_s   (``shade_specular`` in lighting.glsl)

    The texel multiplies the primary colour only; the specular is added after it.
    """
    P = np.asarray(P, dtype=np.float64)
    N = np.asarray(N, dtype=np.float64)
    acc = m.emissive + np.asarray(state.ambient_light_color) * m.ambient + np.zeros_like(P)
    spec = np.zeros_like(P)
    V = view_vector(P, N, state.local_viewer)
    for rec in state.lights:
        acc, spec = rec.add_to(acc, spec, P, N, V, m, state.specular_enabled, state.specular_blinn)
    return acc, spec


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


def _a3(v: Any) -> _F:
    return np.asarray(v, dtype=np.float64).reshape(3)


def lighting_state(effect: BasicEffect, target: TargetFormat = TargetFormat()) -> LightingState:
    """The view-space lights and specular switches of ``effect`` with its own ``view`` (float64, as
    effects.py uploads them: :meth:`BasicEffect.view_lighting`).

    Directions: ``normalize(d @ view[:3, :3])``; positions: ``[p, 1] @ view``.
    The switches come from :meth:`BasicEffect.defines` (SPECULAR_ENABLED,
    SPECULAR_BLINN, LOCAL_VIEWER), so specular that cannot show is skipped
    exactly as the GPU variant skips it.
    """
    return effect.view_lighting(target)


def effect_material(effect: BasicEffect, back: bool = False) -> ShadeMaterial:
    """The ``material`` uniform of a lit variant: M_a is the effective ambient (M_d when unset).

    ``back=True``: the ``back_material`` uniform of a two-sided variant (the
    effect's ``back_material``, or the front material when that is None).
    """
    m = effect.material
    if back and effect.back_material is not None:
        m = effect.back_material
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
# Textures (the sampler of basic_effect.frag, texture.py's upload)
# =============================================================================

def texture_texels(texture: Texture) -> _F:
    """The texels as the sampler reads them: (H, W, 4) float64 in GL row order (row 0 = v 0, the image's bottom).

    Bytes are ``b / 255``; with ``srgb=True`` the colour channels are decoded
    with the exact sRGB curve (alpha is linear), before any filtering, as a
    ``GL_SRGB8_ALPHA8`` texture is; float texels are used as given.
    """
    from .colorspace import srgb_to_linear

    data = texture.upload_rows()
    if data.dtype == np.uint8:
        f = data.astype(np.float64) / 255.0
        if texture.srgb:
            f[..., :3] = srgb_to_linear(f[..., :3])
        return f
    return data.astype(np.float64)


def _wrap_index(i: NDArray[np.int64], n: int, mode: str) -> NDArray[np.int64]:
    """Integer texel index under GL_REPEAT / GL_CLAMP_TO_EDGE / GL_MIRRORED_REPEAT."""
    if mode == "repeat":
        return np.mod(i, n)
    if mode == "clamp":
        return np.clip(i, 0, n - 1)
    t, r = np.divmod(i, n)
    return np.where(t % 2 == 0, r, n - 1 - r)


def unpremultiply(texel: ArrayLike) -> _F:
    """Premultiplied texels (n, 4) made straight: rgb / a where a > 0, else rgb = 0 (basic_effect.frag)."""
    t = np.array(texel, dtype=np.float64)
    a = t[:, 3:4]
    with np.errstate(divide="ignore", invalid="ignore"):
        t[:, :3] = np.where(a > 0.0, t[:, :3] / np.where(a > 0.0, a, 1.0), 0.0)
    return t


def sample_texture(texture: Texture, uv: ArrayLike, filter_bits: int | None = TEXTURE_FILTER_BITS) -> _F:
    """``texture(texture_sampler, uv)`` at points uv (n, 2): (n, 4) float64, level 0 only.

    nearest: texel (floor(u W), floor(v H)) after wrapping; linear: the four
    texels around s = u W - 1/2, t = v H - 1/2 weighted by their fractions
    (GL's bilinear filter at texel centres), each index wrapped.  A unorm8,
    non-sRGB texture without a mirrored-repeat axis, with ``filter_bits`` = b,
    filters as llvmpipe's 8-bit path does (measured bit-exact): s and t
    rounded to 1/2**b texel, integer lerps ``x + (((y - x) w + 2**(b-1)) >> b)``
    of the 8-bit codes (first along s, then t), the result an 8-bit code;
    ``filter_bits=None`` filters in float64 (sRGB and float textures always do,
    and so does llvmpipe for them and for GL_MIRRORED_REPEAT).
    Level 0 only: :func:`sample_texture_mipmapped` samples through the mipmaps.
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    W, H = texture.size
    wu, wv = texture.wrap
    u, v = uv[:, 0], uv[:, 1]
    if texture.filter == "nearest":
        f = texture_texels(texture)
        i = _wrap_index(np.floor(u * W).astype(np.int64), W, wu)
        j = _wrap_index(np.floor(v * H).astype(np.int64), H, wv)
        return f[j, i]
    s_ = u * W - 0.5
    t_ = v * H - 0.5
    if filter_bits is not None and pixel_format(texture.dtype).unorm8 and not texture.srgb \
            and "mirror" not in (wu, wv):
        b = int(filter_bits)
        one = 1 << b
        S = np.round(s_ * one).astype(np.int64)
        T = np.round(t_ * one).astype(np.int64)
        i0, wi = S >> b, (S & (one - 1))[:, None]
        j0, wj = T >> b, (T & (one - 1))[:, None]
        codes = texture.upload_rows().astype(np.int64)
        I0, I1 = _wrap_index(i0, W, wu), _wrap_index(i0 + 1, W, wu)
        J0, J1 = _wrap_index(j0, H, wv), _wrap_index(j0 + 1, H, wv)
        half = one >> 1

        def lerp(x, y, w):
            return x + (((y - x) * w + half) >> b)

        lo = lerp(codes[J0, I0], codes[J0, I1], wi)
        hi = lerp(codes[J1, I0], codes[J1, I1], wi)
        return lerp(lo, hi, wj).astype(np.float64) / 255.0
    f = texture_texels(texture)
    i0 = np.floor(s_).astype(np.int64)
    j0 = np.floor(t_).astype(np.int64)
    a = (s_ - i0)[:, None]
    c = (t_ - j0)[:, None]
    I0, I1 = _wrap_index(i0, W, wu), _wrap_index(i0 + 1, W, wu)
    J0, J1 = _wrap_index(j0, H, wv), _wrap_index(j0 + 1, H, wv)
    return ((1.0 - c) * ((1.0 - a) * f[J0, I0] + a * f[J0, I1])
            + c * ((1.0 - a) * f[J1, I0] + a * f[J1, I1]))


_MIP_CHAINS: "weakref.WeakKeyDictionary[Texture, list[Texture]]" = weakref.WeakKeyDictionary()


def mip_chain(texture: Texture) -> list[Texture]:
    """The mipmap levels ``glGenerateMipmap`` builds, level 0 first, as textures (same sampler).

    Level ``L + 1`` (``max(w // 2, 1)`` x ``max(h // 2, 1)``) is level ``L`` sampled
    bilinearly with clamp-to-edge at the new level's texel centres -- the blit Mesa
    generates mipmaps with, so non-power-of-two sizes come out as it does them: unorm8
    in llvmpipe's 8-bit fixed point (bit-exact), float texels in float64 (stored
    float32), sRGB texels decoded, filtered and encoded again (exact curve; llvmpipe's
    approximate one differs by up to a code).  Cached per texture.
    """
    levels = _MIP_CHAINS.get(texture)         # levels 1.. only: the key must not be kept alive
    if levels is not None:
        return [texture, *levels]
    from .colorspace import linear_to_srgb

    chain = [texture]
    cur = texture
    while cur.width > 1 or cur.height > 1:
        w, h = max(cur.width // 2, 1), max(cur.height // 2, 1)
        U, V = np.meshgrid((np.arange(w) + 0.5) / w, 1.0 - (np.arange(h) + 0.5) / h)
        uv = np.c_[U.ravel(), V.ravel()]
        src = cur.with_sampler(filter="linear", wrap="clamp", mipmaps=False)   # the blit's sampler
        if pixel_format(cur.dtype).unorm8 and not cur.srgb:
            data = np.rint(sample_texture(src, uv, 8) * 255.0).astype(np.uint8)
        elif cur.srgb:
            lin = sample_texture(src, uv, None)
            enc = np.concatenate([linear_to_srgb(np.clip(lin[:, :3], 0.0, 1.0)), lin[:, 3:]], axis=1)
            data = np.floor(np.clip(enc, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
        else:
            data = sample_texture(src, uv, None).astype(np.float32)
        cur = Texture(data.reshape(h, w, 4), filter=texture.filter, wrap=texture.wrap, srgb=texture.srgb)
        chain.append(cur)
    _MIP_CHAINS[texture] = chain[1:]
    return chain


def fast_log2(x: ArrayLike) -> _F:
    """llvmpipe's log2 for the level of detail: exponent + (mantissa - 1), exact at powers of two
    and linear between them (measured: matches llvmpipe's trilinear weights to float32 rounding)."""
    m, e = np.frexp(np.asarray(x, dtype=np.float64))
    return (e - 1).astype(np.float64) + (2.0 * m - 1.0)


def sample_texture_mipmapped(texture: Texture, uv: ArrayLike, duv_dx: ArrayLike, duv_dy: ArrayLike,
                             filter_bits: int | None = TEXTURE_FILTER_BITS, *, fast_lod_log2: bool = True,
                             level_mix_bits: int | None = 8) -> _F:
    """``texture(texture_sampler, uv)`` through the mipmaps, given the texcoord differences to the
    right and lower neighbours of the pixel's 2x2 quad (one level of detail per quad).

    rho^2 = max(|du/dx W, dv/dx H|^2, |du/dy W, dv/dy H|^2) (the Euclidean lengths GL
    describes); magnified (rho^2 <= 1) the magnification filter reads level 0.
    ``"nearest"`` (NEAREST_MIPMAP_NEAREST): level floor((floor(log2 rho^2) + 1) / 2), the
    level nearest to log2 rho.  ``"linear"`` (LINEAR_MIPMAP_LINEAR): lambda = fast_log2(rho^2) / 2
    (:func:`fast_log2`), levels floor(lambda) and the next, each bilinear, mixed by frac(lambda) --
    for unorm8 in 8 bits, ``x + (((y - x) w + 128) >> 8)`` with ``w = floor(256 frac)``, as
    llvmpipe does; both levels clamp to the last one.  Measured bit-exact against llvmpipe
    for float texels and within one code for bytes (float32 derivatives at knife edges).
    ``fast_lod_log2=False`` takes the exact log2; ``level_mix_bits`` = b mixes bytes in b bits
    (None: float64) -- a :class:`~shadelab.drivers.DriverModel`'s choices, llvmpipe's by default.
    """
    uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    size = np.array(texture.size, dtype=np.float64)
    dx = np.asarray(duv_dx, dtype=np.float64).reshape(-1, 2) * size
    dy = np.asarray(duv_dy, dtype=np.float64).reshape(-1, 2) * size
    rho2 = np.maximum(np.einsum("nc,nc->n", dx, dx), np.einsum("nc,nc->n", dy, dy))
    rho2 = np.where(np.isfinite(rho2), rho2, 0.0)            # llvmpipe zeroes a non-finite rho
    chain = mip_chain(texture)
    last = len(chain) - 1
    n = len(uv)
    out = np.zeros((n, 4))
    mag = rho2 <= 1.0
    if mag.any():
        out[mag] = sample_texture(texture, uv[mag], filter_bits)
    mini = ~mag
    if not mini.any():
        return out
    bytes8 = filter_bits is not None and level_mix_bits is not None and pixel_format(texture.dtype).unorm8 \
        and not texture.srgb and "mirror" not in texture.wrap
    um = uv[mini]

    def at_levels(level: NDArray[np.int64]) -> _F:
        """Each point sampled at its own level (bilinear or nearest within the level)."""
        res = np.zeros((len(um), 4))
        for L in np.unique(level):
            sel = level == L
            res[sel] = sample_texture(chain[int(L)], um[sel], filter_bits)
        return res

    if texture.filter == "nearest":
        e = np.frexp(rho2[mini])[1] - 1                       # floor(log2 rho^2)
        out[mini] = at_levels(np.minimum((e + 1) // 2, last))
        return out
    lod = 0.5 * (fast_log2(rho2[mini]) if fast_lod_log2 else np.log2(rho2[mini]))
    l0 = np.floor(lod).astype(np.int64)
    frac = lod - l0
    l1 = np.minimum(l0 + 1, last)
    frac = np.where(l0 >= last, 0.0, frac)
    a, b = at_levels(np.minimum(l0, last)), at_levels(l1)
    if bytes8:
        A = np.rint(a * 255.0).astype(np.int64)
        Bc = np.rint(b * 255.0).astype(np.int64)
        mb = int(cast(int, level_mix_bits))
        w8 = np.floor(frac * float(1 << mb)).astype(np.int64)[:, None]
        out[mini] = (A + (((Bc - A) * w8 + ((1 << mb) >> 1)) >> mb)).astype(np.float64) / 255.0
    else:
        out[mini] = a + (b - a) * frac[:, None]
    return out


# =============================================================================
# Blending and draw order (shadelab.plan orders, renderer.py's _set_raster_state blends)
# =============================================================================

def blend_over(dst: ArrayLike, src: ArrayLike, mode: str, dtype: str = "f4") -> _F:
    """One blended fragment onto the target: the "over" operator of docs/COLOR.md section 4.

    ``src`` is the shader output (already premultiplied for ``"premultiplied"``),
    ``dst`` what the target holds.  rgb: ``a c + (1 - a) d`` (``"alpha"``:
    SRC_ALPHA, ONE_MINUS_SRC_ALPHA) or ``c + (1 - a) d`` (``"premultiplied"``:
    ONE, ONE_MINUS_SRC_ALPHA); alpha: ``a + (1 - a) d_a`` in both.  A u1
    target clamps the source to [0, 1] first (fixed-point blending) and
    stores the result as an 8-bit code (returned as code / 255), as the GPU
    does after every blend: source and destination as 8-bit codes, each
    product ``x y / 255`` rounded, a saturating sum (llvmpipe's unorm8 blend);
    f2 saturates at +-65504 and stores the result as float16 rounded toward zero
    (:func:`to_half`; the destination should hold such values); f4 is as is.
    """
    fmt = pixel_format(dtype)
    dst = np.asarray(dst, dtype=np.float64)
    src = fmt.clamp_output(np.asarray(src, dtype=np.float64))
    if mode not in ("alpha", "premultiplied"):
        raise InvalidArgumentError(f"mode: expected 'alpha' or 'premultiplied', got {mode!r}")
    if fmt.unorm8:
        # in the target's format, as llvmpipe blends unorm8: source and destination as 8-bit
        # codes, every product x y / 255 rounded, a saturating sum (measured: alpha bit-exact,
        # rgb within 1 code)
        cs = to_uint8(src).astype(np.int64)
        cd = to_uint8(dst).astype(np.int64)
        a8 = cs[..., 3:4]

        def mul(x: NDArray[np.int64], y: NDArray[np.int64]) -> NDArray[np.int64]:
            t = x * y + 128
            return (t + (t >> 8)) >> 8                             # round(x y / 255), exactly

        c = mul(cs[..., :3], a8) if mode == "alpha" else cs[..., :3]
        out8 = np.concatenate([c + mul(cd[..., :3], 255 - a8), a8 + mul(cd[..., 3:4], 255 - a8)], axis=-1)
        return np.minimum(out8, 255).astype(np.float64) / 255.0
    a = src[..., 3:4]
    if mode == "alpha":
        rgb = a * src[..., :3] + (1.0 - a) * dst[..., :3]
    else:
        rgb = src[..., :3] + (1.0 - a) * dst[..., :3]
    return fmt.store(fmt.clamp_output(np.concatenate([rgb, a + (1.0 - a) * dst[..., 3:4]], axis=-1)))


def triangle_order(mesh: Mesh, effect: BasicEffect) -> NDArray[np.int64]:
    """The order a ``depth_sort="triangles"`` blended draw draws its triangles in: farthest
    first by the view depth ``-z`` of the centroid ``(p0 + p1 + p2) / 3`` transformed by
    ``world @ view`` (float64), ties in index order (:func:`shadelab.plan.triangle_order`
    with the effect's own view)."""
    return _triangle_order(mesh, fold_origin(mesh, np.asarray(effect.world, dtype=np.float64)
                                             @ np.asarray(effect.view, dtype=np.float64)))


def draw_order(pairs: Sequence[tuple[Mesh, BasicEffect]]) -> list[int]:
    """Indices of ``pairs`` in the order the renderer draws them (the effects' own views).

    Opaque draws in the order given, then the blended ones sorted back to
    front (farthest first) by the view depth ``-z`` of their mesh's
    bounding-box centre ``(min + max) / 2`` transformed by ``world @ view``
    (float64), ties in the order given (:mod:`shadelab.plan`, which orders every frame).
    """
    def depth(i: int) -> float:
        m, e = pairs[i]
        return blend_depth(m, fold_origin(m, np.asarray(e.world, dtype=np.float64) @ np.asarray(e.view, dtype=np.float64)))

    return _plan_order([e.blend for _, e in pairs], depth)


# =============================================================================
# Output
# =============================================================================

def output_clamp(rgba: ArrayLike, dtype: str) -> _F:
    """What the target stores (before quantisation): [0, 1] for u1, +-65504 for f2, as is for f4
    (:meth:`shadelab.formats.PixelFormat.clamp_output`)."""
    return pixel_format(dtype).clamp_output(rgba)


def to_uint8(rgba: Any) -> NDArray[np.uint8]:
    """Quantise to RGBA8: clamp to [0, 1], ``floor(x * 255 + 0.5)`` (NaN -> 0).  Accepts a ReferenceFrame."""
    if isinstance(rgba, ReferenceFrame):
        rgba = rgba.rgba
    a = np.asarray(rgba)
    if a.dtype == np.uint8:
        return a
    return quantize_u8(a)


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
        Analytic scenes with ``supersample > 1``: fraction of sub-samples hit; meshes with
        ``samples=4``: fraction of the four samples covered.
    layers : (H, W, K) int64 or None
        Scenes with blended draws: the global triangle ids of every fragment
        written to the pixel, in the order they were (the opaque winner, then
        each blended fragment that passed the depth test), -1 padded.  With
        blending, ``coverage`` / ``triangle_id`` / ``draw_id`` / ``normals`` /
        ``position`` describe the LAST fragment written, while ``depth`` is the
        depth buffer (blended draws do not write it: 1.0 where only they drew).
    driver : DriverModel or None
        The driver model :func:`render_reference` used (None: :func:`render_analytic`).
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
    layers: NDArray[np.int64] | None = None
    driver: DriverModel | None = None

    @property
    def size(self) -> tuple[int, int]:
        h, w = self.depth.shape
        return (w, h)

    def to_uint8(self) -> NDArray[np.uint8]:
        """The RGBA8 image the GPU would store (``floor(x * 255 + 0.5)``)."""
        return to_uint8(self.rgba)

    def fragment_ids(self) -> NDArray[np.int64]:
        """(H, W) ids equal exactly where pixels saw the same fragments: ``triangle_id`` without
        blending, else one id per distinct sequence of blended triangles (``layers``); -1: none.
        :func:`interior_mask` of it selects pixels whose whole neighbourhood did."""
        if self.layers is None:
            return self.triangle_id
        h, w, k = self.layers.shape
        flat = self.layers.reshape(-1, k)
        _, inv = np.unique(flat, axis=0, return_inverse=True)
        ids = inv.reshape(h, w).astype(np.int64)
        return np.where(np.all(flat < 0, axis=1).reshape(h, w), -1, ids)


#: Knife-edge margins of :func:`texel_knife_edges`: nearest sampling within this many texels of a
#: texel boundary, unorm8 bilinear within this many 1/256 texel of a weight's rounding boundary.
NEAREST_KNIFE_TEXELS = 1e-3
FIXED_KNIFE_STEPS = 0.05


def texel_knife_edges(frame: "ReferenceFrame", pairs: Sequence[tuple[Mesh, BasicEffect]],
                      bilinear: bool = True) -> NDArray[np.bool_]:
    """(H, W) pixels whose visible textured surface samples at a knife edge, where float32 texture
    coordinates on the GPU may legitimately pick the other texel (nearest: within
    :data:`NEAREST_KNIFE_TEXELS` of a texel boundary) or the other 8-bit weight (unorm8 bilinear:
    within :data:`FIXED_KNIFE_STEPS` of a rounding boundary of ``s * 256``; with mipmaps at every
    level, the margin halving per level; ``bilinear=False`` leaves these out: such a flip moves the
    result by at most one code).  ``pairs``: the draws as given to :func:`render_reference`.
    Only the visible (last written) fragment is looked at."""
    out = np.zeros(frame.triangle_id.shape, dtype=bool)
    if frame.barycentrics is None:  # an analytic frame: no textures
        return out
    bary = frame.barycentrics
    offs = np.cumsum([0] + [m.n_triangles for m, _ in pairs])
    for d, (mesh, e) in enumerate(pairs):
        tex = getattr(e, "texture", None)
        if tex is None or not getattr(e, "texture_enabled", False) or mesh.texcoords is None:
            continue
        sel = frame.draw_id == d
        if not sel.any():
            continue
        local = frame.triangle_id[sel] - offs[d]
        idx = mesh.indices.astype(np.int64)[local]
        uv = np.einsum("nk,nkc->nc", bary[sel], mesh.texcoords.astype(np.float64)[idx])
        size = np.array(tex.size, dtype=np.float64)
        levels = int(np.log2(max(tex.size))) + 1 if tex.mipmaps else 1
        knife = np.zeros(len(uv), dtype=bool)
        for level in range(levels):
            x = uv * np.maximum(size // 2 ** level, 1.0)
            if tex.filter == "nearest":
                f = x - np.floor(x)
                knife |= np.any(np.minimum(f, 1.0 - f) < NEAREST_KNIFE_TEXELS / 2 ** level, axis=1)
            elif bilinear and pixel_format(tex.dtype).unorm8 and not tex.srgb:
                y = (x - 0.5) * 256.0
                f = y - np.floor(y)
                knife |= np.any(np.abs(f - 0.5) < FIXED_KNIFE_STEPS / 2 ** level, axis=1)
        out[sel] = knife
    return out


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
                hi = np.maximum(cast(_F, hi), dn)  # hi is set together with lo
    if lo is not None:
        inner &= (hi - lo) <= depth_jump
    ok[1:-1, 1:-1] = inner
    return ok


# =============================================================================
# Mesh rendering
# =============================================================================

def _check_common(size: Any, dtype: str) -> tuple[int, int]:
    if size is None:
        raise InvalidArgumentError("size: expected (width, height), got None")
    w, h = check_size(size)
    pixel_format(dtype)
    return w, h


def _clip_planes(reversed_z: bool = False, clip_xy: bool = True) -> _F:
    """Rows a with a . (x, y, z, w) >= 0 inside: near, far and the viewport's x/y edges.

    llvmpipe clips x and y at the viewport itself (no guard band) and snaps the
    vertices clipping makes, so a triangle running off-screen gets edges that
    differ slightly from the unclipped ones: clipping here the same way makes
    coverage agree at every sample (measured: 300 random off-screen triangles,
    0 differing pixels with and without 4x MSAA; with a wide guard band 8 and
    48).  (A w >= eps plane is added by :func:`_plane_values` / :func:`_clip_polygon`.)
    ``clip_xy=False`` (a driver with a guard band): near and far only.
    """
    near_far = ([[0.0, 0.0, -1.0, 1.0], [0.0, 0.0, 1.0, 0.0]] if reversed_z    # 0 <= z <= w (clip control 0..1)
                else [[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, -1.0, 1.0]])          # -w <= z <= w
    if not clip_xy:
        return np.array(near_far)
    return np.array([
        *near_far,
        [-1.0, 0.0, 0.0, 1.0],    # x <= w
        [1.0, 0.0, 0.0, 1.0],     # x >= -w
        [0.0, -1.0, 0.0, 1.0],    # y <= w
        [0.0, 1.0, 0.0, 1.0],     # y >= -w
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


def _setup_triangles(clip: _F, tri: NDArray[np.int64], src: NDArray[np.int64], W: int, H: int,
                     reversed_z: bool = False, clip_xy: bool = True) -> _Tris:
    """Clip in homogeneous space and map to the viewport.  ``z`` is the depth the test compares,
    smaller nearer: z_ndc / 2 + 1/2, or with reversed-Z (window depth = z_ndc, test GREATER) 1 - z_ndc."""
    planes = _clip_planes(reversed_z, clip_xy)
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
    z = 1.0 - ndc[..., 2] if reversed_z else ndc[..., 2] * 0.5 + 0.5
    return _Tris(np.concatenate(srcs) if srcs else np.zeros(0, np.int64), wts, xy, z, wc)


def _edge_owner(dx: _F, dy: _F) -> NDArray[np.bool_]:
    """Tie rule for a pixel centre exactly on an edge of a counter-clockwise (y-up) triangle.

    The edge owns it when it is a left edge (going down, dy < 0) or a bottom
    edge (horizontal, going right): llvmpipe's rule in GL window coordinates,
    i.e. the top-left rule of the top-left-origin image.
    """
    return (dy < 0.0) | ((dy == 0.0) & (dx > 0.0))


def _fragments(tris: _Tris, W: int, H: int, subpixel_bits: int | None, chunk_pixels: int = 1 << 21,
               offset: tuple[float, float] = (0.5, 0.5)):
    """Every covered (triangle, pixel) of ``tris``, in chunks of (t, pix, z) arrays in triangle order.

    ``pix`` is the flat framebuffer index (row * W + column), ``z`` the window depth; a pixel is
    covered where its sample point ``(column, row) + offset`` is (the centre by default).
    """
    ox, oy = offset
    T = len(tris.src)
    if T == 0:
        return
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
    ix0 = np.clip(np.ceil(lo[:, 0] - ox), 0, W).astype(np.int64)
    ix1 = np.clip(np.floor(hi[:, 0] - ox), -1, W - 1).astype(np.int64)
    iy0 = np.clip(np.ceil(lo[:, 1] - oy), 0, H).astype(np.int64)
    iy1 = np.clip(np.floor(hi[:, 1] - oy), -1, H - 1).astype(np.int64)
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
        cx = (px + ox) * unit
        cy = (py + oy) * unit
        ok = np.ones(len(t), dtype=bool)
        for k in range(3):
            e = sgn[t] * (ex[k][t] * (cy - vy[k][t]) - ey[k][t] * (cx - vx[k][t]))
            ok &= (e > 0.0) | ((e == 0.0) & owner[k][t])
        t, px, py = t[ok], px[ok], py[ok]
        if len(t):
            z = _screen_interp(xs[t], zs[t], a_u[t], px + ox, py + oy, X[t] / unit, area[t] / unit ** 2)
            yield t, py * W + px, z
        start = stop


def _rasterize(tris: _Tris, W: int, H: int, subpixel_bits: int | None,
               chunk_pixels: int = 1 << 21, offset: tuple[float, float] = (0.5, 0.5)) -> tuple[NDArray[np.int64], _F]:
    """Depth-tested coverage: per pixel (flat framebuffer index) the winning triangle (-1) and its depth,
    at the sample point ``offset`` within each pixel (the centre by default)."""
    npx = W * H
    best_t = np.full(npx, -1, dtype=np.int64)
    best_z = np.full(npx, np.inf)
    for t, pix, z in _fragments(tris, W, H, subpixel_bits, chunk_pixels, offset):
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
    return best_t, best_z


def _window_area(tris: _Tris, subpixel_bits: int | None) -> _F:
    """Signed area (x2) of each window triangle as the rasteriser sees it (snapped vertices)."""
    X = tris.xy if subpixel_bits is None else np.round(tris.xy * float(1 << subpixel_bits))
    return ((X[:, 1, 0] - X[:, 0, 0]) * (X[:, 2, 1] - X[:, 0, 1])
            - (X[:, 2, 0] - X[:, 0, 0]) * (X[:, 1, 1] - X[:, 0, 1]))


def _subset(tris: _Tris, keep: NDArray[np.bool_]) -> _Tris:
    return _Tris(tris.src[keep], tris.weights[keep], tris.xy[keep], tris.z[keep], tris.w[keep])


def _screen_bary(xs: _F, a_u: _F, px: NDArray[np.floating[Any]], py: NDArray[np.floating[Any]], xs_snap: _F,
                 a_snap: _F) -> _F:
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
    mirrored: bool = False          # det(world @ view)[:3, :3] < 0: GL's front face flipped to "ccw"
    lighting: LightingState | None = None  # the plan's float64 view-space lights (lit draws)
    normal_view: _F | None = None   # (V, 3) unnormalised view normals (GLSL world_view_normal * in_normal)
    face_normal_view: _F | None = None  # (T, 3) flat: safe_normalize(nmat-applied face normal)
    colors: _F | None = None        # (V, 4)
    texcoords: _F | None = None     # (V, 2) float64 of the float32 attribute (TEXTURE_ENABLED)
    # per-vertex (gouraud / unlit) and per-triangle (flat) colours: front, and back (TWO_SIDED);
    # the specular parts only under SEPARATE_SPECULAR (texture with specular)
    vertex_rgba: _F | None = None   # (V, 4)
    vertex_spec: _F | None = None   # (V, 3)
    vertex_rgba_back: _F | None = None
    vertex_spec_back: _F | None = None
    flat_rgba: _F | None = None     # (T, 4) flat colour (first vertex)
    flat_spec: _F | None = None     # (T, 3)
    flat_rgba_back: _F | None = None
    flat_spec_back: _F | None = None

    @property
    def mipmapped(self) -> bool:
        """Samples a mipmapped texture: its fragments need their quad's texcoord differences."""
        return bool(self.defines["TEXTURE_ENABLED"] and self.effect.texture.mipmaps)


def _separate_specular(defs: dict) -> bool:
    """SEPARATE_SPECULAR of structures.glsl: TEXTURE_ENABLED && SPECULAR_ENABLED."""
    return bool(defs["TEXTURE_ENABLED"] and defs["SPECULAR_ENABLED"])


def _lit_vertex(P: _F, N: _F, m: ShadeMaterial, state: LightingState, sep: bool, clamp: bool,
                n: int) -> tuple[_F, _F | None]:
    """basic_effect.vert's per-vertex colour (rgba) and, under SEPARATE_SPECULAR, specular; clamped apart."""
    if sep:
        c, sp = shade_parts(P, N, m, state)
    else:
        c, sp = shade(P, N, m, state), None
    if clamp:
        c = np.clip(c, 0.0, 1.0)
        if sp is not None:
            sp = np.clip(sp, 0.0, 1.0)
    alpha = np.broadcast_to(np.asarray(m.alpha, dtype=np.float64), (n, 1))
    return np.concatenate([c, alpha], axis=1), sp


def _prepare_draw(pd: PlannedDraw) -> _DrawData:
    """One planned draw's vertex stage in float64 (the plan checked the mesh against the variant)."""
    mesh, effect, p = pd.mesh, cast(BasicEffect, pd.effect), pd.prepared
    defs = cast(dict, p.defines)
    lit = bool(defs["LIGHTING_ENABLED"])
    flat = bool(defs["FLAT_SHADING"])
    vc_mode = int(defs["VERTEX_COLOR_ENABLED"])
    wv = cast(_F, p.world_view)   # float64, the mesh's origin folded in (plan.fold_origin)
    proj = np.asarray(pd.projection, dtype=np.float64)
    pos = mesh.positions.astype(np.float64)   # float32 offsets from mesh.origin, in float64
    P4 = np.concatenate([pos, np.ones((len(pos), 1))], axis=1) @ wv
    clip = P4 @ proj
    d = _DrawData(mesh, effect, defs, mesh.indices.astype(np.int64), P4[:, :3], clip, mirrored=p.mirrored,
                  lighting=p.lighting)
    # mesh.has_colors / has_texcoords say these are not None
    vc = cast("NDArray[np.float32]", mesh.colors).astype(np.float64) if (vc_mode and mesh.has_colors) else None
    d.colors = vc
    if defs["TEXTURE_ENABLED"]:
        d.texcoords = cast("NDArray[np.float32]", mesh.texcoords).astype(np.float64)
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
    nmat = cast(_F, p.normal_matrix)   # lit: prepare checked that world_view inverts
    state = cast(LightingState, p.lighting)
    m = effect_material(effect)
    mb = effect_material(effect, back=True)
    two = bool(defs["TWO_SIDED"])
    sep = _separate_specular(defs)
    clamp = bool(defs["CLAMP_VERTEX_COLOR"])
    if flat:
        # de-indexed mesh with float64 unit face normals, first vertex provoking
        fn = mesh.face_normals(True)
        N = safe_normalize(fn @ nmat)
        d.face_normal_view = N
        i0 = d.tri[:, 0]
        vci = None if vc is None else vc[i0]
        d.flat_rgba, d.flat_spec = _lit_vertex(d.P[i0], N, material_with_color(m, vci, vc_mode), state, sep,
                                               clamp, len(i0))
        if two:
            d.flat_rgba_back, d.flat_spec_back = _lit_vertex(d.P[i0], -N, material_with_color(mb, vci, vc_mode),
                                                             state, sep, clamp, len(i0))
        return d
    n_unit = _unit_rows_f64(cast(_F, mesh.normals))  # lit, not flat: _prepare_draw checked has_normals
    d.normal_view = n_unit @ nmat
    if not defs["PER_PIXEL_LIGHTING"]:
        N = safe_normalize(d.normal_view)
        d.vertex_rgba, d.vertex_spec = _lit_vertex(d.P, N, material_with_color(m, vc, vc_mode), state, sep,
                                                   clamp, len(pos))
        if two:
            d.vertex_rgba_back, d.vertex_spec_back = _lit_vertex(d.P, -N, material_with_color(mb, vc, vc_mode),
                                                                 state, sep, clamp, len(pos))
    return d


#: ``subpixel_bits`` / ``texture_filter_bits`` not given: the driver model's.
_FROM_DRIVER: Any = object()

#: llvmpipe's 4x MSAA sample points within a pixel, (column, row) from its top-left corner
#: (measured: the standard 4x pattern).
MSAA4_POSITIONS = LLVMPIPE.msaa4_positions


def render_reference(mesh: Mesh | Sequence[tuple[Mesh, BasicEffect]], effect: BasicEffect | None = None,
                     size: tuple[int, int] | None = None, *, camera: Camera | None = None,
                     clear_color: Any = (0.0, 0.0, 0.0, 0.0), dtype: str = "f4", hdr: bool = False,
                     subpixel_bits: Any = _FROM_DRIVER, srgb: bool = False,
                     texture_filter_bits: Any = _FROM_DRIVER, samples: int = 0,
                     reversed_z: bool | None = None, driver: Any = None) -> ReferenceFrame:
    """Render like :meth:`Renderer.render`, in float64 NumPy (no GL).

    Parameters
    ----------
    mesh, effect
        A :class:`Mesh` and a :class:`BasicEffect`, or a list of (mesh, effect)
        pairs (``effect=None``): ``render_reference(pairs, size=(w, h))``.
        Drawn as the renderer draws them (:func:`draw_order`): opaque draws in
        the order given with the depth test, then blended draws back to front,
        depth-tested without depth writes and blended "over" the target.
    size : (width, height)
        Required.
    camera : Camera, optional
        The frame's view and projection (for the aspect ``width / height``) for
        every draw, as the renderer uses it (:func:`shadelab.plan.plan_frame`); the
        effects are not changed.
    clear_color : colour
        Where nothing is drawn (encoded on an sRGB target, then clamped per
        ``dtype`` like everything else).
    dtype, hdr, srgb
        The target: ``"u1"`` clamps to [0, 1], ``"f2"`` to +-65504, ``"f4"``
        not at all; ``hdr`` on a float target keeps Gouraud vertex colours
        above 1 (CLAMP_VERTEX_COLOR 0); ``srgb`` is an sRGB output target
        (SRGB_OUTPUT: the shader encodes its final colour, docs/COLOR.md).
    subpixel_bits : int or None
        Vertex snapping for coverage and facing (the driver's: 8 for llvmpipe, 1/256 pixel);
        None for exact float64 edges.  Interpolation always uses the unsnapped vertices.
        Given, it overrides the driver model's.
    texture_filter_bits : int or None
        Bilinear filtering of unorm8 textures in b-bit fixed point (the driver's: 8 for
        llvmpipe, :data:`TEXTURE_FILTER_BITS`); None for float64 weights.  Given, it overrides
        the driver model's.
    samples : 0 or 4
        4: multisampling as llvmpipe's 4x MSAA target and its resolve -- coverage and the
        depth test at each of :data:`MSAA4_POSITIONS`, the fragment shaded once per
        pixel and triangle at the pixel centre (attributes extended past the edge when the
        centre is outside, as GL's non-centroid inputs are), each sample stored in the
        target's format (bytes for ``"u1"``) and the four averaged (bytes: rounded).
        ``rgba`` is the resolve and ``coverage_fraction`` the covered share; depth,
        coverage, ids and the other per-pixel fields are those of the pixel centre.
        Blended draws blend per sample, onto each sample's stored value.
    reversed_z : bool, optional
        The renderer's reversed-Z mode (clip control 0..1, depth cleared to 0, test
        GREATER; ``depth`` is then z_ndc).  Default: the camera's ``reversed_z``.
    driver : DriverModel, GL_RENDERER string or object with ``.renderer``, optional
        The GL implementation modelled (:mod:`shadelab.drivers`): subpixel snapping, the
        unorm8 texture filter, the MSAA sample points, the level-of-detail log2 and level mix,
        x/y clipping.  A string or ``renderer.info`` is matched by
        :func:`~shadelab.drivers.detect_driver` (llvmpipe, else the generic model, which
        comparisons hold with tolerances: docs/HARD_CASES.md).  Default: the renderer of the
        last GL context created in this process, or llvmpipe.

    Returns
    -------
    ReferenceFrame
        ``driver`` is the model used.
    """
    W, H = _check_common(size, dtype)
    drv = as_driver(driver)
    if subpixel_bits is not _FROM_DRIVER or texture_filter_bits is not _FROM_DRIVER:
        drv = replace(drv, subpixel_bits=drv.subpixel_bits if subpixel_bits is _FROM_DRIVER else subpixel_bits,
                      texture_filter_bits=(drv.texture_filter_bits if texture_filter_bits is _FROM_DRIVER
                                           else texture_filter_bits))
    if not isinstance(srgb, (bool, np.bool_)):
        raise InvalidArgumentError(f"srgb: expected True or False, got {srgb!r}")
    if isinstance(samples, bool) or samples not in (0, 4):
        raise InvalidArgumentError(f"samples: expected 0 or 4 (llvmpipe's 4x pattern is modelled), got {samples!r}")
    target = TargetFormat(dtype, bool(hdr), bool(srgb))
    plan = plan_frame(pair_draws(mesh, effect, REFERENCE), camera, target, size=(W, H), clear_color=clear_color,
                      reversed_z=reversed_z, executor=REFERENCE)
    run = _ReferenceRun(plan, drv)
    run.opaque_pass()
    layers = run.blended_pass() if run.blended else None
    fraction = run.multisample() if samples else None
    return run.frame(layers, fraction)


class _ReferenceRun:
    """One plan executed in float64: the framebuffer arrays and the passes that fill them."""

    def __init__(self, plan: FramePlan, driver: DriverModel) -> None:
        self.plan = plan
        self.W, self.H = plan.size
        self.dtype = plan.target.dtype
        self.driver = driver            # what GL leaves to the implementation (shadelab.drivers)
        subpixel_bits = self.subpixel_bits = driver.subpixel_bits
        self.texture_filter_bits = driver.texture_filter_bits
        self.clear = output_clamp(np.asarray(plan.clear_color, dtype=np.float64), self.dtype)
        self.planned = plan.given
        self.draws = [_prepare_draw(pd) for pd in self.planned]
        self.opaque = [pd.index for pd in plan.opaque]
        self.blended = [pd.index for pd in plan.blended]
        # global triangle ids over all draws in the order given
        self.offs = np.cumsum([0] + [len(d.tri) for d in self.draws])
        npx = self.npx = self.W * self.H
        self.rgba = np.broadcast_to(self.clear, (npx, 4)).copy()
        self.depth = np.ones(npx)
        self.tri_id = np.full(npx, -1, dtype=np.int64)
        self.draw_id = np.full(npx, -1, dtype=np.int64)
        self.normals = np.zeros((npx, 3))
        self.position = np.full((npx, 3), np.nan)
        self.lin = np.full(npx, np.inf)
        self.bary = np.zeros((npx, 3))
        self.unit = 1.0 if subpixel_bits is None else float(1 << subpixel_bits)

    def triangles(self, ids: Sequence[int]) -> tuple[_Tris, NDArray[np.bool_]]:
        """Clipped, culled window triangles of these draws (in this order), with their facing."""
        draws, offs = self.draws, self.offs
        vb = np.cumsum([0] + [len(draws[i].P) for i in ids])
        if ids and vb[-1] and sum(len(draws[i].tri) for i in ids):
            clip = np.concatenate([draws[i].clip for i in ids])
            tri = np.concatenate([draws[i].tri + vb[k] for k, i in enumerate(ids)])
            src = np.concatenate([offs[i] + np.arange(len(draws[i].tri), dtype=np.int64) for i in ids])
        else:
            clip, tri, src = np.zeros((0, 4)), np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
        tris = _setup_triangles(clip, tri, src, self.W, self.H, self.plan.reversed_z, self.driver.clip_xy_at_viewport)
        d_of = np.searchsorted(offs, tris.src, side="right") - 1
        mirrored = np.array([d.mirrored for d in draws] + [False], dtype=bool)[d_of]
        front = (_window_area(tris, self.subpixel_bits) < 0.0) != mirrored
        cull = np.array([d.effect.cull for d in draws] + ["none"])[d_of]
        keep = (cull == "none") | ((cull == "back") & front) | ((cull == "front") & ~front)
        return _subset(tris, keep), front[keep]

    def fragment_colours(self, tris: _Tris, front: NDArray[np.bool_], t: NDArray[np.int64], pix: NDArray[np.int64]):
        """Shade fragments (raster triangle t at framebuffer pixel pix): rgba, normal, P, barycentrics, ids."""
        W, unit, draws, offs = self.W, self.unit, self.draws, self.offs
        px = (pix % W) + 0.5
        py = (pix // W) + 0.5
        Xs = tris.xy[t] if self.subpixel_bits is None else np.round(tris.xy[t] * unit) / unit
        a_s = ((Xs[:, 1, 0] - Xs[:, 0, 0]) * (Xs[:, 2, 1] - Xs[:, 0, 1])
               - (Xs[:, 2, 0] - Xs[:, 0, 0]) * (Xs[:, 1, 1] - Xs[:, 0, 1]))
        xs = tris.xy[t]
        a_u = ((xs[:, 1, 0] - xs[:, 0, 0]) * (xs[:, 2, 1] - xs[:, 0, 1])
               - (xs[:, 2, 0] - xs[:, 0, 0]) * (xs[:, 1, 1] - xs[:, 0, 1]))

        def bary(x: NDArray[np.floating[Any]], y: NDArray[np.floating[Any]]) -> _F:
            lam = _screen_bary(xs, a_u, x, y, Xs, a_s)
            q = lam / tris.w[t]
            b = q / np.sum(q, axis=1, keepdims=True)              # perspective-correct, clipped triangle
            return np.einsum("nk,nkj->nj", b, tris.weights[t])    # w.r.t. the source triangle's vertices

        B = bary(px, py)
        g = tris.src[t]
        d_of = np.searchsorted(offs, g, side="right") - 1
        quad_B = None
        if any(draws[di].mipmapped for di in np.unique(d_of)):
            # the 2x2 quad the GPU shades this pixel in: its pixels (x0, y0), (x0 + 1, y0), (x0, y0 + 1),
            # the triangle's interpolation extended past its edges (helper pixels)
            qx = (pix % W) // 2 * 2 + 0.5
            qy = (pix // W) // 2 * 2 + 0.5
            with np.errstate(divide="ignore", invalid="ignore"):
                quad_B = np.stack([bary(qx, qy), bary(qx + 1.0, qy), bary(qx, qy + 1.0)], axis=1)
        n = len(t)
        c, nn, P = np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 3))
        for di in np.unique(d_of):
            sel = d_of == di
            d = draws[di]
            lt = g[sel] - offs[di]
            c[sel], nn[sel], P[sel] = _shade_pixels(d, lt, d.tri[lt], B[sel], self.plan.target, front[t[sel]],
                                                    self.texture_filter_bits,
                                                    None if quad_B is None else quad_B[sel], self.driver)
        return output_clamp(c, self.dtype), nn, P, B, g, d_of

    def record(self, p, c, nn, P, B, g, d_of) -> None:
        self.rgba[p] = c
        self.normals[p] = nn
        self.position[p] = P
        self.lin[p] = -P[:, 2]
        self.bary[p] = B
        self.tri_id[p] = g
        self.draw_id[p] = d_of

    def opaque_pass(self) -> None:
        """1. The opaque draws, in the order given, depth test LESS with depth writes."""
        self.otris, self.ofront = self.triangles(self.opaque)
        self.best_t, best_z = _rasterize(self.otris, self.W, self.H, self.subpixel_bits)
        pix = np.flatnonzero(self.best_t >= 0)
        if len(pix):
            self.depth[pix] = best_z[pix]
            self.record(pix, *self.fragment_colours(self.otris, self.ofront, self.best_t[pix], pix))

    def stored(self, buf: _F) -> _F:
        """What the target holds after a write: 8-bit codes (u1), float16 (f2), float32-as-is (f4)."""
        return pixel_format(self.dtype).store(buf)

    def blend_pass(self, buf: _F, dbuf: _F, offset: tuple[float, float], lay: list | None) -> NDArray[np.bool_]:
        """Blend every blended draw onto ``buf`` at the sample point ``offset`` (fragments shaded at
        the pixel centre), depth-tested against ``dbuf`` without writes; ``lay``: record layers.
        Returns the pixels some fragment blended onto."""
        touched = np.zeros(self.npx, dtype=bool)
        for i in self.blended:
            tris, front = self.triangles([i])
            frags = [(t, p, z) for t, p, z in _fragments(tris, self.W, self.H, self.subpixel_bits, offset=offset)]
            if not frags:
                continue
            t = np.concatenate([f[0] for f in frags])
            p = np.concatenate([f[1] for f in frags])
            z = np.concatenate([f[2] for f in frags])
            ok = z < dbuf[p]
            t, p = t[ok], p[ok]
            if not len(t):
                continue
            touched[p] = True
            t, p = self._fragment_order(i, tris, t, p)
            self._blend_fragments(buf, i, tris, front, t, p, lay)
        return touched

    def _fragment_order(self, i: int, tris: _Tris, t: NDArray[np.int64], p: NDArray[np.int64]):
        """A blended draw's fragments per pixel, in the order its triangles are drawn."""
        pd = self.planned[i]
        if getattr(pd.prepared, "depth_sort", "object") == "triangles":
            # the draw's triangles back to front: each fragment ranked by its triangle's place
            n = len(self.draws[i].tri)
            rank = np.empty(n, dtype=np.int64)
            rank[pd.triangle_order()] = np.arange(n)
            srt = np.lexsort((t, rank[tris.src[t] - self.offs[i]], p))
        else:
            srt = np.lexsort((t, p))                            # per pixel, in triangle order
        return t[srt], p[srt]

    def _blend_fragments(self, buf: _F, i: int, tris: _Tris, front: NDArray[np.bool_], t: NDArray[np.int64],
                         p: NDArray[np.int64], lay: list | None) -> None:
        c, nn, P, B, g, d_of = self.fragment_colours(tris, front, t, p)
        start = np.ones(len(p), dtype=bool)
        start[1:] = p[1:] != p[:-1]
        first = np.flatnonzero(start)
        rank = np.arange(len(p)) - np.repeat(first, np.diff(np.append(first, len(p))))
        mode = self.planned[i].blend
        for r_ in range(int(rank.max()) + 1):
            s_ = rank == r_
            ps = p[s_]
            buf[ps] = blend_over(buf[ps], c[s_], mode, self.dtype)
            if lay is not None:
                self.record(ps, buf[ps], nn[s_], P[s_], B[s_], g[s_], d_of[s_])
                col = np.full((self.npx, 1), -1, dtype=np.int64)
                col[ps, 0] = g[s_]
                lay.append(col)

    def blended_pass(self) -> NDArray[np.int64]:
        """2. The blended draws, back to front; every fragment that passes the depth test against the
        opaque depth (no depth writes) blends, in triangle order, onto what the target holds.
        Returns the fragment layers."""
        self.rgba = self.stored(self.rgba)
        lay = [np.where(self.best_t >= 0, self.tri_id, -1)[:, None]]
        self.blend_pass(self.rgba, self.depth, (0.5, 0.5), lay)
        layers = np.concatenate(lay, axis=1)
        keep = np.any(layers >= 0, axis=0)
        keep[0] = True
        return layers[:, keep]

    def multisample(self) -> _F:
        """3. Multisampling: each sample its own coverage, depth test and blending, the fragments
        shaded at the pixel centre, stored as the target stores them; the resolve averages them
        (into ``rgba``).  Returns the covered fraction per pixel."""
        fmt, npx = pixel_format(self.dtype), self.npx
        acc = np.zeros((npx, 4))
        hits = np.zeros(npx)
        for offset in self.driver.msaa4_positions:
            st, sz = _rasterize(self.otris, self.W, self.H, self.subpixel_bits, offset=offset)
            col = np.broadcast_to(self.clear, (npx, 4)).copy()
            sd = np.ones(npx)
            sp = np.flatnonzero(st >= 0)
            if len(sp):
                col[sp] = self.fragment_colours(self.otris, self.ofront, st[sp], sp)[0]
                sd[sp] = sz[sp]
            col = self.stored(col)
            covered = st >= 0
            if self.blended:
                covered |= self.blend_pass(col, sd, offset, None)
            acc += fmt.sample_value(col)     # bytes: exact integer codes
            hits += covered
        self.rgba = fmt.resolve(acc / 4.0)
        return hits / 4.0

    def frame(self, layers: NDArray[np.int64] | None, fraction: _F | None) -> ReferenceFrame:
        W, H = self.W, self.H

        def img(a: NDArray, ch: int | None = None) -> NDArray:
            a = a.reshape(H, W) if ch is None else a.reshape(H, W, ch)
            return np.ascontiguousarray(a)   # framebuffer rows are already top-left origin

        depth = 1.0 - self.depth if self.plan.reversed_z else self.depth
        return ReferenceFrame(img(self.rgba, 4), img(depth), img(self.tri_id >= 0), img(self.tri_id),
                              img(self.draw_id), img(self.normals, 3), img(self.position, 3), img(self.lin),
                              self.dtype, img(self.bary, 3), None if fraction is None else img(fraction),
                              None if layers is None else img(layers, layers.shape[1]), driver=self.driver)


def _interp(vals: _F, idx: NDArray[np.int64], B: _F) -> _F:
    return np.einsum("nj,njc->nc", B, vals[idx])


def _pick(front: NDArray[np.bool_], a: _F, b: _F | None) -> _F:
    """gl_FrontFacing ? a : b (b None: one-sided, a everywhere)."""
    if b is None:
        return a
    return np.where(front[:, None], a, b)


def _shade_pixels(d: _DrawData, lt: NDArray[np.int64], idx: NDArray[np.int64], B: _F,
                  target: TargetFormat, front: NDArray[np.bool_] | None = None,
                  texture_filter_bits: int | None = TEXTURE_FILTER_BITS,
                  quad_B: _F | None = None, driver: DriverModel = LLVMPIPE) -> tuple[_F, _F, _F]:
    """Fragment stage for one draw's pixels: (rgba (n, 4), normal (n, 3), view position (n, 3)).

    ``front``: gl_FrontFacing per pixel (None: all front).  ``quad_B`` (n, 3, 3): the
    barycentrics at the pixel's quad origin and its right and lower neighbours (for the
    texture derivatives of a mipmapped texture).
    """
    defs = d.defines
    e = d.effect
    n = len(lt)
    if front is None:
        front = np.ones(n, dtype=bool)
    two = bool(defs["TWO_SIDED"])
    P = _interp(d.P, idx, B)
    if d.normal_view is not None:
        N = safe_normalize(_interp(d.normal_view, idx, B))
    elif d.face_normal_view is not None:
        N = d.face_normal_view[lt]
    else:
        N = np.zeros_like(P)
    spec = None
    if defs["FLAT_SHADING"]:
        # _prepare_draw fills flat_rgba for every FLAT_SHADING draw
        c = _pick(front, cast(_F, d.flat_rgba)[lt], None if d.flat_rgba_back is None else d.flat_rgba_back[lt])
        if d.flat_spec is not None:
            spec = _pick(front, d.flat_spec[lt], None if d.flat_spec_back is None else d.flat_spec_back[lt])
    elif defs["LIGHTING_ENABLED"] and defs["PER_PIXEL_LIGHTING"]:
        vc = _interp(d.colors, idx, B) if d.colors is not None else None
        mode = int(defs["VERTEX_COLOR_ENABLED"])
        state = cast(LightingState, d.lighting)
        sep = _separate_specular(defs)

        def lit(N_: _F, m: ShadeMaterial) -> tuple[_F, _F | None]:
            if sep:
                rgb, sp = shade_parts(P, N_, m, state)
            else:
                rgb, sp = shade(P, N_, m, state), None
            alpha = np.broadcast_to(np.asarray(m.alpha, dtype=np.float64), (n, 1))
            return np.concatenate([rgb, alpha], axis=1), sp

        c, spec = lit(N, material_with_color(effect_material(e), vc, mode))
        if two and not front.all():
            # gl_FrontFacing false: -N and back_material (both sides lit, one picked)
            cb, spb = lit(-N, material_with_color(effect_material(e, back=True), vc, mode))
            c = _pick(front, c, cb)
            spec = None if spec is None else _pick(front, spec, spb)
            N = np.where(front[:, None], N, -N)
    else:
        c = _interp(cast(_F, d.vertex_rgba), idx, B)  # set for every per-vertex-lit or unlit draw
        if d.vertex_rgba_back is not None:
            c = _pick(front, c, _interp(d.vertex_rgba_back, idx, B))
        if d.vertex_spec is not None:
            spec = _interp(d.vertex_spec, idx, B)
            if d.vertex_spec_back is not None:
                spec = _pick(front, spec, _interp(d.vertex_spec_back, idx, B))
    if defs["TEXTURE_ENABLED"]:
        tc = cast(_F, d.texcoords)
        if e.texture.mipmaps:
            assert quad_B is not None, "fragment_colours passes quad barycentrics for mipmapped draws"
            q = [_interp(tc, idx, quad_B[:, k]) for k in range(3)]
            texel = sample_texture_mipmapped(e.texture, _interp(tc, idx, B), q[1] - q[0], q[2] - q[0],
                                             texture_filter_bits, fast_lod_log2=driver.fast_lod_log2,
                                             level_mix_bits=driver.level_mix_bits)
        else:
            texel = sample_texture(e.texture, _interp(tc, idx, B), texture_filter_bits)
        if defs.get("TEXTURE_PREMULTIPLIED"):
            texel = unpremultiply(texel)
        c = c * texel
    if spec is not None:
        c = c.copy()
        c[:, :3] = c[:, :3] + spec
    c = _fragment_tail(c, -P[:, 2:3], e, defs)
    return c, N, P


def _fragment_tail(c: _F, z: _F, e: BasicEffect, defs: dict) -> _F:
    """basic_effect.frag after texturing: fog on the view depth, the half-float saturation,
    the sRGB encode (rgb = encode(clamp(rgb)), alpha clamped, never encoded), then the
    premultiplication (rgb *= alpha) -- in this order."""
    mode = int(defs["FOG_MODE"])
    if mode:
        c = c.copy()
        c[:, :3] = apply_fog(c[:, :3], z, mode, e.fog_color, e.fog_start, e.fog_end, e.fog_density)
    if defs["HALF_FLOAT_OUTPUT"]:
        c = np.clip(c, -HALF_MAX, HALF_MAX)
    if defs.get("SRGB_OUTPUT"):
        from .colorspace import linear_to_srgb

        c = np.concatenate([linear_to_srgb(np.clip(c[:, :3], 0.0, 1.0)), np.clip(c[:, 3:4], 0.0, 1.0)], axis=1)
    if defs.get("PREMULTIPLY_ALPHA"):
        c = np.concatenate([c[:, :3] * c[:, 3:4], c[:, 3:4]], axis=1)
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
        # each kind's fields are set (by the analytic_* constructors): the casts below only say so
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            if self.kind == "ellipsoid":
                q = (o - self.center) / cast(_F, self.radii)
                e = d / cast(_F, self.radii)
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
                nrm = (hit - self.center) / (cast(_F, self.radii) * cast(_F, self.radii))
                return t, nrm
            if self.kind == "plane":
                nn = cast(_F, self.normal)
                den = d @ nn
                t = ((self.center - o) @ nn) / den
                ok = np.isfinite(t) & (t >= t_min) & (t <= t_max)
                if self.half_extents is not None:
                    hit = o + np.where(ok, t, 0.0)[:, None] * d
                    rel = hit - self.center
                    ok &= (np.abs(rel @ cast(_F, self.u_axis)) <= self.half_extents[0])
                    ok &= (np.abs(rel @ cast(_F, self.v_axis)) <= self.half_extents[1])
                return np.where(ok, t, np.inf), np.broadcast_to(nn, (n, 3)).copy()
            if self.kind == "box":
                lo = self.center - cast(_F, self.half_extents)
                hi = self.center + cast(_F, self.half_extents)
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
          target: TargetFormat, clear: _F, dtype: str, view: _F | None = None,
          projection: _F | None = None) -> dict[str, _F]:
    """Ray-cast the surfaces at window points (sx, sy); ``view`` / ``projection``: the frame's
    camera (None: each effect's own)."""
    n = len(sx)
    best_z = np.full(n, np.inf)
    out = {"rgba": np.broadcast_to(clear, (n, 4)).copy(), "depth": np.ones(n), "id": np.full(n, -1, np.int64),
           "normal": np.zeros((n, 3)), "P": np.full((n, 3), np.nan)}
    for k, (surf, e) in enumerate(pairs):
        defs = e.defines(target)
        e_view = np.asarray(e.view if view is None else view, dtype=np.float64)
        wv = np.asarray(e.world, dtype=np.float64) @ e_view
        proj = np.asarray(e.projection if projection is None else projection, dtype=np.float64)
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
            state = e.view_lighting(target, e_view)
            rgb = shade(Pw, N, m, state)
            c = np.concatenate([rgb, np.full((len(Pw), 1), m.alpha)], axis=1)
            if defs["TWO_SIDED"]:
                # a back face (its normal along the ray) is lit with -N and the back material
                back = np.einsum("nc,nc->n", N, d_v[win]) > 0.0
                if back.any():
                    mb = effect_material(e, back=True)
                    N[back] = -N[back]
                    c[back] = np.concatenate([shade(Pw[back], N[back], mb, state),
                                              np.full((int(back.sum()), 1), mb.alpha)], axis=1)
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
    colours (the material is used as is).  ``two_sided``: a hit whose exact
    normal points along the ray (a back face) is lit with the flipped normal
    and the back material, as the GPU does; culling, textures and blending are
    not modelled here (:func:`render_reference` has them, on meshes).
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
    view, proj, _ = camera_matrices(camera, (W, H), None, REFERENCE)
    clear = output_clamp(np.asarray(encode_clear(clear_color), dtype=np.float64), dtype)
    target = TargetFormat(dtype, bool(hdr))
    jy, jx = np.divmod(np.arange(W * H), W)
    c = _cast(pairs, W, H, jx + 0.5, jy + 0.5, target, clear, dtype, view, proj)
    frac = None
    rgba = c["rgba"]
    if ss > 1:
        acc = np.zeros((W * H, 4))
        hits = np.zeros(W * H)
        for a in range(ss):
            for b in range(ss):
                s_ = _cast(pairs, W, H, jx + (b + 0.5) / ss, jy + (a + 0.5) / ss, target, clear, dtype, view, proj)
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
