"""``shadelab bench``: speed against error, the Pareto frontier and an advisor.

Everything here is measured in ONE process: shadelab renders a configuration
(scene x shading x tessellation x MSAA x resolution x target dtype) and a
hand-written raw moderngl baseline renders the same scene with a per-pixel
shader into an equivalent framebuffer, so every time is also a ratio.

Figures per configuration (see ``docs/BENCHMARKS.md``):

* ``ms``: median / min / max milliseconds per frame *with readback* over
  ``frames`` frames after ``warmup`` frames, shadelab and raw interleaved
  (ABAB) to cancel drift;
* ``first_frame``: context / compile / upload / first draw / read, ms;
* ``memory``: tracemalloc peak of one frame (Python + numpy) and the process'
  peak RSS;
* ``error``: max abs, RMSE, PSNR and the fraction of interior pixels over
  1/255 and 8/255 against the exact surface (``shadelab.reference``) when it
  is available, else ``None`` (or, with ``--proxy-error``, against the finest
  per-pixel float render, labelled as a proxy), plus ``flip`` (FLIP mean on the
  same interior pixels, ``shadelab.testing.compare.flip_mean``) when the optional
  ``flip-evaluator`` package (the ``metrics`` extra) is importable.

On Mesa llvmpipe every time is a CPU time: absolute numbers mean something
only on a GPU; the ratios are what to read.

The heavy optional parts (matplotlib for the plot, tqdm for a progress bar)
are imported lazily; the core needs only numpy and moderngl.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import sys
import time
import tracemalloc
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence, cast

import numpy as np

from .raw import RawScene
from .report import (
    FLIP_MISSING_NOTE,
    advise,
    flip_available,
    flip_error,
    format_advice,
    image_error,
    markdown_table,
    parse_fraction,
    reference_image,
    write_json,
    write_markdown,
    write_plot,
)
from .scenes import RESOLUTIONS, SCENES, SHADINGS, Scene, n_triangles
from .shadows import SHADOW_SCENES

__all__ = ["main", "summarize", "interleave", "machine_info", "run_bench"]



# ---------------------------------------------------------------------------
# statistics and timing
# ---------------------------------------------------------------------------

def summarize(ms: Sequence[float]) -> dict[str, float]:
    """Median / min / max / n of a list of milliseconds."""
    ms = list(ms)
    if not ms:
        return {"median": float("nan"), "min": float("nan"), "max": float("nan"), "n": 0}
    return {"median": float(statistics.median(ms)), "min": float(min(ms)), "max": float(max(ms)), "n": len(ms)}


def interleave(contenders: dict[str, Callable[[], Any]], frames: int = 30, warmup: int = 5) -> dict[str, list[float]]:
    """Time each callable ``frames`` times, interleaved A B C A B C ..., after ``warmup`` rounds.

    Returns milliseconds per call per contender.  Each call must be
    synchronous (a readback is), so wall time is the frame time.
    """
    for _ in range(warmup):
        for fn in contenders.values():
            fn()
    out: dict[str, list[float]] = {k: [] for k in contenders}
    pc = time.perf_counter
    for _ in range(frames):
        for k, fn in contenders.items():
            t0 = pc()
            fn()
            out[k].append((pc() - t0) * 1e3)
    return out


def machine_info(renderer: Any = None) -> dict[str, Any]:
    """CPU, cores, OS, Python / numpy / moderngl versions and (with a renderer) the GL strings."""
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info: dict[str, Any] = {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    try:
        import moderngl

        info["moderngl"] = moderngl.__version__  # type: ignore[attr-defined]  # not in moderngl's stubs
    except Exception:  # pragma: no cover
        pass
    try:
        from .. import __version__

        info["shadelab"] = __version__
    except Exception:  # pragma: no cover
        pass
    if renderer is not None:
        ci = renderer.context.info
        info.update(backend=renderer.context.backend, gl_vendor=ci.vendor, gl_renderer=ci.renderer,
                    gl_version=ci.version, software=getattr(ci, "is_software", None))
    return info


# ---------------------------------------------------------------------------
# the sweep
# ---------------------------------------------------------------------------

def _progress(total: int, enabled: bool = True):
    try:
        if not enabled:
            raise ImportError
        from tqdm import tqdm  # lazily: optional

        return tqdm(total=total, unit="cfg", file=sys.stderr)
    except ImportError:
        class _Plain:
            def __init__(self) -> None:
                self.n = 0

            def update(self, k: int = 1) -> None:
                self.n += k
                if enabled:
                    print(f"[{self.n}/{total}] {getattr(self, 'desc', '')}", file=sys.stderr, flush=True)

            def set_description(self, d: str) -> None:
                self.desc = d

            def close(self) -> None:
                pass

        return _Plain()


def _first_frame(r: Any, mesh: Any, effect: Any, clear) -> dict[str, float | None]:
    """Compile / upload / first draw / read of one configuration, ms (compile 0 when cached)."""
    from ..effects import TargetFormat

    pc = time.perf_counter
    out: dict[str, float | None] = {}
    tgt = r.target
    p = effect.prepare(TargetFormat(tgt.dtype, r.hdr), 330)
    cached = p.key in r.programs
    t0 = pc()
    entry = r.programs.get(p.key)
    out["compile"] = (pc() - t0) * 1e3
    out["compile_cached"] = cached
    t0 = pc()
    try:  # private API: fall back to lumping upload into the first draw
        rec = r._meshes.get(id(mesh))
        out["upload_cached"] = bool(rec is not None and rec[0]() is mesh and (not p.flat or rec[2] is not None))
        gm = r._gpu_mesh(mesh, p.flat)
        gm.vao(entry, p.attributes)
        r.ctx.finish()
        out["upload"] = (pc() - t0) * 1e3
    except Exception:
        out["upload"] = None
    t0 = pc()
    r.render(mesh, effect, clear_color=clear, read=False)
    r.ctx.finish()
    out["first_draw"] = (pc() - t0) * 1e3
    t0 = pc()
    tgt.read_rgba()
    out["read"] = (pc() - t0) * 1e3
    out["total"] = sum(v for k, v in out.items() if not k.endswith("_cached") and v is not None)
    return out


def run_bench(scenes: Sequence[str] = tuple(SCENES),
              sizes: Sequence[tuple[int, int]] = ((256, 256), (512, 512), (1920, 1080)),
              shadings: Sequence[str] = SHADINGS, levels: Sequence[int] | None = None,
              samples: Sequence[int] = (0, 4), dtypes: Sequence[str] = ("u1", "f4"), frames: int = 30,
              warmup: int = 5, raw: bool = True, proxy_error: bool = False, progress: bool = True,
              backend: str = "auto", context: Any = None, flip: bool | None = None) -> dict[str, Any]:
    """Measure every configuration; returns the results dict (see the module docstring).

    ``flip``: add FLIP mean (``error["flip"]``) to the error figures; None (default)
    = when ``flip-evaluator`` is importable, False = never (a note says so either way).

    ``levels``: indices into each scene's tessellation levels (None: all).
    ``context``: an existing :class:`shadelab.Context` to share (else one is created, timed and released).
    """
    from ..camera import Camera  # noqa: F401  (import cost outside the timings)
    from ..gl.renderer import Renderer

    for s in scenes:
        if s not in SCENES:
            raise ValueError(f"scene: expected one of {', '.join(SCENES)}, got {s!r}")
    have_flip = flip_available() if flip is None or flip else False
    if flip and not have_flip:
        raise ImportError("flip=True needs the flip-evaluator package (pip install 'shadelab[metrics]')")
    pc = time.perf_counter
    t0 = pc()
    r = Renderer(size=cast("tuple[int, int]", tuple(sizes[0])), backend=backend, context=context)
    context_ms = (pc() - t0) * 1e3
    results: dict[str, Any] = {"machine": machine_info(r), "context_ms": context_ms, "frames": frames,
                               "warmup": warmup, "configs": [], "notes": []}
    results["flip"] = have_flip
    if not have_flip:
        results["notes"].append(FLIP_MISSING_NOTE if flip is None else "FLIP mean not computed (--no-flip)")
    clear = (0.0, 0.0, 0.0, 0.0)
    plan = _configurations(scenes, sizes, shadings, levels, samples, dtypes)
    bar = _progress(len(plan), progress)
    # keys: (scene, size) for the exact surface, (scene, size, "proxy") for the proxy reference
    refs: dict[tuple[str, tuple[int, int]] | tuple[str, tuple[int, int], str], tuple[np.ndarray | None, str]] = {}
    sources = set()
    meshes: dict[tuple[str, int], Any] = {}
    raws: dict[tuple, RawScene] = {}
    try:
        for sname, size, ns, dt, li, sh in plan:
            sc = SCENES[sname]
            bar.set_description(f"{sname} {sh} L{li} {size[0]}x{size[1]} s{ns} {dt}")
            r.resize(size, samples=ns, dtype=dt)
            mkey = (sname, li)
            if mkey not in meshes:
                meshes.clear()
                for rs in raws.values():
                    rs.release()
                raws.clear()
                meshes[mkey] = sc.make_mesh(sc.levels[li])
            mesh = meshes[mkey]
            cam = sc.camera()
            effect = sc.effect(sh)
            effect.view = cam.view
            effect.projection = cam.projection_for(size[0] / size[1])
            ff = _first_frame(r, mesh, effect, clear)
            ff["context"] = context_ms

            def sl_frame(effect=effect, mesh=mesh):
                r.render(mesh, effect, clear_color=clear)

            contenders: dict[str, Callable[[], Any]] = {"shadelab": sl_frame}
            rkey = (sname, li, size, ns, dt)
            if raw:
                if rkey not in raws:
                    raws[rkey] = sc.raw(r.ctx, size, mesh, samples=ns, dtype=dt, clear_color=clear)
                contenders["raw"] = raws[rkey].frame
            times = interleave(contenders, frames=frames, warmup=warmup)
            tracemalloc.start()
            frame = r.render(mesh, effect, clear_color=clear)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            rec: dict[str, Any] = {
                "scene": sname, "shading": sh, "level": li, "triangles": n_triangles(sc, sc.levels[li]),
                "size": list(size), "samples": ns, "dtype": dt,
                "variant": str(frame.variants[0]) if frame.variants else None,
                "ms": summarize(times["shadelab"]), "first_frame": ff,
                "memory": {"tracemalloc_peak_bytes": peak,
                           "rss_peak_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss},
                "error": None,
            }
            if raw:
                rec["raw_ms"] = summarize(times["raw"])
                rec["ratio"] = rec["ms"]["median"] / rec["raw_ms"]["median"]
            sources.add(_error_figures(rec, frame.rgba, r, sname, size, ns, dt, refs, have_flip, proxy_error))
            results["configs"].append(rec)
            bar.update(1)
    finally:
        bar.close()
        for rs in raws.values():
            rs.release()
        r.release()
    results["error_source"] = "; ".join(sorted(sources))
    if not any(c["error"] for c in results["configs"]):
        results["notes"].append("no error figures: " + results["error_source"])
    return results


def _configurations(scenes: Sequence[str], sizes: Sequence[tuple[int, int]], shadings: Sequence[str],
                    levels: Sequence[int] | None, samples: Sequence[int], dtypes: Sequence[str]) -> list[tuple]:
    """Every configuration :func:`run_bench` measures, in the order it measures them."""
    plan = []
    for sname in scenes:
        sc = SCENES[sname]
        lv = list(range(len(sc.levels))) if levels is None else [i for i in levels if i < len(sc.levels)] or [0]
        for size in sizes:
            for ns in samples:
                for dt in dtypes:
                    for li in lv:
                        for sh in shadings:
                            if sh in sc.shadings:
                                plan.append((sname, cast("tuple[int, int]", tuple(size)), ns, dt, li, sh))
    return plan


def _error_figures(rec: dict[str, Any], rgba: np.ndarray, r: Any, sname: str, size: tuple[int, int], ns: int,
                   dt: str, refs: dict, have_flip: bool, proxy_error: bool) -> str:
    """Put one configuration's error figures in ``rec``; the source of its reference (``refs`` caches them)."""
    sc = SCENES[sname]
    # error against the exact surface
    if (sname, size) not in refs:
        refs[(sname, size)] = reference_image(sc, size)
    ref, src = refs[(sname, size)]
    if ref is not None:
        rec["error"] = image_error(rgba, ref)
        if have_flip and rec["error"] is not None:
            rec["error"]["flip"] = flip_error(rgba, ref)
        rec["error_source"] = src
    elif proxy_error and sc.lit:
        pkey = (sname, size, "proxy")
        if pkey not in refs:
            refs[pkey] = (_proxy_reference(r, sc, size), "proxy: finest per-pixel f4 render, 4x MSAA")
            r.resize(size, samples=ns, dtype=dt)
        pref, psrc = refs[pkey]  # _proxy_reference always returns an image
        rec["error"] = image_error(rgba, cast(np.ndarray, pref))
        if have_flip and rec["error"] is not None:
            rec["error"]["flip"] = flip_error(rgba, cast(np.ndarray, pref))
        rec["error_source"] = src = psrc
    return src


