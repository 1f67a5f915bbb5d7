"""Cost of one render-many manifest rewrite (serialise + atomic write) at 1,000 and 10,000 entries.

    python bench/bench_manifest.py

Entries are pre-serialised as render-many keeps them; the figure is the median of 50 rewrites.
Not a timed test: run it by hand; docs/SCENES.md quotes it.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from shadelab.scene.workers import atomic_write  # noqa: E402

ENTRY = {"index": 0, "scene": "examples/torus.toml", "scene_sha256": "a" * 64,
         "overrides": {"camera.eye[0]": -1.2345, "size": [64, 64]}, "format": "png", "path": "00000.png",
         "bytes": 12345, "sha256": "b" * 64, "error": None}


def main() -> None:
    for n in (1000, 10000):
        entries = {i: json.dumps({**ENTRY, "index": i, "path": f"{i:05d}.png"}) for i in range(n)}
        with tempfile.TemporaryDirectory() as d:
            m = Path(d) / "manifest.json"
            times = []
            for _ in range(50):
                t0 = time.perf_counter()
                text = "[\n" + ",\n".join(entries[i] for i in sorted(entries)) + "\n]\n"
                atomic_write(m, lambda p: p.write_text(text))
                times.append(time.perf_counter() - t0)
            times.sort()
            print(f"{n:6d} entries: median {times[len(times) // 2] * 1e3:.2f} ms per rewrite, "
                  f"{m.stat().st_size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
