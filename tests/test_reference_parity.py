"""GPU against the float64 reference for the features added after it: textures, separate
specular, two-sided lighting, face culling, alpha blending and sRGB output.

Same structure as ``tests/test_reference.py``: the GPU image and
:func:`shadelab.reference.render_reference` of the SAME scene; interior pixels
(covered, and whose 3x3 neighbourhood is one triangle -- with blending: one
sequence of blended triangles, ``ReferenceFrame.layers``) are held to float32
rounding, edge pixels to a 3x3 neighbourhood compare.

Tolerances (Mesa llvmpipe, measured, see docs/COLOR.md "The reference"):

* f4: ``max(2e-5, 1e-7 p) |ref| + 1e-6`` as in test_reference.py;
* u1: 1 LSB of ``floor(255 ref + 1/2)``;
* unorm8 bilinear textures: the reference filters in llvmpipe's 8-bit fixed
  point (weights rounded to 1/256 texel, integer lerps with rounding, an 8-bit
  result), which llvmpipe matches bit for bit, so the bounds above hold; only
  pixels whose texel-space coordinate (x 256) is within 0.05 of a rounding
  boundary are left out (float32 texcoords can round either way there).  Against
  float64 weights (``texture_filter_bits=None``) llvmpipe is off by up to 1.39
  codes of the texel range (bound: ``BILINEAR_IDEAL_LSB`` = 1.5);
* sRGB textures: llvmpipe decodes them with an approximation of the curve, up to
  1.19e-3 from the exact decode over all 256 codes (bound: ``SRGB_TEXEL_ATOL`` =
  1.5e-3 times the factor multiplying the texel);
* nearest filtering: pixels whose texel coordinate lies within 1e-3 texel of a
  texel boundary are left out (a knife edge: either texel is right);
* mipmaps: the chain and the per-quad level of detail are llvmpipe's (see
  ``shadelab.reference.sample_texture_mipmapped``); unorm8 bilinear knife edges
  are left out at every level, the margin halving with each level; sRGB levels
  are re-encoded by llvmpipe's approximate curves (``SRGB_MIP_ATOL``).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_reference import neighborhood_pass

import shadelab as s
from shadelab.reference import interior_mask, render_reference, to_uint8

pytestmark = pytest.mark.gl

F4_RTOL = 2e-5
F4_RTOL_PER_POWER = 1e-7
F4_ATOL = 1e-6
U1_LSB = 1
F2_RTOL = 2.0 ** -10            # llvmpipe stores float16 by truncation: 1 ulp (test_reference.py)
EDGE_ATOL = 1.0 / 64
SRGB_TEXEL_ATOL = 1.5e-3        # llvmpipe's sRGB texel decode: worst 1.19e-3 over all codes
BILINEAR_IDEAL_LSB = 1.5        # llvmpipe's 8-bit filter vs float64 weights: worst 1.39 codes
FLOAT_BILINEAR_ATOL = 1e-5      # float-path bilinear: frac(s) in float32, ~ulp(s) for s up to ~40 texels
NEAREST_MARGIN = 1e-3           # texels
FIXED_MARGIN = 0.05             # 1/256 texels, around the .5 rounding boundary
SIZE = (64, 64)


# ----------------------------------------------------------------------------- helpers

def signature_ids(ref) -> np.ndarray:
    """(H, W) ids equal exactly where the pixels saw the same sequence of triangles (-1: none)."""
    return ref.fragment_ids()


def compare(frame, ref, dtype: str, label: str, power: float = 0.0, extra_atol: float = 0.0,
            exclude: np.ndarray | None = None, blended: bool = False, min_interior: int = 50) -> dict:
    """Interior pixels within the tolerance, edges through the 3x3 neighbourhood (both ways)."""
    interior = interior_mask(signature_ids(ref)) & ref.coverage
    if not blended:
        gpu_cov = np.asarray(frame.depth) < 1.0
        interior &= gpu_cov
        mismatch = int((gpu_cov != ref.coverage).sum())
        assert mismatch <= max(2, int(0.005 * ref.coverage.sum())), f"{label}: coverage differs by {mismatch}"
    if exclude is not None:
        interior &= ~exclude
    if dtype == "u1":
        g = frame.rgba.astype(np.int64)
        r = to_uint8(ref.rgba).astype(np.int64)
        diff = np.abs(g - r)
        bad = np.any(diff > U1_LSB + extra_atol * 255, axis=-1) & interior
        stats = {"interior_max_lsb": int(diff[interior].max(initial=0))}
        ga, ra = g / 255.0, r / 255.0
    else:
        g = frame.rgba.astype(np.float64)
        diff = np.abs(g - ref.rgba)
        tol = max(F4_RTOL, F4_RTOL_PER_POWER * power) * np.abs(ref.rgba) + F4_ATOL + extra_atol
        if dtype == "f2":
            tol = tol + F2_RTOL * np.abs(ref.rgba)
        excess = diff / tol
        bad = np.any(excess > 1.0, axis=-1) & interior
        stats = {"interior_max_abs": float(diff[interior].max(initial=0.0)),
                 "interior_max_tol_ratio": float(excess[interior].max(initial=0.0))}
        ga, ra = g, ref.rgba
    stats["n_interior"] = int(interior.sum())
    print(label, stats)
    assert stats["n_interior"] >= min_interior, f"{label}: too few interior pixels ({stats['n_interior']})"
    assert not bad.any(), f"{label}: {int(bad.sum())} interior pixels beyond tolerance, {stats}"
    edge = ~interior & ~(exclude if exclude is not None else False)
    e1 = neighborhood_pass(ga, ra, EDGE_ATOL + extra_atol) | ~edge
    e2 = neighborhood_pass(ra, ga, EDGE_ATOL + extra_atol) | ~edge
    assert e1.all() and e2.all(), f"{label}: {int((~e1).sum() + (~e2).sum())} edge pixels fail the 3x3 compare"
    return stats


def ref_texcoords(ref, mesh: s.Mesh) -> tuple[np.ndarray, np.ndarray]:
    """(mask, uv) of the visible point's interpolated texcoord (single-mesh scenes), written out here."""
    tid = ref.triangle_id
    cov = tid >= 0
    idx = mesh.indices[tid[cov]]
    uv = np.einsum("nk,nkc->nc", ref.barycentrics[cov], mesh.texcoords.astype(np.float64)[idx])
    return cov, uv


