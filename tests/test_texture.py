"""Textures: construction, orientation, nearest / bilinear sampling, wrap modes, mipmaps,
separate specular, the upload cache and the errors.

Expected values are closed forms computed here: a screen-aligned quad whose
pixels land on texel centres (nearest == the texel), or halfway between them
at the 1/4 - 3/4 points (bilinear weights 0.75 / 0.25).
"""

import gc
import itertools

import numpy as np
import pytest
from PIL import Image

import shadelab as sl
from shadelab.effects import _EXTRA_SWITCHES, all_variant_defines
from shadelab.errors import InvalidArgumentError

pytestmark = pytest.mark.gl

VIEW = sl.look_at((0, 0, 5), (0, 0, 0))
ORTHO = sl.orthographic(-1, 1, -1, 1, 0.1, 10)


def quad(u0=0.0, v0=0.0, u1=1.0, v1=1.0):
    """The full-viewport quad facing +Z, uv (u0, v0) bottom-left to (u1, v1) top-right."""
    return sl.Mesh([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], [[0, 1, 2], [0, 2, 3]],
                   normals=[[0, 0, 1]] * 4, texcoords=[[u0, v0], [u1, v0], [u1, v1], [u0, v1]])


def unlit(tex, **kw):
    return sl.BasicEffect(view=VIEW, projection=ORTHO, texture_enabled=True, texture=tex, **kw)


def texels(h=4, w=6, dtype=np.uint8, seed=3):
    rng = np.random.default_rng(seed)
    if dtype == np.uint8:
        return rng.integers(0, 256, (h, w, 4), dtype=np.uint8)
    return rng.random((h, w, 4)).astype(np.float32)


def wrap_index(j, n, mode):
    if mode == "repeat":
        return np.mod(j, n)
    if mode == "clamp":
        return np.clip(j, 0, n - 1)
    t, r = np.divmod(j, n)
    return np.where(t % 2 == 0, r, n - 1 - r)             # mirror


def bilinear(img, px_u, px_v, mode="repeat"):
    """GL's bilinear filter of image ``img`` (row 0 = top) at texel-space coords (s, t), t measured from the top."""
    h, w = img.shape[:2]
    s, t = px_u - 0.5, px_v - 0.5
    i0, j0 = np.floor(t).astype(int), np.floor(s).astype(int)
    a, b = t - i0, s - j0
    f = img.astype(np.float64)

    def at(i, j):
        return f[wrap_index(i, h, mode)[:, None], wrap_index(j, w, mode)[None, :]]

    a, b = a[:, None, None], b[None, :, None]
    return ((1 - a) * (1 - b) * at(i0, j0) + (1 - a) * b * at(i0, j0 + 1)
            + a * (1 - b) * at(i0 + 1, j0) + a * b * at(i0 + 1, j0 + 1))


# --------------------------------------------------------------------------
# sampling
# --------------------------------------------------------------------------

@pytest.mark.parametrize("filter", ["nearest", "linear"])
def test_texel_centres_read_back_exactly_and_row_0_is_the_top(make_renderer, filter):
    img = texels()
    r = make_renderer((6, 4))
    out = r.render(quad(), unlit(sl.Texture(img, filter=filter))).rgba
    assert (out == img).all()                             # every pixel centre is a texel centre


