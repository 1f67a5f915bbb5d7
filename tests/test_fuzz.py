"""A fuzz test of the public API (issue 13): Mesh, BasicEffect, lights, Camera and scene dicts.

Hypothesis builds arguments from finite, non-finite, empty, huge, mis-shaped and wrongly
typed values.  Every case must either

* render (into a 16x16 float target, so that NaN cannot hide as black) an image in which
  every pixel is finite, or
* raise a :class:`shadelab.ShadelabError` whose message names one of the arguments given;

and after every case no moderngl, numpy or other exception has escaped, a NumPy overflow
warning (a value silently turned into inf) counts as an escape, and GL reports no error.
At the end the GL objects the driver holds are counted (``glIs*``, as the soak test does):
nothing created by a case may be left alive.

The run is deterministic (``derandomize=True``) and bounded (``max_examples`` per test);
the number of cases, by outcome, is printed in the terminal summary and asserted by the
last test of the module.
"""

from __future__ import annotations

import gc
import math
import warnings
from collections import Counter
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from test_reliability import gl_name_bound, live_gl_names

import shadelab as sl
from shadelab.errors import ShadelabError

FUZZ: Counter = Counter()          # (kind, outcome) -> cases
SIZE = (16, 16)
#: the least number of cases the module must have run (what the lead reports)
MIN_CASES = 1000

FUZZ_SETTINGS = settings(derandomize=True, deadline=None, database=None, print_blob=False,
                         suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                HealthCheck.filter_too_much])


def fuzz(n: int):
    return settings(FUZZ_SETTINGS, max_examples=n)


# ----------------------------------------------------------------------------- harness

class _Summary:
    """Prints the case counts in the terminal summary (registered by the module fixture)."""

    def pytest_terminal_summary(self, terminalreporter):
        if not FUZZ:
            return
        kinds = sorted({k for k, _ in FUZZ})
        total = sum(FUZZ.values())
        terminalreporter.section("shadelab fuzz")
        for k in kinds:
            terminalreporter.write_line(
                f"{k:>10}: {FUZZ[k, 'rendered']:5d} rendered, {FUZZ[k, 'raised']:5d} raised a shadelab error")
        terminalreporter.write_line(f"{'total':>10}: {total} cases")


@pytest.fixture(scope="module")
def rig(gl_context, request):
    """Two 16x16 f4 HDR renderers on the session context (normal and reversed-Z depth),
    shared by every case, and the driver's live GL objects before the fuzzing."""
    plugin = _Summary()
    if request.config.pluginmanager.get_plugin("shadelab-fuzz") is None:
        request.config.pluginmanager.register(plugin, "shadelab-fuzz")
    gc.collect()
    gl_context.gc()
    before = live_gl_names(gl_context, gl_name_bound(gl_context))
    r = sl.Renderer(SIZE, dtype="f4", hdr=True, context=gl_context)
    rz = sl.Renderer(SIZE, dtype="f4", hdr=True, context=gl_context, reversed_z=True)
    # warm-up: the objects every frame needs exist before the baseline
    for rr, cam in ((r, sl.Camera()), (rz, sl.Camera(reversed_z=True))):
        rr.render(sl.plane(), sl.BasicEffect(), camera=cam)
    gc.collect()
    gl_context.gc()
    state = {"r": r, "rz": rz, "ctx": gl_context, "before": before,
             "base": live_gl_names(gl_context, gl_name_bound(gl_context)),
             "programs": len(r.programs) + len(rz.programs)}
    yield state
    r.release()
    rz.release()


def _pick(rig: dict, camera: Any):
    return rig["rz"] if isinstance(camera, sl.Camera) and camera.reversed_z is True else rig["r"]


def _names_in(msg: str, names) -> bool:
    return any(n in msg for n in names)


def check_case(rig: dict, kind: str, names, run: Callable[[], Any], must_raise: str | None = None) -> None:
    """Run one case: ``run()`` builds the arguments and returns (draws, camera) to render, or raises.

    ``names``: the argument names (or key paths) the case gave; a shadelab error must name one.
    ``must_raise``: why this case has to raise (a rule of the API, e.g. a string for a number).
    """
    ctx = rig["ctx"].ctx
    assert ctx.error == "GL_NO_ERROR"
    with warnings.catch_warnings():
        # a NumPy overflow / invalid-value warning means a value silently became inf or NaN
        warnings.simplefilter("error", RuntimeWarning)
        warnings.filterwarnings("ignore", message="Camera far/near", category=RuntimeWarning)
        warnings.simplefilter("ignore", UserWarning)          # e.g. "looks like a 0..255 colour"
        try:
            draws, camera = run()
            renderer = _pick(rig, camera)
            rgba = renderer.render(draws, camera=camera).rgba
        except ShadelabError as exc:
            msg = str(exc)
            assert _names_in(msg, names), f"{kind}: the message names none of {sorted(names)}: {msg!r}"
            FUZZ[kind, "raised"] += 1
        else:
            bad = int(np.count_nonzero(~np.isfinite(rgba)))
            assert bad == 0, f"{kind}: {bad} non-finite values in the image"
            assert must_raise is None, f"{kind}: rendered although {must_raise}"
            FUZZ[kind, "rendered"] += 1
        finally:
            err = ctx.error
    assert err == "GL_NO_ERROR", f"{kind}: GL error {err} left behind"


