"""Renderer.render_stream: the frames of render(), in order, for many jobs (issue 14 item 5)."""

from __future__ import annotations

import ctypes
import gc

import numpy as np
import pytest
from bench_scripts import load_bench_script
from test_reliability import live_gl_names

import shadelab as sl
from shadelab.errors import InvalidArgumentError

MODES = ("deferred", "pbo")


def orbit(n, radius=3.0, **kw):
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return [sl.Camera(eye=(radius * np.sin(a), 0.7, radius * np.cos(a)), near=0.5, far=20.0, **kw) for a in t]


def lit(**kw):
    e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.8, 0.4, 0.2), **kw)
    e.enable_default_lighting()
    return e


def assert_same_frame(got: sl.Frame, want: sl.Frame, depth: bool = False) -> None:
    assert got.rgba.dtype == want.rgba.dtype and got.rgba.shape == want.rgba.shape
    np.testing.assert_array_equal(got.rgba, want.rgba)
    assert (got.renderer, got.backend, got.size, got.dtype, got.samples, got.variants, got.mesa_version) == \
        (want.renderer, want.backend, want.size, want.dtype, want.samples, want.variants, want.mesa_version)
    if depth:
        np.testing.assert_array_equal(got.depth, want.depth)
        np.testing.assert_array_equal(got.linear_depth, want.linear_depth)


def _name_bound(context):
    """Above every GL name in use: Mesa hands out new names above the largest one so far, per kind,
    so one fresh object of each kind the stream makes bounds them (the session context has made many)."""
    ctx = context.ctx
    probes = [ctx.buffer(reserve=4), ctx.texture((1, 1), 4), ctx.renderbuffer((1, 1))]
    probes.append(ctx.framebuffer([probes[1]]))
    top = max(p.glo for p in probes)
    for p in reversed(probes):
        p.release()
    return max(top + 64, 4096)       # and at least what the soak test counts


def gl_objects(context):
    gc.collect()
    context.gc()
    return len(context.ctx._objects), live_gl_names(context, upto=_name_bound(context))


# ----------------------------------------------------------------------------- same frames as render()
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("in_flight", [1, 2, 3, 5])
def test_orbit_frames_equal_render(make_renderer, mode, in_flight):
    r = make_renderer((48, 32))
    mesh, e = sl.uv_sphere(12, 24), lit()
    cams = orbit(12)
    want = [r.render(mesh, e, camera=c) for c in cams]
    got = list(r.render_stream(cams, mesh, e, in_flight=in_flight, readback=mode))
    assert len(got) == len(cams)
    for g, w in zip(got, want, strict=True):
        assert_same_frame(g, w)
    # the orbit really moves: frames differ from each other, so order is checked too
    assert not np.array_equal(got[0].rgba, got[3].rgba)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kw", [dict(samples=4), dict(dtype="f4", hdr=True), dict(dtype="f2"),
                                dict(samples=4, dtype="f4"), dict(srgb=True), dict(reversed_z=True)],
                         ids=["msaa4", "f4-hdr", "f2", "msaa4-f4", "srgb", "reversed-z"])
def test_formats_with_depth_equal_render(make_renderer, mode, kw):
    r = make_renderer((40, 40), **kw)
    rz = kw.get("reversed_z", False)
    mesh = sl.torus()
    e = lit(specular_color=(1, 1, 1))
    if kw.get("hdr"):
        e.point_lights = [sl.PointLight(position=(1.5, 2.0, 2.0), diffuse_color=(3.0, 3.0, 3.0))]
    cams = orbit(6, reversed_z=rz)
    want = [r.render(mesh, e, camera=c, clear_color=(0.1, 0.2, 0.3, 1.0), with_depth=True) for c in cams]
    got = list(r.render_stream(cams, mesh, e, clear_color=(0.1, 0.2, 0.3, 1.0), with_depth=True, readback=mode))
    for g, w in zip(got, want, strict=True):
        assert_same_frame(g, w, depth=True)
    if kw.get("hdr"):
        assert max(float(g.rgba.max()) for g in got) > 1.0       # float targets keep HDR through the stream
    assert np.isfinite(got[0].linear_depth).any() and np.isinf(got[0].linear_depth).any()


