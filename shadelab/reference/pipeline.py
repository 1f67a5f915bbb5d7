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
to the implementation is the ``driver`` model, :mod:`shadelab.reference.drivers`)::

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
    alpha test  alpha_cutoff: a fragment whose alpha (after the texture) is below it is
                discarded before the depth test writes (each MSAA sample with it)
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

from dataclasses import replace
from typing import Any, Sequence, TypeAlias

import numpy as np
from numpy.typing import NDArray

from ..alpha_test import ALPHA_EQUAL, ALPHA_KNIFE
from ..camera import Camera
from ..effects import BasicEffect, TargetFormat
from ..errors import InvalidArgumentError
from ..formats import pixel_format
from ..mesh import Mesh
from ..plan import REFERENCE, FramePlan, pair_draws, plan_frame
from .drivers import LLVMPIPE, DriverModel, as_driver
from .output import ReferenceFrame, blend_over, output_clamp
from .raster import Tris, check_common, fragments, rasterize, screen_bary, setup_triangles, subset, window_area
from .shading import prepare_draw, shade_pixels, vertex_shadow_lookups
from .shadowmap import VertexLookups, check_shadows, shadow_knife_edges, shadow_lighting

__all__ = ["render_reference", "MSAA4_POSITIONS"]

_F: TypeAlias = NDArray[np.float64]


#: llvmpipe's 4x MSAA sample points within a pixel, (column, row) from its top-left corner
#: (measured: the standard 4x pattern).
MSAA4_POSITIONS = LLVMPIPE.msaa4_positions

#: ``subpixel_bits`` / ``texture_filter_bits`` not given: the driver model's.
_FROM_DRIVER: Any = object()


