"""Per-draw preparation and per-fragment shading of the reference.

Vertex lighting, the fragment colour of every shading mode and the fragment tail (fog, clamps, sRGB,
premultiplication).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeAlias, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..effects import BasicEffect, TargetFormat
from ..formats import HALF_MAX
from ..lights import LightingState
from ..mesh import Mesh
from ..plan import PlannedDraw
from .drivers import LLVMPIPE, DriverModel
from .lighting import (
    ShadeMaterial,
    a3,
    apply_fog,
    effect_material,
    material_with_color,
    safe_normalize,
    shade,
    shade_parts,
)
from .textures import TEXTURE_FILTER_BITS, sample_texture, sample_texture_mipmapped, unpremultiply

_F: TypeAlias = NDArray[np.float64]


def _unit_rows_f64(n: ArrayLike) -> _F:
    """Normalise rows in float64, robust to tiny/huge rows, zero rows stay zero (as the renderer's upload)."""
    return safe_normalize(np.asarray(n, dtype=np.float64))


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


def prepare_draw(pd: PlannedDraw, lighting: LightingState | None = None) -> _DrawData:
    """One planned draw's vertex stage in float64 (the plan checked the mesh against the variant).

    ``lighting``: the draw's LightingState with its shadow hooks (None: the plan's own).
    """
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
                  lighting=p.lighting if lighting is None else lighting)
    # mesh.has_colors / has_texcoords say these are not None
    vc = cast("NDArray[np.float32]", mesh.colors).astype(np.float64) if (vc_mode and mesh.has_colors) else None
    d.colors = vc
    if defs["TEXTURE_ENABLED"]:
        d.texcoords = cast("NDArray[np.float32]", mesh.texcoords).astype(np.float64)
    mat = effect.material
    if not lit:
        # XNA: unlit colour = (diffuse + emissive) * vertex colour
        base = np.append(a3(mat.diffuse_color) + a3(mat.emissive_color), float(mat.alpha))
        vr = np.broadcast_to(base, (len(pos), 4)).copy()
        if vc is not None:
            vr = vr * vc
        d.vertex_rgba = vr
        if flat:
            d.flat_rgba = vr[d.tri[:, 0]] if len(d.tri) else np.zeros((0, 4))
        return d
    nmat = cast(_F, p.normal_matrix)   # lit: prepare checked that world_view inverts
    state = cast(LightingState, d.lighting)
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
    n_unit = _unit_rows_f64(cast(_F, mesh.normals))  # lit, not flat: prepare_draw checked has_normals
    d.normal_view = n_unit @ nmat
    if not defs["PER_PIXEL_LIGHTING"]:
        N = safe_normalize(d.normal_view)
        d.vertex_rgba, d.vertex_spec = _lit_vertex(d.P, N, material_with_color(m, vc, vc_mode), state, sep,
                                                   clamp, len(pos))
        if two:
            d.vertex_rgba_back, d.vertex_spec_back = _lit_vertex(d.P, -N, material_with_color(mb, vc, vc_mode),
                                                                 state, sep, clamp, len(pos))
    return d



def vertex_shadow_lookups(d: _DrawData) -> tuple[_F, _F, NDArray[np.int64]]:
    """Where a per-vertex-lit draw's lighting (and so its shadow lookup) is evaluated.

    ``(points, normals, triangles)``: the view-space points and unit normals that
    :func:`prepare_draw` lit (Gouraud: every vertex; flat: each triangle's first vertex with its
    face normal; two-sided: each again with the normal negated) and, per triangle, the indices
    of the lookups its colour depends on.
    """
    T = len(d.tri)
    if d.face_normal_view is not None:
        P, N, tri = d.P[d.tri[:, 0]], d.face_normal_view, np.arange(T, dtype=np.int64)[:, None]
    else:
        P, N, tri = d.P, safe_normalize(cast(_F, d.normal_view)), d.tri
    if d.defines["TWO_SIDED"]:
        P, N, tri = np.concatenate([P, P]), np.concatenate([N, -N]), np.concatenate([tri, tri + len(N)], axis=1)
    return P, N, tri


def _interp(vals: _F, idx: NDArray[np.int64], B: _F) -> _F:
    return np.einsum("nj,njc->nc", B, vals[idx])


def _pick(front: NDArray[np.bool_], a: _F, b: _F | None) -> _F:
    """gl_FrontFacing ? a : b (b None: one-sided, a everywhere)."""
    if b is None:
        return a
    return np.where(front[:, None], a, b)


def shade_pixels(d: _DrawData, lt: NDArray[np.int64], idx: NDArray[np.int64], B: _F,
                  target: TargetFormat, front: NDArray[np.bool_] | None = None,
                  texture_filter_bits: int | None = TEXTURE_FILTER_BITS,
                  quad_B: _F | None = None, driver: DriverModel = LLVMPIPE) -> tuple[_F, _F, _F, _F]:
    """Fragment stage for one draw's pixels: (rgba (n, 4), normal (n, 3), view position (n, 3), alpha (n,)).

    ``alpha`` is what the alpha test compares (ALPHA_TEST, :mod:`shadelab.alpha_test`): the
    fragment's alpha after the texture, before the tail (fog, clamps, premultiplication).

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
        # prepare_draw fills flat_rgba for every FLAT_SHADING draw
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
    alpha = c[:, 3].copy()
    c = fragment_tail(c, -P[:, 2:3], e, defs)
    return c, N, P, alpha


def fragment_tail(c: _F, z: _F, e: BasicEffect, defs: dict) -> _F:
    """The tail of basic_effect.frag after texturing, in this order.

    Fog on the view depth, the half-float saturation, the sRGB encode (rgb = encode(clamp(rgb)),
    alpha clamped, never encoded), then the premultiplication (rgb *= alpha).
    """
    mode = int(defs["FOG_MODE"])
    if mode:
        c = c.copy()
        c[:, :3] = apply_fog(c[:, :3], z, mode, e.fog_color, e.fog_start, e.fog_end, e.fog_density)
    if defs["HALF_FLOAT_OUTPUT"]:
        c = np.clip(c, -HALF_MAX, HALF_MAX)
    if defs.get("SRGB_OUTPUT"):
        from ..colorspace import linear_to_srgb

        c = np.concatenate([linear_to_srgb(np.clip(c[:, :3], 0.0, 1.0)), np.clip(c[:, 3:4], 0.0, 1.0)], axis=1)
    if defs.get("PREMULTIPLY_ALPHA"):
        c = np.concatenate([c[:, :3] * c[:, 3:4], c[:, 3:4]], axis=1)
    return c


