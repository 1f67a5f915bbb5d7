"""What ``shadelab bench`` reports.

Error figures against the exact surface, the Pareto front, the advisor and the markdown / JSON / plot
writers.
"""

from __future__ import annotations

import argparse
import json
import math
from fractions import Fraction
from pathlib import Path
from typing import Any, Sequence, cast

import numpy as np

from ..formats import U1, pixel_format
from .scenes import SHADINGS, Scene

__all__ = ["advise", "pareto_front", "image_error", "flip_available", "flip_error", "write_json", "write_markdown",
           "markdown_table"]

# ---------------------------------------------------------------------------
# error figures
# ---------------------------------------------------------------------------

def _interior(mask: np.ndarray, margin: int = 2) -> np.ndarray:
    """Pixels of ``mask`` whose (2 margin + 1)^2 neighbourhood is all inside (edges excluded)."""
    m = mask.copy()
    for _ in range(margin):
        e = m.copy()
        e[1:, :] &= m[:-1, :]
        e[:-1, :] &= m[1:, :]
        e[:, 1:] &= m[:, :-1]
        e[:, :-1] &= m[:, 1:]
        e[0, :] = e[-1, :] = False
        e[:, 0] = e[:, -1] = False
        m = e
    return m


def _interior_mask(ref: np.ndarray, mask: np.ndarray | None) -> np.ndarray | None:
    """The interior of ``mask`` (default: where ``ref`` alpha > 0.5), or None when it is empty."""
    if mask is None:
        alpha = ref[..., 3].astype(np.float64) / (255.0 if ref.dtype == np.uint8 else 1.0)
        mask = alpha > 0.5
    inner = _interior(np.asarray(mask, dtype=bool))
    return inner if inner.any() else None


def image_error(img: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None) -> dict[str, float] | None:
    """Error of ``img`` against ``ref`` (RGB in [0,1]; uint8 is divided by 255) on interior pixels.

    ``mask`` (H, W) bool selects the surface; default: where ``ref`` alpha > 0.5.
    Returns max_abs, rmse, psnr (dB, against a peak of 1), frac_over_1 (of 1/255)
    and frac_over_8 (of 8/255), per-pixel error = max over RGB, and n_pixels.
    """
    inner = _interior_mask(ref, mask)
    if inner is None:
        return None
    a = img[..., :3].astype(np.float64) / (255.0 if img.dtype == np.uint8 else 1.0)
    b = ref[..., :3].astype(np.float64) / (255.0 if ref.dtype == np.uint8 else 1.0)
    d = np.abs(np.clip(a, 0, 1) - np.clip(b, 0, 1))[inner]
    per_px = d.max(axis=1)
    rmse = float(np.sqrt(np.mean(d * d)))
    return {
        "max_abs": float(d.max()),
        "rmse": rmse,
        "psnr": float("inf") if rmse == 0 else float(20 * math.log10(1.0 / rmse)),
        "frac_over_1": float(np.mean(per_px > 1 / 255 + 1e-12)),
        "frac_over_8": float(np.mean(per_px > 8 / 255 + 1e-12)),
        "n_pixels": int(inner.sum()),
    }


def flip_available() -> bool:
    """Whether FLIP mean can be computed: the optional ``flip-evaluator`` package is importable."""
    try:
        import flip_evaluator  # noqa: F401
    except Exception:
        return False
    return True


FLIP_MISSING_NOTE = ("FLIP mean not computed: the flip-evaluator package is not installed "
                     "(pip install 'shadelab[metrics]'); no flip column")


def flip_error(img: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None) -> float | None:
    """FLIP mean of ``img`` against ``ref`` over the interior pixels :func:`image_error` uses.

    FLIP itself is evaluated on the whole image (it is a spatial metric) and its
    per-pixel map averaged over the interior mask.  LDR: values clipped to
    [0, 1] and read as sRGB-encoded, as a viewer shows the bytes
    (:func:`shadelab.testing.compare.flip_mean` defaults).  Returns None when nothing
    is covered; raises ImportError without ``flip-evaluator``.
    """
    from ..testing.compare import flip_mean

    inner = _interior_mask(ref, mask)
    if inner is None:
        return None
    return float(flip_mean(ref[..., :3], img[..., :3], inner))