def render_reference(mesh: Mesh | Sequence[tuple[Mesh, BasicEffect]], effect: BasicEffect | None = None,
                     size: tuple[int, int] | None = None, *, camera: Camera | None = None,
                     clear_color: Any = (0.0, 0.0, 0.0, 0.0), dtype: str = "f4", hdr: bool = False,
                     subpixel_bits: Any = _FROM_DRIVER, srgb: bool = False,
                     texture_filter_bits: Any = _FROM_DRIVER, samples: int = 0,
                     reversed_z: bool | None = None, driver: Any = None, lights: Any = None,
                     shadows: str = "map") -> ReferenceFrame:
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
        ``rgba`` is the resolve and ``coverage_fraction`` the covered share; ``depth`` is
        that of SAMPLE 0 (the driver's first sample point), and so are coverage, ids, normals,
        position, linear depth and barycentrics (what covers sample 0, shaded at the centre),
        as the renderer resolves its output buffers (docs/SCENES.md) and llvmpipe its depth.
        Blended draws blend per sample, onto each sample's stored value.
    reversed_z : bool, optional
        The renderer's reversed-Z mode (clip control 0..1, depth cleared to 0, test
        GREATER; ``depth`` is then z_ndc).  Default: the camera's ``reversed_z``.
    driver : DriverModel, GL_RENDERER string or object with ``.renderer``, optional
        The GL implementation modelled (:mod:`shadelab.reference.drivers`): subpixel snapping, the
        unorm8 texture filter, the MSAA sample points, the level-of-detail log2 and level mix,
        x/y clipping.  A string or ``renderer.info`` is matched by
        :func:`~shadelab.reference.drivers.detect_driver` (llvmpipe, else the generic model, which
        comparisons hold with tolerances: docs/HARD_CASES.md).  Default: the renderer of the
        last GL context created in this process, or llvmpipe.
    lights : sequence of Light, optional
        Scene lights for every lit draw, after each effect's own (as :meth:`Renderer.render`'s:
        the same plan, so the same lights in the same slots).
    shadows : str, optional
        The visibility of shadow-casting lights (:mod:`shadelab.reference.shadowmap`): ``"map"``
        (default) models the GPU's shadow maps (``shadow_knife`` then flags the pixels whose
        lookup is at a knife edge), ``"none"`` ignores them, and a registered model such as
        ``"exact"`` (the ray-cast shadow) replaces them.

    Returns
    -------
    ReferenceFrame
        ``driver`` is the model used.

    Raises
    ------
    InvalidArgumentError
        When a mesh, effect, ``size``, ``dtype``, ``samples`` or a driver setting is not valid (before any work).
    """
    W, H = check_common(size, dtype)
    drv = as_driver(driver)
    if subpixel_bits is not _FROM_DRIVER or texture_filter_bits is not _FROM_DRIVER:
        drv = replace(drv, subpixel_bits=drv.subpixel_bits if subpixel_bits is _FROM_DRIVER else subpixel_bits,
                      texture_filter_bits=(drv.texture_filter_bits if texture_filter_bits is _FROM_DRIVER
                                           else texture_filter_bits))
    if not isinstance(srgb, (bool, np.bool_)):
        raise InvalidArgumentError(f"srgb: expected True or False, got {srgb!r}")
    if isinstance(samples, bool) or samples not in (0, 4):
        raise InvalidArgumentError(f"samples: expected 0 or 4 (llvmpipe's 4x pattern is modelled), got {samples!r}")
    check_shadows(shadows)
    target = TargetFormat(dtype, bool(hdr), bool(srgb))
    plan = plan_frame(pair_draws(mesh, effect, REFERENCE), camera, target, size=(W, H), clear_color=clear_color,
                      reversed_z=reversed_z, executor=REFERENCE, lights=lights)
    run = _ReferenceRun(plan, drv, shadows)
    run.opaque_pass()
    layers = run.blended_pass() if run.blended else None
    fraction = run.multisample() if samples else None
    return run.frame(layers, fraction)


class _ReferenceRun:
    """One plan executed in float64: the framebuffer arrays and the passes that fill them."""

    def __init__(self, plan: FramePlan, driver: DriverModel, shadows: str = "map") -> None:
        self.plan = plan
        self.W, self.H = plan.size
        self.dtype = plan.target.dtype
        self.driver = driver            # what GL leaves to the implementation (shadelab.reference.drivers)
        subpixel_bits = self.subpixel_bits = driver.subpixel_bits
        self.texture_filter_bits = driver.texture_filter_bits
        self.clear = output_clamp(np.asarray(plan.clear_color, dtype=np.float64), self.dtype)
        self.planned = plan.given
        self.shadows = shadows
        self.lightings = shadow_lighting(plan, driver, shadows)   # {} without shadow-casting lights
        self.draws = [prepare_draw(pd, self.lightings.get(pd.index)) for pd in self.planned]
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
        # the alpha test (shadelab.alpha_test): each draw's cutoff (None: no test), the knife-edge pixels
        self.cutoffs = [d.effect.alpha_cutoff if d.defines.get("ALPHA_TEST") else None for d in self.draws]
        self.alpha_knife = np.zeros(npx, dtype=bool)

    def triangles(self, ids: Sequence[int]) -> tuple[Tris, NDArray[np.bool_]]:
        """Clipped, culled window triangles of these draws (in this order), with their facing."""
        draws, offs = self.draws, self.offs
        vb = np.cumsum([0] + [len(draws[i].P) for i in ids])
        if ids and vb[-1] and sum(len(draws[i].tri) for i in ids):
            clip = np.concatenate([draws[i].clip for i in ids])
            tri = np.concatenate([draws[i].tri + vb[k] for k, i in enumerate(ids)])
            src = np.concatenate([offs[i] + np.arange(len(draws[i].tri), dtype=np.int64) for i in ids])
        else:
            clip, tri, src = np.zeros((0, 4)), np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
        tris = setup_triangles(clip, tri, src, self.W, self.H, self.plan.reversed_z, self.driver.clip_xy_at_viewport)
        d_of = np.searchsorted(offs, tris.src, side="right") - 1
        mirrored = np.array([d.mirrored for d in draws] + [False], dtype=bool)[d_of]
        front = (window_area(tris, self.subpixel_bits) < 0.0) != mirrored
        cull = np.array([d.effect.cull for d in draws] + ["none"])[d_of]
        keep = (cull == "none") | ((cull == "back") & front) | ((cull == "front") & ~front)
        return subset(tris, keep), front[keep]

    def fragment_colours(self, tris: Tris, front: NDArray[np.bool_], t: NDArray[np.int64], pix: NDArray[np.int64]):
        """Shade fragments (raster triangle t at framebuffer pixel pix): rgba, normal, P, barycentrics, ids."""
        return self._shade(tris, front, t, pix)[:6]

    def alpha_keep(self, tris: Tris, front: NDArray[np.bool_]):
        """``keep(t, pix)`` for :func:`rasterize`: False where the alpha test discards (None: no draw tests).

        The alpha is computed at the pixel centre (GL shades once per pixel, with or without MSAA, and
        a discard drops every sample); fragments within ALPHA_KNIFE of their cutoff mark ``alpha_knife``.
        """
        tested = np.array([c is not None for c in self.cutoffs] + [False])
        if not tested.any():
            return None
        cut = np.array([np.nan if c is None else c for c in self.cutoffs] + [np.nan])

        def keep(t: NDArray[np.int64], pix: NDArray[np.int64]) -> NDArray[np.bool_]:
            d_of = np.searchsorted(self.offs, tris.src[t], side="right") - 1
            out = np.ones(len(t), dtype=bool)
            sel = np.flatnonzero(tested[d_of])
            if len(sel):
                a = self._shade(tris, front, t[sel], pix[sel])[6]
                c = cut[d_of[sel]]
                out[sel] = ~(a < c - ALPHA_EQUAL)
                self.alpha_knife[pix[sel[np.abs(a - c) <= ALPHA_KNIFE]]] = True
            return out

        return keep

    def _shade(self, tris: Tris, front: NDArray[np.bool_], t: NDArray[np.int64], pix: NDArray[np.int64]):
        """:meth:`fragment_colours` and the alpha the alpha test compares."""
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
            lam = screen_bary(xs, a_u, x, y, Xs, a_s)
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
        c, nn, P, alpha = np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n)
        for di in np.unique(d_of):
            sel = d_of == di
            d = draws[di]
            lt = g[sel] - offs[di]
            c[sel], nn[sel], P[sel], alpha[sel] = shade_pixels(
                d, lt, d.tri[lt], B[sel], self.plan.target, front[t[sel]], self.texture_filter_bits,
                None if quad_B is None else quad_B[sel], self.driver)
        return output_clamp(c, self.dtype), nn, P, B, g, d_of, alpha

    def clear_fields(self) -> None:
        """Empty the per-pixel fields (ids -1, normals 0, position NaN, view depth inf)."""
        self.tri_id.fill(-1)
        self.draw_id.fill(-1)
        self.normals.fill(0.0)
        self.position.fill(np.nan)
        self.lin.fill(np.inf)
        self.bary.fill(0.0)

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
        self.okeep = self.alpha_keep(self.otris, self.ofront)
        self.best_t, best_z = rasterize(self.otris, self.W, self.H, self.subpixel_bits, keep=self.okeep)
        pix = np.flatnonzero(self.best_t >= 0)
        if len(pix):
            self.depth[pix] = best_z[pix]
            self.record(pix, *self.fragment_colours(self.otris, self.ofront, self.best_t[pix], pix))

    def stored(self, buf: _F) -> _F:
        """What the target holds after a write: 8-bit codes (u1), float16 (f2), float32-as-is (f4)."""
        return pixel_format(self.dtype).store(buf)

    def blend_pass(self, buf: _F, dbuf: _F, offset: tuple[float, float], lay: list | None,
                   record: bool = False) -> NDArray[np.bool_]:
        """Blend every blended draw onto ``buf`` at the sample point ``offset``.

        Fragments are shaded at the pixel centre, depth-tested against ``dbuf`` without writes;
        ``lay``: record layers (and the per-pixel fields); ``record``: record the per-pixel
        fields (the last fragment written).  Returns the pixels some fragment blended onto.
        """
        touched = np.zeros(self.npx, dtype=bool)
        for i in self.blended:
            tris, front = self.triangles([i])
            frags = [(t, p, z) for t, p, z in fragments(tris, self.W, self.H, self.subpixel_bits, offset=offset)]
            if not frags:
                continue
            t = np.concatenate([f[0] for f in frags])
            p = np.concatenate([f[1] for f in frags])
            z = np.concatenate([f[2] for f in frags])
            ok = z < dbuf[p]
            t, p = t[ok], p[ok]
            keep = self.alpha_keep(tris, front)
            if keep is not None and len(t):
                ok = keep(t, p)
                t, p = t[ok], p[ok]
            if not len(t):
                continue
            touched[p] = True
            t, p = self._fragment_order(i, tris, t, p)
            self._blend_fragments(buf, i, tris, front, t, p, lay, record)
        return touched

    def _fragment_order(self, i: int, tris: Tris, t: NDArray[np.int64], p: NDArray[np.int64]):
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

    def _blend_fragments(self, buf: _F, i: int, tris: Tris, front: NDArray[np.bool_], t: NDArray[np.int64],
                         p: NDArray[np.int64], lay: list | None, record: bool = False) -> None:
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
            if lay is not None or record:
                self.record(ps, buf[ps], nn[s_], P[s_], B[s_], g[s_], d_of[s_])
            if lay is not None:
                col = np.full((self.npx, 1), -1, dtype=np.int64)
                col[ps, 0] = g[s_]
                lay.append(col)

    def blended_pass(self) -> NDArray[np.int64]:
        """2. The blended draws, back to front.

        Every fragment that passes the depth test against the opaque depth (no depth writes) blends,
        in triangle order, onto what the target holds.  Returns the fragment layers.
        """
        self.rgba = self.stored(self.rgba)
        lay = [np.where(self.best_t >= 0, self.tri_id, -1)[:, None]]
        self.blend_pass(self.rgba, self.depth, (0.5, 0.5), lay)
        layers = np.concatenate(lay, axis=1)
        keep = np.any(layers >= 0, axis=0)
        keep[0] = True
        return layers[:, keep]

    def multisample(self) -> _F:
        """3. Multisampling: each sample its own coverage, depth test and blending.

        The fragments are shaded at the pixel centre, stored as the target stores them; the resolve
        averages them (into ``rgba``).  Returns the covered fraction per pixel.
        """
        fmt, npx = pixel_format(self.dtype), self.npx
        acc = np.zeros((npx, 4))
        hits = np.zeros(npx)
        for k, offset in enumerate(self.driver.msaa4_positions):
            st, sz = rasterize(self.otris, self.W, self.H, self.subpixel_bits, offset=offset, keep=self.okeep)
            col = np.broadcast_to(self.clear, (npx, 4)).copy()
            sd = np.ones(npx)
            sp = np.flatnonzero(st >= 0)
            if k == 0:
                # the per-pixel fields are those of sample 0, as the GPU's resolve of its output
                # buffers (shaders/output_resolve.frag): what covers sample 0, shaded at the centre
                self.clear_fields()
            if len(sp):
                shaded = self.fragment_colours(self.otris, self.ofront, st[sp], sp)
                col[sp] = shaded[0]
                sd[sp] = sz[sp]
                if k == 0:
                    self.record(sp, *shaded)
            if k == 0:
                self.depth = sd.copy()   # llvmpipe's depth resolve keeps sample 0 too (measured)
            col = self.stored(col)
            covered = st >= 0
            if self.blended:
                covered |= self.blend_pass(col, sd, offset, None, record=k == 0)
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
        knife = None
        if self.lightings and self.shadows == "map":
            per_pixel = {i: bool(d.defines["PER_PIXEL_LIGHTING"]) for i, d in enumerate(self.draws)}
            # per-vertex lighting looks its shadows up where it lights: a knife edge there flags its triangles
            vertex = {i: VertexLookups(*vertex_shadow_lookups(self.draws[i]), int(self.offs[i]))
                      for i in self.lightings if not per_pixel[i]}
            knife = img(shadow_knife_edges(self.position, self.normals, self.draw_id, self.lightings, per_pixel,
                                           self.tri_id, vertex))
        return ReferenceFrame(img(self.rgba, 4), img(depth), img(self.tri_id >= 0), img(self.tri_id),
                              img(self.draw_id), img(self.normals, 3), img(self.position, 3), img(self.lin),
                              self.dtype, img(self.bary, 3), None if fraction is None else img(fraction),
                              None if layers is None else img(layers, layers.shape[1]), driver=self.driver,
                              shadow_knife=knife,
                              alpha_knife=img(self.alpha_knife) if any(c is not None for c in self.cutoffs) else None,
                              object_ids=tuple(d.object_id for d in self.plan.given))