# ----------------------------------------------------------------------------- values

_HUGE = (1e30, -1e30, 3.5e38, -3.5e38, 1e300, -1e300, 1.7976931348623157e308)
_TINY = (1e-30, -1e-30, 1e-45, 5e-324, -5e-324)
_NONFINITE = (math.nan, math.inf, -math.inf)

sane = st.floats(-4.0, 4.0, allow_nan=False, allow_infinity=False)
positive = st.floats(0.05, 8.0)
extreme = st.sampled_from(_HUGE + _TINY + _NONFINITE + (0.0, -0.0))
any_float = st.floats(allow_nan=True, allow_infinity=True)
#: values that are not numbers by any rule
not_number = st.sampled_from(["1.5", "", "nan", "abc", None, b"\x01", (), [], {}, object(), 1j, [1.0], (2.0, 3.0)])
wrong_number = st.one_of(not_number, st.booleans())


def mostly(good, bad, percent: int = 85):
    """``good`` ``percent`` % of the time, else ``bad`` (so that cases with several arguments
    still render often enough)."""
    return st.integers(0, 99).flatmap(lambda i: good if i < percent else bad)


def number(good=sane):
    """Mostly ``good``; else extreme, arbitrary, numpy-scalar, integer or not a number."""
    return mostly(st.one_of(good, good.map(np.float32), good.map(np.float64)),
                  st.one_of(extreme, any_float, st.integers(-3, 3), st.integers(-2**70, 2**70), wrong_number))


def vector(n=3, good=sane):
    """Mostly ``n`` good numbers; else extreme entries, wrong length, strings, arrays of odd dtypes."""
    ok = st.tuples(*[good] * n)
    return mostly(st.one_of(ok, ok.map(list), ok.map(np.array), ok.map(lambda v: np.array(v, np.float32))), st.one_of(
        st.tuples(*[st.one_of(good, extreme)] * n),
        st.lists(good, min_size=0, max_size=5),
        st.tuples(*[st.one_of(good, wrong_number)] * n),
        ok.map(lambda v: np.array(v).astype(str)),
        ok.map(lambda v: np.array(v) > 0),
        ok.map(lambda v: np.array(v, complex)),
        ok.map(lambda v: np.array(v).reshape(n, 1)),
        not_number, number(),
    ))


unit = st.floats(0.0, 1.0)
color = st.one_of(vector(3, unit), vector(3, unit), vector(3, st.floats(0.0, 50.0)),
                  st.sampled_from([np.array([255, 128, 0], np.uint8), np.array([300, 0, 0], np.int32),
                                   np.array([-1, 0, 0], np.int64), [255, 128, 0], (np.int64(1), 0, 0)]),
                  st.sampled_from(["red", "CornflowerBlue", "#336699", "#33669980", "notacolour", "#12"]),
                  st.just(sl.Color.Yellow), st.just((1e9, 0.0, 0.0)), st.just((2e9, 0.0, 0.0)))


def flag():
    return mostly(st.booleans(), st.sampled_from([0, 1, "true", "yes", None, np.bool_(True), 1.0]))


def choice(options):
    return mostly(st.sampled_from(options), st.sampled_from([o.upper() for o in options] + ["", None, 1, "phong "]))


def _is_str_number(v: Any) -> bool:
    """A string where a number (or an array of numbers) is expected: the API must refuse it."""
    if isinstance(v, (str, bytes)):
        return True
    if isinstance(v, np.ndarray):
        return v.dtype.kind in "SU"
    if isinstance(v, (list, tuple)):
        return any(_is_str_number(x) for x in v)
    return False


# ----------------------------------------------------------------------------- Mesh

_DTYPES = (np.float64, np.float32, np.float16, np.int32, np.int64, np.uint8, np.bool_, np.complex128, str, object)


def _cast(a: np.ndarray, dtype) -> Any:
    with np.errstate(all="ignore"):
        return a.astype(dtype)


def mesh_array(draw, n: int, width: int, lo: float = -1.5, hi: float = 1.5):
    """An (n, width) attribute, often well formed, sometimes bad in one way."""
    kind = draw(st.sampled_from(["ok"] * 10 + ["extreme", "shape", "rows", "dtype", "list", "ragged", "empty"]))
    elems = st.floats(lo, hi)
    if kind == "extreme":
        elems = st.one_of(elems, extreme)
    a = draw(hnp.arrays(np.float64, (n, width), elements=elems))
    if kind == "shape":
        return a.reshape(-1) if draw(st.booleans()) else np.zeros((n, width + draw(st.sampled_from([-1, 1, 2]))))
    if kind == "rows":
        return np.zeros((n + draw(st.sampled_from([-1, 1, 5])), width)) if n else np.zeros((3, width))
    if kind == "dtype":
        return _cast(a, draw(st.sampled_from(_DTYPES[1:])))
    if kind == "list":
        return a.tolist()
    if kind == "ragged":
        rows = a.tolist() + [[0.0]]
        return rows
    if kind == "empty":
        return np.zeros((0, width))
    return a