def knife_edges(ref, mesh: s.Mesh, tex: s.Texture) -> np.ndarray:
    """Pixels where float32 texcoords may legitimately pick another texel (nearest) or weight (8-bit bilinear)."""
    cov, uv = ref_texcoords(ref, mesh)
    x = uv * np.array(tex.size, dtype=np.float64)
    if tex.filter == "nearest":
        f = x - np.floor(x)
        knife = np.any(np.minimum(f, 1.0 - f) < NEAREST_MARGIN, axis=1)
    elif tex.dtype == "u1" and not tex.srgb:
        # with mipmaps, at every level (which two a pixel reads depends on its quad), the margin
        # shrinking with the level as float32 texcoords' error does in its texels
        levels = int(np.log2(max(tex.size))) + 1 if tex.mipmaps else 1
        knife = np.zeros(len(uv), bool)
        for level in range(levels):
            y = (uv * np.maximum(np.array(tex.size) >> level, 1) - 0.5) * 256.0
            f = y - np.floor(y)
            knife |= np.any(np.abs(f - 0.5) < FIXED_MARGIN / 2 ** level, axis=1)
    else:
        knife = np.zeros(len(uv), bool)
    out = np.zeros(ref.triangle_id.shape, bool)
    out[cov] = knife
    return out


def random_texture(h=12, w=16, kind="u1", seed=5, **kw) -> s.Texture:
    rng = np.random.default_rng(seed)
    if kind == "f4":
        img = rng.uniform(0.05, 1.0, (h, w, 4)).astype(np.float32)
    else:
        img = rng.integers(0, 256, (h, w, 4), dtype=np.uint8)
    img[..., 3] = np.maximum(img[..., 3], 40 if kind != "f4" else 0.15)
    return s.Texture(img, srgb=(kind == "srgb"), **kw)


def tilted_plane(uv_scale=3.4, uv_offset=-1.2) -> s.Mesh:
    """A 2x2 plane (4x4 quads) whose texcoords run over [-1.2, 2.2]: three tiles, every wrap mode shows."""
    m = s.plane(2.0, 4)
    return m.with_texcoords(m.texcoords.astype(np.float64) * uv_scale + uv_offset)


TILT_CAM = s.Camera(eye=(0.5, -1.7, 2.1), target=(0.0, 0.1, 0.0))


def render_both(r, scene, effect, cam, dtype, srgb=False, clear=(0.1, 0.2, 0.3, 0.4), **kw):
    f = r.render(scene, effect, camera=cam, clear_color=clear, with_depth=True)
    ref = render_reference(scene, effect, SIZE, camera=cam, clear_color=clear, dtype=dtype, srgb=srgb, **kw)
    return f, ref


# ============================================================================= textures

@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("kind", ["u1", "f4", "srgb"])
@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror", ("mirror", "repeat")])
@pytest.mark.parametrize("filt", ["nearest", "linear"])
def test_texture_sampling(make_renderer, filt, wrap, kind, dtype):
    r = make_renderer(SIZE, dtype=dtype)
    tex = random_texture(kind=kind, filter=filt, wrap=wrap)
    m = tilted_plane()
    e = s.BasicEffect(texture_enabled=True, texture=tex, diffuse_color=(0.9, 1.0, 0.8), alpha=0.9)
    f, ref = render_both(r, m, e, TILT_CAM, dtype)
    knife = knife_edges(ref, m, tex)
    cov, uv = ref_texcoords(ref, m)
    assert uv.min() < -0.5 and uv.max() > 1.5          # several tiles: the wrap mode decides texels
    float_path = filt == "linear" and (kind != "u1" or "mirror" in tex.wrap)
    compare(f, ref, dtype, f"{filt}/{wrap}/{kind}/{dtype}", exclude=knife,
            extra_atol=(SRGB_TEXEL_ATOL if kind == "srgb" else 0.0) + (FLOAT_BILINEAR_ATOL if float_path else 0.0))


@pytest.mark.parametrize("wrap", ["repeat", "clamp"])
def test_bilinear_unorm8_fixed_point_is_measured(make_renderer, wrap):
    # llvmpipe filters unorm8 texels in 8-bit fixed point: against float64 weights it is off by
    # more than a rounding (so the reference models the fixed point), but by at most 1.5 codes.
    # (With GL_MIRRORED_REPEAT llvmpipe takes its float path: test_texture_sampling covers it.)
    r = make_renderer(SIZE, dtype="f4")
    tex = random_texture(kind="u1", filter="linear", wrap=wrap)
    m = tilted_plane()
    e = s.BasicEffect(texture_enabled=True, texture=tex)
    f = r.render(m, e, camera=TILT_CAM, with_depth=True)
    ideal = render_reference(m, e, SIZE, camera=TILT_CAM, texture_filter_bits=None)
    inner = interior_mask(ideal.triangle_id) & (np.asarray(f.depth) < 1.0)
    err = np.abs(f.rgba.astype(np.float64) - ideal.rgba)[inner] * 255.0
    print("bilinear unorm8 vs float64 weights: max", err.max(), "codes")
    assert 0.5 < err.max() <= BILINEAR_IDEAL_LSB