@pytest.mark.parametrize("mode", MODES)
def test_linear_depth_uses_each_jobs_own_projection(make_renderer, mode):
    # the effect's projection changes with every job while earlier frames are still in flight
    r = make_renderer((32, 32))
    mesh, e = sl.uv_sphere(10, 20), lit()
    cams = [sl.Camera(eye=(0, 0, 3), fov_y=f, near=n, far=10.0)
            for f, n in ((30, 0.5), (45, 1.0), (60, 0.2), (90, 2.0))]
    want = [r.render(mesh, e, camera=c, with_depth=True) for c in cams]
    got = list(r.render_stream(cams, mesh, e, with_depth=True, readback=mode))
    for g, w in zip(got, want, strict=True):
        assert_same_frame(g, w, depth=True)


@pytest.mark.parametrize("mode", MODES)
def test_dict_jobs_override_defaults_and_draw_lists(make_renderer, mode):
    r = make_renderer((32, 24))
    sphere, cube = sl.uv_sphere(8, 16), sl.color_cube()
    e, ec = lit(), sl.BasicEffect(vertex_color_enabled=True)
    glass = sl.BasicEffect(diffuse_color=(0.2, 0.9, 0.3), alpha=0.5, blend="alpha")
    cam = sl.Camera(eye=(2, 2, 4))
    jobs = [cam,                                                        # defaults
            {"camera": sl.Camera(eye=(0, 3, 3))},
            {"mesh": cube, "effect": ec, "clear_color": "CornflowerBlue"},
            {"mesh": [(cube, ec), (sphere, glass)], "effect": None, "with_depth": True},
            {}]
    want = [r.render(sphere, e, camera=cam),
            r.render(sphere, e, camera=sl.Camera(eye=(0, 3, 3))),
            r.render(cube, ec, camera=cam, clear_color="CornflowerBlue"),
            r.render([(cube, ec), (sphere, glass)], camera=cam, with_depth=True),
            r.render(sphere, e, camera=cam)]
    got = list(r.render_stream(jobs, sphere, e, camera=cam, readback=mode))
    for i, (g, w) in enumerate(zip(got, want, strict=True)):
        assert_same_frame(g, w, depth=i == 3)
    with pytest.raises(sl.ShadelabError, match="with_depth=True"):
        _ = got[0].depth


def test_auto_picks_deferred_on_llvmpipe(renderer):
    assert renderer.context.info.is_software
    mesh, e = sl.plane(), sl.BasicEffect(diffuse_color=(1, 0, 0))
    got = list(renderer.render_stream(orbit(3), mesh, e))
    want = [renderer.render(mesh, e, camera=c) for c in orbit(3)]
    for g, w in zip(got, want, strict=True):
        assert_same_frame(g, w)


# ----------------------------------------------------------------------------- mixed use, GL state
def test_render_between_frames_and_bindings_restored(make_renderer, gl_context):
    r = make_renderer((32, 32))
    mesh, e, other = sl.uv_sphere(10, 20), lit(), sl.BasicEffect(diffuse_color=(0, 0, 1))
    cams = orbit(8)
    want = [r.render(mesh, e, camera=c) for c in cams]
    plane_img = r.render(sl.plane(), other).rgba.copy()
    gl = gl_context.ctx.mglo._context.load_opengl_function
    get = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.POINTER(ctypes.c_int))(int(gl("glGetIntegerv")))

    def binding(pname):
        v = ctypes.c_int(0)
        get(pname, ctypes.byref(v))
        return v.value

    got = []
    for f in r.render_stream(cams, mesh, e, readback="deferred"):
        got.append(f)
        # the read framebuffer is moderngl's again between frames: its own reads see the right target
        assert binding(0x8CAA) == binding(0x8CA6)     # GL_READ_/GL_DRAW_FRAMEBUFFER_BINDING
        np.testing.assert_array_equal(r.render(sl.plane(), other).rgba, plane_img)
    for g, w in zip(got, want, strict=True):
        assert_same_frame(g, w)


