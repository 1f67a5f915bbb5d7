"""Pure logic of shadelab.bench (Pareto frontier, advisor, writers) and one tiny end-to-end run.

No timing assertions: machines are noisy.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from bench_scripts import load_bench_script

from shadelab.bench import report
from shadelab.bench import run as bench


def _rec(scene="sphere", shading="phong", tris=960, ms=1.0, rmse=0.001, size=(256, 256), samples=0, dtype="u1"):
    return {"scene": scene, "shading": shading, "level": 0, "triangles": tris, "size": list(size),
            "samples": samples, "dtype": dtype, "ms": {"median": ms, "min": ms, "max": ms, "n": 30},
            "error": None if rmse is None else {"rmse": rmse, "max_abs": rmse * 4},
            "raw_ms": {"median": ms, "min": ms, "max": ms, "n": 30}, "ratio": 1.0}


# -- Pareto frontier ------------------------------------------------------------

def test_pareto_front_hand_made():
    pts = [(1.0, 0.5), (2.0, 0.1), (1.5, 0.6), (3.0, 0.1), (0.5, 0.9), (4.0, 0.01), (2.5, 0.2)]
    # sorted by time: 0.5/0.9 (front), 1.0/0.5 (front), 1.5/0.6 (dominated), 2.0/0.1 (front),
    # 2.5/0.2 (dominated), 3.0/0.1 (equal error, slower: dominated), 4.0/0.01 (front)
    assert report.pareto_front(pts) == [4, 0, 1, 5]


def test_pareto_front_edge_cases():
    assert report.pareto_front([]) == []
    assert report.pareto_front([(1.0, 1.0)]) == [0]
    assert report.pareto_front([(1.0, 1.0), (1.0, 1.0)]) == [0]          # duplicates: first kept
    assert report.pareto_front([(1.0, None), (2.0, 0.5), (float("nan"), 0.1)]) == [1]
    assert report.pareto_front([(1.0, 0.5), (1.0, 0.2)]) == [1]          # same time, better error wins


# -- advisor --------------------------------------------------------------------------

def test_advise_picks_fastest_under_budget_and_names_the_per_pixel_baseline():
    recs = [
        _rec(shading="phong", tris=48, ms=1.0, rmse=0.02),           # too coarse
        _rec(shading="phong", tris=960, ms=3.0, rmse=0.003),         # naive baseline: coarsest phong under budget
        _rec(shading="phong", tris=16128, ms=9.0, rmse=0.001),
        _rec(shading="gouraud", tris=16128, ms=1.5, rmse=0.0035),    # fastest under budget
        _rec(shading="gouraud", tris=960, ms=0.8, rmse=0.01),        # fast but over budget
        _rec(shading="flat", tris=960, ms=0.5, rmse=None),           # no error figure: ignored
        _rec(shading="phong", tris=960, ms=2.0, rmse=0.001, samples=4),   # not naive (MSAA)
    ]
    [ans] = bench.advise({"configs": recs}, 1 / 255)
    assert ans["scene"] == "sphere" and ans["size"] == [256, 256]
    assert ans["config"]["shading"] == "gouraud" and ans["config"]["triangles"] == 16128
    assert ans["baseline"]["shading"] == "phong" and ans["baseline"]["triangles"] == 960
    assert ans["speedup"] == pytest.approx(3.0 / 1.5)
    text = bench.format_advice([ans])
    assert "gouraud 16128 tris" in text and "2.00x faster" in text


def test_advise_per_scene_and_size_and_nothing_under_budget():
    recs = [_rec(scene="sphere", ms=2.0, rmse=0.001), _rec(scene="sphere", ms=5.0, rmse=0.001, size=(512, 512)),
            _rec(scene="plane_point", ms=1.0, rmse=0.5), _rec(scene="colorcube", shading="flat", rmse=None)]
    ans = {(a["scene"], tuple(a["size"])): a for a in bench.advise(recs, 1 / 255)}
    assert set(ans) == {("sphere", (256, 256)), ("sphere", (512, 512)), ("plane_point", (256, 256)),
                        ("colorcube", (256, 256))}
    assert ans[("sphere", (512, 512))]["config"]["ms"]["median"] == 5.0
    assert ans[("plane_point", (256, 256))]["config"] is None
    cube = ans[("colorcube", (256, 256))]
    assert cube["config"] is None and "no error figures" in cube["note"]
    assert "nothing measured meets the budget" in bench.format_advice(list(ans.values()))


def test_advise_other_metric():
    recs = [_rec(ms=1.0, rmse=0.001), _rec(ms=2.0, rmse=0.0001)]   # max_abs = 4 * rmse
    [a] = bench.advise(recs, 0.002, metric="max_abs")
    assert a["config"]["ms"]["median"] == 2.0


def test_parse_fraction():
    assert bench.parse_fraction("1/255") == pytest.approx(1 / 255)
    assert bench.parse_fraction("0.5") == 0.5
    with pytest.raises(Exception, match="fraction"):
        bench.parse_fraction("one")


# -- error figures ----------------------------------------------------------------------

def test_image_error_interior_only():
    ref = np.zeros((20, 20, 4), np.float32)
    ref[4:16, 4:16] = (0.5, 0.5, 0.5, 1.0)
    img = ref.copy()
    img[4, 4:16, :3] = 1.0                        # an edge row: outside the interior, not counted
    assert bench.image_error(img, ref)["max_abs"] == 0.0
    img[10, 10, 0] = 0.5 + 2 / 255                # one interior pixel off by 2/255 in one channel
    e = bench.image_error(img, ref)
    assert e["max_abs"] == pytest.approx(2 / 255, rel=1e-5)
    assert e["n_pixels"] == 8 * 8
    assert e["frac_over_1"] == pytest.approx(1 / 64) and e["frac_over_8"] == 0.0
    assert e["rmse"] == pytest.approx(math.sqrt((2 / 255) ** 2 / (64 * 3)), rel=1e-5)
    assert e["psnr"] == pytest.approx(20 * math.log10(1 / e["rmse"]))
    u8 = (np.clip(ref, 0, 1) * 255).round().astype(np.uint8)
    assert bench.image_error(u8, u8)["psnr"] == math.inf
    assert bench.image_error(img, np.zeros_like(ref)) is None   # nothing covered


# -- writers ------------------------------------------------------------------------------

def test_json_and_markdown_writers(tmp_path):
    res = {"machine": {"cpu": "Test CPU", "cores": 2, "gl_renderer": "llvmpipe", "software": True},
           "configs": [_rec(ms=1.25, rmse=0.002), _rec(shading="flat", rmse=None)],
           "notes": ["a note"], "error_source": "hand-made"}
    res["configs"][0]["error"]["psnr"] = math.inf
    res["configs"][1]["ms"]["max"] = float("nan")
    res["advice"] = bench.advise(res, 1 / 255)
    p = bench.write_json(res, tmp_path / "sub" / "b.json")
    back = json.loads(p.read_text())
    assert back["configs"][0]["error"]["psnr"] == "inf" and back["configs"][1]["ms"]["max"] is None
    assert back["machine"]["cpu"] == "Test CPU"
    md = bench.write_markdown(res, tmp_path / "b.md").read_text()
    assert "Test CPU" in md and "CPU times" in md and "a note" in md and "## Advice" in md
    table = bench.markdown_table(res["configs"])
    lines = table.splitlines()
    assert len(lines) == 4 and all(line.count("|") == lines[0].count("|") for line in lines)
    assert "| sphere | phong | 960 | 256x256 | 0 | u1 | 1.25 |" in table and "RMSE" in table
    assert "RMSE" not in bench.markdown_table([_rec(rmse=None)])


def test_write_plot_without_matplotlib_says_so(tmp_path, monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):
        if name.startswith("matplotlib"):
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    note = bench.write_plot({"configs": [_rec()]}, tmp_path / "p.png")
    assert note and "matplotlib" in note and not (tmp_path / "p.png").exists()


def test_summarize():
    assert bench.summarize([3.0, 1.0, 2.0]) == {"median": 2.0, "min": 1.0, "max": 3.0, "n": 3}
    assert bench.summarize([])["n"] == 0


def test_cli_bad_arguments_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        bench.main(["--scenes", "nope"])
    assert exc.value.code == 2
    assert "expected a comma list of" in capsys.readouterr().err


# -- end to end on the session's GL ---------------------------------------------------------------

@pytest.mark.gl
def test_run_bench_tiny_shared_context(gl_context):
    res = bench.run_bench(["sphere", "colorcube"], [(32, 32)], ["flat", "phong"], levels=[0], samples=[0],
                          dtypes=["u1"], frames=2, warmup=1, proxy_error=True, progress=False, context=gl_context)
    assert [(c["scene"], c["shading"]) for c in res["configs"]] == [("sphere", "flat"), ("sphere", "phong"),
                                                                      ("colorcube", "flat")]
    for c in res["configs"]:
        assert c["ms"]["n"] == 2 and c["raw_ms"]["n"] == 2 and c["ratio"] > 0
        assert set(c["first_frame"]) >= {"context", "compile", "upload", "first_draw", "read", "total"}
    assert res["configs"][0]["error"] is not None and res["configs"][2]["error"] is None
    assert res["machine"]["gl_renderer"]
    assert gl_context.ctx.error == "GL_NO_ERROR"


@pytest.mark.gl
def test_main_quick_end_to_end_writes_valid_json(tmp_path, gl_context, capsys):
    try:
        rc = bench.main(["--quick", "--scenes", "colorcube,sphere", "--levels", "0", "--shading", "gouraud",
                         "--sizes", "32", "--frames", "2", "--warmup", "1", "--out", str(tmp_path),
                         "--advise", "--max-error", "1/255", "--no-progress"])
    finally:
        gl_context.make_current()   # main() made (and released) its own context
    assert rc == 0
    data = json.loads((tmp_path / "bench.json").read_text())
    assert {c["scene"] for c in data["configs"]} == {"colorcube", "sphere"}
    assert all(c["size"] == [32, 32] and c["ms"]["n"] == 2 for c in data["configs"])
    assert "advice" in data and data["machine"]["gl_renderer"]
    assert (tmp_path / "bench.md").read_text().startswith("# shadelab bench")
    out = capsys.readouterr().out
    assert "| colorcube | gouraud |" in out and "wrote" in out


# -- FLIP mean in the error figures ---------------------------------------------------------------

def _disc(n=48):
    yy, xx = np.mgrid[:n, :n]
    inside = (xx - n / 2 + 0.5) ** 2 + (yy - n / 2 + 0.5) ** 2 < (n / 3) ** 2
    ref = np.zeros((n, n, 4), np.float64)
    ref[inside] = (0.6, 0.4, 0.2, 1.0)
    return ref, inside


def test_flip_error_interior_only():
    pytest.importorskip("flip_evaluator")
    ref, inside = _disc()
    u8 = (ref * 255).round().astype(np.uint8)
    assert bench.flip_error(u8, ref) == pytest.approx(0.0, abs=1e-3)
    edge = u8.copy()
    edge[~report._interior(inside)] = 255                   # only pixels outside the eroded disc change
    far = u8.copy()
    far[report._interior(inside)] = 255                      # every interior pixel changes
    assert bench.flip_error(edge, ref) < bench.flip_error(far, ref)
    assert bench.flip_error(far, ref) > 0.1
    assert bench.flip_error(u8, np.zeros_like(ref)) is None  # nothing covered


def test_flip_available_false_without_the_package(monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):
        if name.startswith("flip_evaluator"):
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    assert bench.flip_available() is False


def test_markdown_table_flip_column_only_when_measured():
    with_flip = _rec(rmse=0.002)
    with_flip["error"]["flip"] = 0.01234
    table = bench.markdown_table([with_flip, _rec(rmse=0.003), _rec(shading="flat", rmse=None)])
    lines = table.splitlines()
    assert lines[0].rstrip(" |").endswith("flip")
    assert all(line.count("|") == lines[0].count("|") for line in lines)
    assert "| 0.0123 |" in lines[2] and lines[3].endswith("| - |")
    assert "flip" not in bench.markdown_table([_rec(rmse=0.002)])


def test_cli_metric_flip_without_flip_evaluator_exits_2(monkeypatch, capsys):
    monkeypatch.setattr(bench, "flip_available", lambda: False)
    assert bench.main(["--quick", "--metric", "flip", "--advise"]) == 2
    assert "flip-evaluator" in capsys.readouterr().err


def test_advise_on_flip():
    a, b = _rec(ms=1.0, rmse=0.001), _rec(ms=2.0, rmse=0.001)
    a["error"]["flip"], b["error"]["flip"] = 0.2, 0.01
    [ans] = bench.advise([a, b], 0.05, metric="flip")
    assert ans["config"]["ms"]["median"] == 2.0


@pytest.mark.gl
def test_run_bench_flip_column_or_note(gl_context, monkeypatch):
    kw = dict(levels=[0], samples=[0], dtypes=["u1"], frames=1, warmup=0, raw=False, progress=False,
              context=gl_context)
    monkeypatch.setattr(bench, "flip_available", lambda: False)
    res = bench.run_bench(["sphere"], [(32, 32)], ["phong"], **kw)
    assert res["flip"] is False and "flip" not in res["configs"][0]["error"]
    assert any("flip-evaluator" in n for n in res["notes"])
    res = bench.run_bench(["sphere"], [(32, 32)], ["phong"], flip=False, **kw)
    assert any("--no-flip" in n for n in res["notes"])
    monkeypatch.undo()
    if bench.flip_available():
        res = bench.run_bench(["sphere"], [(32, 32)], ["phong"], **kw)
        f = res["configs"][0]["error"]["flip"]
        assert res["flip"] is True and 0.0 <= f <= 1.0
        assert not any("FLIP" in n for n in res["notes"])


# -- bench/bench_core.py pure helpers ---------------------------------------------------------------

@pytest.fixture(scope="module")
def core():
    return load_bench_script("bench_core.py", "bench_core_under_test")


def test_orbit_eyes(core):
    eyes = core.orbit_eyes(8, radius=3.0, height=0.5)
    assert eyes.shape == (8, 3)
    assert np.allclose(np.linalg.norm(eyes, axis=1), 3.0)
    assert np.allclose(eyes[:, 1], 0.5)
    assert np.allclose(eyes[0], (0.0, 0.5, np.sqrt(9 - 0.25)))
    assert len({tuple(np.round(e, 6)) for e in eyes}) == 8          # every frame moves the camera


def test_raw_frame_uniforms(core):
    import shadelab as sl

    cam = sl.Camera(eye=(1.0, 2.0, 3.0))
    u = core.raw_frame_uniforms(cam.view, light_dir=(0.0, 0.0, -2.0))
    wv = np.frombuffer(u["world_view"], np.float32).reshape(4, 4)
    assert np.allclose(wv, cam.view, atol=1e-6)
    nm = np.frombuffer(u["normal_matrix"], np.float32).reshape(3, 3)
    assert np.allclose(nm, np.linalg.inv(cam.view[:3, :3]).T, atol=1e-6)
    d = np.frombuffer(u["d_dir"], np.float32)
    assert np.isclose(np.linalg.norm(d), 1.0) and np.allclose(d, np.array([0, 0, -1.0]) @ cam.view[:3, :3], atol=1e-6)
    assert "d_dir" not in core.raw_frame_uniforms(np.eye(4))


def test_per_frame_ms_and_batch_ratios(core):
    assert core.per_frame_ms([100.0, 300.0, 200.0], 100) == {"median": 2.0, "min": 1.0, "max": 3.0, "n": 3}
    stats = {"render(out=) reused": {"median": 10.0}, "render() fresh array": {"median": 11.0},
             "raw moderngl": {"median": 9.5}, "read=False, finish per frame": {"median": 8.0}}
    r = core.batch_ratios(stats)
    assert r["ratio_to"] == "render(out=) reused"
    assert r["ratios"]["render() fresh array"] == pytest.approx(1.1)
    assert r["ratios"]["raw moderngl"] == pytest.approx(0.95)
    assert r["readback_ms"] == pytest.approx(2.0) and r["readback_share"] == pytest.approx(0.2)
    r = core.batch_ratios({"render(out=) reused": {"median": 4.0}})
    assert r["readback_ms"] is None and r["readback_share"] is None


def test_checker(core):
    img = core.checker(16, 4)
    assert img.shape == (16, 16, 4) and img.dtype == np.uint8
    assert (img[..., 3] == 255).all()
    assert img[0, 0, 0] == 255 and img[0, 4, 0] == 96 and img[4, 4, 0] == 255 and img[3, 3, 0] == 255
    assert (img[..., 0] == 255).mean() == 0.5