# ============================================================================= mipmaps

SRGB_MIP_ATOL = 0.011   # one sRGB code at full scale (the levels are re-encoded) + llvmpipe's decode


@pytest.mark.parametrize("kind", ["u1", "f4", "srgb"])
@pytest.mark.parametrize("size", [(16, 8), (13, 7), (37, 20)])
def test_mip_chain_is_what_glGenerateMipmap_builds(gl_context, size, kind):
    from shadelab.gl.uploads import upload_texture as _upload_texture
    from shadelab.reference import mip_chain

    tex = random_texture(size[1], size[0], kind=kind, seed=21, mipmaps=True)
    gpu = _upload_texture(gl_context.ctx, tex)
    chain = mip_chain(tex)
    assert [c.size for c in chain][:3] == [size, (size[0] // 2, size[1] // 2), (size[0] // 4, size[1] // 4)]
    assert chain[-1].size == (1, 1)
    for level, want in enumerate(chain[1:], start=1):
        dt = np.uint8 if tex.dtype == "u1" else np.float32
        # GL rows: bottom first
        got = np.frombuffer(gpu.read(level=level), dt).reshape(want.height, want.width, 4)[::-1]
        if kind == "srgb":
            # llvmpipe's approximate sRGB curves: a code per level at most, 2 after 5 levels
            assert np.abs(got.astype(int) - want.data.astype(int)).max() <= (1 if level < 4 else 2), level
        elif kind == "u1":
            assert np.array_equal(got, want.data), level
        else:
            np.testing.assert_allclose(got, want.data, rtol=0, atol=FLOAT_BILINEAR_ATOL)  # float32 weights
    gpu.release()


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("kind", ["u1", "f4", "srgb"])
@pytest.mark.parametrize("wrap", ["repeat", "mirror"])
@pytest.mark.parametrize("filt", ["nearest", "linear"])
@pytest.mark.parametrize("tiling", [6.0, 1.5])
def test_mipmapped_sampling(make_renderer, tiling, filt, wrap, kind, dtype):
    # a 32x32 texture over a plane seen at a slant, one level of detail per 2x2 quad from its
    # texcoord differences: tiled 6 times it is minified 1 to 4 levels deep everywhere; tiled
    # 1.5 times about half of it is magnified (level 0, the magnification filter), in front
    r = make_renderer(SIZE, dtype=dtype)
    tex = random_texture(32, 32, kind=kind, filter=filt, wrap=wrap, mipmaps=True)
    m = tilted_plane(tiling, -2.0 if tiling > 2 else 0.1)
    e = s.BasicEffect(texture_enabled=True, texture=tex, diffuse_color=(0.9, 1.0, 0.8), alpha=0.9)
    f, ref = render_both(r, m, e, TILT_CAM, dtype)
    flat = render_reference(m, s.BasicEffect(texture_enabled=True, texture=tex.with_sampler(mipmaps=False),
                                             diffuse_color=(0.9, 1.0, 0.8), alpha=0.9),
                            SIZE, camera=TILT_CAM, clear_color=(0.1, 0.2, 0.3, 0.4), dtype=dtype)
    same = np.all(flat.rgba == ref.rgba, axis=-1)[ref.coverage]
    assert not same.all() and np.abs(flat.rgba - ref.rgba)[ref.coverage].max() > 0.1   # other levels read
    assert same.any() == (tiling < 2), same.mean()               # magnified pixels read level 0 as without
    float_path = filt == "linear" and (kind != "u1" or wrap == "mirror")
    compare(f, ref, dtype, f"mip/{tiling}/{filt}/{wrap}/{kind}/{dtype}", exclude=knife_edges(ref, m, tex),
            extra_atol=(SRGB_MIP_ATOL if kind == "srgb" else 0.0) + (FLOAT_BILINEAR_ATOL if float_path else 0.0))


# ============================================================================= textured lighting

def lit_textured(shading: str, tex: s.Texture, **kw) -> s.BasicEffect:
    e = s.BasicEffect(lighting_enabled=True, shading=shading, texture_enabled=True, texture=tex,
                      diffuse_color=(0.9, 0.8, 0.7), emissive_color=(0.05, 0.02, 0.0), specular_power=12.0,
                      ambient_light_color=(0.35, 0.3, 0.3), **kw)
    e.directional_light0.direction = (-0.4, -0.5, -1.0)
    e.directional_light0.diffuse_color = (0.9, 0.9, 0.9)
    e.directional_light0.specular_color = (0.9, 0.8, 0.7)
    e.point_lights.append(s.PointLight(position=(1.2, 1.0, 1.8), diffuse_color=(0.6, 0.5, 0.4),
                                       specular_color=(0.7, 0.7, 0.7), attenuation=(0.6, 0.1, 0.05)))
    return e


SPHERE = s.uv_sphere(12, 24)
SPHERE_CAM = s.Camera(eye=(0.3, 0.6, 3.0))


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("kind", ["u1", "f4"])
def test_textured_lighting_separate_specular(make_renderer, shading, kind, dtype):
    r = make_renderer(SIZE, dtype=dtype)
    tex = random_texture(6, 8, kind=kind, seed=11, filter="linear")
    e = lit_textured(shading, tex, alpha=0.8)
    f, ref = render_both(r, SPHERE, e, SPHERE_CAM, dtype)
    if shading != "phong":
        # the scene saturates primary + specular at vertices: the separate clamps matter
        st = render_reference(SPHERE, lit_textured(shading, tex), SIZE, camera=SPHERE_CAM, hdr=True, dtype="f4")
        assert st.rgba[st.coverage][:, :3].max() > 1.05
    compare(f, ref, dtype, f"textured/{shading}/{kind}/{dtype}", power=12.0, exclude=knife_edges(ref, SPHERE, tex))


def test_textured_vertex_colours_fog_hdr(make_renderer):
    r = make_renderer(SIZE, dtype="f4", hdr=True)
    rng = np.random.default_rng(3)
    m = SPHERE.with_colors(np.c_[rng.uniform(0.3, 1.0, (SPHERE.n_vertices, 3)),
                                 rng.uniform(0.4, 1.0, SPHERE.n_vertices)])
    tex = random_texture(6, 8, kind="f4", seed=2, filter="linear", wrap="mirror")
    e = lit_textured("gouraud", tex, vertex_color_enabled=True, fog_enabled=True, fog_start=2.0, fog_end=4.0,
                     fog_color=(0.2, 0.3, 0.4))
    e.ambient_light_color = (1.2, 1.0, 1.0)                # beyond 1: hdr keeps it
    f = r.render(m, e, camera=SPHERE_CAM, with_depth=True)
    ref = render_reference(m, e, SIZE, camera=SPHERE_CAM, hdr=True)
    assert ref.rgba[ref.coverage][:, :3].max() > 1.0
    compare(f, ref, "f4", "textured/vc/fog/hdr", power=12.0)


# ============================================================================= two-sided, culling, mirrors

def bowl() -> s.Mesh:
    """An open sphere (the cap above y = 0.35 removed): seen from above, its inside shows back faces."""
    m = s.uv_sphere(8, 16)
    keep = ~np.all(m.positions[m.indices][:, :, 1] > 0.35, axis=1)
    return s.Mesh(m.positions, m.indices[keep], normals=m.normals, texcoords=m.texcoords)


BOWL = bowl()
BOWL_CAM = s.Camera(eye=(0.4, 1.5, 2.6), target=(0.0, -0.1, 0.0))
BACK = s.Material(diffuse_color=(0.2, 0.9, 0.3), emissive_color=(0.05, 0.0, 0.1), specular_color=(0.3, 0.3, 0.9),
                  specular_power=6.0, alpha=0.7)


def sided(shading: str, **kw) -> s.BasicEffect:
    e = s.BasicEffect(lighting_enabled=True, shading=shading, diffuse_color=(0.9, 0.5, 0.2),
                      ambient_light_color=(0.15, 0.15, 0.15), specular_power=10.0, **kw)
    e.directional_light0.direction = (0.3, -1.0, -0.4)
    e.directional_light0.specular_color = (0.8, 0.8, 0.8)
    e.point_lights.append(s.PointLight(position=(-0.3, 0.2, 0.2), attenuation=(0.5, 0.5, 0.5)))  # inside the bowl
    return e


def _facing_mix(ref, cam: s.Camera) -> tuple[int, int]:
    """(front, back) visible pixel counts of the bowl (a unit sphere part at the origin), by hand:
    the outward normal P - centre faces the eye where (P - centre).P < 0 (view space)."""
    cov = ref.coverage
    centre = (np.array([0.0, 0.0, 0.0, 1.0]) @ cam.view)[:3]
    P = ref.position[cov]
    facing = np.sum((P - centre) * P, axis=1) < 0
    return int(facing.sum()), int((~facing).sum())


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("two_sided", [False, True])
def test_two_sided_lighting(make_renderer, shading, two_sided, dtype):
    r = make_renderer(SIZE, dtype=dtype)
    e = sided(shading, two_sided=two_sided, back_material=BACK if two_sided else None)
    f, ref = render_both(r, BOWL, e, BOWL_CAM, dtype)
    n_front, n_back = _facing_mix(ref, BOWL_CAM)
    assert n_front > 200 and n_back > 200, (n_front, n_back)       # both sides really show
    # alpha: the back material's 0.7 exactly where back faces show
    if two_sided:
        assert np.isclose(ref.rgba[ref.coverage][:, 3], 0.7).sum() > 200
    compare(f, ref, dtype, f"two_sided={two_sided}/{shading}/{dtype}", power=10.0)


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("cull", ["back", "front"])
def test_culling(make_renderer, cull, dtype):
    r = make_renderer(SIZE, dtype=dtype)
    e = sided("phong", two_sided=True, back_material=BACK, cull=cull)
    f, ref = render_both(r, BOWL, e, BOWL_CAM, dtype)
    full = render_reference(BOWL, sided("phong", two_sided=True, back_material=BACK), SIZE, camera=BOWL_CAM)
    assert ref.coverage.sum() > 200
    assert (ref.triangle_id != full.triangle_id).sum() > 200          # culling changed what is seen
    alpha = ref.rgba[ref.coverage][:, 3]
    assert np.all(np.isclose(alpha, 1.0 if cull == "back" else 0.7))   # only one side survives
    compare(f, ref, dtype, f"cull={cull}/{dtype}", power=10.0)


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_mirrored_world_two_sided_and_cull(make_renderer, shading, dtype):
    r = make_renderer(SIZE, dtype=dtype)
    for cull in ("none", "back"):
        e = sided(shading, two_sided=True, back_material=BACK, cull=cull)
        e.world = np.diag([-1.0, 1.0, 1.2, 1.0]) @ s.rotation_y(25.0)
        assert e.prepare().mirrored
        f, ref = render_both(r, BOWL, e, BOWL_CAM, dtype)
        compare(f, ref, dtype, f"mirrored/{shading}/cull={cull}/{dtype}", power=10.0)


def test_two_sided_textured_gouraud_back_specular(make_renderer):
    r = make_renderer(SIZE, dtype="f4")
    tex = random_texture(6, 8, kind="u1", seed=4, filter="nearest")
    e = sided("gouraud", two_sided=True, back_material=BACK, texture_enabled=True, texture=tex)
    f, ref = render_both(r, BOWL, e, BOWL_CAM, "f4")
    compare(f, ref, "f4", "two_sided/textured/gouraud", power=10.0, exclude=knife_edges(ref, BOWL, tex))


# ============================================================================= blending and draw order

def blend_scene(mode: str, texture: s.Texture | None = None):
    """An opaque floor, a blended uncullled sphere (both its sides blend, in triangle order), a blended
    textured plane in front and a blended vertex-alpha sphere behind, given in the wrong order."""
    floor = s.plane(3.0, 2)
    e_floor = s.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.6, 0.6, 0.5))
    e_floor.world = s.rotation_x(-70.0) @ s.translation((0.0, -0.6, -0.5))
    glass = s.uv_sphere(8, 16, radius=0.7)
    e_glass = s.BasicEffect(lighting_enabled=True, shading="gouraud", diffuse_color=(0.2, 0.5, 1.0), alpha=0.45,
                            blend=mode, two_sided=True)
    e_glass.world = s.translation((-0.2, 0.1, 0.0))
    pane = s.plane(1.2)
    tex = texture or random_texture(4, 4, kind="f4", seed=9, filter="linear", wrap="clamp")
    e_pane = s.BasicEffect(texture_enabled=True, texture=tex, diffuse_color=(1.0, 0.9, 0.8), alpha=0.8, blend=mode)
    e_pane.world = s.rotation_y(20.0) @ s.translation((0.35, -0.2, 0.9))
    rng = np.random.default_rng(8)
    back = s.uv_sphere(6, 12, radius=0.5)
    back = back.with_colors(np.c_[rng.uniform(0.2, 1, (back.n_vertices, 3)), rng.uniform(0.2, 0.9, back.n_vertices)])
    e_back = s.BasicEffect(vertex_color_enabled=True, blend=mode, cull="back")
    e_back.world = s.translation((0.5, 0.4, -1.2))
    return [(pane, e_pane), (glass, e_glass), (floor, e_floor), (back, e_back)], (pane, tex)