# ----------------------------------------------------------------------------- bad jobs, failures
def test_bad_list_job_fails_at_the_call_naming_its_index(renderer, gl_context):
    mesh, e = sl.plane(), sl.BasicEffect()
    base = gl_objects(gl_context)
    cams = orbit(5)
    cases = [
        (cams[:3] + [("not", "a job")] + cams[3:], r"jobs\[3\]: expected a shadelab.Camera or a dict .*got tuple"),
        (cams[:1] + [{"camra": cams[0]}], r"jobs\[1\]: unknown key 'camra' \(did you mean 'camera'\?\)"),
        ([{"camera": "front"}], r"jobs\[0\] camera: expected a shadelab.Camera, got str"),
        (cams[:2] + [{"mesh": "sphere"}],
         r"jobs\[2\]: mesh: expected a shadelab.Mesh or a list of \(mesh, effect\) pairs, got str"),
        ([cams[0], {"with_depth": "yes"}], r"jobs\[1\]: with_depth: expected True or False, got 'yes'"),
    ]
    for jobs, msg in cases:
        with pytest.raises(InvalidArgumentError, match=msg):
            renderer.render_stream(jobs, mesh, e)       # raised by the call: nothing drawn, nothing made
    with pytest.raises(InvalidArgumentError, match=r"jobs\[0\]: no mesh"):
        renderer.render_stream(cams)
    assert gl_objects(gl_context) == base


@pytest.mark.parametrize("bad, msg", [
    (dict(in_flight=0), r"in_flight: expected an integer >= 1, got 0"),
    (dict(in_flight=True), r"in_flight: expected an integer >= 1, got True"),
    (dict(in_flight="3"), r"in_flight: expected an integer >= 1, got '3'"),
    (dict(readback="async"), r"readback: expected one of 'auto', 'deferred', 'pbo', got 'async'"),
    (dict(readback=np.array(["auto", "pbo"])), r"readback: expected one of 'auto', 'deferred', 'pbo', got \["),
    (dict(readback=None), r"readback: expected one of 'auto', 'deferred', 'pbo', got None"),
    (dict(with_depth=1), r"with_depth: expected True or False, got 1"),
    (dict(camera=(0, 0, 5)), r"camera: expected a shadelab.Camera, got tuple"),
    (dict(clear_color="NoSuchColour"), r"clear_color"),
])
def test_bad_arguments_fail_at_the_call(renderer, bad, msg):
    with pytest.raises(InvalidArgumentError, match=msg):
        renderer.render_stream(orbit(2), sl.plane(), sl.BasicEffect(), **bad)


@pytest.mark.parametrize("jobs, msg", [
    (sl.Camera(), r"jobs: expected an iterable of jobs .*got Camera \(a single job\? pass \[job\]\)"),
    ({"camera": sl.Camera()}, r"jobs: .*got dict \(a single job\?"),
    ("cameras", r"jobs: expected an iterable of jobs .*got str"),
    (3, r"jobs: expected an iterable of jobs .*got int"),
])
def test_jobs_must_be_an_iterable_of_jobs(renderer, jobs, msg):
    with pytest.raises(InvalidArgumentError, match=msg):
        renderer.render_stream(jobs, sl.plane(), sl.BasicEffect())


@pytest.mark.parametrize("mode", MODES)
def test_failure_mid_stream_yields_earlier_frames_then_names_the_job(make_renderer, gl_context, mode):
    r = make_renderer((32, 32))
    mesh, e = sl.uv_sphere(8, 16), lit()
    bare = sl.Mesh(mesh.positions, mesh.indices)                   # no normals: a lit draw refuses it
    cams = orbit(6)
    want = [r.render(mesh, e, camera=c) for c in cams]
    base = gl_objects(gl_context)

    def jobs():                                                     # a generator: checked as it is pulled
        for i, c in enumerate(cams):
            yield {"camera": c, "mesh": bare} if i == 4 else c

    got = []
    with pytest.raises(InvalidArgumentError, match=r"jobs\[4\]: draws\[0\] mesh: lighting needs vertex normals"):
        for f in r.render_stream(jobs(), mesh, e, readback=mode):
            got.append(f)
    assert len(got) == 4                                           # 0..3 were drawn before job 4 failed
    for g, w in zip(got, want[:4], strict=True):
        assert_same_frame(g, w)
    assert gl_objects(gl_context) == base                           # the ring is gone
    # the renderer is usable: the same frames again, by render() and by a new stream
    assert_same_frame(r.render(mesh, e, camera=cams[5]), want[5])
    for g, w in zip(r.render_stream(cams, mesh, e, readback=mode), want, strict=True):
        assert_same_frame(g, w)

    def bad_later():
        yield cams[0]
        yield {"effct": e}

    out = []
    with pytest.raises(InvalidArgumentError, match=r"jobs\[1\]: unknown key 'effct' \(did you mean 'effect'\?\)"):
        for f in r.render_stream(bad_later(), mesh, e, readback=mode):
            out.append(f)
    assert len(out) == 1
    assert_same_frame(out[0], want[0])
    assert gl_objects(gl_context) == base


