"""``shadelab bench --shadows`` (shadelab/bench/shadows.py): the figures on synthetic frames whose answers are
known by construction, the advisor, and one tiny real sweep."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from shadelab.bench.run import main
from shadelab.bench.shadows import SHADOW_SCENES, ShadowScene, advise_shadows, run_shadow_bench, shadow_errors


def _frames(h=40, w=40):
    """An unshadowed floor of 0.8, the exact shadow (0.2) in columns 10..19, one draw everywhere."""
    none = np.full((h, w, 4), 1.0)
    none[..., :3] = 0.8
    exact = none.copy()
    exact[:, 10:20, :3] = 0.2
    pos = np.zeros((h, w, 3))
    xs = np.arange(w) / 10.0                         # world x = column / 10 (camera = identity below)
    pos[..., 0] = xs[None, :]
    ids = np.zeros((h, w), np.int64)
    return (SimpleNamespace(rgba=exact, draw_id=ids, position=pos),
            SimpleNamespace(rgba=none, draw_id=ids.copy(), position=pos))


def test_shadow_errors_count_missing_and_spurious_shadow():
    """A GPU image with columns 10..11 lit (missing) and 30..32 darkened (acne): wrong = 5 columns of interior."""
    exact, none = _frames()
    gpu = (exact.rgba * 255 + 0.5).astype(np.uint8)
    gpu[:, 10:12, :3] = round(0.8 * 255)
    gpu[:, 30:33, :3] = round(0.5 * 255)
    e = shadow_errors(gpu, exact, none)
    inner = 36 * 36                                   # margin 2 on each side
    assert e["n_pixels"] == inner
    assert e["wrong"] == pytest.approx(36 * 5 / inner)
    want = np.sqrt((36 * 2 * 3 * 0.6 ** 2 + 36 * 3 * 3 * 0.3 ** 2) / (inner * 3))
    assert e["rmse"] == pytest.approx(want, abs=2e-3)
    assert e["gap_px"] is None
    perfect = shadow_errors(exact.rgba.astype(np.float32), exact, none)
    assert perfect["rmse"] == pytest.approx(0.0, abs=1e-6) and perfect["wrong"] == 0.0


def test_gap_width_is_missing_shadow_near_the_contact_per_contact_length():
    """A contact line along x = 1.0 (column 10) spanning 40 rows; 2 lit columns next to it: gap = 2 px."""
    exact, none = _frames()
    gpu = (exact.rgba * 255 + 0.5).astype(np.uint8)
    gpu[:, 10:12, :3] = round(0.8 * 255)

    class Cam:
        view = np.eye(4)

        def projection_for(self, aspect):
            # world (x, y) -> window: x_px = 10 x, y_px = 40 - y (ndc from these, w = 1)
            p = np.eye(4)
            p[0, 0] = 2.0 * 10 / 40
            p[3, 0] = -1.0
            p[1, 1] = -2.0 / 40
            p[3, 1] = 1.0
            return p

    line = np.array([[1.0, 0.0, 0.0], [1.0, 40.0, 0.0]])
    sc = ShadowScene("t", "test", lambda st: [], (0, 0, 1), (0, 0, 0), lambda: line, contact_band=0.5)
    e = shadow_errors(gpu, exact, none, sc, Cam())
    # missing floor pixels within 0.5 world (5 columns) of x = 1: columns 10, 11 of all 40 rows, per 40 px of line
    assert e["gap_px"] == pytest.approx(2.0)


def test_advisor_picks_the_fastest_under_the_budget_and_says_when_none_is():
    """Fastest with rmse <= budget; otherwise None and the closest."""
    cfg = [{"scene": "a", "ms": {"median": m}, "rmse": r, "map_size": 1, "filter": "hard", "kernel": 1,
            "bias": 0.0, "slope_bias": 0.0} for m, r in ((5.0, 0.001), (2.0, 0.003), (1.0, 0.02))]
    cfg.append({**cfg[0], "scene": "b", "rmse": 0.5})
    adv = {a["scene"]: a for a in advise_shadows({"configs": cfg}, 1 / 255)}
    assert adv["a"]["config"] is cfg[1]
    assert adv["b"]["config"] is None and adv["b"]["closest"] is cfg[3]


def test_cli_scene_names_are_checked():
    """A shadow scene without --shadows, or a standard scene with it: exit 2 with a message."""
    assert main(["--scenes", "sun", "--no-progress"]) == 2
    assert main(["--shadows", "--scenes", "sphere", "--no-progress"]) == 2


@pytest.mark.gl
def test_a_tiny_sweep_runs_and_marks_its_pareto_front(gl_context):
    """One scene, 2 x 2 x 2 configurations at 48 x 48: every record has its figures; the front is non-empty."""
    res = run_shadow_bench(["spot_grazing"], (48, 48), quick=True, frames=1, warmup=0)
    recs = res["configs"]
    assert len(recs) == 8 and set(SHADOW_SCENES) >= {r["scene"] for r in recs}
    assert all(np.isfinite(r["rmse"]) and 0 <= r["wrong"] <= 1 and r["gap_px"] is not None for r in recs)
    front = [r for r in recs if r.get("pareto")]
    assert front
    best = min(recs, key=lambda r: r["rmse"])
    fastest = min(recs, key=lambda r: r["ms"]["median"])
    assert best.get("pareto") and fastest.get("pareto")


def test_the_point_box_scene_shadows_the_floor_and_the_walls_through_a_cube():
    """point_box: one cube map; the exact shadow darkens the floor (draw 0) and the walls (draw 1)."""
    from shadelab.effects import TargetFormat
    from shadelab.plan import plan_frame
    from shadelab.reference import render_reference

    sc = SHADOW_SCENES["point_box"]
    draws = sc.build({"cast_shadows": True, "shadow_map_size": 64})
    plan = plan_frame(draws, sc.camera(), TargetFormat(), size=(64, 64))
    assert [m.kind for m in plan.shadows.maps] == ["point"] and plan.shadows.maps[0].texels == (384, 64)
    exact = render_reference(draws, size=(64, 64), camera=sc.camera(), shadows="exact")
    none = render_reference(draws, size=(64, 64), camera=sc.camera(), shadows="none")
    dark = (none.rgba[..., :3] - exact.rgba[..., :3]).max(axis=2) > 16 / 255
    assert (dark & (exact.draw_id == 0)).sum() > 20 and (dark & (exact.draw_id == 1)).sum() > 5
    assert len(sc.contact()) == 5
