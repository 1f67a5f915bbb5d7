"""Loading a script of bench/ as a module (the tests of bench_core.py, bench_minimal.py and bench_stream.py)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "bench"


def load_bench_script(filename, module_name):
    """``bench/<filename>`` executed as a fresh module named ``module_name``."""
    spec = importlib.util.spec_from_file_location(module_name, BENCH / filename)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