@st.composite
def meshes(draw):
    """(kwargs for Mesh, effect kwargs): a mesh built from fuzzed arrays, and how to draw it."""
    n = draw(st.sampled_from([0, 3, 4, 6, 9]))
    kw: dict[str, Any] = {"positions": mesh_array(draw, n, 3)}
    mode = draw(st.sampled_from(["valid"] * 6 + ["none", "oob", "neg", "float", "shape", "flat", "uint64", "list"]))
    if mode != "none":
        m = max(n, 1)
        tris = draw(hnp.arrays(np.int64, (draw(st.integers(0, 4)), 3), elements=st.integers(0, m - 1)))
        if mode == "oob":
            tris = np.append(tris, [[0, m, m + 7]], axis=0)
        elif mode == "neg":
            tris = np.append(tris, [[0, -1, 1]], axis=0)
        elif mode == "float":
            tris = tris.astype(np.float64)
        elif mode == "shape":
            tris = tris.reshape(-1)[:-1] if tris.size else np.zeros((2, 2), np.int64)
        elif mode == "flat":
            tris = tris.reshape(-1)
        elif mode == "uint64":
            tris = tris.astype(np.uint64)
        elif mode == "list":
            tris = tris.tolist()
        kw["indices"] = tris
    if draw(st.booleans()):
        kw["normals"] = mesh_array(draw, n, 3, -2.0, 2.0)
    if draw(st.booleans()):
        kw["colors"] = mesh_array(draw, n, draw(st.sampled_from([3, 4])), 0.0, 1.0)
    if draw(st.integers(0, 3)) == 0:
        kw["texcoords"] = mesh_array(draw, n, 2, -2.0, 2.0)
    return kw


_MESH_EFFECTS = [
    {},
    {"vertex_color_enabled": True},
    {"lighting_enabled": True},
    {"lighting_enabled": True, "shading": "phong"},
    {"lighting_enabled": True, "shading": "flat", "vertex_color_enabled": True},
    {"texture_enabled": True},
]
_TEXTURE = sl.Texture(np.linspace(0.0, 1.0, 4 * 4 * 4, dtype=np.float32).reshape(4, 4, 4))


@pytest.mark.gl
@fuzz(250)
@given(kw=meshes(), how=st.sampled_from(range(len(_MESH_EFFECTS))), ortho=st.booleans())
@example(kw={"positions": [[-1, -1, 0], [1, -1, 0], [0, 1, 0]], "indices": [[0, 1, 2]],
             "texcoords": np.full((3, 2), 3e38)}, how=5, ortho=False)     # NaN texels from LOD overflow
@example(kw={"positions": np.zeros((0, 3), complex), "indices": np.zeros((0, 3), np.int64)},
         how=0, ortho=False)                                              # ComplexWarning from the cast
@example(kw={"positions": [[-1, -1, 0], [1, -1, 0], [0, 1, 0]], "normals": [[0, 0, 1]] * 3,
             "colors": np.full((3, 3), 3e38)}, how=4, ortho=False)        # inf lit colour
def test_fuzz_mesh(rig, kw, how, ortho):
    ekw = dict(_MESH_EFFECTS[how])
    if ekw.get("texture_enabled"):
        ekw["texture"] = _TEXTURE

    def run():
        mesh = sl.Mesh(**kw)
        cam = sl.Camera(eye=(0.5, 0.7, 4.0), ortho_height=4.0 if ortho else None)
        return [(mesh, sl.BasicEffect(**ekw))], cam

    check_case(rig, "Mesh", set(kw) | {"draws[0] mesh"}, run)


# ----------------------------------------------------------------------------- lights

@st.composite
def directional_kw(draw):
    fields = {"direction": vector(), "diffuse_color": color, "specular_color": color,
              "ambient_color": color, "enabled": flag()}
    return {k: draw(v) for k, v in fields.items() if draw(st.booleans())}


@st.composite
def point_kw(draw, spot=False):
    fields = {"position": vector(), "diffuse_color": color, "specular_color": color, "ambient_color": color,
              "attenuation": vector(3, st.floats(0.0, 2.0)), "enabled": flag()}
    if spot:
        fields.update(direction=vector(), cutoff=number(st.sampled_from([0.0, 5.0, 30.0, 45.0, 89.9, 90.0, 180.0])),
                      exponent=number(st.floats(0.0, 128.0)),
                      inner_cutoff=st.one_of(st.none(), number(st.floats(0.0, 90.0))))
    out = {k: draw(v) for k, v in fields.items() if draw(st.booleans())}
    if draw(st.integers(0, 9)) == 0:
        out["intensity"] = 1.0  # not a field
    return out


