"""``shadelab`` command line: a thin layer over the public API.

Exit codes: 0 success, 1 a comparison over tolerance, 2 bad arguments or no
context (one line on stderr saying what is wrong).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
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


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="shadelab", description="Render lit 3D scenes offscreen and prove the pixels right.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    info = sub.add_parser("info", help="backend, renderer and GL limits")
    info.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))
    info.add_argument("--json", action="store_true", help="print JSON")
    sub.add_parser("demos", help="list the demos")
    r = sub.add_parser("render", help="render a demo to a PNG")
    r.add_argument("demo", help="demo name (see `shadelab demos`), or 'all'")
    r.add_argument("-o", "--output", required=True, help="output PNG (a folder for 'all')")
    r.add_argument("--size", type=_size, default=None, help="WIDTHxHEIGHT of each panel (default 256x256)")
    r.add_argument("--samples", type=int, default=0, help="MSAA samples (0 = none)")
    r.add_argument("--backend", default="auto", choices=("auto", "egl", "osmesa"))
    c = sub.add_parser("compare", help="compare two images (PNG or .npy); see `shadelab compare --help`", add_help=False)
    c.add_argument("args", nargs=argparse.REMAINDER)
    b = sub.add_parser("bench", help="speed against error report; see `shadelab bench --help`", add_help=False)
    b.add_argument("args", nargs=argparse.REMAINDER)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["compare"]:
        from .compare import main as compare_main

        return compare_main(argv[1:])
    if argv[:1] == ["bench"]:
        from .bench import main as bench_main

        return bench_main(argv[1:])
    args = _parser().parse_args(argv)
    from .errors import ShadelabError

    try:
        return _run(args)
    except ShadelabError as exc:
        print(f"shadelab: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    import shadelab as sl
    from .demos import DEFAULT_SIZE, list_demos, render_demo

    if args.command == "info":
        with sl.create_context(backend=args.backend) as ctx:
            d = ctx.info.as_dict()
        if args.json:
            print(json.dumps(d, indent=2))
        else:
            for k, v in d.items():
                print(f"{k:32s} {v}")
        return 0
    if args.command == "demos":
        for name, title in list_demos().items():
            print(f"{name:18s} {title}")
        return 0
    if args.command == "render":
        names = list(list_demos()) if args.demo == "all" else [args.demo]
        if args.demo != "all" and args.demo not in list_demos():
            raise sl.InvalidArgumentError(f"demo: expected one of {', '.join(list_demos())} or 'all', got {args.demo!r}")
        if args.samples < 0:
            raise sl.InvalidArgumentError(f"--samples: expected >= 0, got {args.samples}")
        out = Path(args.output)
        if args.demo == "all":
            out.mkdir(parents=True, exist_ok=True)
        elif out.parent and not out.parent.exists():
            raise sl.InvalidArgumentError(f"-o: folder {out.parent} does not exist")
        with sl.Renderer(size=args.size or DEFAULT_SIZE, backend=args.backend, samples=args.samples) as r:
            for name in names:
                path = out / f"{name}.png" if args.demo == "all" else out
                sl.to_pil(render_demo(name, r)).save(path)
                print(path)
        return 0
    raise AssertionError(args.command)  # pragma: no cover


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