def _proxy_reference(r: Any, sc: Scene, size: tuple[int, int]) -> np.ndarray:
    """A stand-in for the exact surface: the finest level, per-pixel, float target, 4x MSAA."""
    r.resize(size, samples=4, dtype="f4")
    mesh = sc.make_mesh(sc.levels[-1])
    cam = sc.camera()
    e = sc.effect("phong")
    return r.render(mesh, e, camera=cam, clear_color=(0, 0, 0, 0)).rgba.copy()


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------

def _sizes(text: str) -> list[tuple[int, int]]:
    out = []
    for tok in text.split(","):
        tok = tok.strip().lower()
        if tok in RESOLUTIONS:
            out.append(RESOLUTIONS[tok])
            continue
        try:
            if "x" in tok:
                w, h = (int(v) for v in tok.split("x"))
            else:
                w = h = int(tok)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected sizes such as 256,512,1920x1080, got {tok!r}") from None
        if w <= 0 or h <= 0:
            raise argparse.ArgumentTypeError(f"expected positive sizes, got {tok!r}")
        out.append((w, h))
    return out


def _csv(choices: Iterable[str] | None = None):
    def parse(text: str) -> list[str]:
        items = [t.strip() for t in text.split(",") if t.strip()]
        if choices is not None:
            bad = [t for t in items if t not in choices]
            if bad:
                raise argparse.ArgumentTypeError(f"expected a comma list of {', '.join(choices)}, got {', '.join(bad)}")
        return items
    return parse