_LIGHT_CLASSES = {"directional": sl.DirectionalLight, "point": sl.PointLight, "spot": sl.SpotLight}


@pytest.mark.gl
@fuzz(250)
@given(lights=st.lists(st.one_of(st.tuples(st.just("directional"), directional_kw()),
                                 st.tuples(st.just("point"), point_kw()),
                                 st.tuples(st.just("spot"), point_kw(spot=True))), min_size=1, max_size=3),
       shading=st.sampled_from(["gouraud", "phong", "flat"]), setattr_=st.booleans())
@example(lights=[("point", {"attenuation": (1e-45, 0.0, 0.0)})], shading="phong", setattr_=False)
def test_fuzz_lights(rig, lights, shading, setattr_):
    names = {k for _, kw in lights for k in kw} | {"lights", "Light"}

    def run():
        e = sl.BasicEffect(lighting_enabled=True, shading=shading, specular_power=8.0)
        e.directional_light0.enabled = False
        for kind, kw in lights:
            cls = _LIGHT_CLASSES[kind]
            if setattr_:
                light = cls()
                for k, v in kw.items():
                    setattr(light, k, v)
            else:
                light = cls(**kw)
            if kind == "directional":
                e.directional_light1 = light
            elif kind == "point":
                e.point_lights = [*e.point_lights, light]
            else:
                e.spot_lights = [*e.spot_lights, light]
        return [(sl.uv_sphere(6, 12), e)], sl.Camera(eye=(0.0, 0.5, 4.0))

    strings = any(_is_str_number(v) for _, kw in lights for k, v in kw.items()
                  if k not in ("diffuse_color", "specular_color", "ambient_color"))
    try:
        check_case(rig, "lights", names, run, "a string was given for a number" if strings else None)
    except AttributeError as exc:  # an unknown field set with setattr (or given as a keyword)
        assert "intensity" in str(exc)


# ----------------------------------------------------------------------------- BasicEffect

def _matrix():
    good = st.one_of(st.just(np.eye(4)), st.builds(lambda s, t: sl.scaling((s, s, s)) @ sl.translation(t),
                                                   st.floats(0.2, 2.0), st.tuples(sane, sane, sane)),
                     st.builds(sl.rotation_y, st.floats(-360, 360)))
    return st.one_of(good, good, good,
                     good.map(lambda m: m.reshape(-1)), good.map(lambda m: m.tolist()),
                     st.sampled_from([np.zeros((4, 4)), np.diag([1e-30] * 3 + [1.0]), np.diag([1e30] * 3 + [1.0]),
                                      np.diag([1e300] * 3 + [1.0]), np.full((4, 4), np.nan), np.eye(3), np.eye(4) * -1,
                                      np.eye(4).astype(str), "identity", None, np.diag([1.0, 1.0, 0.0, 1.0])]))


EFFECT_PROPS: dict[str, Any] = {
    "diffuse_color": color, "emissive_color": color, "specular_color": color,
    "ambient_color": st.one_of(st.none(), color),
    "specular_power": number(st.sampled_from([0.0, 1e-3, 1.0, 16.0, 128.0, 1e4])),
    "alpha": number(unit), "ambient_light_color": color,
    "lighting_enabled": flag(), "prefer_per_pixel_lighting": flag(), "vertex_color_enabled": flag(),
    "shading": st.one_of(st.none(), choice(("flat", "gouraud", "phong"))),
    "specular_model": choice(("blinn", "phong")), "local_viewer": flag(),
    "fog_enabled": flag(), "fog_mode": choice(("linear", "exp", "exp2")),
    "fog_start": number(st.floats(-10, 10)), "fog_end": number(st.floats(-10, 10)),
    "fog_density": number(st.floats(0.0, 5.0)), "fog_color": color,
    "two_sided": flag(), "cull": choice(("none", "back", "front")),
    "blend": choice(("opaque", "alpha", "premultiplied")), "depth_sort": choice(("object", "triangles")),
    "world": _matrix(), "view": _matrix(), "projection": _matrix(),
    "texture_enabled": flag(),
    "texture": st.one_of(st.none(), st.just(_TEXTURE), st.just(np.ones((2, 2, 4))), st.just("tex.png")),
    "back_material": st.one_of(st.none(), st.just(sl.Material(diffuse_color=(1.0, 0.2, 0.1))), st.just({})),
    "material": st.one_of(st.just(sl.Material(specular_power=4.0)), st.just("matte")),
}
_NUMBER_PROPS = {"specular_power", "alpha", "fog_start", "fog_end", "fog_density", "world", "view", "projection"}