def test_an_error_in_the_callers_generator_passes_through(renderer):
    def jobs():
        yield sl.Camera()
        raise KeyError("the caller's own bug")

    got = []
    with pytest.raises(KeyError, match="the caller's own bug"):
        for f in renderer.render_stream(jobs(), sl.plane(), sl.BasicEffect()):
            got.append(f)
    assert len(got) == 1


# ----------------------------------------------------------------------------- fences (deferred)
class SyncSpy:
    """Records render_stream's GL sync-object calls and the renderer's plan() calls, in order."""

    def __init__(self, monkeypatch, renderer):
        from shadelab.gl import rawgl

        self.events = []
        self.frame = -1
        orig_fn = rawgl.GLFunctions._fn
        events = self.events

        def spied(gl, name):
            f = orig_fn(gl, name)
            if name == "glFenceSync":
                def fence(*a):
                    h = f(*a)
                    events.append(("fence", h))
                    return h
                return fence
            if name in ("glClientWaitSync", "glDeleteSync"):
                kind = "wait" if name == "glClientWaitSync" else "delete"

                def call(h, *a, _f=f, _k=kind):
                    events.append((_k, h))
                    return _f(h, *a)
                return call
            return f

        monkeypatch.setattr(rawgl.GLFunctions, "_fn", spied)
        orig_plan = renderer.plan

        def plan(*a, **kw):
            events.append(("plan", None))
            return orig_plan(*a, **kw)

        monkeypatch.setattr(renderer, "plan", plan)

    def fences(self):
        return [h for k, h in self.events if k == "fence"]

    def deleted(self):
        return [h for k, h in self.events if k == "delete"]


def test_deferred_begins_each_frame_after_the_fence_of_the_frame_it_reads_next(make_renderer, monkeypatch):
    # llvmpipe drains every queued frame on a read of a target that an unrecycled scene references
    # (gl/stream.py's docstring): frame i is begun only once frame i - 2 (in_flight 3) is finished
    r = make_renderer((32, 24))
    mesh, e = sl.uv_sphere(8, 16), lit()
    cams = orbit(6)
    want = [r.render(mesh, e, camera=c) for c in cams]
    spy = SyncSpy(monkeypatch, r)
    got = list(r.render_stream(cams, mesh, e, in_flight=3, readback="deferred"))
    for g, w in zip(got, want, strict=True):
        assert_same_frame(g, w)
    fences = spy.fences()
    assert len(fences) == len(cams) and len(set(fences)) == len(cams) and all(fences)   # one per frame
    assert sorted(spy.deleted()) == sorted(fences)                                   # every one deleted
    plans = [n for n, (k, _) in enumerate(spy.events) if k == "plan"]
    waits = {h: n for n, (k, h) in enumerate(spy.events) if k == "wait"}
    assert len(plans) == len(cams)
    for i in range(2, len(cams)):
        assert waits[fences[i - 2]] < plans[i], f"frame {i} begun before frame {i - 2} was waited for"
    for i in range(len(cams)):          # and never waits for a frame before the one after it is begun
        if i + 2 < len(cams):
            assert waits[fences[i]] > plans[i + 1]


@pytest.mark.parametrize("mode, in_flight", [("deferred", 2), ("deferred", 1), ("pbo", 3)])
def test_no_fences_where_they_would_serialise_or_do_not_apply(make_renderer, monkeypatch, mode, in_flight):
    # with 2 targets, waiting for frame i - 1 before frame i would leave nothing to overlap
    r = make_renderer((32, 24))
    mesh, e = sl.uv_sphere(8, 16), lit()
    cams = orbit(5)
    want = [r.render(mesh, e, camera=c) for c in cams]
    spy = SyncSpy(monkeypatch, r)
    for g, w in zip(r.render_stream(cams, mesh, e, in_flight=in_flight, readback=mode), want, strict=True):
        assert_same_frame(g, w)
    assert spy.fences() == [] and spy.deleted() == []


