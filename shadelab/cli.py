"""``shadelab`` command line: a thin layer over the public API.

Exit codes: 0 success, 1 a comparison over tolerance (or, for render-many and
turntable, some jobs failed), 2 bad arguments or no context (one line on stderr
saying what is wrong).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from pathlib import Path
from typing import Any, Sequence

from .cliparse import build_parser

__all__ = ["main"]


def _first_line(exc: BaseException) -> str:
    """An error's first line, or its type's name when it has no message (e.g. MemoryError())."""
    return (str(exc).splitlines() or [type(exc).__name__])[0]


def _save(path: Path, save) -> None:
    """Run ``save(path)``; a format Pillow cannot write (no suffix, .jpg for RGBA ...) is bad input."""
    import shadelab as sl

    try:
        save(path)
    except (ValueError, OSError) as exc:
        raise sl.InvalidArgumentError(
            f"-o: cannot write {str(path)!r} (use .png or .npy): {_first_line(exc)}") from None


def _is_scene_file(name: str) -> bool:
    return name.lower().endswith((".toml", ".json"))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``shadelab`` command line with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["compare"]:
        from .testing.compare import main as compare_main

        return compare_main(argv[1:])
    if argv[:1] == ["bench"]:
        from .bench.run import main as bench_main

        return bench_main(argv[1:])
    args = build_parser(argv[0] if argv else None).parse_args(argv)
    from .errors import ShadelabError

    try:
        return _run(args)
    except ShadelabError as exc:
        print(f"shadelab: error: {_first_line(exc)}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:

    import shadelab as sl

    from .demos import DEFAULT_SIZE, demo_names, list_demos, render_demo
    from .frame import image_format, save_image
    from .gl.target import check_samples

    if getattr(args, "raster_threads", None) is not None:  # before the first context: llvmpipe keeps it
        sl.set_raster_threads(args.raster_threads)
    if args.command == "info":
        with sl.create_context(backend=args.backend) as ctx:
            d = ctx.info.as_dict()
        if args.json:
            import json

            print(json.dumps(d, indent=2))
        else:
            for k, v in d.items():
                print(f"{k:32s} {v}")
        return 0
    if args.command == "demos":
        for name, title in list_demos().items():
            print(f"{name:18s} {title}")
        return 0
    if args.command == "render" and _is_scene_file(args.demo):
        return _render_scene(args)
    if args.command == "render-many":
        return _render_many(args)
    if args.command == "turntable":
        return _turntable(args)
    if args.command == "verify":
        from .testing.verify import verify_scene

        return verify_scene(args.scene, size=args.size, backend=args.backend, threshold=args.threshold,
                            out=args.out)
    if args.command == "render":
        if args.outputs is not None:
            raise sl.InvalidArgumentError(
                f"--outputs: only a scene file (.toml/.json) renders output buffers, got the demo {args.demo!r}")
        if args.samples is None:
            args.samples = 0
        known = demo_names()  # not list_demos(): that imports every demo for its title
        names = known if args.demo == "all" else [args.demo]
        if args.demo != "all" and args.demo not in known:
            raise sl.InvalidArgumentError(
                f"demo: expected one of {', '.join(known)} or 'all', got {args.demo!r}")
        if args.samples < 0:
            raise sl.InvalidArgumentError(f"--samples: expected >= 0, got {args.samples}")
        check_samples(args.samples, name="--samples")
        out = Path(args.output)
        if args.demo == "all":
            out.mkdir(parents=True, exist_ok=True)
        elif out.parent and not out.parent.exists():
            raise sl.InvalidArgumentError(f"-o: folder {out.parent} does not exist")
        else:
            image_format(out, "-o")  # an unknown extension is refused before rendering
        with sl.Renderer(size=args.size or DEFAULT_SIZE, backend=args.backend, samples=args.samples) as r:
            for name in names:
                path = out / f"{name}.png" if args.demo == "all" else out
                img = render_demo(name, r)
                _save(path, lambda p, img=img: save_image(img, p, "-o"))
                print(path)
        return 0
    raise AssertionError(args.command)  # pragma: no cover


def _render_scene(args: argparse.Namespace) -> int:
    import shadelab as sl

    from .frame import image_format, save_image
    from .gl.target import check_samples
    from .outputs import check_outputs, parse_outputs, save_outputs

    names = None if args.outputs is None else parse_outputs(args.outputs)
    scene = sl.Scene.load(args.demo)
    if names is None and scene.outputs is not None:   # the file's `outputs`; the colour is always written to -o
        names = check_outputs(("rgba", *scene.outputs)) if "rgba" not in scene.outputs else scene.outputs
    if args.size is not None:
        scene.size = args.size
    if args.samples is not None:
        if args.samples < 0:
            raise sl.InvalidArgumentError(f"--samples: expected >= 0, got {args.samples}")
        scene.samples = check_samples(args.samples, name="--samples")
    out = Path(args.output)
    if out.parent and not out.parent.exists():
        raise sl.InvalidArgumentError(f"-o: folder {out.parent} does not exist")
    image_format(out, "-o")  # an unknown extension is refused before rendering
    with sl.Renderer(scene.size, backend=args.backend, samples=scene.samples, dtype=scene.dtype, hdr=scene.hdr,
                     srgb=scene.srgb,
                     reversed_z=scene.camera.reversed_z) as r:
        frame = scene.render(r, outputs=names)
        _save(out, lambda p: save_image(frame.rgba, p, "-o"))
    print(out)
    for path in save_outputs(frame, names or (), out):
        print(path)
    return 0


def _executor(args: argparse.Namespace):
    """(executor or None, client to close or None) for --scheduler / --workers."""
    import shadelab as sl

    if args.workers is not None and args.workers < 1:
        raise sl.InvalidArgumentError(f"--workers: expected >= 1, got {args.workers}")
    if args.scheduler is None:
        return None, None
    try:
        from distributed import Client
    except ImportError:
        raise sl.ShadelabError("--scheduler needs dask distributed: pip install 'shadelab[dask]'") from None
    try:
        client = Client(args.scheduler, timeout=10)
    except (OSError, TimeoutError, ValueError) as exc:
        raise sl.ShadelabError(f"--scheduler: cannot connect to {args.scheduler!r}: {exc}") from None
    return client.get_executor(), client


def _progress(results, total: int, enabled: bool):
    """Wrap an iterator of results in a tqdm bar (frames done, frames/s, ETA) when tqdm is installed."""
    if not enabled:
        return results, None
    try:
        from tqdm import tqdm
    except ImportError:
        return results, None
    bar = tqdm(total=total, unit="frame", desc="render", file=sys.stderr, dynamic_ncols=True)

    def gen():
        for r in results:
            bar.update(1)
            yield r
        bar.close()

    return gen(), bar


def _file_sha256(path: Path) -> str | None:
    import hashlib

    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return None
    return h.hexdigest()


#: render-many rewrites its manifest after a frame once this many times the last rewrite's own
#: duration has passed since it (so at most ~1/20 of the run), and always at the end: a rewrite costs
#: 1.4-4 ms at 1,000 entries, 22-23 ms at 10,000 (bench/bench_manifest.py); 0: after every frame
_MANIFEST_SPACING = 20.0


def _remove_stale_temporaries(out: Path) -> None:
    """Remove temporary files of writers that are gone (``.NAME.PID.tmp.SUFFIX``, see batch.atomic_write).

    A process killed mid-write, or a folder moved away under a write, can leave one behind.
    """
    import re

    for p in out.glob(".*.tmp.*"):
        m = re.fullmatch(r"\.(.+)\.(\d+)\.tmp\.(png|npy|json)", p.name)
        if m is None:
            continue
        try:
            os.kill(int(m[2]), 0)
            continue  # its writer is still running
        except ProcessLookupError:
            pass
        except (PermissionError, OverflowError):
            continue
        with contextlib.suppress(OSError):
            p.unlink()


def _done_before(manifest: Path, meta: list[dict]) -> dict[int, dict]:
    """--resume: the manifest's entries whose job is the same and whose file is whole on disk."""
    import json

    import shadelab as sl

    if not manifest.exists():
        return {}
    try:
        old = json.loads(manifest.read_text())
        if not isinstance(old, list):
            raise ValueError("expected a list of entries")
    except (OSError, ValueError) as exc:
        raise sl.InvalidArgumentError(f"--resume: cannot read {manifest}: {_first_line(exc)}") from None
    kept = {}
    for e in old:
        if not isinstance(e, dict) or not isinstance(e.get("index"), int) or not 0 <= e["index"] < len(meta):
            continue
        m = meta[e["index"]]
        if e.get("error") is not None or not isinstance(e.get("path"), str) or \
                any(e.get(k) != m[k] for k in ("scene", "scene_sha256", "overrides", "format")):
            continue  # failed, or another job under this index now: render it
        f = manifest.parent / e["path"]
        if f.name != e["path"] or not f.is_file() or f.stat().st_size != e.get("bytes") or \
                _file_sha256(f) != e.get("sha256"):
            continue  # missing, truncated or changed: render it again
        kept[e["index"]] = e
    return kept