def reference_image(scene: Scene, size: tuple[int, int]) -> tuple[np.ndarray | None, str]:
    """The exact surface from ``shadelab.reference.render_analytic`` (float64 RGBA, alpha = coverage).

    Or (None, why not).
    """
    if scene.analytic is None:
        return None, "no analytic form (unlit scene)"
    try:
        from .. import reference  # type: ignore[attr-defined]

        surfaces = {"sphere": lambda: reference.analytic_sphere((0.0, 0.0, 0.0), 1.0),
                    "plane": lambda: reference.analytic_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (2.0, 2.0))}
        surf = surfaces[scene.analytic]()
        out = reference.render_analytic(surf, scene.effect("phong"), cast("tuple[int, int]", tuple(size)),
                                        camera=scene.camera(), clear_color=(0.0, 0.0, 0.0, 0.0), dtype="f4")
    except Exception as exc:
        msg = str(exc).splitlines()[0] if str(exc) else ""
        return None, f"shadelab.reference unavailable or failed ({type(exc).__name__}: {msg})"
    rgba = np.array(out.rgba, dtype=np.float64)
    rgba[..., 3] = np.asarray(out.coverage, dtype=np.float64)
    return rgba, "exact surface: shadelab.reference.render_analytic (float64 ray cast), interior pixels"


# ---------------------------------------------------------------------------
# Pareto frontier and advisor
# ---------------------------------------------------------------------------

def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points not dominated in (time, error), both minimised, sorted by time.

    A point is on the frontier if no other point is at least as fast and at
    least as accurate and strictly better in one; of exact duplicates the
    first is kept.  Points with a NaN/None coordinate are ignored.
    """
    ok = [i for i, (t, e) in enumerate(points)
          if t is not None and e is not None and not (math.isnan(t) or math.isnan(e))]
    ok.sort(key=lambda i: (points[i][0], points[i][1], i))
    front: list[int] = []
    best = math.inf
    for i in ok:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def _err(rec: dict, metric: str) -> float | None:
    err = rec.get("error")
    if not err:
        return None
    v = err.get(metric)
    return None if v is None else float(v)


def advise(results: Any, max_error: float, metric: str = "rmse") -> list[dict[str, Any]]:
    """The fastest measured configuration with ``error[metric] <= max_error``, per scene and size.

    ``results`` is the JSON dict of :func:`run_bench` (or its ``"configs"``
    list).  Each answer also names the naive per-pixel baseline at that
    budget: Phong shading, no MSAA, an RGBA8 target at the same size and the
    coarsest tessellation that meets the budget, and the speed-up
    ``baseline_ms / advised_ms``.  A scene/size with no configuration under
    the budget gets ``config: None``.
    """
    configs = results["configs"] if isinstance(results, dict) else list(results)
    groups: dict[tuple[str, tuple[int, int]], list[dict]] = {}
    for rec in configs:
        groups.setdefault((rec["scene"], tuple(rec["size"])), []).append(rec)
    out = []
    for (scene, size), recs in groups.items():
        ok = [r for r in recs if _err(r, metric) is not None and cast(float, _err(r, metric)) <= max_error]
        ans: dict[str, Any] = {"scene": scene, "size": list(size), "metric": metric, "max_error": max_error,
                               "config": None, "baseline": None, "speedup": None}
        if not any(_err(r, metric) is not None for r in recs):
            ans["note"] = "no error figures for this scene"
        if ok:
            best = min(ok, key=lambda r: (r["ms"]["median"], _err(r, metric)))
            ans["config"] = best
            naive = [r for r in ok if r["shading"] == "phong" and r["samples"] == 0 and pixel_format(r["dtype"]) is U1]
            if naive:
                base = min(naive, key=lambda r: (r["triangles"], r["ms"]["median"]))
                ans["baseline"] = base
                ans["speedup"] = base["ms"]["median"] / best["ms"]["median"]
            else:
                ans["note"] = "no per-pixel (phong, samples 0, u1) configuration meets the budget"
        out.append(ans)
    return out


def _config_label(r: dict) -> str:
    w, h = r["size"]
    return f"{r['shading']} {r['triangles']} tris, {w}x{h}, msaa {r['samples']}, {r['dtype']}"


def format_advice(answers: list[dict]) -> str:
    lines = []
    for a in answers:
        w, h = a["size"]
        head = f"{a['scene']} @ {w}x{h}, {a['metric']} <= {a['max_error']:.5g}:"
        if a["config"] is None:
            lines.append(f"{head} nothing measured meets the budget" + (f" ({a['note']})" if a.get("note") else ""))
            continue
        c = a["config"]
        s = f"{head} {_config_label(c)} at {c['ms']['median']:.2f} ms"
        if a["speedup"] is not None:
            b = a["baseline"]
            s += f"; {a['speedup']:.2f}x faster than per-pixel at {b['triangles']} tris ({b['ms']['median']:.2f} ms)"
        elif a.get("note"):
            s += f" ({a['note']})"
        lines.append(s)
    return "\n".join(lines)


def parse_fraction(text: str) -> float:
    """``"1/255"`` or ``"0.004"`` -> float."""
    try:
        return float(Fraction(text.strip()))
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"expected a number or a fraction such as 1/255, got {text!r}") from None


# ---------------------------------------------------------------------------
# writers
# ---------------------------------------------------------------------------

def _fmt(v: Any, spec: str = ".3g") -> str:
    if v is None:
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return format(v, spec)


def markdown_table(configs: Sequence[dict]) -> str:
    """One row per configuration: ms (median/min/max), ratio to raw, first frame, error."""
    has_err = any(c.get("error") for c in configs)
    has_flip = any((c.get("error") or {}).get("flip") is not None for c in configs)
    head = ["scene", "shading", "tris", "size", "msaa", "dtype", "median ms", "min", "max", "raw ms", "ratio",
            "first frame ms"]
    if has_err:
        head += ["max abs", "RMSE", "PSNR", ">1/255", ">8/255"]
    if has_flip:
        head += ["flip"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in configs:
        w, h = c["size"]
        raw = c.get("raw_ms") or {}
        ff = c.get("first_frame") or {}
        row = [c["scene"], c["shading"], str(c["triangles"]), f"{w}x{h}", str(c["samples"]), c["dtype"],
               _fmt(c["ms"]["median"], ".2f"), _fmt(c["ms"]["min"], ".2f"), _fmt(c["ms"]["max"], ".2f"),
               _fmt(raw.get("median"), ".2f"), _fmt(c.get("ratio"), ".3f"), _fmt(ff.get("total"), ".1f")]
        if has_err:
            e = c.get("error") or {}
            row += [_fmt(e.get("max_abs"), ".4f"), _fmt(e.get("rmse"), ".5f"), _fmt(e.get("psnr"), ".1f"),
                    _fmt(e.get("frac_over_1"), ".3f"), _fmt(e.get("frac_over_8"), ".3f")]
        if has_flip:
            row += [_fmt((c.get("error") or {}).get("flip"), ".4f")]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def _jsonable(o: Any) -> Any:
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, (np.floating, float)):
        f = float(o)
        return None if math.isnan(f) else (str(f) if math.isinf(f) else f)
    if isinstance(o, np.integer):
        return int(o)
    return o


def write_json(results: dict, path: str | Path) -> Path:
    """Write ``results`` as JSON (NaN -> null, inf -> "inf"); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_jsonable(results), indent=1, allow_nan=False) + "\n")
    return path