BLEND_CAM = s.Camera(eye=(0.2, 0.3, 3.4))


@pytest.mark.parametrize("dtype", ["f4", "f2", "u1"])
@pytest.mark.parametrize("mode", ["alpha", "premultiplied"])
def test_blending_order_and_over(make_renderer, mode, dtype):
    r = make_renderer(SIZE, dtype=dtype)
    pairs, (pane, tex) = blend_scene(mode)
    clear = (0.1, 0.2, 0.3, 0.4)
    f = r.render(pairs, camera=BLEND_CAM, clear_color=clear, with_depth=True)
    ref = render_reference(pairs, size=SIZE, camera=BLEND_CAM, clear_color=clear, dtype=dtype)
    assert ref.layers is not None and ref.layers.shape[2] >= 4       # up to 4 fragments on one pixel
    assert np.array_equal(np.asarray(f.depth) < 1.0, ref.depth < 1.0)   # only the opaque floor writes depth
    compare(f, ref, dtype, f"blend/{mode}/{dtype}", blended=True)


def test_blended_draws_sort_by_bounds_centre_not_given_order():
    # the reference's own order: the far sphere first whatever the given order (closed form)
    pairs, _ = blend_scene("alpha")
    from shadelab.reference import draw_order

    for p in pairs:
        p[1].view, p[1].projection = BLEND_CAM.view, BLEND_CAM.projection_for(1.0)
    assert draw_order(pairs) == [2, 3, 1, 0]


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("mode", ["alpha", "premultiplied"])
def test_texture_alpha_blending(make_renderer, mode, dtype):
    # texel alpha x material alpha, bilinear, blended over an opaque lit sphere
    r = make_renderer(SIZE, dtype=dtype)
    tex = random_texture(6, 6, kind="f4", seed=12, filter="linear", wrap="repeat")
    pane = tilted_plane(1.7, -0.3)
    e_pane = s.BasicEffect(texture_enabled=True, texture=tex, alpha=0.9, blend=mode)
    e_pane.world = s.translation((0.0, 0.0, 0.6))
    e_ball = s.BasicEffect(lighting_enabled=True, shading="phong")
    pairs = [(pane, e_pane), (SPHERE, e_ball)]
    f = r.render(pairs, camera=SPHERE_CAM, clear_color=(0.3, 0.1, 0.2, 0.6), with_depth=True)
    ref = render_reference(pairs, size=SIZE, camera=SPHERE_CAM, clear_color=(0.3, 0.1, 0.2, 0.6), dtype=dtype)
    compare(f, ref, dtype, f"texture-alpha/{mode}/{dtype}", power=16.0, blended=True)