def _check_sweeps(scenes: list, sweeps: list, size: Any) -> None:
    """Apply each sweep's first and last values (with --size) to every scene before any job starts.

    A misspelt key path or a value out of range is bad input: one line and exit 2,
    not one failed job per frame.  A sweep is linear, so its values lie between
    the two ends that are checked; combinations of several sweeps (far below
    near ...) can still fail per job.
    """
    if not sweeps and size is None:
        return
    import shadelab as sl

    for pick in (0, -1):
        ov = {p: values[pick] for p, values in sweeps}
        if size is not None:
            ov["size"] = list(size)
        for name, scene, *_ in scenes:
            try:
                scene.with_overrides(ov)
            except sl.InvalidArgumentError as exc:
                which = next((f"--sweep {p}" for p in ov if p in str(exc)), "--sweep")
                raise sl.InvalidArgumentError(f"{which} on {name}: {_first_line(exc)}") from None


def _render_many(args: argparse.Namespace) -> int:
    import itertools
    import json
    import time

    import shadelab as sl

    from .scene.overrides import parse_path
    from .scene.workers import atomic_write

    scenes = []
    for name in args.scenes:
        if not _is_scene_file(name):
            raise sl.InvalidArgumentError(f"SCENE: expected a .toml or .json file, got {name!r}")
        scenes.append((name, sl.Scene.load(name), _file_sha256(Path(name))))
    for param, _ in args.sweep:
        parse_path(param)
    if args.timeout is not None and args.scheduler is not None:
        raise sl.InvalidArgumentError("--timeout: only with local workers (a Dask job cannot be stopped)")
    _check_sweeps(scenes, args.sweep, args.size)
    grids = [[(p, v) for v in values] for p, values in args.sweep]
    jobs, meta = [], []
    for name, scene, digest in scenes:
        for combo in itertools.product(*grids):
            ov = dict(combo)
            if args.size is not None:
                ov["size"] = list(args.size)
            jobs.append((scene, ov))
            meta.append({"scene": name, "scene_sha256": digest, "overrides": ov, "format": args.format})
    out = Path(args.output)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise sl.InvalidArgumentError(f"-o: cannot create the folder {str(out)!r}: {exc.strerror or exc}") from None
    _remove_stale_temporaries(out)
    manifest = out / "manifest.json"
    kept = _done_before(manifest, meta) if args.resume else {}
    # one JSON text per entry, serialised once; the manifest is rewritten whole, atomically, as frames finish
    entries: dict[int, str] = {i: json.dumps(e) for i, e in sorted(kept.items())}
    manifest_error: list[str] = []
    last = [-math.inf, 0.0]  # when the manifest was last rewritten, and how long that took

    def write_manifest(force: bool = True) -> None:
        t = time.perf_counter()
        if not force and t - last[0] < _MANIFEST_SPACING * last[1]:
            return
        order = sorted(entries) if not args.as_completed else list(entries)
        text = "[\n" + ",\n".join(entries[i] for i in order) + ("\n]\n" if entries else "]\n")
        try:
            atomic_write(manifest, lambda p: p.write_text(text))
        except OSError as exc:
            if not manifest_error:  # say it once; the last manifest written stays whole
                print(f"shadelab: cannot write {manifest}: {exc.strerror or exc}", file=sys.stderr)
            manifest_error.append(str(exc))
        else:
            manifest_error.clear()
        last[0] = time.perf_counter()
        last[1] = last[0] - t

    executor, client = _executor(args)
    write_manifest()  # a fresh run starts from an empty manifest; a resumed one from what it keeps
    t0 = time.perf_counter()
    failed = 0
    results = None
    todo = len(jobs) - len(kept)
    try:
        results = sl.render_many(jobs, executor, workers=args.workers, ordered=not args.as_completed,
                                 output_dir=out, fmt=args.format, backend=args.backend, timeout=args.timeout,
                                 skip=set(kept))
        it, bar = _progress(results, todo, not args.no_progress)
        for r in it:
            entry = {"index": r.index, **meta[r.index], "path": None if r.path is None else r.path.name,
                     "bytes": r.nbytes, "sha256": r.sha256,
                     "error": None if r.error is None else _first_line(r.error)}
            entries.pop(r.index, None)
            entries[r.index] = json.dumps(entry)
            if r.error is not None:
                failed += 1
                job = meta[r.index]
                msg = f"shadelab: job {r.index} ({job['scene']} {job['overrides']}): {entry['error']}"
                (bar.write(msg, file=sys.stderr) if bar is not None else print(msg, file=sys.stderr))
            write_manifest(force=False)
    finally:
        if results is not None:
            results.close()
        if client is not None:
            client.close()
        write_manifest()
    dt = time.perf_counter() - t0
    done = todo - failed
    print(f"rendered {done} of {todo} frames into {out} in {dt:.2f} s ({done / dt if dt > 0 else 0:.1f} frames/s)"
          + (f"; {len(kept)} of {len(jobs)} were already done" if args.resume else "")
          + (f"; {failed} failed" if failed else "")
          + ("; the manifest could not be written" if manifest_error else ""))
    return 1 if failed or manifest_error else 0


