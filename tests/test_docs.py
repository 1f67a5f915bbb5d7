"""Every Python and shell example in README.md and docs/*.md runs as written.

The fenced ``python``, ``sh`` and ``console`` blocks are collected, one test
per block (``FILE:LINE`` of the opening fence), and each runs in a fresh
temporary folder holding a copy of ``examples/`` and the few stand-in files
the examples name (``expected.png``, ``actual.png``, ``shifted.png``):

* ``python``: a block that defines ``test_*`` functions is a pytest module
  using the installed plugin: it is run by pytest in a subprocess, first with
  ``--shadelab-add-missing`` (as the docs say to create a baseline) and then
  plainly, and both runs must pass.  A block whose first line is a comment
  naming a file (``# tests/test_scene.py``) is written to that path, in every
  folder of the same page, so the page's later shell examples find it.  Any
  other block runs as a script (``python block.py``).
* ``sh``: each command line runs through ``bash`` with the venv's ``bin``
  first on ``PATH`` (so ``shadelab`` is the installed CLI) and must exit 0.
* ``console``: each ``$ COMMAND`` runs the same way; the lines after it are
  its expected output (every line must appear, in order; ``...`` stands for
  anything), ``$ echo $?`` checks the previous exit status, and a command not
  followed by ``echo $?`` must exit 0.

A block that is deliberately not runnable is marked with an HTML comment on
the line before its fence, ``<!-- not-run: REASON -->``; its test checks that
a reason is given.  Blocks without one of these languages (equations,
synopses, sample output, TOML and JSON) are not examples and are not run.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUN_LANGS = ("python", "sh", "console")
BIN = Path(sys.executable).parent
TIMEOUT = 120
_FENCE = re.compile(r"^(?P<indent> *)```(?P<info>[^`]*)$")
_NOT_RUN = re.compile(r"^\s*<!--\s*not-run:(?P<reason>.*?)-->\s*$")
_FILE_LINE = re.compile(r"^#\s*(?P<path>[\w./-]+\.py)\s*$")


@dataclass(frozen=True)
class Block:
    page: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    not_run: str | None  # the reason, when marked not-run

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    @property
    def file_path(self) -> str | None:
        """The file a python block says it is (``# tests/test_scene.py`` first), if any."""
        first = self.code.lstrip("\n").splitlines()[0] if self.code.strip() else ""
        m = _FILE_LINE.match(first)
        return m.group("path") if m else None


def collect(page: Path) -> list[Block]:
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, info = len(m.group("indent")), m.group("info").strip()
        start = i
        i += 1
        body = []
        while i < len(lines) and lines[i].strip() != "```":
            body.append(lines[i][indent:] if lines[i][:indent].strip() == "" else lines[i])
            i += 1
        i += 1  # the closing fence
        lang = info.split()[0] if info else ""
        j = start - 1
        while j >= 0 and not lines[j].strip():
            j -= 1
        marker = _NOT_RUN.match(lines[j]) if j >= 0 else None
        blocks.append(Block(page, start + 1, lang, textwrap.dedent("\n".join(body)) + "\n",
                            marker.group("reason").strip() if marker else None))
    return blocks


ALL_BLOCKS = [b for page in PAGES for b in collect(page)]
BLOCKS = [b for b in ALL_BLOCKS if b.lang in RUN_LANGS]


def _stand_in_images(folder: Path) -> None:
    """The two images the `shadelab compare` examples compare, and a shifted one.

    expected.png: 16x16 RGBA, the left half black and the right half grey 200.
    actual.png: one channel of one pixel two steps up (max_abs 2/255 over 1024 values).
    shifted.png: the edge one pixel to the right (max_abs 200/255, all on a moved edge).
    """
    img = np.zeros((16, 16, 4), np.uint8)
    img[..., 3] = 255
    img[:, 8:, :3] = 200
    Image.fromarray(img).save(folder / "expected.png")
    actual = img.copy()
    actual[3, 3, 0] += 2
    Image.fromarray(actual).save(folder / "actual.png")
    shifted = img.copy()
    shifted[:, 8, :3] = 0
    Image.fromarray(shifted).save(folder / "shifted.png")


@pytest.fixture
def doc_folder(tmp_path: Path, request: pytest.FixtureRequest) -> Path:
    block: Block = request.node.callspec.params["block"]
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    _stand_in_images(tmp_path)
    for other in ALL_BLOCKS:  # the page's named files, e.g. tests/test_scene.py
        if other.page == block.page and other.lang == "python" and other.file_path and other.not_run is None:
            target = tmp_path / other.file_path
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(other.code, encoding="utf-8")
    return tmp_path


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    env["COLUMNS"] = "80"  # pytest's rule lines as the docs print them
    env.pop("PYTEST_ADDOPTS", None)
    env.pop("PYTEST_DISABLE_PLUGIN_AUTOLOAD", None)  # the docs assume the installed plugin loads
    return env


def _sh(command: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=_env(), capture_output=True,
                          text=True, timeout=TIMEOUT)


def _explain(command: str, proc: subprocess.CompletedProcess[str]) -> str:
    return f"`{command}` exited {proc.returncode}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"


def _commands(code: str) -> list[str]:
    """The command lines of an sh block, continuation lines joined; comment lines dropped."""
    out: list[str] = []
    pending = ""
    for raw in code.splitlines():
        line = pending + raw
        if line.rstrip().endswith("\\"):
            pending = line.rstrip()[:-1] + " "
            continue
        pending = ""
        if line.strip() and not line.strip().startswith("#"):
            out.append(line.strip())
    assert not pending, "a shell block ends with a continuation backslash"
    return out


def _line_matches(expected: str, actual: str) -> bool:
    # The GL_RENDERER string in sample output is that of the machine that wrote the docs.
    return re.sub(r"llvmpipe \([^)]*\)", "<renderer>", expected) == re.sub(
        r"llvmpipe \([^)]*\)", "<renderer>", actual)


def _check_output(command: str, expected: list[str], proc: subprocess.CompletedProcess[str]) -> None:
    got = (proc.stdout + proc.stderr).splitlines()
    pos = 0
    for want in expected:
        if want.strip() == "...":
            continue
        while pos < len(got) and not _line_matches(want.rstrip(), got[pos].rstrip()):
            pos += 1
        assert pos < len(got), (f"`{command}`: the docs show the line\n  {want}\n"
                                "which is not in its output (in order)\n" + _explain(command, proc))
        pos += 1


def run_console(code: str, cwd: Path) -> None:
    steps: list[tuple[str, list[str]]] = []
    for line in code.splitlines():
        if line.startswith("$ "):
            steps.append((line[2:].strip(), []))
        else:
            assert steps, f"console block: output before any `$ ` command: {line!r}"
            steps[-1][1].append(line)
    last: tuple[str, subprocess.CompletedProcess[str]] | None = None
    for k, (command, expected) in enumerate(steps):
        if command == "echo $?":
            assert last is not None, "`echo $?` before any command"
            want = [e for e in expected if e.strip()]
            assert len(want) == 1, f"`echo $?` should be followed by one exit status, got {expected}"
            assert last[1].returncode == int(want[0]), _explain(*last)
            continue
        proc = _sh(command, cwd)
        _check_output(command, expected, proc)
        followed_by_status = k + 1 < len(steps) and steps[k + 1][0] == "echo $?"
        if not followed_by_status:
            assert proc.returncode == 0, _explain(command, proc)
        last = (command, proc)


def run_python(block: Block, cwd: Path) -> None:
    is_tests = re.search(r"^def test_\w*\(", block.code, re.M) is not None
    if is_tests:
        rel = block.file_path or "test_doc_example.py"
        path = cwd / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(block.code, encoding="utf-8")
        for extra in (["--shadelab-add-missing"], []):
            command = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", rel, *extra]
            proc = subprocess.run(command, cwd=cwd, env=_env(), capture_output=True, text=True,
                                  timeout=TIMEOUT)
            assert proc.returncode == 0, _explain(" ".join(command), proc)
            assert re.search(r"\b[1-9]\d* passed", proc.stdout), _explain(" ".join(command), proc)
    else:
        path = cwd / (block.file_path or "doc_example.py")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(block.code, encoding="utf-8")
        command = [sys.executable, str(path.relative_to(cwd))]
        proc = subprocess.run(command, cwd=cwd, env=_env(), capture_output=True, text=True,
                              timeout=TIMEOUT)
        assert proc.returncode == 0, _explain(" ".join(command), proc)


@pytest.mark.parametrize("block", BLOCKS, ids=[b.id for b in BLOCKS])
def test_doc_example_runs(block: Block, doc_folder: Path) -> None:
    if block.not_run is not None:
        # Deliberately not run: the Markdown must say why, in words.
        assert len(block.not_run.split()) >= 3, f"{block.id}: `<!-- not-run: REASON -->` needs a reason"
        return
    if block.lang == "python":
        run_python(block, doc_folder)
    elif block.lang == "sh":
        commands = _commands(block.code)
        assert commands, f"{block.id}: an empty shell block"
        for command in commands:
            proc = _sh(command, doc_folder)
            assert proc.returncode == 0, _explain(command, proc)
    else:
        run_console(block.code, doc_folder)


def test_collector_finds_the_examples() -> None:
    # The pages hold this many runnable examples; a collector that silently found
    # none (a changed fence style, a moved page) would make every test above vacuous.
    ran = [b for b in BLOCKS if b.not_run is None]
    not_run = [b for b in BLOCKS if b.not_run is not None]
    assert len(ran) >= 15, [b.id for b in ran]
    assert {b.lang for b in ran} == set(RUN_LANGS)
    # Few blocks are exempt, each for a stated reason.
    assert len(not_run) <= 5, [(b.id, b.not_run) for b in not_run]


def test_not_run_marker_only_before_a_fence() -> None:
    # A not-run comment that does not sit right before a fence marks nothing: a typo guard.
    for page in PAGES:
        lines = page.read_text(encoding="utf-8").splitlines()
        for k, line in enumerate(lines):
            if "not-run" in line:
                assert _NOT_RUN.match(line), f"{page.name}:{k + 1}: malformed marker {line!r}"
                rest = [x for x in lines[k + 1:] if x.strip()]
                assert rest and _FENCE.match(rest[0]), f"{page.name}:{k + 1}: not-run marker not before a fence"
                info = _FENCE.match(rest[0]).group("info").strip()
                assert info.split()[0] in RUN_LANGS, f"{page.name}:{k + 1}: marks a block that never runs"


def test_collector_reads_a_page(tmp_path: Path) -> None:
    page = tmp_path / "x.md"
    page.write_text(
        "text\n\n```python\nprint(1)\n```\n\n<!-- not-run: needs a cluster somewhere -->\n"
        "```sh\nshadelab x\n```\n\n* item\n\n  ```console\n  $ echo hi\n  hi\n  ```\n```\nplain\n```\n",
        encoding="utf-8")
    got = [(b.line, b.lang, b.code, b.not_run) for b in collect(page)]
    assert got == [(3, "python", "print(1)\n", None),
                   (8, "sh", "shadelab x\n", "needs a cluster somewhere"),
                   (14, "console", "$ echo hi\nhi\n", None),
                   (18, "", "plain\n", None)]
    assert _commands("a \\\n  b\n# c\n\nd  # e\n") == ["a    b", "d  # e"]
