"""Renderer, render targets, readback and the unlit BasicEffect."""

import numpy as np
import pytest

import shadelab as sl
from shadelab.errors import InvalidArgumentError, LimitExceededError, ShadelabError

ORTHO = sl.orthographic(-1, 1, -1, 1, 0.1, 10)
VIEW = sl.look_at((0, 0, 5), (0, 0, 0))


def _unlit(**kw):
    return sl.BasicEffect(view=VIEW, projection=ORTHO, **kw)


def _quad(x0, y0, x1, y1, color, z=0.0):
    p = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=np.float64)
    return p, np.array([[0, 1, 2], [0, 2, 3]]), np.tile(color, (4, 1))


def test_every_uint8_vertex_colour_comes_out_bit_exact(make_renderer):
    """An unlit vertex colour c/255 reads back as c: no hidden gamma, no rounding drift."""
    r = make_renderer((64, 64))
    pos, idx, col = [], [], []
    for i in range(256):
        gx, gy = i % 16, i // 16
        x0, y0 = -1 + gx / 8, 1 - (gy + 1) / 8
        p, t, c = _quad(x0, y0, x0 + 1 / 8, y0 + 1 / 8, [i / 255, (255 - i) / 255, (i * 7 % 256) / 255, 1.0])
        idx.append(t + 4 * i)
        pos.append(p)
        col.append(c)
    mesh = sl.Mesh(np.concatenate(pos), np.concatenate(idx), colors=np.concatenate(col))
    img = r.render(mesh, _unlit(vertex_color_enabled=True)).rgba
    assert img.dtype == np.uint8 and img.shape == (64, 64, 4)
    # each quad covers a 4x4 block; the block of value i starts at row 4*(i//16), col 4*(i%16)
    for i in (0, 1, 2, 100, 127, 128, 200, 254, 255):
        block = img[4 * (i // 16):4 * (i // 16) + 4, 4 * (i % 16):4 * (i % 16) + 4]
        assert (block[..., 0] == i).all(), i
        assert (block[..., 1] == 255 - i).all(), i
        assert (block[..., 2] == i * 7 % 256).all(), i
    values = img[::4, ::4, 0].reshape(-1)
    assert sorted(values.tolist()) == list(range(256))


def test_flat_unlit_uses_the_first_vertex_colour(renderer):
    tri = sl.Mesh([[-1, -1, 0], [1, -1, 0], [0, 1, 0]], [[0, 1, 2]],
                  colors=[[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]])
    img = renderer.render(tri, _unlit(vertex_color_enabled=True, shading="flat")).rgba
    covered = img[..., 3] > 0
    assert covered.sum() > 500
    assert (img[covered] == [255, 0, 0, 255]).all()
    # same triangle with the index order rotated: now the green vertex is first
    tri2 = sl.Mesh(tri.positions, [[1, 2, 0]], colors=tri.colors)
    img2 = renderer.render(tri2, _unlit(vertex_color_enabled=True, shading="flat")).rgba
    assert (img2[img2[..., 3] > 0] == [0, 255, 0, 255]).all()


def test_gouraud_interpolates_vertex_colours(make_renderer):
    r = make_renderer((64, 64), dtype="f4")
    tri = sl.Mesh([[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], [[0, 1, 2]],
                  colors=[[1, 0, 0, 1], [0, 1, 0, 1], [0, 0, 1, 1]])
    img = r.render(tri, _unlit(vertex_color_enabled=True)).rgba
    # pixel (row 48, col 16): centre x = -1 + 16.5/32, y = 1 - 48.5/32; barycentrics by hand
    x, y = -1 + 16.5 / 32, 1 - 48.5 / 32
    b1, b2 = (x + 1) / 2, (y + 1) / 2
    np.testing.assert_allclose(img[48, 16, :3], [1 - b1 - b2, b1, b2], atol=2e-6)


def test_point_in_front_of_camera_lands_where_expected(make_renderer):
    """Right-handed, camera down -Z, top-left readback: +X is right, +Y is up (smaller row)."""
    r = make_renderer((64, 64))
    cam = sl.Camera(eye=(0, 0, 5), target=(0, 0, 0), fov_y=60, near=0.1, far=100)
    # a small quad at world (1, 1, 0): projected x_ndc = 1/(5 tan 30deg) = 0.3464
    p, t, c = _quad(0.95, 0.95, 1.05, 1.05, [1, 1, 1, 1])
    img = r.render(sl.Mesh(p, t, colors=c), sl.BasicEffect(vertex_color_enabled=True), camera=cam).rgba
    rows, cols = np.nonzero(img[..., 0])
    ndc = 1 / (5 * np.tan(np.radians(30)))
    expect_col = (ndc + 1) / 2 * 64
    expect_row = (1 - ndc) / 2 * 64
    assert abs(cols.mean() + 0.5 - expect_col) < 1.0
    assert abs(rows.mean() + 0.5 - expect_row) < 1.0


def test_float_targets_keep_hdr_and_rgba8_saturates(make_renderer):
    quad = sl.Mesh(*_quad(-1, -1, 1, 1, [0, 0, 0, 1])[:2])
    e = _unlit(diffuse_color=(2.0, 0.25, 3.5))
    f4 = make_renderer((8, 8), dtype="f4").render(quad, e).rgba
    assert f4.dtype == np.float32
    np.testing.assert_array_equal(f4[4, 4], np.float32([2.0, 0.25, 3.5, 1.0]))
    f2 = make_renderer((8, 8), dtype="f2").render(quad, e).rgba
    assert f2.dtype == np.float32
    np.testing.assert_array_equal(f2[4, 4], [2.0, 0.25, 3.5, 1.0])
    u1 = make_renderer((8, 8), dtype="u1").render(quad, e).rgba
    np.testing.assert_array_equal(u1[4, 4], [255, 64, 255, 255])


def test_unlit_emissive_adds_to_diffuse_as_xna(make_renderer):
    quad = sl.Mesh(*_quad(-1, -1, 1, 1, [0, 0, 0, 1])[:2])
    effect = _unlit(diffuse_color=(0.25, 0.5, 0), emissive_color=(0.5, 0, 0.125), alpha=0.5)
    img = make_renderer((8, 8), dtype="f4").render(quad, effect).rgba
    np.testing.assert_allclose(img[4, 4], [0.75, 0.5, 0.125, 0.5])


def test_clear_colour_and_empty_mesh(renderer):
    empty = sl.Mesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    img = renderer.render(empty, _unlit(), clear_color=(0.2, 0.4, 0.6, 1.0)).rgba
    assert (img == [51, 102, 153, 255]).all()
    img = renderer.render(empty, _unlit(), clear_color="CornflowerBlue").rgba
    assert (img == [100, 149, 237, 255]).all()


def test_msaa_resolves_on_read(make_renderer):
    tri = sl.Mesh([[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], [[0, 1, 2]])
    plain = make_renderer((32, 32)).render(tri, _unlit()).rgba
    msaa = make_renderer((32, 32), samples=4).render(tri, _unlit()).rgba
    assert set(np.unique(plain[..., 0])) <= {0, 255}
    partial = (msaa[..., 0] > 0) & (msaa[..., 0] < 255)
    assert partial.sum() >= 16  # the diagonal edge is antialiased
    interior = (plain[..., 0] == 255) & ~partial
    assert (msaa[interior][:, 0] == 255).all()


def test_msaa_colour_readback_resolves_only_the_colour(make_renderer, monkeypatch):
    """Issue 14's MSAA gap: a colour readback blits the colour samples alone (the depth resolve is a
    second full-target pass); the depth is resolved when it is read, and both are what a full resolve gives."""
    r = make_renderer((32, 24), samples=4)
    tri = sl.Mesh([[-1, -1, 0.2], [1, -1, -0.4], [-1, 1, 0]], [[0, 1, 2]])
    blits = []
    real = r.ctx.copy_framebuffer
    monkeypatch.setattr(r.ctx, "copy_framebuffer",
                        lambda dst, src: (blits.append(dst.depth_attachment is not None), real(dst, src))[1])
    colour = r.render(tri, _unlit(diffuse_color=(1, 0.5, 0))).rgba
    assert blits == [False]                       # the colour, not the depth
    blits.clear()
    frame = r.render(tri, _unlit(diffuse_color=(1, 0.5, 0)), with_depth=True)
    assert True in blits                          # the depth when it is read
    np.testing.assert_array_equal(frame.rgba, colour)
    blits.clear()
    r.target.resolve()                            # the full resolve (colour and depth), as before
    assert blits == [True]
    full = np.empty_like(colour)
    r.target.resolve_fbo.read_into(full, components=4)
    np.testing.assert_array_equal(full, colour)
    assert np.isclose(frame.depth, r.target.read_depth()).all() and (frame.depth < 1).sum() > 100


def test_read_into_reuses_the_callers_buffer(renderer):
    tri = sl.Mesh([[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], [[0, 1, 2]])
    first = renderer.render(tri, _unlit(diffuse_color=(1, 0, 0))).rgba
    buf = np.zeros((64, 64, 4), dtype=np.uint8)
    out = renderer.target.read_into(buf)
    assert out is buf
    np.testing.assert_array_equal(buf, first)
    with pytest.raises(InvalidArgumentError,
                       match=r"out: expected a \(64, 64, 4\) uint8 array, got \(64, 64, 3\) uint8"):
        renderer.target.read_into(np.zeros((64, 64, 3), dtype=np.uint8))
    with pytest.raises(InvalidArgumentError, match="float32"):
        renderer.target.read_into(np.zeros((64, 64, 4), dtype=np.float32))
    with pytest.raises(InvalidArgumentError, match="C-contiguous"):
        renderer.target.read_into(np.zeros((64, 64, 8), dtype=np.uint8)[:, :, ::2])


def test_depth_window_and_linear(make_renderer):
    r = make_renderer((16, 16))
    cam = sl.Camera(eye=(0, 0, 5), target=(0, 0, 0), fov_y=60, near=1.0, far=10.0)
    quad = sl.Mesh(*_quad(-3, -3, 3, 3, [0, 0, 0, 1], z=1.0)[:2])  # 4 units in front of the eye
    f = r.render(quad, sl.BasicEffect(), camera=cam, with_depth=True)
    n, fa, d = 1.0, 10.0, 4.0
    z_ndc = (fa + n) / (fa - n) - 2 * fa * n / ((fa - n) * d)
    np.testing.assert_allclose(f.depth[8, 8], z_ndc * 0.5 + 0.5, atol=1e-6)
    np.testing.assert_allclose(f.linear_depth, 4.0, rtol=1e-4)
    f2 = r.render(quad, sl.BasicEffect(), camera=cam)
    with pytest.raises(ShadelabError, match="with_depth=True"):
        _ = f2.depth


def test_frame_metadata_image_and_save(renderer, tmp_path):
    tri = sl.Mesh([[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], [[0, 1, 2]])
    f = renderer.render(tri, _unlit())
    assert f.size == (64, 64) and f.dtype == "u1" and f.backend == "egl"
    assert f.renderer == renderer.info.renderer and f.renderer
    assert f.image.size == (64, 64) and f.image.mode == "RGBA"
    p = f.save(tmp_path / "x.png")
    from PIL import Image

    np.testing.assert_array_equal(np.asarray(Image.open(p)), f.rgba)
    f.save(tmp_path / "x.npy")
    np.testing.assert_array_equal(np.load(tmp_path / "x.npy"), f.rgba)


def test_several_draws_are_depth_tested(renderer):
    near = sl.Mesh(*_quad(-0.5, -0.5, 0.5, 0.5, [0, 0, 0, 1], z=1.0)[:2])
    far = sl.Mesh(*_quad(-1, -1, 1, 1, [0, 0, 0, 1], z=-1.0)[:2])
    red, blue = _unlit(diffuse_color=(1, 0, 0)), _unlit(diffuse_color=(0, 0, 1))
    for order in ([(near, red), (far, blue)], [(far, blue), (near, red)]):
        img = renderer.render(order).rgba
        assert (img[32, 32] == [255, 0, 0, 255]).all()
        assert (img[2, 2] == [0, 0, 255, 255]).all()


def test_program_cache_and_mesh_cache_do_not_grow(renderer):
    tri = sl.Mesh([[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], [[0, 1, 2]])
    e = _unlit()
    for _ in range(5):
        renderer.render(tri, e)
    assert len(renderer.programs) == 1 and renderer.programs.compiles == 1
    assert renderer.n_cached_meshes == 1
    e.diffuse_color = (0.5, 0.5, 0.5)  # a uniform change is not a new variant
    renderer.render(tri, e)
    assert len(renderer.programs) == 1
    del tri
    import gc

    gc.collect()
    assert renderer.n_cached_meshes == 0  # buffers freed with the mesh


def test_only_the_attributes_the_variant_reads_are_uploaded(renderer):
    mesh = sl.uv_sphere(4, 6)
    assert mesh.has_normals
    renderer.render(mesh, _unlit())
    gm = renderer._gpu_mesh(mesh, False)
    assert set(gm.buffers) == {"position"}
    lit = _unlit(lighting_enabled=True)
    renderer.render(mesh, lit)
    assert set(gm.buffers) == {"position", "normal"}


@pytest.mark.parametrize("size, msg", [
    ((0, 0), "size: expected width >= 1, got 0"),
    ((-4, 8), "size: expected width >= 1, got -4"),
    ((8, 0), "size: expected height >= 1, got 0"),
    ((8.5, 8), "size: expected integer width, got 8.5"),
    ("big", "size: expected \\(width, height\\), got 'big'"),
])
def test_bad_target_sizes(gl_context, size, msg):
    with pytest.raises(InvalidArgumentError, match=msg):
        sl.RenderTarget(gl_context, size)


def test_oversized_target_and_too_many_samples_name_the_limit(gl_context):
    lim = gl_context.info.max_renderbuffer_size
    with pytest.raises(LimitExceededError, match=f"GL_MAX_RENDERBUFFER_SIZE={lim}"):
        sl.RenderTarget(gl_context, (lim + 1, 4))
    ms = gl_context.info.max_samples
    with pytest.raises(LimitExceededError, match=f"samples: {ms * 2} exceeds GL_MAX_SAMPLES={ms}"):
        sl.RenderTarget(gl_context, (8, 8), samples=ms * 2)
    with pytest.raises(InvalidArgumentError, match="dtype: expected one of 'u1', 'f2', 'f4', got 'f8'"):
        sl.RenderTarget(gl_context, (8, 8), dtype="f8")
    with pytest.raises(InvalidArgumentError, match="samples: expected an integer >= 0, got -1"):
        sl.RenderTarget(gl_context, (8, 8), samples=-1)


def test_bad_render_arguments(renderer):
    tri = sl.Mesh([[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], [[0, 1, 2]])
    with pytest.raises(InvalidArgumentError, match="effect: expected an Effect"):
        renderer.render(tri)
    with pytest.raises(InvalidArgumentError, match="mesh: expected a shadelab.Mesh or a list"):
        renderer.render(np.zeros((3, 3)), _unlit())
    with pytest.raises(InvalidArgumentError, match=r"draws\[0\] effect: expected a shadelab Effect, got str"):
        renderer.render([(tri, "red")])
    with pytest.raises(InvalidArgumentError, match="lighting needs vertex normals"):
        renderer.render(tri, _unlit(lighting_enabled=True))
    with pytest.raises(InvalidArgumentError, match="vertex_color_enabled needs vertex colours"):
        renderer.render(tri, _unlit(vertex_color_enabled=True))
    with pytest.raises(InvalidArgumentError, match="camera: expected a shadelab.Camera"):
        renderer.render(tri, _unlit(), camera="front")
    with pytest.raises(InvalidArgumentError, match="clear_color"):
        renderer.render(tri, _unlit(), clear_color=(1, 2))
    assert len(renderer.programs) == 0  # nothing was compiled for the rejected draws


def test_release_is_idempotent_and_use_after_release_raises(gl_context):
    r = sl.Renderer((8, 8), context=gl_context)
    r.release()
    r.release()
    with pytest.raises(ShadelabError, match="already released"):
        r.render(sl.color_cube(), _unlit())
    assert not gl_context.released  # a shared context is not released by the renderer
    t = sl.RenderTarget(gl_context, (4, 4))
    t.release()
    t.release()
    with pytest.raises(ShadelabError, match="already released"):
        t.read_rgba()


def test_renderer_owns_its_context_as_a_context_manager():
    with sl.Renderer((8, 8), backend="egl") as r:
        ctx = r.context
        img = r.render(sl.color_cube(), _unlit(vertex_color_enabled=True)).rgba
        assert img.shape == (8, 8, 4)
    assert ctx.released


@pytest.mark.osmesa
def test_egl_and_osmesa_render_the_colour_cube_identically():
    cam = sl.Camera(eye=(3, 2.5, 4))
    images = {}
    for backend in ("egl", "osmesa"):
        with sl.Renderer((96, 96), backend=backend) as r:
            f = r.render(sl.color_cube(), sl.BasicEffect(vertex_color_enabled=True), camera=cam,
                         clear_color=(0, 0, 0, 1))
            assert f.backend == backend
            images[backend] = f.rgba
    assert (images["egl"][..., :3] > 0).any(axis=-1).sum() > 2000
    np.testing.assert_array_equal(images["egl"], images["osmesa"])


def test_resize_replaces_the_target_only_on_change(renderer):
    t = renderer.target
    renderer.resize((64, 64))
    assert renderer.target is t
    renderer.resize((32, 16), dtype="f4")
    assert renderer.target is not t and renderer.size == (32, 16) and renderer.target.dtype == "f4"
    img = renderer.render(sl.color_cube(), _unlit(vertex_color_enabled=True)).rgba
    assert img.shape == (16, 32, 4) and img.dtype == np.float32



_EXIT_WITHOUT_RELEASE = """
import numpy as holder   # imported before shadelab.gl.context and alive to the end (as a user's cache or pytest's
import shadelab as sl    # test modules): at shutdown its globals are cleared after shadelab.gl.context's
{meshes}
holder.shadelab_renderer = sl.Renderer((16, 16))   # after the meshes: at teardown they die first, the renderer alive
for mesh in holder.shadelab_meshes:
    holder.shadelab_renderer.render(mesh, sl.BasicEffect(vertex_color_enabled=True))
del mesh
print("rendered", len(holder.shadelab_meshes))
"""


@pytest.mark.parametrize("meshes", [
    "holder.shadelab_meshes = [sl.color_cube()]",
    "holder.shadelab_meshes = [sl.color_cube().transformed(sl.translation((i, 0, 0))) for i in range(4)]",
])
def test_exiting_without_releasing_a_renderer_is_silent(meshes):
    # A renderer and its meshes kept to the end, never released: at interpreter shutdown module globals are
    # cleared, shadelab.gl.context's before the holder's, and then the cache's weakref callbacks drop the GPU
    # meshes. That path must neither raise nor print "Exception ignored" (it printed a TypeError:
    # keeps_foreign_context called a module global that was already None).
    import subprocess
    import sys
    from pathlib import Path

    code = _EXIT_WITHOUT_RELEASE.format(meshes=meshes)
    r = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parent.parent,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "rendered" in r.stdout
    assert "Exception ignored" not in r.stderr and "Traceback" not in r.stderr, r.stderr