@st.composite
def effect_kw(draw):
    keys = draw(st.lists(st.sampled_from(sorted(EFFECT_PROPS)), max_size=9, unique=True))
    kw = {k: draw(EFFECT_PROPS[k]) for k in keys}
    if draw(st.integers(0, 14)) == 0:   # a misspelling: refused with a did-you-mean, never stored
        kw[draw(st.sampled_from(["prefer_per_pixel_ligthing", "difuse_color", "specularPower"]))] = True
    return kw


_MISSPELT = ("prefer_per_pixel_ligthing", "difuse_color", "specularPower")


@pytest.mark.gl
@fuzz(300)
@given(kw=effect_kw(), setattr_=st.booleans(), camera=st.booleans(), lights=st.integers(0, 2),
       mesh=st.sampled_from(["sphere", "plane", "empty"]))
@example(kw={"lighting_enabled": True, "world": np.diag([1e300] * 3 + [1.0])}, setattr_=False, camera=True,
         lights=0, mesh="sphere")
@example(kw={"lighting_enabled": True, "diffuse_color": (1e300, 1.0, 1.0)}, setattr_=False, camera=True,
         lights=0, mesh="sphere")
def test_fuzz_effect(rig, kw, setattr_, camera, lights, mesh):
    def run():
        if setattr_:
            e = sl.BasicEffect()
            for k, v in kw.items():
                setattr(e, k, v)
        else:
            e = sl.BasicEffect(**kw)
        for i in range(lights):
            e.point_lights = [*e.point_lights, sl.PointLight(position=(1.0 + i, 2.0, 3.0))]
        m = {"sphere": sl.uv_sphere(6, 12), "plane": sl.plane(2.0, 2),
             "empty": sl.Mesh(np.zeros((0, 3)), np.zeros((0, 3), np.uint32))}[mesh]
        return [(m, e)], (sl.Camera(eye=(0.3, 0.5, 4.0)) if camera else None)

    strings = any(_is_str_number(v) for k, v in kw.items() if k in _NUMBER_PROPS)
    misspelt = [k for k in kw if k in _MISSPELT]
    try:
        check_case(rig, "effect", set(kw) | {"draws[0]", "texture", "world", "lights", "material"}, run,
                   "a string was given for a number" if strings else
                   "a misspelt property was given" if misspelt else None)
    except AttributeError as exc:   # setattr of a misspelt name (the constructor raises a shadelab error)
        assert misspelt and setattr_ and "did you mean" in str(exc), exc


# ----------------------------------------------------------------------------- Camera

CAMERA_FIELDS: dict[str, Any] = {
    "eye": vector(3, st.floats(-8.0, 8.0)), "target": vector(3, st.floats(-1.0, 1.0)),
    "up": vector(3, st.sampled_from([0.0, 1.0, -1.0, 0.3])),
    "fov_y": number(st.floats(1.0, 179.0)), "near": number(st.floats(1e-3, 1.0)),
    "far": number(st.sampled_from([2.0, 10.0, 100.0, 1e5, 1e7])),
    "aspect": st.one_of(st.none(), number(st.floats(0.1, 10.0))),
    "ortho_height": st.one_of(st.none(), st.none(), number(st.floats(0.5, 10.0))),
    "reversed_z": flag(),
}


@st.composite
def camera_kw(draw):
    return {k: draw(v) for k, v in CAMERA_FIELDS.items() if draw(st.booleans())}


@pytest.mark.gl
@fuzz(250)
@given(kw=camera_kw(), mutate=st.booleans())
@example(kw={"eye": (0.0, 0.0, 1e300)}, mutate=False)
def test_fuzz_camera(rig, kw, mutate):
    def run():
        if mutate:     # fields set after construction are checked when the frame is planned
            cam = sl.Camera()
            for k, v in kw.items():
                setattr(cam, k, v)
        else:
            cam = sl.Camera(**kw)
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.8, 0.5, 0.2))
        e.point_lights = [sl.PointLight(position=(2.0, 3.0, 4.0))]
        return [(sl.uv_sphere(6, 12), e)], cam

    strings = any(_is_str_number(v) for k, v in kw.items())
    # "up" may be named when only eye or target was given: the default up is then parallel to the view
    check_case(rig, "Camera", set(kw) | {"camera", "up"}, run, "a string was given for a number" if strings else None)


# ----------------------------------------------------------------------------- scene dicts

def _table(fields: dict[str, Any], unknown=("colour", "diffuse", "intensity", "eyes")):
    @st.composite
    def build(draw):
        d = {k: draw(v) for k, v in fields.items() if draw(st.integers(0, 2)) == 0}
        if draw(st.integers(0, 11)) == 0:
            d[draw(st.sampled_from(unknown))] = 1.0
        return d
    return build()


