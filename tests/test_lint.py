"""The repository is ruff-clean: ``ruff check`` with the ``[tool.ruff]`` settings of pyproject.toml finds nothing.

Those settings select pyflakes (F), pycodestyle (E, W) at 120 columns, isort (I), bugbear (B) and
numpy-convention docstrings (D) for the package. ruff comes with the ``test`` extra; without it this
test fails (it does not skip), so ``make test`` and ``.ci/run`` fail on a lint finding.
"""

import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _ruff(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    try:
        from ruff.__main__ import find_ruff_bin
    except ImportError as exc:  # the failure says what to do instead of a bare ModuleNotFoundError
        raise AssertionError(f"ruff is not installed ({exc}); pip install -e '.[test]'") from exc
    return subprocess.run([find_ruff_bin(), *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_ruff_clean():
    # --no-cache: the test leaves nothing in the checkout.
    r = _ruff("check", "--no-cache", "--output-format", "concise", ".")
    assert r.returncode == 0, f"ruff check exited with {r.returncode}:\n{r.stdout}\n{r.stderr}"


def test_ruff_reads_the_project_settings(tmp_path):
    # The clean run above means something only if ruff applies pyproject's rules: a file under
    # shadelab/ with an unused import, a 121-column line and an undocumented public function is
    # reported with all three codes (F401, E501, D103), and a test file only with the first two.
    bad = "import os\n\n\ndef f():\n    return '" + "x" * 108 + "'\n"
    assert max(len(line) for line in bad.splitlines()) == 121
    for sub, expected in (("shadelab", {"F401", "E501", "D103"}), ("tests", {"F401", "E501"})):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "lint_probe.py").write_text('"""Probe."""\n\n' + bad)
        r = _ruff("check", "--no-cache", "--output-format", "concise", "--config", str(ROOT / "pyproject.toml"),
                  str(tmp_path / sub / "lint_probe.py"), cwd=tmp_path)
        assert r.returncode == 1, r.stdout + r.stderr
        found = {line.split(": ")[1].split()[0] for line in r.stdout.splitlines() if "lint_probe.py:" in line}
        assert found == expected, r.stdout