# ============================================================================= sRGB output

@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_srgb_output(make_renderer, shading, dtype):
    r = make_renderer(SIZE, dtype=dtype, srgb=True)
    e = s.BasicEffect(lighting_enabled=True, shading=shading, diffuse_color=(0.8, 0.5, 0.3), alpha=0.75,
                      specular_power=24.0)
    e.enable_default_lighting()
    e.point_lights.append(s.PointLight(position=(1.5, 1.0, 2.0), diffuse_color=(0.9, 0.9, 1.4)))   # saturates
    f, ref = render_both(r, SPHERE, e, SPHERE_CAM, dtype, srgb=True, clear=(0.2, 0.01, 0.7, 0.5))
    lin = render_reference(SPHERE, e, SIZE, camera=SPHERE_CAM, clear_color=(0.2, 0.01, 0.7, 0.5))
    assert not np.allclose(lin.rgba, ref.rgba, atol=0.05)
    compare(f, ref, dtype, f"srgb/{shading}/{dtype}", power=24.0)


@pytest.mark.parametrize("dtype", ["f4", "u1"])
def test_srgb_premultiplied_blend_with_srgb_texture(make_renderer, dtype):
    # encode first, then premultiply (basic_effect.frag), blended on encoded values
    r = make_renderer(SIZE, dtype=dtype, srgb=True)
    tex = random_texture(6, 6, kind="srgb", seed=13, filter="linear", wrap="clamp")
    pane = tilted_plane(1.0, 0.0)
    e_pane = s.BasicEffect(texture_enabled=True, texture=tex, alpha=0.7, blend="premultiplied")
    e_pane.world = s.translation((0.0, 0.0, 0.6))
    e_ball = s.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.4, 0.8, 0.3))
    pairs = [(pane, e_pane), (SPHERE, e_ball)]
    clear = (0.3, 0.1, 0.2, 0.6)
    f = r.render(pairs, camera=SPHERE_CAM, clear_color=clear, with_depth=True)
    ref = render_reference(pairs, size=SIZE, camera=SPHERE_CAM, clear_color=clear, dtype=dtype, srgb=True)
    compare(f, ref, dtype, f"srgb/premultiplied/{dtype}", power=16.0, blended=True, extra_atol=SRGB_TEXEL_ATOL)