def _ints(text: str) -> list[int]:
    try:
        return [int(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a comma list of integers, got {text!r}") from None


def _parser() -> argparse.ArgumentParser:
    from ..cliparse import Parser as _Parser

    p = _Parser(prog="shadelab bench", description="Speed against error for the standard scenes.")
    p.add_argument("--scenes", type=_csv([*SCENES, *SHADOW_SCENES]), default=None,
                   help=f"comma list of {', '.join(SCENES)} (default all); "
                        f"with --shadows of {', '.join(SHADOW_SCENES)}")
    p.add_argument("--sizes", type=_sizes, default=None, help="comma list: 256, 512, 1920x1080 (default all three)")
    p.add_argument("--shading", type=_csv(SHADINGS), default=None, help="comma list of flat, gouraud, phong")
    p.add_argument("--levels", type=_ints, default=None, help="tessellation level indices (default all)")
    p.add_argument("--samples", type=_ints, default=None, help="MSAA sample counts (default 0,4)")
    p.add_argument("--dtypes", type=_csv(("u1", "f4")), default=None, help="target dtypes (default u1,f4)")
    p.add_argument("--frames", type=int, default=30, help="timed frames per configuration (default 30)")
    p.add_argument("--warmup", type=int, default=5, help="warm-up frames (default 5)")
    p.add_argument("--quick", action="store_true", help="a small subset (under a minute)")
    p.add_argument("--out", default=None, help="folder for bench.json, bench.md and bench.png")
    p.add_argument("--advise", action="store_true", help="print the fastest configuration under --max-error")
    p.add_argument("--max-error", type=parse_fraction, default=1 / 255, help="error budget, e.g. 1/255 (default)")
    p.add_argument("--metric", default="rmse", choices=("rmse", "max_abs", "flip"),
                   help="error figure the budget applies to (flip needs flip-evaluator)")
    p.add_argument("--no-flip", action="store_true", help="skip FLIP mean even when flip-evaluator is installed")
    p.add_argument("--proxy-error", action="store_true",
                   help="without shadelab.reference, measure error against the finest per-pixel f4 render (a proxy)")
    p.add_argument("--no-raw", action="store_true", help="skip the raw moderngl baseline")
    p.add_argument("--no-progress", action="store_true", help="no progress output")
    p.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))
    p.add_argument("--shadows", action="store_true",
                   help="the shadow sweep instead (map size x filter x bias against the exact shadow; "
                        "--scenes from sun, spot_grazing; the first --sizes; --max-error the advisor's budget)")
    return p


