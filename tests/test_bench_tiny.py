"""bench/bench_tiny.py runs end to end (a smoke run: a few frames; its figures are not checked here)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.gl
def test_bench_tiny_smoke_run():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_tiny.py"), "--frames", "5", "--warmup", "1"],
                         capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "images within 0/255" in out.stdout or "images within 1/255" in out.stdout
    assert "over raw" in out.stdout and "plan only" in out.stdout