def _plainify(v: Any) -> Any:
    """Scene dicts come from TOML/JSON: plain lists, numbers, strings and bools (mostly)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, tuple):
        return [_plainify(x) for x in v]
    if isinstance(v, sl.Color):
        return list(v)
    return v


def _plain_strategy(s):
    return s.map(_plainify)


_SCENE_EFFECT = {k: _plain_strategy(v) for k, v in EFFECT_PROPS.items()
                 if k not in ("world", "view", "projection", "texture", "back_material", "material")}
_SCENE_EFFECT["default_lighting"] = flag()
_SCENE_EFFECT["material"] = _table({"diffuse_color": _plain_strategy(color), "specular_power": number(positive)})
_SCENE_EFFECT["point_lights"] = st.lists(_table({"position": _plain_strategy(vector()),
                                                 "attenuation": _plain_strategy(vector(3, st.floats(0.0, 1.0)))}),
                                         max_size=2)
_SCENE_EFFECT["spot_lights"] = st.lists(_table({"position": _plain_strategy(vector()),
                                                "cutoff": number(st.floats(0, 90))}),
                                        max_size=2)
_SCENE_EFFECT["directional_light0"] = _table({"direction": _plain_strategy(vector()), "enabled": flag()})

_PRIMITIVE = st.fixed_dictionaries({"primitive": st.sampled_from(["cube", "plane", "uv_sphere", "icosphere", "torus",
                                                                  "sphere", "color_cube"])},
                                   optional={"params": st.sampled_from([{}, {"size": 2.0}, {"subdivisions": 1},
                                                                        {"stacks": 4, "slices": 8}, {"size": "2"},
                                                                        {"size": -1.0}, {"sise": 1.0},
                                                                        {"stacks": 1e9}, {"stacks": 2.5}])})
_INLINE = st.fixed_dictionaries({"positions": st.sampled_from([[[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                                                              [[0, 0, 0], [1, 0, 0], [0, "1", 0]],
                                                              [[0, 0, 0], [1, 0, 0]],
                                                              [[1e300, 0, 0], [1, 0, 0], [0, 1, 0]]]),
                                 "indices": st.sampled_from([[[0, 1, 2]], [[0, 1, 3]], [0, 1, 2], [[0, 1]], "0 1 2"])},
                                optional={"normals": st.sampled_from([[[0, 0, 1]] * 3, [[0, 0, 1]] * 2]),
                                          "colors": st.sampled_from([[[1, 0, 0]] * 3, [[2, 0, 0, 1]] * 3])})
_TRANSFORM = _table({"translate": _plain_strategy(vector()), "rotate": _plain_strategy(vector(3, st.floats(-360, 360))),
                     "scale": st.one_of(number(st.floats(0.2, 2.0)), _plain_strategy(vector(3, st.floats(0.2, 2.0)))),
                     "matrix": _plain_strategy(_matrix())})


@st.composite
def scene_mesh(draw):
    d = dict(draw(st.one_of(_PRIMITIVE, _PRIMITIVE, _INLINE)))
    if draw(st.booleans()):
        d["effect"] = draw(_table(_SCENE_EFFECT, unknown=("colour", "world", "diffuse", "lighting")))
    if draw(st.integers(0, 2)) == 0:
        d["transform"] = draw(_TRANSFORM)
    if draw(st.integers(0, 5)) == 0:
        d["compute_normals"] = draw(st.sampled_from([True, False, "area", "angle", "mean", "median", 1]))
    if draw(st.integers(0, 9)) == 0:
        d["name"] = draw(st.sampled_from(["a", 3, None]))
    return d


_SCENE = {
    "version": st.sampled_from([1, 2, "1"]), "size": st.sampled_from([[16, 16], [0, 4], [4.5, 4], "16x16"]),
    "dtype": st.sampled_from(["u1", "f2", "f4", "f8"]), "hdr": flag(), "srgb": flag(),
    "background": _plain_strategy(st.one_of(vector(4, unit), color)),
    "camera": _table({k: _plain_strategy(v) for k, v in CAMERA_FIELDS.items()}),
    "meshes": st.one_of(st.lists(scene_mesh(), min_size=1, max_size=2), st.lists(scene_mesh(), min_size=1, max_size=2),
                        st.sampled_from([[], {}, "cube", [1]])),
}


def _keys(d: Any, out: set) -> set:
    if isinstance(d, dict):
        for k, v in d.items():
            out.add(str(k))
            _keys(v, out)
    elif isinstance(d, list):
        for v in d:
            _keys(v, out)
    return out


@pytest.mark.gl
@fuzz(250)
@given(d=_table(_SCENE, unknown=("meshs", "camra", "sizes", "background_color")))
def test_fuzz_scene_dict(rig, d):
    def run():
        scene = sl.Scene.from_dict(d)
        return scene.draws(), scene.camera

    check_case(rig, "scene", _keys(d, {"scene", "version", "meshes"}), run)


# ----------------------------------------------------------------------------- regressions
# Defects the fuzzing found, each reduced to one case (each failed before its fix): the case
# either raises a shadelab error naming ``name`` or, with ``name`` None, renders finite.

def _lit(**kw):
    e = sl.BasicEffect(lighting_enabled=True, shading="phong", **kw)
    return e


def _with(e, **attrs):
    for k, v in attrs.items():
        if k in ("point_lights", "spot_lights"):
            setattr(e, k, v)
        else:
            setattr(e.directional_light0, k, v)
    return e


_TRI = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]]
_OBLIQUE = sl.Camera(eye=(4.0, 4.0, 4.0))
REGRESSIONS = {
    # a colour beyond float32 became inf in its uniform: inf (HDR) or NaN (inf * 0) pixels
    "diffuse_color 1e300": ("diffuse_color", lambda: (sl.uv_sphere(6, 12), _lit(diffuse_color=(1e300, 1, 1)))),
    "ambient_light_color 1e300": ("ambient_light_color",
                                  lambda: (sl.uv_sphere(6, 12), _lit(ambient_light_color=(1e300, 0, 0)))),
    # a float32-finite colour whose lit sum overflows (3.5e38 ambient + 3.5e38 diffuse light)
    "light colours 3.5e38": ("ambient_color", lambda: (sl.uv_sphere(6, 12), _with(
        _lit(), ambient_color=(3.4e38, 0, 0), diffuse_color=(3.4e38, 0, 0)))),
    # numbers beyond float32 were cast to inf silently
    "specular_power 1e300": ("specular_power", lambda: (sl.uv_sphere(6, 12), _lit(specular_power=1e300))),
    "fog_end 1e300": ("fog_end", lambda: (sl.uv_sphere(6, 12), sl.BasicEffect(fog_enabled=True, fog_end=1e300))),
    "spot exponent 1e300": ("exponent", lambda: (sl.uv_sphere(6, 12), _with(
        _lit(), spot_lights=[sl.SpotLight(position=(0, 0, 2), exponent=1e300)]))),
    "point light position 1e300": ("position", lambda: (sl.uv_sphere(6, 12), _with(
        _lit(), point_lights=[sl.PointLight(position=(1e300, 0, 0))]))),
    # world @ view beyond float32: Python's OverflowError escaped from the normal-matrix check
    "world 1e300": ("world", lambda: (sl.uv_sphere(6, 12), _lit(world=np.diag([1e300] * 3 + [1.0])))),
    # each inside float32, the camera's rotation sums them beyond it
    "world @ view overflows": ("world", lambda: (sl.uv_sphere(6, 12), _lit(world=sl.translation((3.4e38,) * 3)),
                                                 _OBLIQUE)),
    # a light inside float32 whose view-space position is not
    "light position @ view overflows": ("point_lights[0].position", lambda: (sl.uv_sphere(6, 12), _with(
        _lit(), point_lights=[sl.PointLight(position=(3.4e38,) * 3)]), _OBLIQUE)),
    # texture coordinates whose LOD derivatives overflow: NaN texels
    "texcoords 3e38": ("texcoords", lambda: (sl.Mesh(_TRI, [0, 1, 2], texcoords=np.full((3, 2), 3e38)),
                                             sl.BasicEffect(texture_enabled=True, texture=_TEXTURE))),
    "mesh colors 3e38": ("colors", lambda: (sl.Mesh(_TRI, [0, 1, 2], normals=[[0, 0, 1]] * 3,
                                                    colors=np.full((3, 3), 3e38)),
                                            _with(_lit(vertex_color_enabled=True, ambient_light_color=(1, 1, 1)),
                                                  direction=(0, 0, -1), ambient_color=(1, 1, 1)))),
}


@pytest.mark.gl
@pytest.mark.parametrize("case", sorted(REGRESSIONS))
def test_fuzz_regression(rig, case):
    name, build = REGRESSIONS[case]

    def run():
        mesh, effect, *camera = build()
        return [(mesh, effect)], camera[0] if camera else sl.Camera(eye=(0.0, 0.0, 4.0))

    check_case(rig, "regression", {name}, run, must_raise=f"{case} must be refused")


CAMERA_REGRESSIONS = {
    # the eye beyond float32 was reported as "up: must not be parallel to the view direction [nan, nan, nan]"
    "eye 1e300": ("eye", {"eye": (0.0, 0.0, 1e300)}),
    # an orthographic camera took aspect 0 and failed at render with "right: must differ from left"
    "ortho aspect 0": ("aspect", {"aspect": 0.0, "ortho_height": 2.0}),
    # a tiny fov gave a projection beyond float32 (1 / tan(fov / 2) = 1e46)
    "fov_y 1e-45": ("projection", {"fov_y": 1e-45}),
    "ortho_height 1e-300": ("projection", {"ortho_height": 1e-300}),
}


@pytest.mark.gl
@pytest.mark.parametrize("case", sorted(CAMERA_REGRESSIONS))
def test_fuzz_camera_regression(rig, case):
    name, kw = CAMERA_REGRESSIONS[case]
    check_case(rig, "regression", {name}, lambda: ([(sl.uv_sphere(6, 12), _lit())], sl.Camera(**kw)),
               must_raise=f"{case} must be refused")


@pytest.mark.gl
@pytest.mark.parametrize("field, value", [("far", "1.5"), ("near", None), ("aspect", 0.0), ("ortho_height", "2")])
def test_camera_fields_set_after_construction_are_checked_at_render(rig, field, value):
    # Camera().far = '1.5' then a render raised TypeError (far / near) from projection_for
    cam = sl.Camera(ortho_height=2.0) if field == "aspect" else sl.Camera()
    setattr(cam, field, value)
    check_case(rig, "regression", {field}, lambda: ([(sl.uv_sphere(6, 12), _lit())], cam),
               must_raise=f"{field}={value!r} must be refused")


@pytest.mark.gl
@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_huge_and_tiny_light_directions_light_as_unit_ones(rig, scale):
    # a direction is only normalised: (1e300, -1e300, -1e300) overflowed its norm (a NumPy warning,
    # then a zero direction: an unlit sphere), (1e-300, ...) underflowed it
    cam = sl.Camera(eye=(0.0, 0.0, 4.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        for kind in ("directional", "spot"):
            imgs = []
            for s in (1.0, scale):
                e = _lit()
                if kind == "directional":
                    e.directional_light0.direction = (s, -s, -s)
                else:
                    e.directional_light0.enabled = False
                    e.spot_lights = [sl.SpotLight(position=(-2.0, 2.0, 2.0), direction=(s, -s, -s), cutoff=60.0)]
                imgs.append(rig["r"].render(sl.uv_sphere(6, 12), e, camera=cam).rgba)
            assert imgs[0].max() > 0.2
            np.testing.assert_array_equal(imgs[1], imgs[0])
        np.testing.assert_allclose(sl.rotation((0.0, scale, scale), 30.0), sl.rotation((0.0, 1.0, 1.0), 30.0),
                                   rtol=0, atol=1e-15)


@pytest.mark.gl
def test_clear_color_beyond_float32_is_refused(rig):
    with pytest.raises(sl.InvalidArgumentError, match="clear_color"):
        rig["r"].render(sl.plane(), sl.BasicEffect(), clear_color=(1e300, 0.0, 0.0, 1.0))
    assert rig["ctx"].ctx.error == "GL_NO_ERROR"


def test_scene_background_beyond_float32_is_refused():
    with pytest.raises(sl.InvalidArgumentError, match="background"):
        sl.Scene.from_dict({"background": [1e300, 0, 0, 1], "meshes": [{"primitive": "cube"}]})


def test_colour_limits_are_inclusive():
    # MAX_COLOR itself is a colour; anything above it is not
    assert sl.BasicEffect(diffuse_color=(1e9, 0, 0)).diffuse_color == (1e9, 0.0, 0.0)
    with pytest.raises(sl.InvalidArgumentError, match="diffuse_color"):
        sl.BasicEffect(diffuse_color=(2e9, 0, 0))
    assert sl.Mesh(_TRI, [0, 1, 2], texcoords=[[2.0 ** 24, 0]] * 3).texcoords[0, 0] == 2.0 ** 24


# ----------------------------------------------------------------------------- nothing left behind

@pytest.mark.gl
def test_fuzz_leaves_nothing_behind(rig):
    """Run last: every case's meshes and textures are gone and GL holds what it held before."""
    r, rz, ctx = rig["r"], rig["rz"], rig["ctx"]
    for rr in (r, rz):
        rr.forget(_TEXTURE)            # the one texture the module itself holds
    sl.scene.codec.MESH_CACHE.clear()  # scenes keep their last 32 primitives alive on purpose (an LRU)
    gc.collect()
    ctx.gc()
    assert r.n_cached_meshes == rz.n_cached_meshes == r.n_cached_textures == rz.n_cached_textures == 0
    now = live_gl_names(ctx, gl_name_bound(ctx))
    grown = len(r.programs) + len(rz.programs) - rig["programs"]
    base = rig["base"]
    assert {k: v for k, v in now.items() if k not in ("Program", "Shader")} == \
        {k: v for k, v in base.items() if k not in ("Program", "Shader")}
    assert now["Program"] == base["Program"] + grown      # only the program cache grew
    assert ctx.ctx.error == "GL_NO_ERROR"
    # every kind that ran both rendered and raised often (the strategies reach both outcomes);
    # the whole module (not a -k selection) runs at least MIN_CASES cases
    kinds = {k for k, _ in FUZZ} - {"regression"}
    for kind in kinds:
        assert FUZZ[kind, "rendered"] >= 20 and FUZZ[kind, "raised"] >= 20, dict(FUZZ)
    if kinds == {"Mesh", "lights", "effect", "Camera", "scene"}:     # the whole module ran
        total = sum(FUZZ.values())
        assert total >= MIN_CASES, f"only {total} fuzz cases ran: {dict(FUZZ)}"
