"""bench/bench_minimal.py: its image-equality check runs, passes on the real contenders and fails on a
different image.  Untimed: nothing here asserts a speed (timings live in the benchmark)."""

from __future__ import annotations

import numpy as np
import pytest
from bench_scripts import load_bench_script

import shadelab as sl


@pytest.fixture(scope="module")
def bm():
    return load_bench_script("bench_minimal.py", "bench_minimal_under_test")


def _disc(size=32, radius=10, value=200):
    img = np.zeros((size, size, 4), np.uint8)
    img[..., 3] = 255
    yy, xx = np.mgrid[:size, :size]
    img[(yy - size / 2) ** 2 + (xx - size / 2) ** 2 < radius ** 2, :3] = value
    return img


def test_check_images_tolerance_is_one_level(bm):
    a = _disc()
    b = a.copy()
    b[16, 16, 1] += 1                                     # 1/255: within tolerance
    res = bm.check_images(a, b)
    assert res["max_diff"] == 1 and res["differing"] == 1 and res["checked"] == 32 * 32
    b[16, 16, 1] += 1                                     # 2/255: a different image
    with pytest.raises(bm.ImageMismatch, match=r"1 of 1024 pixels differ by more than 1/255 \(worst 2/255, "
                                               r"first at row 16, column 16\)"):
        bm.check_images(a, b)
    with pytest.raises(bm.ImageMismatch, match="one shape"):
        bm.check_images(a, a[:-1])


def test_check_images_allows_only_a_few_silhouette_ties(bm):
    a = _disc(size=64, radius=20)
    b = a.copy()
    edge = np.argwhere(a[..., 0] > 0)[0]                  # the top row of the disc
    b[edge[0], edge[1], :3] = 0                            # a tie: covered in one image only, on the silhouette
    res = bm.check_images(a, b)
    assert res["silhouette_ties"] == 1 and res["max_diff"] == 0
    b = a.copy()
    b[32, 32, :3] = 0                                      # a hole inside the disc is no tie
    with pytest.raises(bm.ImageMismatch, match="differ by more than 1/255"):
        bm.check_images(a, b)
    b = _disc(size=64, radius=21)                          # a whole ring more: no rasteriser tie
    with pytest.raises(bm.ImageMismatch, match="more than rasteriser ties"):
        bm.check_images(a, b)


def test_check_images_interior_leaves_out_only_the_silhouette(bm):
    a = _disc()
    b = a.copy()
    edge = np.argwhere(a[..., 0] > 0)[0]                  # the top row of the disc: a silhouette pixel
    b[edge[0], edge[1], :3] = 0
    res = bm.check_images(a, b, interior=True)
    assert res["interior"] and 0 < res["checked"] < (a[..., 0] > 0).sum()
    assert bm.check_images(a, b)["silhouette_ties"] == 1   # every pixel: a tie, counted
    b[edge[0], edge[1], :3] = a[edge[0], edge[1], :3] // 2
    with pytest.raises(bm.ImageMismatch):
        bm.check_images(a, b)                              # every pixel: a covered edge pixel counts
    b = a.copy()
    b[16, 16, 0] -= 5                                      # the centre: interior
    with pytest.raises(bm.ImageMismatch, match="interior pixels differ"):
        bm.check_images(a, b, interior=True)


@pytest.mark.parametrize("samples", [0, 4])
def test_contenders_draw_the_same_image_and_a_different_one_is_caught(bm, gl_context, samples):
    r = sl.Renderer((64, 64), samples=samples, context=gl_context)
    mesh = sl.uv_sphere(*bm.SPHERES["1k"])
    try:
        sc = bm.Shadelab(r, mesh)
        raw = bm.HandWritten(r.ctx, r.size, mesh, samples=samples)
        eq = bm.HandWritten(r.ctx, r.size, mesh, samples=samples, flavour="equivalent")
        res = bm.check_contenders({"shadelab": sc.frame, "minimal": raw.frame, "eq": eq.frame}, "minimal",
                                  interior=bool(samples), label="test")
        assert set(res) == {"shadelab", "eq"} and all(v["max_diff"] <= 1 for v in res.values())
        # a hand-written program with another shininess draws another image: the check says so
        other = bm.HandWritten(r.ctx, r.size, mesh, samples=samples, shininess=4.0)
        other.i = sc.i                                     # the same frame state
        with pytest.raises(bm.ImageMismatch, match="pixels differ by more than 1/255"):
            bm.check_contenders({"shadelab": sc.frame, "minimal": other.frame}, "minimal",
                                interior=bool(samples), label="test")
        black = np.zeros((64, 64, 4), np.uint8)
        with pytest.raises(bm.ImageMismatch, match="does not show the scene"):
            bm.check_contenders({"a": lambda: black, "b": lambda: black}, "b", interior=False, label="test")
        for x in (raw, eq, other):
            x.release()
    finally:
        r.release()


def test_run_checks_before_it_times(bm, gl_context, monkeypatch):
    # the smallest run of every case kind: structure, checks and no compiles while timing
    res = bm.run(spheres=["1k"], sizes=[(48, 32)], samples=(0, 4), frames=1, warmup=0, tiny_frames=1,
                 context=gl_context, progress=lambda s: None)
    assert [c["samples"] for c in res["cases"]] == [0, 4, 0]
    assert res["cases"][-1]["moving_camera"] and res["cases"][-1]["size"] == [32, 32]
    for c in res["cases"]:
        assert c["compiles_during_timing"] == 0
        assert set(c["ms"]) == set(c["cpu_ms"]) == {bm.SHADELAB, bm.MINIMAL, bm.EQUIVALENT}
        assert all(v["max_diff"] <= 1 for v in (*c["check_before"].values(), *c["check_after"].values()))
    assert "shadelab / minimal" in bm.markdown(res)
    # shadelab drawing another shininess than the hand-written programs: the run stops before timing
    monkeypatch.setattr(bm, "SHININESS", 4.0)
    called = []
    monkeypatch.setattr(bm, "interleave", lambda *a, **k: called.append(1) or ({}, {}))
    with pytest.raises(bm.ImageMismatch):
        bm.run(spheres=["1k"], sizes=[(48, 32)], samples=(0,), frames=1, warmup=0, tiny=False,
               context=gl_context, progress=lambda s: None)
    assert not called