@pytest.mark.parametrize("how", ["break", "dropped", "failure"])
def test_every_fence_is_deleted_when_a_stream_ends_early(make_renderer, gl_context, monkeypatch, how):
    r = make_renderer((32, 24))
    mesh, e = sl.uv_sphere(8, 16), lit()
    cams = orbit(8)
    r.render(mesh, e, camera=cams[0])
    spy = SyncSpy(monkeypatch, r)
    if how == "break":
        for i, _f in enumerate(r.render_stream(cams, mesh, e, in_flight=4, readback="deferred")):
            if i == 1:
                break
    elif how == "dropped":
        g = r.render_stream(iter(cams), mesh, e, in_flight=4, readback="deferred")
        next(g)
        del g
        gc.collect()
    else:
        bare = sl.Mesh(mesh.positions, mesh.indices)                # no normals: a lit draw refuses it
        jobs = (dict(camera=c, mesh=bare) if i == 6 else c for i, c in enumerate(cams))
        with pytest.raises(InvalidArgumentError, match=r"jobs\[6\]"):
            list(r.render_stream(jobs, mesh, e, in_flight=4, readback="deferred"))
    fences = spy.fences()
    assert len(fences) >= 4                         # frames were in flight when it ended
    assert sorted(spy.deleted()) == sorted(fences)
    assert gl_context.ctx.error == "GL_NO_ERROR"


# ----------------------------------------------------------------------------- lifetime
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kw", [{}, dict(samples=4, dtype="f4")], ids=["u1", "msaa4-f4"])
def test_early_termination_releases_everything(make_renderer, gl_context, mode, kw):
    r = make_renderer((32, 32), **kw)
    mesh, e = sl.uv_sphere(8, 16), lit()
    cams = orbit(10)
    r.render(mesh, e, camera=cams[0])                               # programs and mesh buffers exist
    base = gl_objects(gl_context)
    names_mid = None
    for i, _f in enumerate(r.render_stream(cams, mesh, e, with_depth=True, readback=mode)):
        if i == 0:
            names_mid = live_gl_names(gl_context, upto=_name_bound(gl_context))
        if i == 2:
            break                                                   # the for loop closes the generator
    assert sum(names_mid.values()) > sum(base[1].values())          # the ring was really there (and counted)
    assert gl_objects(gl_context) == base
    g = r.render_stream(iter(cams), mesh, e, readback=mode)        # dropped half way, never closed
    next(g)
    del g
    assert gl_objects(gl_context) == base
    g = r.render_stream(cams, mesh, e, readback=mode)              # made but never started: nothing to free
    del g
    assert gl_objects(gl_context) == base
    assert list(r.render_stream([], mesh, e, readback=mode)) == []
    assert gl_objects(gl_context) == base
    assert gl_context.ctx.error == "GL_NO_ERROR"


def test_a_stream_on_a_released_renderer_or_other_thread_refuses(gl_context):
    import threading

    r = sl.Renderer((16, 16), context=gl_context)
    g = r.render_stream(orbit(3), sl.plane(), sl.BasicEffect())
    out = {}

    def other():
        try:
            next(g)
        except sl.ShadelabError as exc:
            out["err"] = str(exc)

    t = threading.Thread(target=other)
    t.start()
    t.join()
    assert "jobs[0]" in out["err"] and "thread" in out["err"]
    r.release()
    with pytest.raises(sl.ShadelabError, match="already released"):
        r.render_stream(orbit(3), sl.plane(), sl.BasicEffect())


# ----------------------------------------------------------------------------- the benchmark runs
def test_bench_stream_runs_and_checks_frames_first(tmp_path, capsys):
    # a smoke run of bench/bench_stream.py (no timing asserted): it checks every streamed frame
    # against render() before timing anything and reports every contender
    mod = load_bench_script("bench_stream.py", "bench_stream")
    out = tmp_path / "stream.json"
    res = mod.main(["--frames", "5", "--reps", "1", "--size", "24x16", "--json", str(out)])
    assert res["frames identical to render()"] is True
    assert set(res["fps"]) == {"render() loop", "raw sync (minimal program)", "raw sync (shadelab's equation)",
                               "render_stream (deferred)", "render_stream (pbo)", "raw pipelined", "raw draw only",
                               "shadelab draw only"}
    assert all(v > 0 for v in res["fps"].values()) and res["ratio_to_render_loop"]["render() loop"] == 1.0
    assert res["ratio_to_raw_sync_minimal"]["raw sync (minimal program)"] == 1.0
    # the minimal program draws the image shadelab draws (within 1/255), so its row is a fair baseline
    assert res["max diff minimal vs shadelab"] <= 1
    assert out.exists() and "| render_stream (deferred) |" in capsys.readouterr().out
