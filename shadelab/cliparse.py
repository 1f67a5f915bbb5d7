"""The argument parser of every ``shadelab`` command line (``shadelab``, ``shadelab bench``).

:func:`build_parser` makes ``shadelab``'s subcommand tree, or only the subcommand a command line names.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any, NoReturn

__all__ = ["Parser", "build_parser", "COMMANDS"]


class Parser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose usage errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:  # one line, exit 2
        """Print ``shadelab: error: MESSAGE`` on stderr and exit with status 2.

        Parameters
        ----------
        message : str
            What is wrong with the command line.

        Raises
        ------
        SystemExit
            Always, with status 2.
        """
        print(f"shadelab: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = text.lower().split("x")
        size = (int(w), int(h))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 512x512, got {text!r}") from None
    if size[0] <= 0 or size[1] <= 0:
        raise argparse.ArgumentTypeError(f"expected positive WIDTHxHEIGHT, got {text!r}")
    return size


def _sweep(text: str) -> tuple[str, list[float]]:
    try:
        param, rng = text.split("=", 1)
        start, stop, n = rng.split(":")
        a, b, k = float(start), float(stop), int(n)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected PARAM=START:STOP:N such as camera.eye[0]=-3:3:10, got {text!r}") from None
    if k < 1:
        raise argparse.ArgumentTypeError(f"expected N >= 1 in {text!r}")
    if not param:
        raise argparse.ArgumentTypeError(f"expected a key path before '=' in {text!r}")
    import numpy as np

    return param.strip(), [float(v) for v in np.linspace(a, b, k)]


def _seconds(text: str) -> float:
    try:
        t = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds such as 30, got {text!r}") from None
    if not (math.isfinite(t) and t > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds > 0, got {text!r}")
    return t


def _threshold(text: str) -> float:
    try:
        num, _, den = text.partition("/")
        t = float(num) / (float(den) if den else 1.0)
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"expected a number such as 0.01 or 2/255, got {text!r}") from None
    if not (math.isfinite(t) and t >= 0):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return t


def _raster_threads(text: str) -> int:
    from .errors import InvalidArgumentError
    from .gl.llvmpipe import check_raster_threads

    try:
        return check_raster_threads(int(text) if text.strip().lstrip("+-").isdigit() else text, "--raster-threads")
    except InvalidArgumentError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None


_THREADS_HELP = "llvmpipe rasteriser threads (shadelab.set_raster_threads; default: LP_NUM_THREADS or one per CPU)"


def _add_info(sub: Any) -> None:
    info = sub.add_parser("info", help="backend, renderer and GL limits")
    info.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))
    info.add_argument("--json", action="store_true", help="print JSON")
    info.add_argument("--raster-threads", type=_raster_threads, default=None, metavar="N", help=_THREADS_HELP)


def _add_demos(sub: Any) -> None:
    sub.add_parser("demos", help="list the demos")


def _add_render(sub: Any) -> None:
    r = sub.add_parser("render", help="render a demo or a scene file (.toml/.json) to a PNG")
    r.add_argument("demo", help="demo name (see `shadelab demos`), 'all', or a scene file ending in .toml/.json")
    r.add_argument("-o", "--output", required=True, help="output PNG or .npy (a folder for 'all')")
    r.add_argument("--size", type=_size, default=None,
                   help="WIDTHxHEIGHT of each panel (default 256x256; a scene file's own size)")
    r.add_argument("--samples", type=int, default=None, help="MSAA samples (0 = none; default: 0, or the scene's)")
    r.add_argument("--outputs", default=None, metavar="NAMES",
                   help="scene files: also write these buffers beside -o, e.g. normal,object_id,triangle_id,depth "
                        "(OUT.normal.png and .npy, ids as 16-bit PNG id+1, or .npy with a .npy -o)")
    r.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))
    r.add_argument("--raster-threads", type=_raster_threads, default=None, metavar="N", help=_THREADS_HELP)


def _add_render_many(sub: Any) -> None:
    m = sub.add_parser("render-many", help="render many scene files or a parameter sweep into a folder",
                       description="Render every scene once per point of the sweep grid into a folder, with "
                                   "DIR/manifest.json (rewritten atomically as frames finish).",
                       epilog="exit codes: 0 every frame is on disk, 1 some jobs failed (one line each on "
                              "stderr: index and reason; --resume renders them), 2 bad arguments",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    m.add_argument("scenes", nargs="+", metavar="SCENE", help="scene files (.toml/.json)")
    m.add_argument("-o", "--output", required=True, help="output folder")
    m.add_argument("--sweep", action="append", default=[], type=_sweep, metavar="PARAM=START:STOP:N",
                   help="vary a key path over N evenly spaced values, e.g. camera.eye[0]=-3:3:10 "
                        "(repeat for a grid)")
    m.add_argument("--workers", type=int, default=None, help="local worker processes (default: cores)")
    m.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster (tcp://host:8786); needs the 'dask' extra")
    m.add_argument("--format", default="png", choices=("png", "npy"), help="file format of each frame")
    m.add_argument("--size", type=_size, default=None, help="WIDTHxHEIGHT (default: each scene's)")
    m.add_argument("--as-completed", action="store_true", help="write the manifest in completion order")
    m.add_argument("--timeout", type=_seconds, default=None, metavar="SECONDS",
                   help="stop a job (and its worker process) that runs longer than this; it is reported "
                        "as failed (local workers only)")
    m.add_argument("--resume", action="store_true",
                   help="render only the jobs DIR/manifest.json does not list as done with their file "
                        "whole on disk (size and SHA-256 checked)")
    m.add_argument("--no-progress", action="store_true", help="no progress bar")
    m.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))


def _add_turntable(sub: Any) -> None:
    t = sub.add_parser("turntable", help="orbit the camera around a scene into a GIF or MP4 (needs the 'anim' extra)")
    t.add_argument("scene", help="scene file (.toml/.json)")
    t.add_argument("-o", "--output", required=True, help="output animation (.gif, or .mp4 with imageio-ffmpeg)")
    t.add_argument("--frames", type=int, default=120, help="frames per turn (default 120)")
    t.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    t.add_argument("--degrees", type=float, default=360.0, help="angle turned over all frames (default 360)")
    t.add_argument("--size", type=_size, default=None, help="WIDTHxHEIGHT (default: the scene's)")
    t.add_argument("--workers", type=int, default=None, help="local worker processes (default: cores)")
    t.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on a Dask cluster")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))


def _add_verify(sub: Any) -> None:
    v = sub.add_parser("verify", help="render a scene file and hold it to the float64 reference")
    v.add_argument("scene", help="scene file (.toml/.json)")
    v.add_argument("--size", type=_size, default=None, help="WIDTHxHEIGHT (default: the scene's)")
    v.add_argument("--threshold", type=_threshold, default=2 / 255,
                   help="largest channel difference allowed (default 2/255): interior pixels directly, "
                        "edge pixels through the 3x3 neighbourhood compare")
    v.add_argument("--out", default=None, metavar="DIR",
                   help="write gpu, reference and diff images here (created if missing)")
    v.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))


def _add_compare(sub: Any) -> None:
    c = sub.add_parser("compare", help="compare two images (PNG or .npy); see `shadelab compare --help`",
                       add_help=False)
    c.add_argument("args", nargs=argparse.REMAINDER)


def _add_bench(sub: Any) -> None:
    b = sub.add_parser("bench", help="speed against error report; see `shadelab bench --help`", add_help=False)
    b.add_argument("args", nargs=argparse.REMAINDER)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The command line's parser; with ``command`` one of :data:`COMMANDS`, only that subcommand's.

    A subcommand's parser parses, helps and fails exactly as in the whole tree (its ``prog`` is
    ``shadelab COMMAND`` either way); the others' ~40 ``add_argument`` calls (each makes a help formatter,
    ~0.2 ms) are what a cold ``shadelab render`` would otherwise pay for nothing.  Any other first word
    (``--help``, a typo) gets every subcommand, so the top-level help and errors list them all.
    """
    p = Parser(prog="shadelab", description="Render lit 3D scenes offscreen and prove the pixels right.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    for name, add in COMMANDS.items():
        if command is None or command not in COMMANDS or name == command:
            add(sub)
    return p


#: Each subcommand, in the order of the help, and the function adding its parser.
COMMANDS = {"info": _add_info, "demos": _add_demos, "render": _add_render, "render-many": _add_render_many,
             "turntable": _add_turntable, "verify": _add_verify, "compare": _add_compare, "bench": _add_bench}