def _check_ffmpeg() -> None:
    """Refuse an .mp4 before any frame is rendered when imageio cannot find ffmpeg to write it."""
    import shadelab as sl

    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as exc:  # not installed; installed without a binary
        raise sl.ShadelabError(f"-o: writing .mp4 needs ffmpeg, which is not available ({_first_line(exc)}): "
                               "pip install 'shadelab[video]' (imageio-ffmpeg), or write a .gif") from None


def _turntable(args: argparse.Namespace) -> int:
    import numpy as np

    import shadelab as sl

    from .scene.batch import turntable_jobs

    try:
        import imageio.v3 as iio
    except ImportError:
        raise sl.ShadelabError("turntable needs imageio: pip install 'shadelab[anim]'") from None
    if not (args.fps > 0 and math.isfinite(args.fps)):
        raise sl.InvalidArgumentError(f"--fps: expected > 0, got {args.fps}")
    out = Path(args.output)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise sl.InvalidArgumentError(f"-o: expected a file name ending in .gif or .mp4, got {args.output!r}")
    if out.suffix.lower() == ".mp4":
        _check_ffmpeg()
    if out.parent and not out.parent.exists():
        raise sl.InvalidArgumentError(f"-o: folder {out.parent} does not exist")
    if not _is_scene_file(args.scene):
        raise sl.InvalidArgumentError(f"scene: expected a .toml or .json file, got {args.scene!r}")
    scene = sl.Scene.load(args.scene)
    if args.size is not None:
        scene.size = args.size
    jobs = turntable_jobs(scene, args.frames, args.degrees)
    executor, client = _executor(args)
    frames = []
    results = None
    try:
        results = sl.render_many(jobs, executor, workers=args.workers, ordered=True, backend=args.backend)
        it, _ = _progress(results, len(jobs), not args.no_progress)
        for r in it:
            if r.error is not None:
                # the arguments were fine and rendering began: a failed frame is exit 1, as in render-many
                print(f"shadelab: frame {r.index} failed: {_first_line(r.error)}", file=sys.stderr)
                return 1
            frames.append(sl.to_uint8(r.frame.rgba)[..., :3])
    finally:
        if results is not None:
            results.close()  # a failed frame must not leave the pool rendering the rest
        if client is not None:
            client.close()
    stack = np.stack(frames)
    try:
        if out.suffix.lower() == ".gif":
            iio.imwrite(out, stack, duration=1000.0 / args.fps, loop=0)
        else:
            iio.imwrite(out, stack, fps=args.fps)
    except Exception as exc:  # a failing video plugin (the extension and ffmpeg were checked before rendering)
        hint = " (video formats need ffmpeg: pip install 'shadelab[video]')" if out.suffix.lower() != ".gif" else ""
        raise sl.ShadelabError(f"-o: could not write {str(out)!r}: {_first_line(exc)}{hint}") from None
    print(out)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
