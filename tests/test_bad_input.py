"""Bad input: rejected before any GL call, with a message naming the argument,
what was expected and what was given; convertible input renders the same image.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import shadelab as sl
from shadelab.gl.glsl import ProgramKey
from shadelab.gl.renderer import ProgramCache

TRI = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])


def lit_effect():
    e = sl.BasicEffect(lighting_enabled=True, diffuse_color=(0.8, 0.5, 0.3))
    e.directional_light0.direction = (-0.3, -0.4, -1.0)
    return e


class NoGL:
    """Asserts that a block made no GL call that left state behind: no program, no buffers, no error."""

    def __init__(self, r):
        self.r = r

    def __enter__(self):
        assert self.r.ctx.error == "GL_NO_ERROR"
        self.before = (len(self.r.programs), self.r.programs.compiles, self.r.n_cached_meshes)
        return self

    def __exit__(self, *exc):
        assert (len(self.r.programs), self.r.programs.compiles, self.r.n_cached_meshes) == self.before
        assert self.r.ctx.error == "GL_NO_ERROR"
        return False


# ----------------------------------------------------------------------------- arrays
@pytest.mark.parametrize("kw,match", [
    (dict(positions=[[0, 0, np.nan], [1, 0, 0], [0, 1, 0]]), r"positions: .*non-finite"),
    (dict(positions=[[0, 0, np.inf], [1, 0, 0], [0, 1, 0]]), r"positions: .*non-finite"),
    (dict(positions=np.zeros((3, 2))), r"positions: expected shape \(N, 3\), got \(3, 2\)"),
    (dict(positions=np.zeros((3, 3, 1))), r"positions: expected shape \(N, 3\), got \(3, 3, 1\)"),
    (dict(normals=np.full((3, 3), np.nan)), r"normals: .*non-finite"),
    (dict(normals=np.zeros((2, 3))), r"normals: expected 3 rows .*got 2"),
    (dict(normals=np.zeros((3, 4))), r"normals: expected shape \(N, 3\), got \(3, 4\)"),
    (dict(colors=np.zeros((3, 5))), r"colors: expected shape .*got \(3, 5\)"),
    (dict(indices=[[0, 1, 3]]), r"indices: value 3 out of range \[0, 3\)"),
    (dict(indices=[[0, 1, 2 ** 40]]), r"indices: value 1099511627776 out of range"),
    (dict(indices=[[0, -1, 2]]), r"indices: negative value -1"),
    (dict(indices=[[0, 1.5, 2]]), r"indices: expected integers, got float64"),
    (dict(indices=[[0, 1]]), r"indices: expected shape"),
    (dict(positions=[["a", "b", "c"]] * 3), r"positions: "),
])
def test_bad_arrays_are_rejected_with_a_clear_message(renderer, kw, match):
    args = dict(positions=TRI, indices=[[0, 1, 2]])
    args.update(kw)
    with NoGL(renderer):
        with pytest.raises(sl.InvalidMeshError, match=match):
            sl.Mesh(**args)


def test_out_of_range_index_cannot_reach_a_draw(renderer):
    # moderngl would draw it silently; a Mesh never holds one.
    with NoGL(renderer), pytest.raises(sl.InvalidMeshError, match="out of range"):
        sl.Mesh(TRI, np.array([[0, 1, 7]], np.int64))


def _image(renderer, mesh):
    return renderer.render(mesh, lit_effect(), camera=sl.Camera()).rgba


def test_float64_noncontiguous_and_int64_inputs_convert_to_the_same_image(renderer):
    ref = sl.uv_sphere(8, 16)
    pos32 = np.ascontiguousarray(ref.positions, np.float32)
    nrm32 = np.ascontiguousarray(ref.normals, np.float32)
    idx32 = np.ascontiguousarray(ref.indices, np.uint32)
    want = _image(renderer, sl.Mesh(pos32, idx32, normals=nrm32))
    assert (want[..., 3] > 0).sum() > 100
    wide = np.zeros((len(pos32), 6))
    wide[:, ::2] = pos32                       # a strided, non-contiguous float64 view
    nwide = np.asfortranarray(nrm32.astype(np.float64))
    variants = [
        sl.Mesh(pos32.astype(np.float64), idx32, normals=nrm32.astype(np.float64)),
        sl.Mesh(wide[:, ::2], idx32.astype(np.int64), normals=nwide),
        sl.Mesh(pos32[::-1][::-1], idx32.astype(np.int64).reshape(-1)[::1], normals=nrm32),
    ]
    assert not wide[:, ::2].flags.c_contiguous
    for m in variants:
        np.testing.assert_array_equal(_image(renderer, m), want)


def test_empty_mesh_renders_the_clear_colour(make_renderer):
    r = make_renderer((16, 16), dtype="f4")
    empty = sl.Mesh(np.zeros((0, 3)), np.zeros((0, 3), np.int64))
    for e in (sl.BasicEffect(), lit_effect()):
        if e.lighting_enabled:
            empty = empty.with_normals(np.zeros((0, 3)))
        img = r.render(empty, e, clear_color=(0.25, 0.5, 0.75, 1.0)).rgba
        np.testing.assert_array_equal(img, np.broadcast_to(np.float32([0.25, 0.5, 0.75, 1.0]), img.shape))


# ----------------------------------------------------------------------------- targets
@pytest.mark.parametrize("size,match", [
    ((0, 0), r"size: expected width >= 1, got 0"),
    ((4, 0), r"size: expected height >= 1, got 0"),
    ((-1, 4), r"size: expected width >= 1, got -1"),
    ((4, 4.5), r"size: expected integer height, got 4.5"),
    ((4,), r"size: expected \(width, height\)"),
    ((10 ** 6, 4), r"size: 1000000x4 exceeds GL_MAX_RENDERBUFFER_SIZE="),
])
def test_bad_target_sizes(gl_context, renderer, size, match):
    with NoGL(renderer):
        with pytest.raises(sl.InvalidArgumentError, match=match):
            sl.RenderTarget(gl_context, size)
        with pytest.raises(sl.InvalidArgumentError, match=match):
            sl.Renderer(size, context=gl_context)
        with pytest.raises(sl.InvalidArgumentError, match=match):
            renderer.resize(size)
    assert renderer.size == (64, 64)


def test_too_many_samples_names_the_limit(gl_context, renderer):
    limit = gl_context.info.max_samples
    with NoGL(renderer):
        with pytest.raises(sl.LimitExceededError, match=f"samples: {limit * 2} exceeds GL_MAX_SAMPLES={limit}"):
            sl.RenderTarget(gl_context, (8, 8), samples=limit * 2)
        with pytest.raises(sl.LimitExceededError, match="GL_MAX_SAMPLES"):
            sl.Renderer((8, 8), context=gl_context, samples=limit * 2)
        with pytest.raises(sl.InvalidArgumentError, match="samples: expected an integer >= 0, got -1"):
            sl.RenderTarget(gl_context, (8, 8), samples=-1)


@pytest.mark.parametrize("kind", ("point_lights", "spot_lights", "directional"))
def test_too_many_lights_names_the_limit(renderer, kind):
    e = lit_effect()
    n = sl.MAX_LIGHTS_PER_TYPE + 1
    if kind == "directional":
        # only 3 directional slots exist; exceeding them is impossible by construction
        assert len(e.directional_lights) == 3
        return
    cls = sl.PointLight if kind == "point_lights" else sl.SpotLight
    setattr(e, kind, [cls(position=(0, 0, 2)) for _ in range(n)])
    with NoGL(renderer), pytest.raises(sl.LimitExceededError,
                                       match=f"MAX_LIGHTS_PER_TYPE={sl.MAX_LIGHTS_PER_TYPE}.*got {n}"):
        renderer.render(sl.plane(), e)


def test_missing_normals_and_singular_world_before_any_gl_call(renderer):
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError, match="normals"):
        renderer.render(sl.Mesh(TRI, [[0, 1, 2]]), lit_effect())
    e = lit_effect()
    e.world = np.diag([1.0, 1.0, 0.0, 1.0])
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError, match="singular"):
        renderer.render(sl.plane(), e)
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError, match="world: .*non-finite"):
        e.world = np.full((4, 4), np.nan)
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError, match="mesh: expected a shadelab.Mesh"):
        renderer.render(np.zeros((3, 3)), e)
    with NoGL(renderer), pytest.raises(sl.InvalidArgumentError, match="camera: expected a shadelab.Camera"):
        renderer.render(sl.plane(), sl.BasicEffect(), camera="front")


def test_glsl_syntax_error_has_driver_log_and_source_line(gl_context):
    bad = "#version 330 core\nuniform mat4 m;\nvoid main() { gl_Position = vec4(0.0) }\n"
    with pytest.raises(sl.ShaderCompileError) as info:
        ProgramCache(gl_context.ctx).compile(ProgramKey.make("basic_effect", {}), vertex=bad)
    msg = str(info.value)
    assert "vertex" in msg and "syntax error" in msg          # the driver's log
    assert "gl_Position = vec4(0.0) }" in msg                 # the offending source line
    assert ":3" in msg
    assert gl_context.ctx.error == "GL_NO_ERROR"


# ----------------------------------------------------------------------------- property test
finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False, width=32)
anyfloat = st.one_of(finite, st.sampled_from([np.nan, np.inf, -np.inf, 0.0, 1e-30, 1e30]))


@st.composite
def scenes(draw):
    nv = draw(st.integers(0, 12))
    wild = draw(st.booleans())
    elem = anyfloat if wild else finite
    pos = draw(hnp.arrays(np.float64, draw(st.sampled_from([(nv, 3), (nv, 2), (nv, 3)])), elements=elem))
    nt = draw(st.integers(0, 8))
    idx = draw(hnp.arrays(np.int64, (nt, 3), elements=st.integers(-2, max(nv, 1) + 1)))
    normals = draw(st.one_of(st.none(), hnp.arrays(np.float64, (nv, 3), elements=elem)))
    params = dict(
        power=draw(st.one_of(st.floats(0, 1e4), st.sampled_from([-1.0, np.nan, 0.0]))),
        light=draw(st.tuples(anyfloat, anyfloat, anyfloat)),
        att=draw(st.tuples(st.floats(-1, 2), st.floats(-1, 2), st.floats(-1, 2))),
        cutoff=draw(st.one_of(st.floats(0, 90), st.sampled_from([180.0, 120.0, -5.0]))),
        shading=draw(st.sampled_from(["flat", "gouraud", "phong", "bad"])),
        lighting=draw(st.booleans()),
        world=draw(hnp.arrays(np.float64, (4, 4), elements=st.floats(-3, 3))),
        near=draw(st.sampled_from([0.1, 0.0, -1.0, 1.0])),
        far=draw(st.sampled_from([100.0, 0.5, np.inf])),
        fov=draw(st.sampled_from([45.0, 0.0, 179.9, 180.0])),
    )
    return pos, idx, normals, params


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scenes())
def test_random_input_gives_a_finite_image_or_a_shadelab_error(make_renderer, gl_context, scene):
    r = make_renderer((8, 8), dtype="f4", hdr=True)
    pos, idx, normals, p = scene
    try:
        mesh = sl.Mesh(pos, idx, normals=normals)
        e = sl.BasicEffect(lighting_enabled=p["lighting"], specular_power=p["power"], shading=p["shading"])
        e.world = p["world"]
        e.point_lights = [sl.PointLight(position=p["light"], attenuation=p["att"])]
        e.spot_lights = [sl.SpotLight(position=p["light"], cutoff=p["cutoff"])]
        cam = sl.Camera(near=p["near"], far=p["far"], fov_y=p["fov"])
        frame = r.render(mesh, e, camera=cam)
    except sl.ShadelabError:
        pass
    else:
        assert np.isfinite(frame.rgba).all()
    assert gl_context.ctx.error == "GL_NO_ERROR"



# ----------------------------------------------------------------------------- issue 13, item 5: misspelt attributes
@pytest.mark.parametrize("make, name, suggestion", [
    (sl.BasicEffect, "prefer_per_pixel_ligthing", "prefer_per_pixel_lighting"),
    (sl.BasicEffect, "point_light", "point_lights"),
    (sl.BasicEffect, "specular_powr", "specular_power"),
    (sl.AmbientEffect, "ambient_colour", "ambient_color"),
    (sl.DiffuseEffect, "light_directon", "light_direction"),
    (sl.SpecularEffect, "specular_intensty", "specular_intensity"),
    (sl.DirectionalLight, "directon", "direction"),
    (sl.PointLight, "attenuaton", "attenuation"),
    (sl.SpotLight, "cuttoff", "cutoff"),
    (sl.Material, "diffuse_colour", "diffuse_color"),
    (sl.Camera, "eyes", "eye"),
    (sl.Camera, "fovy", "fov_y"),
])
def test_a_misspelt_attribute_raises_with_a_did_you_mean(make, name, suggestion):
    obj = make()
    with pytest.raises(AttributeError,
                       match=rf"{type(obj).__name__} has no attribute '{name}'; did you mean '{suggestion}'\?"):
        setattr(obj, name, 1.0)
    assert name not in vars(obj)


def test_a_misspelt_renderer_attribute_raises_and_known_ones_still_set(renderer):
    with pytest.raises(AttributeError, match=r"Renderer has no attribute 'hrd'; did you mean 'hdr'\?"):
        renderer.hrd = True
    old = renderer.hdr
    renderer.hdr = not old       # a declared public attribute
    renderer.hdr = old
    renderer._scratch = 1        # the library's own (private) names are always settable
    del renderer._scratch


def test_known_attributes_still_set_and_render_after_a_refused_misspelling(renderer):
    e = lit_effect()
    with pytest.raises(AttributeError, match="did you mean 'prefer_per_pixel_lighting'"):
        e.prefer_per_pixel_ligthing = True
    e.prefer_per_pixel_lighting = True
    e.point_lights = [sl.PointLight(position=(0, 0, 2))]
    e.directional_light1 = sl.DirectionalLight(enabled=False)
    cam = sl.Camera()
    cam.eye = (0.0, 0.0, 4.0)
    assert e.shading == "phong"
    frame = renderer.render(sl.Mesh(TRI, [[0, 1, 2]], normals=[[0, 0, 1]] * 3), e, camera=cam)
    assert frame.rgba[frame.rgba.shape[0] // 2, frame.rgba.shape[1] // 2, 3] == 255


# ----------------------------------------------------------------------------- item 6: strings are never numbers
@pytest.mark.parametrize("make, name", [
    (lambda: sl.Camera(near="0.1"), "near"),
    (lambda: sl.Camera(far="100"), "far"),
    (lambda: sl.Camera(fov_y="45"), "fov_y"),
    (lambda: sl.Camera(aspect="1.5"), "aspect"),
    (lambda: sl.Camera(eye=(0, 0, "a")), "eye"),
    (lambda: sl.Camera(eye=("0", "0", "5")), "eye"),
    (lambda: sl.Camera(ortho_height=2.0, fov_y="45"), "fov_y"),
    (lambda: sl.camera.perspective("45", 1.0, 0.1, 10.0), "fov_y"),
    (lambda: sl.BasicEffect(specular_power="64"), "specular_power"),
    (lambda: sl.BasicEffect(alpha="0.5"), "alpha"),
    (lambda: sl.BasicEffect(fog_start="1"), "fog_start"),
    (lambda: sl.BasicEffect(diffuse_color=("1", "0", "0")), "diffuse_color"),
    (lambda: sl.BasicEffect(world=np.eye(4).astype(str)), "world"),
    (lambda: sl.Material(specular_power="64"), "specular_power"),
    (lambda: sl.SpotLight(cutoff="45"), "SpotLight.cutoff"),
    (lambda: sl.PointLight(attenuation=("1", "0", "0")), "PointLight.attenuation"),
    (lambda: sl.PointLight(position=["0", "0", "1"]), "PointLight.position"),
    (lambda: sl.AmbientEffect(ambient_intensity="0.1"), "ambient_intensity"),
    (lambda: sl.SpecularEffect(specular_power="64"), "specular_power"),
    (lambda: sl.DiffuseEffect(light_direction=["0", "-1", "0"]), "light_direction"),
    (lambda: sl.color_cube().transformed(np.eye(4).astype(str)), "matrix"),
    (lambda: sl.uv_sphere(radius="1"), "radius"),
    (lambda: sl.Mesh(TRI, [[0, 1, 2]]).face_normals(rtol="0.1"), "rtol"),
])
def test_strings_are_never_numbers(make, name):
    with pytest.raises(sl.InvalidArgumentError,
                       match=rf"^{re_escape(name)}: expected .*\(strings are never numbers\)$"):
        make()


def re_escape(s):
    import re

    return re.escape(s)


@pytest.mark.parametrize("make, match", [
    (lambda: sl.Camera(reversed_z=1), r"^reversed_z: expected True or False, got 1$"),
    (lambda: sl.Camera(reversed_z="yes"), r"^reversed_z: expected True or False, got 'yes'$"),
    (lambda: sl.Camera(eye=(0, 0, True)), r"^eye: expected 3 numbers, got \(0, 0, True\) \(bools are not numbers\)$"),
    (lambda: sl.BasicEffect(alpha=True), r"^alpha: expected a number, got True \(bools are not numbers\)$"),
])
def test_bools_are_bools_and_not_numbers(make, match):
    with pytest.raises(sl.InvalidArgumentError, match=match):
        make()


def test_renderer_refuses_a_non_bool_hdr(gl_context):
    with pytest.raises(sl.InvalidArgumentError, match=r"^hdr: expected True or False, got 1$"):
        sl.Renderer((8, 8), context=gl_context, hdr=1)


@pytest.mark.parametrize("make, match", [
    (lambda: sl.camera.look_at(np.zeros(3), np.array([0.0, 0.0, -5.0]), np.array([0.0, 0.0, 1.0])),
     r"^up: must not be parallel to the view direction \[0\.0, 0\.0, -5\.0\], got \[0\.0, 0\.0, 1\.0\]$"),
    (lambda: sl.BasicEffect(lighting_enabled=np.int64(1)), r"^lighting_enabled: expected True or False, got 1$"),
    (lambda: sl.BasicEffect(fog_mode=np.str_("fast")), r"fog_mode: expected one of .*, got 'fast'$"),
    (lambda: sl.Camera(fov_y=np.float64(200.0)), r"^fov_y: expected degrees in \(0, 180\), got 200\.0$"),
    (lambda: sl.Renderer(size=(np.float64(8.0), 8)), r"^size: expected integer width, got 8\.0$"),
])
def test_messages_print_plain_numbers_not_numpy_reprs(make, match):
    with pytest.raises(sl.InvalidArgumentError, match=match) as exc:
        make()
    assert "np." not in str(exc.value)


# ----------------------------------------------------------------------------- item 9: integer-typed colours
@pytest.mark.parametrize("dtype", [np.uint8, np.int32, np.int64, np.uint16])
def test_an_integer_array_colour_is_bytes_everywhere(dtype):
    c = np.array([255, 51, 0], dtype)
    want = (1.0, 51 / 255, 0.0)
    assert sl.Material(diffuse_color=c).diffuse_color == pytest.approx(want, abs=1e-15)
    assert sl.BasicEffect(emissive_color=c).emissive_color == pytest.approx(want, abs=1e-15)
    assert sl.PointLight(diffuse_color=c).diffuse_color == pytest.approx(want, abs=1e-15)
    assert sl.DiffuseEffect(diffuse_color=c).diffuse_color == pytest.approx(want, abs=1e-15)
    assert tuple(sl.Color.from_any(c))[:3] == pytest.approx(want, abs=1e-15)
    mesh = sl.Mesh(TRI, [[0, 1, 2]], colors=np.tile(c, (3, 1)))
    np.testing.assert_allclose(mesh.colors[:, :3], np.tile(want, (3, 1)).astype(np.float32), rtol=0, atol=0)
    tex = sl.Texture(np.tile(np.append(c, 255).astype(dtype), (2, 2, 1)))
    assert tex.data.dtype == np.uint8 and tex.data[1, 1].tolist() == [255, 51, 0, 255]


def test_an_integer_array_colour_out_of_0_255_is_refused():
    with pytest.raises(sl.InvalidArgumentError, match=r"^diffuse_color: an integer-typed colour \(int64\) is read as "
                                                      r"bytes 0\.\.255, got values in \[0, 300\]"):
        sl.Material(diffuse_color=np.array([300, 0, 0]))


def test_plain_integer_colours_above_1_warn_once_naming_the_argument():
    with pytest.warns(UserWarning, match=r"^diffuse_color: \[255, 128, 0\] are integers above 1, "
                                         r"which look like a 0\.\.255 colour") as rec:
        m = sl.Material(diffuse_color=[255, 128, 0])
    assert len(rec) == 1 and m.diffuse_color == (255.0, 128.0, 0.0)  # a warning, not a reinterpretation
    with pytest.warns(UserWarning, match=r"^PointLight\.specular_color: \(2, 2, 2\)") as rec:
        sl.PointLight(specular_color=(2, 2, 2))
    assert len(rec) == 1


def test_colours_that_do_not_look_like_bytes_do_not_warn():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sl.Material(diffuse_color=[1, 0, 1])          # integers, none above 1
        sl.Material(emissive_color=[2.0, 0.5, 0.0])   # floats above 1: HDR, on purpose
        sl.DirectionalLight(diffuse_color=np.array([255, 0, 0], np.uint8))  # bytes, read as such