def write_markdown(results: dict, path: str | Path) -> Path:
    """Machine header, the configuration table and (if present) the advice, as markdown."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    m = results.get("machine", {})
    text = ["# shadelab bench", "",
            f"Machine: {m.get('cpu', '?')}, {m.get('cores', '?')} cores; GL_RENDERER {m.get('gl_renderer', '?')}; "
            f"{m.get('gl_version', '')}; moderngl {m.get('moderngl', '?')}, numpy {m.get('numpy', '?')}, "
            f"Python {m.get('python', '?')}.", ""]
    if m.get("software"):
        text += ["Software renderer: these are CPU times; only the ratios transfer to a GPU.", ""]
    if results.get("error_source"):
        text += [f"Error figures: {results['error_source']}.", ""]
    text += [markdown_table(results.get("configs", [])), ""]
    if results.get("advice"):
        text += ["## Advice", "", "```", format_advice(results["advice"]), "```", ""]
    if results.get("notes"):
        text += ["## Notes", ""] + [f"* {n}" for n in results["notes"]] + [""]
    path.write_text("\n".join(text))
    return path


def write_plot(results: dict, path: str | Path, metric: str = "rmse") -> str | None:
    """PNG of error vs ms per frame, one panel per scene, Pareto frontier marked.

    Returns None on success, else a note saying why no plot was written.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except Exception:
        return "matplotlib is not installed (pip install shadelab[plot]): no plot written"
    configs = [c for c in results.get("configs", []) if _err(c, metric) is not None]
    scenes = sorted({c["scene"] for c in configs})
    if not scenes:
        return "no error figures: no plot written"
    fig, axes = plt.subplots(1, len(scenes), figsize=(5 * len(scenes), 4), squeeze=False)
    marker = {"flat": "s", "gouraud": "^", "phong": "o"}
    for ax, scene in zip(axes[0], scenes, strict=True):
        cs = [c for c in configs if c["scene"] == scene]
        pts = [(c["ms"]["median"], _err(c, metric)) for c in cs]
        for sh in SHADINGS:
            sel = [p for c, p in zip(cs, pts, strict=True) if c["shading"] == sh]
            if sel:
                ax.scatter(*zip(*sel, strict=True), marker=marker[sh], label=sh, alpha=0.6)
        # configs holds only records with an error figure, so no None in pts
        front = [pts[i] for i in pareto_front(cast("list[tuple[float, float]]", pts))]
        if front:
            ax.step(*zip(*front, strict=True), where="post", color="k", lw=1.5, label="Pareto frontier")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("ms per frame (with readback)")
        ax.set_ylabel(metric)
        ax.set_title(scene)
        ax.legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return None