def _shadow_main(args: argparse.Namespace, argv: list[str]) -> int:
    """``shadelab bench --shadows``: the sweep of :mod:`shadelab.bench.shadows`, its table and advice."""
    from ..errors import ShadelabError
    from .shadows import advise_shadows, run_shadow_bench, shadow_markdown

    scenes = args.scenes or list(SHADOW_SCENES)
    unknown = [n for n in scenes if n not in SHADOW_SCENES]
    if unknown:
        print(f"shadelab: error: --scenes: expected shadow scenes from {', '.join(SHADOW_SCENES)}, got "
              f"{', '.join(unknown)}", file=sys.stderr)
        return 2
    size = (args.sizes or [(256, 256)])[0]
    show = None if args.no_progress else (lambda line: print(line, file=sys.stderr))
    try:
        results = run_shadow_bench(scenes, size, quick=args.quick, frames=args.frames, warmup=args.warmup,
                                   backend=args.backend, progress=show)
    except ShadelabError as exc:
        print(f"shadelab: error: {(str(exc).splitlines() or [type(exc).__name__])[0]}", file=sys.stderr)
        return 2
    results["argv"] = argv
    results["advice"] = advise_shadows(results, args.max_error)
    text = shadow_markdown(results, results["advice"])
    print(text)
    if args.out:
        out = Path(args.out)
        write_json(results, out / "shadows.json")
        out.mkdir(parents=True, exist_ok=True)
        (out / "shadows.md").write_text(text + "\n")
        print(f"wrote {out / 'shadows.json'} and {out / 'shadows.md'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``shadelab bench``; returns the exit code (2 on bad arguments or no context)."""
    args = _parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    if args.frames < 1 or args.warmup < 0:
        print("shadelab: error: --frames must be >= 1 and --warmup >= 0", file=sys.stderr)
        return 2
    if args.shadows:
        return _shadow_main(args, list(sys.argv[1:] if argv is None else argv))
    if args.scenes and any(n in SHADOW_SCENES for n in args.scenes):
        print(f"shadelab: error: --scenes: {', '.join(n for n in args.scenes if n in SHADOW_SCENES)} "
              "are shadow scenes: add --shadows", file=sys.stderr)
        return 2
    if args.quick:
        scenes = args.scenes or ["sphere", "colorcube"]
        sizes = args.sizes or [(256, 256)]
        levels = args.levels if args.levels is not None else [0, 2, 4]
        samples = args.samples or [0]
        dtypes = args.dtypes or ["u1"]
    else:
        scenes = args.scenes or list(SCENES)
        sizes = args.sizes or list(RESOLUTIONS.values())
        levels = args.levels
        samples = args.samples if args.samples is not None else [0, 4]
        dtypes = args.dtypes or ["u1", "f4"]
    if args.metric == "flip" and (args.no_flip or not flip_available()):
        print("shadelab: error: --metric flip needs the flip-evaluator package (pip install 'shadelab[metrics]') "
              "and no --no-flip", file=sys.stderr)
        return 2
    from ..errors import ShadelabError

    try:
        results = run_bench(scenes, sizes, args.shading or SHADINGS, levels, samples, dtypes, frames=args.frames,
                            warmup=args.warmup, raw=not args.no_raw, proxy_error=args.proxy_error,
                            progress=not args.no_progress, backend=args.backend,
                            flip=False if args.no_flip else None)
    except ShadelabError as exc:
        print(f"shadelab: error: {(str(exc).splitlines() or [type(exc).__name__])[0]}", file=sys.stderr)
        return 2
    results["argv"] = list(sys.argv[1:] if argv is None else argv)
    if args.advise:
        results["advice"] = advise(results, args.max_error, args.metric)
    print(markdown_table(results["configs"]))
    for n in results["notes"]:
        print(f"note: {n}")
    if args.advise:
        print()
        print(format_advice(results["advice"]))
    if args.out:
        out = Path(args.out)
        write_json(results, out / "bench.json")
        write_markdown(results, out / "bench.md")
        note = write_plot(results, out / "bench.png", args.metric)
        if note:
            print(f"note: {note}")
        print(f"wrote {out / 'bench.json'} and {out / 'bench.md'}" + ("" if note else f" and {out / 'bench.png'}"))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
