"""The package type-checks: mypy, with the ``[tool.mypy]`` settings of pyproject.toml, finds no errors.

shadelab ships ``py.typed``, so its annotations are part of its interface.
mypy comes with the ``test`` extra; without it this test fails (it does not skip).
"""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_mypy_clean(tmp_path):
    # The configuration (files, python_version, ignore_missing_imports) is read
    # from pyproject.toml in ROOT; the cache goes to a temporary folder so that
    # the test leaves nothing in the checkout.
    r = subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", str(tmp_path / "mypy_cache")],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, f"mypy exited with {r.returncode}:\n{r.stdout}\n{r.stderr}"