# ============================================================================= premultiplied texels

def premultiplied_texture(h=6, w=6, kind="f4", seed=14, **kw) -> s.Texture:
    """Random texels stored premultiplied (a*rgb, a), some fully transparent (rgb 0 there)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.2, 1.0, (h, w))
    a[rng.random((h, w)) < 0.2] = 0.0
    img = np.dstack([rng.uniform(0.05, 1.0, (h, w, 3)) * a[..., None], a])
    if kind == "u1":
        img = np.floor(img * 255.0 + 0.5).astype(np.uint8)
    return s.Texture(img.astype(np.float32) if kind == "f4" else img, premultiplied=True, **kw)


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("mode", ["alpha", "premultiplied"])
def test_premultiplied_texels_lit_and_blended(make_renderer, mode, dtype):
    # filtered premultiplied, made straight, lit with separate specular, blended over a lit sphere
    r = make_renderer(SIZE, dtype=dtype)
    tex = premultiplied_texture(kind="f4", filter="linear", wrap="repeat")
    pane = tilted_plane(1.7, -0.3)
    e_pane = lit_textured("phong", tex, alpha=0.9, blend=mode)
    e_pane.world = s.translation((0.0, 0.0, 0.6))
    assert e_pane.defines()["TEXTURE_PREMULTIPLIED"] == 1
    e_ball = s.BasicEffect(lighting_enabled=True, shading="phong")
    pairs = [(pane, e_pane), (SPHERE, e_ball)]
    clear = (0.3, 0.1, 0.2, 0.6)
    f = r.render(pairs, camera=SPHERE_CAM, clear_color=clear, with_depth=True)
    ref = render_reference(pairs, size=SIZE, camera=SPHERE_CAM, clear_color=clear, dtype=dtype)
    compare(f, ref, dtype, f"premultiplied-texels/{mode}/{dtype}", power=12.0, blended=True)


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("mode", ["opaque", "alpha", "premultiplied"])
def test_premultiplied_unorm8_texels(make_renderer, mode, dtype):
    # bytes: llvmpipe's 8-bit bilinear result, then the division by alpha, as the reference does
    r = make_renderer(SIZE, dtype=dtype)
    tex = premultiplied_texture(8, 8, kind="u1", seed=15, filter="linear", wrap="repeat")
    m = tilted_plane()
    e = s.BasicEffect(texture_enabled=True, texture=tex, diffuse_color=(0.9, 1.0, 0.8), alpha=0.9, blend=mode)
    f, ref = render_both(r, m, e, TILT_CAM, dtype)
    compare(f, ref, dtype, f"premultiplied-u1/{mode}/{dtype}", exclude=knife_edges(ref, m, tex),
            blended=mode != "opaque")


# ============================================================================= per-triangle depth sort

def two_panes() -> s.Mesh:
    """One mesh of two parallel quads facing +Z: the NEAR one (z = 0.5, red) first in index order."""
    q = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
    pos = np.r_[np.c_[q * 0.6, np.full(4, 0.5)], np.c_[q, np.full(4, -0.5)]]
    col = np.r_[np.tile([1.0, 0.0, 0.0, 0.5], (4, 1)), np.tile([0.0, 0.0, 1.0, 0.5], (4, 1))]
    return s.Mesh(pos, [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]], colors=col)


@pytest.mark.parametrize("mode", ["alpha", "premultiplied"])
def test_depth_sort_triangles_blends_a_self_overlapping_mesh_far_to_near(make_renderer, mode):
    # closed form at the centre pixel over a black clear (alpha 0): far blue then near red is
    # red*0.5 + (blue*0.5)*0.5; index order (near first) is the other way round
    r = make_renderer((32, 32), dtype="f4")
    cam = s.Camera(eye=(0.0, 0.0, 4.0))
    e = s.BasicEffect(vertex_color_enabled=True, blend=mode)
    as_given = r.render(two_panes(), e, camera=cam, clear_color=(0, 0, 0, 0)).rgba[16, 16]
    e.depth_sort = "triangles"
    sorted_ = r.render(two_panes(), e, camera=cam, clear_color=(0, 0, 0, 0)).rgba[16, 16]
    np.testing.assert_allclose(sorted_, [0.5, 0.0, 0.25, 0.75], atol=1e-6)
    np.testing.assert_allclose(as_given, [0.25, 0.0, 0.5, 0.75], atol=1e-6)
    # from behind the order flips with the camera (re-sorted when the view moves): near is now blue
    back = s.Camera(eye=(0.0, 0.0, -4.0))
    panes = two_panes()
    np.testing.assert_allclose(r.render(panes, e, camera=back, clear_color=(0, 0, 0, 0)).rgba[16, 16],
                               [0.25, 0.0, 0.5, 0.75], atol=1e-6)
    # the same view again: the order held is reused, not sorted and uploaded again
    import shadelab.gl.uploads as R  # the GPU mesh sorts its triangles there

    calls = []
    real = R._triangle_order
    R._triangle_order = lambda *a: (calls.append(1), real(*a))[1]
    try:
        again = r.render(panes, e, camera=back, clear_color=(0, 0, 0, 0)).rgba[16, 16]
        assert calls == []
        r.render(panes, e, camera=cam, clear_color=(0, 0, 0, 0))
        assert calls == [1]
    finally:
        R._triangle_order = real
    np.testing.assert_allclose(again, [0.25, 0.0, 0.5, 0.75], atol=1e-6)


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("shading", ["flat", "phong"])
def test_depth_sorted_transparent_sphere(make_renderer, shading, dtype):
    # a lit, two-sided, uncull'd glass sphere: its back half must blend before its front half
    r = make_renderer(SIZE, dtype=dtype)
    glass = s.uv_sphere(10, 20, radius=0.9)
    e = s.BasicEffect(lighting_enabled=True, shading=shading, diffuse_color=(0.3, 0.6, 1.0), alpha=0.4,
                      blend="alpha", two_sided=True, back_material=s.Material(diffuse_color=(1.0, 0.4, 0.2)),
                      depth_sort="triangles")
    e.enable_default_lighting()
    floor = s.plane(3.0, 2)
    e_floor = s.BasicEffect(lighting_enabled=True, diffuse_color=(0.6, 0.6, 0.5))
    e_floor.world = s.rotation_x(-70.0) @ s.translation((0.0, -0.8, -0.5))
    pairs = [(glass, e), (floor, e_floor)]
    clear = (0.1, 0.2, 0.3, 0.4)
    f = r.render(pairs, camera=SPHERE_CAM, clear_color=clear, with_depth=True)
    ref = render_reference(pairs, size=SIZE, camera=SPHERE_CAM, clear_color=clear, dtype=dtype)
    unsorted = e.copy()
    unsorted.depth_sort = "object"
    ref_index = render_reference([(glass, unsorted), (floor, e_floor)], size=SIZE, camera=SPHERE_CAM,
                                 clear_color=clear, dtype=dtype)
    assert np.abs(ref_index.rgba - ref.rgba).max() > 0.05      # the order shows
    compare(f, ref, dtype, f"depth-sort/{shading}/{dtype}", power=16.0, blended=True)


def test_depth_sort_is_validated():
    with pytest.raises(s.InvalidArgumentError,
                       match=r"depth_sort: expected one of 'object', 'triangles', got 'pixels'"):
        s.BasicEffect(depth_sort="pixels")


# ============================================================================= MSAA

@pytest.mark.parametrize("dtype", ["f4", "f2", "u1"])
@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_msaa_4x_resolve_matches_the_reference_on_every_pixel(make_renderer, shading, dtype):
    # edges included: coverage and depth per sample at llvmpipe's 4x points, one shade per pixel
    # at its centre, each sample stored in the target's format, the four averaged
    r = make_renderer(SIZE, samples=4, dtype=dtype)
    sphere_fx = lit_textured(shading, random_texture(6, 8, kind="f4", seed=3, filter="linear"))
    box = s.BasicEffect(lighting_enabled=True, shading=shading, diffuse_color=(0.9, 0.4, 0.2))
    box.enable_default_lighting()
    box.world = s.rotation_y(30.0) @ s.translation((0.6, 0.3, 0.5))
    pairs = [(SPHERE, sphere_fx), (s.cube(0.8), box)]
    clear = (0.1, 0.2, 0.3, 1.0)
    f = r.render(pairs, camera=SPHERE_CAM, clear_color=clear)
    ref = render_reference(pairs, size=SIZE, camera=SPHERE_CAM, clear_color=clear, dtype=dtype, samples=4)
    partly = (ref.coverage_fraction > 0) & (ref.coverage_fraction < 1)
    assert partly.sum() > 60                                   # many edge pixels really are mixed
    no_msaa = render_reference(pairs, size=SIZE, camera=SPHERE_CAM, clear_color=clear, dtype=dtype)
    assert np.abs(no_msaa.rgba - ref.rgba)[partly].max() > 0.1  # ... and differ from the centre sample
    if dtype == "u1":
        diff = np.abs(f.rgba.astype(np.int64) - to_uint8(ref.rgba).astype(np.int64))
        assert diff.max() <= U1_LSB, diff.max()
    else:
        tol = max(F4_RTOL, F4_RTOL_PER_POWER * 16.0) * np.abs(ref.rgba) + F4_ATOL + FLOAT_BILINEAR_ATOL
        if dtype == "f2":
            tol = tol + F2_RTOL * np.abs(ref.rgba)
        excess = np.abs(f.rgba.astype(np.float64) - ref.rgba) / tol
        assert excess.max() <= 1.0, excess.max()


@pytest.mark.parametrize("dtype", ["f4", "u1"])
@pytest.mark.parametrize("mode", ["alpha", "premultiplied"])
def test_msaa_4x_with_blending_matches_the_reference_on_every_pixel(make_renderer, mode, dtype):
    # each sample blends the fragments that cover it onto its own stored value; then the resolve
    r = make_renderer(SIZE, samples=4, dtype=dtype)
    pairs, _ = blend_scene(mode)
    clear = (0.1, 0.2, 0.3, 0.4)
    f = r.render(pairs, camera=BLEND_CAM, clear_color=clear)
    ref = render_reference(pairs, size=SIZE, camera=BLEND_CAM, clear_color=clear, dtype=dtype, samples=4)
    glassy = render_reference([p for p in pairs if p[1].blend != "opaque"], size=SIZE, camera=BLEND_CAM,
                              dtype=dtype, samples=4)
    assert ((glassy.coverage_fraction > 0) & (glassy.coverage_fraction < 1)).any()   # blended samples count
    if dtype == "u1":
        # the reference's 8-bit blend is within a code of llvmpipe's per blend (COLOR.md): through up
        # to four layers per sample, a few pixels of the resolve come out 2 codes apart
        diff = np.abs(f.rgba.astype(np.int64) - to_uint8(ref.rgba).astype(np.int64)).max(axis=-1)
        assert diff.max() <= U1_LSB + 1 and np.mean(diff > U1_LSB) < 0.005, np.bincount(diff.ravel())
    else:
        tol = max(F4_RTOL, F4_RTOL_PER_POWER * 16.0) * np.abs(ref.rgba) + F4_ATOL + FLOAT_BILINEAR_ATOL
        excess = np.abs(f.rgba.astype(np.float64) - ref.rgba) / tol
        assert excess.max() <= 1.0, excess.max()


def test_msaa_reference_refuses_what_it_does_not_model():
    with pytest.raises(s.InvalidArgumentError, match=r"^samples: expected 0 or 4 .* got 2"):
        render_reference(SPHERE, s.BasicEffect(), SIZE, camera=SPHERE_CAM, samples=2)


# ============================================================================= reversed-Z, odd sizes

@pytest.mark.parametrize("samples", [0, 4])
def test_reversed_z_matches_the_reference_depth_and_colour(make_renderer, samples):
    # near/far 1e6 with two planes 0.1% apart (the hard case reversed-Z exists for), plus a lit sphere
    cam = s.Camera(eye=(0.0, 0.0, 5.0), near=1e-3, far=1e3, reversed_z=True)
    back = s.BasicEffect(diffuse_color=(0.0, 1.0, 0.0), emissive_color=(0.0, 0.4, 0.0))
    front = s.BasicEffect(diffuse_color=(1.0, 0.0, 0.0), emissive_color=(0.4, 0.0, 0.0))
    back.world, front.world = s.translation((0.0, 0.0, -1.0)), s.translation((0.0, 0.0, -0.995))
    ball = s.BasicEffect(lighting_enabled=True, shading="phong")
    ball.enable_default_lighting()
    ball.world = s.scaling(0.5) @ s.translation((0.6, 0.4, 0.5))
    pairs = [(s.plane(3.0), front), (s.plane(3.0), back), (SPHERE, ball)]   # far one drawn last
    r = make_renderer((61, 47), samples=samples, reversed_z=True)
    f = r.render(pairs, camera=cam, clear_color=(0, 0, 0, 1), with_depth=True)
    ref = render_reference(pairs, size=(61, 47), camera=cam, clear_color=(0, 0, 0, 1), dtype="u1", samples=samples)
    assert np.abs(f.rgba.astype(int) - to_uint8(ref.rgba).astype(int)).max() <= U1_LSB
    assert (ref.draw_id == 0).sum() > 500 and not (ref.draw_id == 1).any()   # the near plane wins everywhere
    assert not ((f.rgba[..., 1] > 200) & (f.rgba[..., 0] < 50)).any()           # no green z-fighting through
    inner = interior_mask(ref.triangle_id) & ref.coverage
    if not samples:                                                      # (MSAA: depth resolves one sample)
        np.testing.assert_allclose(np.asarray(f.depth)[inner], ref.depth[inner], rtol=1e-5, atol=1e-7)
        assert ref.depth[0, 0] == 0.0 or not ref.coverage[0, 0]


@pytest.mark.parametrize("mode", ["alpha", "premultiplied"])
def test_msaa_blending_at_an_odd_size_with_triangles_off_screen(make_renderer, mode):
    # triangles clipped at the viewport (llvmpipe has no guard band) and an odd size
    r = make_renderer((97, 61), samples=4)
    pairs, _ = blend_scene(mode)
    f = r.render(pairs, camera=BLEND_CAM, clear_color=(0.1, 0.2, 0.3, 0.4))
    ref = render_reference(pairs, size=(97, 61), camera=BLEND_CAM, clear_color=(0.1, 0.2, 0.3, 0.4), dtype="u1",
                           samples=4)
    diff = np.abs(f.rgba.astype(np.int64) - to_uint8(ref.rgba).astype(np.int64)).max(axis=-1)
    assert diff.max() <= U1_LSB + 1 and np.mean(diff > U1_LSB) < 0.005, np.bincount(diff.ravel())