def test_nearest_magnification(make_renderer):
    img = texels()
    out = make_renderer((18, 8)).render(quad(), unlit(sl.Texture(img, filter="nearest"))).rgba
    # pixel (y, x) centre is at texel (y + .5) / 2, (x + .5) / 3 -> floor
    want = img[np.arange(8) // 2][:, np.arange(18) // 3]
    assert (out == want).all()


@pytest.mark.parametrize("mode", ["repeat", "clamp", "mirror"])
def test_bilinear_magnification_float(make_renderer, mode):
    img = texels(dtype=np.float32)
    r = make_renderer((12, 8), dtype="f4")
    out = r.render(quad(), unlit(sl.Texture(img, filter="linear", wrap=mode))).rgba
    # pixel x centre (x + .5) / 2 in texels: samples 1/4 and 3/4 of the way between texel centres
    want = bilinear(img, (np.arange(12) + 0.5) / 2, (np.arange(8) + 0.5) / 2, mode)
    assert np.abs(want[1, 1] - img[0, 0]).max() > 0.01   # really a blend, not the texel
    np.testing.assert_allclose(out, want, rtol=0, atol=2e-6)


def test_bilinear_bytes_within_one_code(make_renderer):
    img = texels(8, 8)
    out = make_renderer((16, 16)).render(quad(), unlit(sl.Texture(img, wrap="clamp"))).rgba
    want = bilinear(img, (np.arange(16) + 0.5) / 2, (np.arange(16) + 0.5) / 2, "clamp")
    assert np.abs(out - np.floor(want + 0.5)).max() <= 1


@pytest.mark.parametrize("mode", ["repeat", "clamp", "mirror"])
def test_wrap_modes(make_renderer, mode):
    img = texels(2, 4)
    r = make_renderer((12, 6))
    # u from -1 to 2 and v from -1 to 2: three tiles each way, one pixel per texel
    out = r.render(quad(-1, -1, 2, 2), unlit(sl.Texture(img, filter="nearest", wrap=mode))).rgba
    col = wrap_index(np.arange(12) - 4, 4, mode)
    # image row i of the middle tile sits at screen row 2 + i; rows above are the tile "beyond the top"
    row = wrap_index(np.arange(6) - 2, 2, mode)
    assert (out == img[row][:, col]).all()


def test_wrap_per_axis(make_renderer):
    img = texels(2, 4)
    out = make_renderer((12, 6)).render(
        quad(-1, -1, 2, 2), unlit(sl.Texture(img, filter="nearest", wrap=("repeat", "clamp")))).rgba
    assert (out == img[wrap_index(np.arange(6) - 2, 2, "clamp")][:, wrap_index(np.arange(12) - 4, 4, "repeat")]).all()


def test_mipmaps_average_a_minified_checker(make_renderer):
    checker = (np.indices((16, 16)).sum(axis=0) % 2).astype(np.float32)
    img = np.stack([checker] * 3 + [np.ones_like(checker)], axis=2)
    r = make_renderer((2, 2), dtype="f4")
    mip = r.render(quad(), unlit(sl.Texture(img, mipmaps=True))).rgba
    np.testing.assert_allclose(mip[..., :3], 0.5, atol=1e-6)        # level 3 (2x2) is the box average
    near = r.render(quad(), unlit(sl.Texture(img, filter="nearest"))).rgba
    assert set(np.unique(near[..., :3])) <= {0.0, 1.0}              # without mipmaps: single texels


def test_srgb_texture_is_decoded_before_filtering(make_renderer):
    img = np.zeros((1, 2, 4), np.uint8)
    img[0, 0, :3], img[0, 1, :3], img[..., 3] = 0, 255, 255
    r = make_renderer((4, 1), dtype="f4")
    out = r.render(quad(), unlit(sl.Texture(img, srgb=True, wrap="clamp"))).rgba
    # pixel centres at texel-space 0.25, 0.75, 1.25, 1.75 -> weights of the white texel 0, .25, .75, 1
    np.testing.assert_allclose(out[0, :, 0], [0.0, 0.25, 0.75, 1.0], atol=2e-3)
    mid = np.full((1, 1, 4), 188, np.uint8)
    got = r.render(quad(), unlit(sl.Texture(mid, srgb=True))).rgba[0, 0, 0]
    assert got == pytest.approx(((188 / 255 + 0.055) / 1.055) ** 2.4, abs=2e-3)   # sRGB 188 -> 0.5029


# --------------------------------------------------------------------------
# with lighting: texel x (emissive + ambient + diffuse) + specular
# --------------------------------------------------------------------------

def lit(tex, shading, **kw):
    e = sl.BasicEffect(view=VIEW, projection=ORTHO, lighting_enabled=True, shading=shading, local_viewer=False,
                       texture_enabled=tex is not None, texture=tex, ambient_light_color=(0.2, 0.2, 0.2),
                       emissive_color=(0.1, 0.0, 0.0), specular_power=8, **kw)
    d = e.directional_light0
    d.direction, d.diffuse_color, d.specular_color = (0, 0, -1), (0.5, 0.5, 0.5), (0.25, 0.25, 0.25)
    return e


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_texture_multiplies_diffuse_ambient_emissive_but_not_specular(make_renderer, shading):
    img = np.array([[[1.0, 0.0, 0.0, 1.0], [0.2, 0.4, 0.6, 0.5]]], np.float32)
    r = make_renderer((2, 1), dtype="f4")
    out = r.render(quad(), lit(sl.Texture(img, filter="nearest"), shading, alpha=0.8)).rgba
    # head-on light, infinite viewer: N.L = 1, N.H = 1, so s = 1 everywhere
    primary = np.array([0.1, 0.0, 0.0]) + 0.2 + 0.5          # M_e + A_global M_a + L_d M_d
    want_rgb = img[0, :, :3] * primary + 0.25
    np.testing.assert_allclose(out[0, :, :3], want_rgb, atol=2e-6)
    np.testing.assert_allclose(out[0, :, 3], img[0, :, 3] * 0.8, atol=2e-7)   # alpha multiplies
    # the same scene untextured is primary + specular (the old single-colour path), which
    # per-vertex lighting clamps to 1 before interpolation (the textured path clamps primary
    # and specular apart, as OpenGL's separate specular does, so 0.8 + 0.25 stays 1.05 above)
    plain = r.render(quad(), lit(None, shading)).rgba
    want = primary + 0.25 if shading == "phong" else np.minimum(primary + 0.25, 1.0)
    np.testing.assert_allclose(plain[0, :, :3], np.tile(want, (2, 1)), atol=2e-6)


def test_texture_with_vertex_colours_and_fog(make_renderer):
    img = np.array([[[0.5, 1.0, 0.25, 1.0]]], np.float32)
    m = quad().with_colors([0.5, 0.5, 1.0, 0.5])
    e = unlit(sl.Texture(img), vertex_color_enabled=True, diffuse_color=(1.0, 0.5, 1.0),
              fog_enabled=True, fog_start=4.0, fog_end=6.0, fog_color=(0, 0, 1))
    out = make_renderer((4, 4), dtype="f4").render(m, e).rgba
    c = np.array([0.5, 0.5, 1.0]) * [1.0, 0.5, 1.0] * img[0, 0, :3]           # vertex colour x diffuse x texel
    f = (6.0 - 5.0) / (6.0 - 4.0)                                              # view depth 5, halfway
    np.testing.assert_allclose(out[..., :3], np.broadcast_to(f * c + (1 - f) * np.array([0, 0, 1]), (4, 4, 3)),
                               atol=2e-6)
    np.testing.assert_allclose(out[..., 3], 0.5, atol=1e-7)


# --------------------------------------------------------------------------
# model only what the scene needs; upload once
# --------------------------------------------------------------------------

def test_untextured_scenes_pay_nothing(renderer):
    e = sl.BasicEffect(view=VIEW, projection=ORTHO)
    p = e.prepare()
    assert e.defines()["TEXTURE_ENABLED"] == 0 and "texcoord" not in p.attributes and p.textures == ()
    prog = renderer.programs.get(p.key).program
    assert "in_texcoord" not in prog and "texture_sampler" not in prog
    e.texture = sl.Texture(texels())                         # a texture alone does not switch it on
    assert e.defines()["TEXTURE_ENABLED"] == 0
    e.texture_enabled = True
    p = e.prepare()
    assert "texcoord" in p.attributes and p.textures[0][1] is e.texture
    assert "in_texcoord" in renderer.programs.get(p.key).program


def test_texture_uploads_once_per_context_and_is_freed_with_the_texture(renderer):
    tex = sl.Texture(texels())
    e = unlit(tex)
    for _ in range(3):
        renderer.render(quad(), e)
    assert renderer.texture_uploads == 1 and renderer.n_cached_textures == 1
    e2 = unlit(tex.with_sampler(filter="nearest"))           # other sampler settings: another GL texture
    renderer.render(quad(), e2)
    assert renderer.texture_uploads == 2
    del e2
    gc.collect()
    assert renderer.n_cached_textures == 2                    # a derived texture lives as long as its source
    renderer.render(quad(), unlit(tex.with_sampler(filter="nearest")))
    assert renderer.texture_uploads == 2                      # ... so asking again is not another upload
    renderer.forget(tex)
    assert renderer.n_cached_textures == 1
    renderer.render(quad(), e)
    assert renderer.texture_uploads == 3
    del e, tex
    gc.collect()
    assert renderer.n_cached_textures == 0                    # the source gone, both GL textures are freed


# --------------------------------------------------------------------------
# construction and errors
# --------------------------------------------------------------------------

def test_texture_sources(tmp_path):
    rgb = texels()[..., :3]
    t = sl.Texture(rgb)
    assert t.size == (6, 4) and t.dtype == "u1" and (t.data[..., 3] == 255).all() and (t.data[..., :3] == rgb).all()
    assert not t.data.flags.writeable
    Image.fromarray(rgb).save(tmp_path / "t.png")
    assert (sl.Texture(tmp_path / "t.png").data == t.data).all()
    assert (sl.Texture(str(tmp_path / "t.png")).data == t.data).all()
    assert (sl.Texture(Image.fromarray(rgb)).data == t.data).all()
    grey = sl.Texture(Image.fromarray(rgb[..., 0]))            # L -> RGB
    assert (grey.data[..., 1] == rgb[..., 0]).all()
    f = sl.Texture(np.full((2, 2, 3), 2.5))                    # float texels as given (HDR allowed)
    assert f.dtype == "f4" and (f.data[..., :3] == 2.5).all() and (f.data[..., 3] == 1.0).all()
    assert t.wrap == ("repeat", "repeat") and t.filter == "linear" and not t.mipmaps
    assert "6x4 u1" in repr(t)


@pytest.mark.parametrize("kw, match", [
    (dict(source=np.zeros((4, 4))), r"source: expected an \(H, W, 3\) or \(H, W, 4\) image, got shape \(4, 4\)"),
    (dict(source=np.zeros((4, 4, 2))), r"got shape \(4, 4, 2\)"),
    (dict(source=np.zeros((0, 4, 4))), r"got shape \(0, 4, 4\)"),
    (dict(source=np.full((2, 2, 4), np.nan)), r"source: expected finite texel values"),
    (dict(source=np.full((2, 2, 4), 300, np.int32)),
     r"source: integer texels \(int32\) are bytes 0..255, got values in \[300, 300\]"),
    (dict(source=[[[1, 0, 0, 1]]]),
     r"source: expected integer \(bytes 0..255\) or float texels, got dtype int64 \(plain Python ints"),
    (dict(source=np.zeros((2, 2, 4)), filter="cubic"), r"filter: expected one of 'nearest', 'linear', got 'cubic'"),
    (dict(source=np.zeros((2, 2, 4)), wrap="border"), r"wrap: expected one of 'repeat', 'clamp', 'mirror'"),
    (dict(source=np.zeros((2, 2, 4)), mipmaps=1), r"mipmaps: expected True or False, got 1"),
    (dict(source=np.zeros((2, 2, 4)), srgb=True), r"srgb: sRGB decoding applies to uint8 texels"),
    (dict(source=np.zeros((2, 2, 4)), premultiplied="yes"), r"premultiplied: expected True or False, got 'yes'"),
    (dict(source=np.zeros((2, 2, 4), np.uint8), premultiplied=True, srgb=True),
     r"premultiplied: a premultiplied texture cannot also be srgb=True"),
])
def test_texture_rejects_bad_input(kw, match):
    with pytest.raises(InvalidArgumentError, match=match):
        sl.Texture(**kw)


def test_missing_file():
    with pytest.raises(FileNotFoundError, match=r"source: no such file"):
        sl.Texture("/nonexistent/texture.png")


def test_draw_errors(renderer):
    e = sl.BasicEffect(view=VIEW, projection=ORTHO, texture_enabled=True)
    with pytest.raises(InvalidArgumentError, match=r"texture_enabled is True but texture is None"):
        renderer.render(quad(), e)
    e.texture = sl.Texture(texels())
    with pytest.raises(InvalidArgumentError, match=r"texture_enabled needs texture coordinates and .* has none"):
        renderer.render(quad().without("texcoord"), e)
    with pytest.raises(InvalidArgumentError, match=r"texture: expected a shadelab.Texture or None, got ndarray"):
        e.texture = texels()


def test_covering_list_mixes_the_new_switches_with_every_old_one():
    variants = all_variant_defines()
    old = [k for k in variants[0] if k not in _EXTRA_SWITCHES and k != "TEXTURE_PREMULTIPLIED"]
    for new in _EXTRA_SWITCHES:
        for name in old:
            seen = {(v[new], v[name]) for v in variants}
            want = {(a, b) for a, b in itertools.product((0, 1), {v[name] for v in variants})}
            if new == "TWO_SIDED":               # only lit variants can be two-sided
                want = {(a, b) for a, b in want if not (a and name == "LIGHTING_ENABLED" and b == 0)}
                seen_lit = {(v[new], v[name]) for v in variants if v["LIGHTING_ENABLED"]}
                want_lit = {(a, b) for a, b in itertools.product((0, 1), {v[name] for v in variants
                                                                           if v["LIGHTING_ENABLED"]})}
                assert want_lit <= seen_lit, (new, name)
            assert want <= seen, (new, name, want - seen)
    for a, b in itertools.combinations(_EXTRA_SWITCHES, 2):
        assert {(v[a], v[b]) for v in variants if v["LIGHTING_ENABLED"]} == set(itertools.product((0, 1), repeat=2))
    assert not any(v["TWO_SIDED"] and not v["LIGHTING_ENABLED"] for v in variants)
    # premultiplied texels: only with a texture, and there with every value of every other switch
    textured = [v for v in variants if v["TEXTURE_ENABLED"]]
    for name in old + [k for k in _EXTRA_SWITCHES if k != "TEXTURE_ENABLED"]:
        values = {v[name] for v in textured}
        assert {(v["TEXTURE_PREMULTIPLIED"], v[name]) for v in textured} == set(itertools.product((0, 1), values)), name
    assert not any(v["TEXTURE_PREMULTIPLIED"] and not v["TEXTURE_ENABLED"] for v in variants)


def test_float64_texels_that_overflow_float32_are_refused_not_stored_as_inf():
    with pytest.raises(InvalidArgumentError, match=r"source: expected finite texel values"):
        sl.Texture(np.full((2, 2, 3), 1e39))


def test_an_image_file_pillow_cannot_read_is_an_invalid_argument(tmp_path):
    p = tmp_path / "not_an_image.png"
    p.write_text("hello")
    with pytest.raises(InvalidArgumentError, match=r"source: cannot read"):
        sl.Texture(p)


# --------------------------------------------------------------------------
# premultiplied texels
# --------------------------------------------------------------------------

@pytest.mark.parametrize("mode", ["opaque", "alpha", "premultiplied"])
def test_premultiplied_texels_filter_without_bleeding(make_renderer, mode):
    # 2x1 texels: opaque red | transparent.  Straight texels keep a colour under alpha 0 (green here),
    # which bilinear filtering drags into the red; premultiplied ones cannot: closed form at 4x1 pixels,
    # pixel x samples s = (x + 1/2)/2 - 1/2 = -1/4, 1/4, 3/4, 5/4 texels (clamped).
    r = make_renderer((4, 1), dtype="f4")
    clear = (0.0, 0.0, 1.0, 1.0)                           # blue behind
    straight = sl.Texture(np.array([[[1, 0, 0, 1], [0, 1, 0, 0]]], np.float32), wrap="clamp")
    premul = sl.Texture(np.array([[[1, 0, 0, 1], [0, 0, 0, 0]]], np.float32), wrap="clamp", premultiplied=True)
    got_s = r.render(quad(), unlit(straight, blend=mode), clear_color=clear).rgba.astype(np.float64)[0]
    got_p = r.render(quad(), unlit(premul, blend=mode), clear_color=clear).rgba.astype(np.float64)[0]
    a = np.array([1.0, 0.75, 0.25, 0.0])                 # the filtered alpha, the same for both
    src_s = np.c_[a, 1 - a, np.zeros(4)]                 # straight: red and green mixed
    src_p = np.c_[np.where(a > 0, 1.0, 0.0), np.zeros(4), np.zeros(4)]   # premultiplied: red, or nothing
    blue = np.array([0.0, 0.0, 1.0])
    for got, src in ((got_s, src_s), (got_p, src_p)):
        if mode == "opaque":
            want = np.c_[src, a]
        else:                                             # "over" (both modes give the same pixels)
            want = np.c_[a[:, None] * src + (1 - a[:, None]) * blue, a + (1 - a) * 1.0]
        np.testing.assert_allclose(got, want, atol=2e-6)
    assert got_s[1, 1] > 0.1 and got_p[1, 1] == 0.0      # the bleed, and its absence


def test_premultiplied_is_kept_by_with_sampler_and_shown_in_repr():
    t = sl.Texture(texels(), premultiplied=True)
    assert t.premultiplied and t.with_sampler(filter="nearest").premultiplied
    assert "premultiplied=True" in repr(t) and not sl.Texture(texels()).premultiplied
    e = unlit(t)
    assert e.defines()["TEXTURE_PREMULTIPLIED"] == 1
    e.texture = sl.Texture(texels())
    assert e.defines()["TEXTURE_PREMULTIPLIED"] == 0
    assert sl.BasicEffect(texture=t).defines()["TEXTURE_PREMULTIPLIED"] == 0   # texture_enabled is off


def test_a_texture_pickled_twice_unpickles_as_one_object():
    import pickle

    t = sl.Texture(texels(), filter="nearest", premultiplied=True)
    a, b = pickle.loads(pickle.dumps(t)), pickle.loads(pickle.dumps(t))
    assert a is b and a is not t                         # one per process: uploaded once by a worker
    assert np.array_equal(a.data, t.data) and not a.data.flags.writeable
    assert (a.filter, a.premultiplied, a.wrap) == ("nearest", True, t.wrap)
    other = pickle.loads(pickle.dumps(t.with_sampler(filter="linear")))
    assert other is not a and other.filter == "linear"   # another sampler is another texture


def test_the_reference_mip_chain_cache_does_not_keep_its_texture_alive():
    import weakref

    from shadelab.reference import mip_chain

    t = sl.Texture(texels(8, 8), mipmaps=True)
    assert [c.size for c in mip_chain(t)] == [(8, 8), (4, 4), (2, 2), (1, 1)]
    assert mip_chain(t)[0] is t
    ref = weakref.ref(t)
    del t
    gc.collect()
    assert ref() is None


def test_derived_textures_are_one_object_per_source_and_settings():
    t = sl.Texture(texels(), filter="nearest")
    assert t.with_sampler(filter="nearest") is t                    # its own settings: itself
    a = t.with_sampler(filter="linear", wrap="clamp")
    assert t.with_sampler(wrap="clamp", filter="linear") is a and a.data is t.data
    p = t.derived(premultiplied=True)
    assert p.premultiplied and p is t.derived(premultiplied=True) and p.filter == "nearest"
    with pytest.raises(InvalidArgumentError, match=r"^srgb: sRGB decoding applies to uint8 texels"):
        sl.Texture(texels(dtype=np.float32)).derived(srgb=True)


def test_unpickling_textures_on_many_threads_is_safe():
    import pickle
    import sys
    import threading

    blobs = [pickle.dumps(sl.Texture(np.full((1, 1, 4), i, np.uint8))) for i in range(40)]
    errors = []
    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        def work(seed):
            rng = np.random.default_rng(seed)
            try:
                for _ in range(3000):
                    pickle.loads(blobs[rng.integers(40)])
            except Exception as exc:  # the LRU of unpickled textures raced
                errors.append(repr(exc))

        threads = [threading.Thread(target=work, args=(k,)) for k in range(6)]
        for th in threads:
            th.start()
        for th in threads:
            th.join()
    finally:
        sys.setswitchinterval(old)
    assert not errors, errors[:3]
