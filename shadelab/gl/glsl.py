"""GLSL source assembly, in plain Python and testable without a GL context.

A shader permutation is only a ``#define`` header (STYLE.md 3-4)::

    #version 330 core          <- must be the first directive of the root file
    #define NUM_DIR_LIGHTS 1   <- generated, sorted by name
    #line 2 0                  <- driver line numbers match the file again
    ...body, with #include "chunks/x.glsl" resolved recursively...

``#include`` paths are relative to the ``shaders/`` folder.  Each file is
inlined once (later includes of the same file are dropped, like
``#pragma once``), nesting deeper than ``max_depth`` is an error, and every
inlined file gets its own GLSL *source-string number* in ``#line`` so that a
driver log line ``0:12(5)`` or ``2:7(1)`` maps back to a file and line
(:meth:`AssembledSource.locate`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Callable, Mapping

from ..errors import ShaderCompileError
from .resources import read_shader_file

__all__ = [
    "ProgramKey",
    "AssembledSource",
    "define_header",
    "assemble",
    "format_compile_error",
]

_VERSION_RE = re.compile(r"^\s*#\s*version\s+(\d+)(\s+\w+)?\s*$")
_INCLUDE_RE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_NAME_RE = re.compile(r"^[A-Z][A-Z0-9_]*$")
# Mesa: "0:12(5): error: ..."; NVIDIA: "0(12) : error ..."; AMD/Intel: "ERROR: 0:12: ..."
# (plain patterns, compiled by re's cache on the first compile error, not at import)
_LOG_LINE_PATTERNS = (
    r"^\s*(\d+):(\d+)\(\d+\)",
    r"^\s*(\d+)\((\d+)\)\s*:",
    r"^\s*(?:ERROR|WARNING):\s*(\d+):(\d+):",
)


@dataclass(frozen=True)
class ProgramKey:
    """Frozen cache key of a compiled program: the effect and its sorted defines."""

    effect: str
    defines: tuple[tuple[str, str], ...]
    glsl_version: int = 330

    @classmethod
    def make(cls, effect: str, defines: Mapping[str, object], glsl_version: int = 330) -> "ProgramKey":
        """The key of ``effect`` with ``defines`` (sorted, values normalised) at ``glsl_version``."""
        return cls(effect, tuple(sorted((k, _define_value(k, v)) for k, v in defines.items())), glsl_version)

    def __str__(self) -> str:
        defs = ", ".join(f"{k}={v}" for k, v in self.defines)
        return f"{self.effect}[{defs}]"


def _define_value(name: str, value: object) -> str:
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ValueError(f"define name {name!r}: expected SCREAMING_SNAKE_CASE")
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str) and re.fullmatch(r"[A-Za-z0-9_.+-]+", value):
        return value
    raise ValueError(f"define {name}: expected bool, int or a token, got {value!r}")


def define_header(defines: Mapping[str, object] | tuple[tuple[str, str], ...]) -> str:
    """``#define`` lines for ``defines`` (sorted by name, bools as 0/1)."""
    items = defines.items() if isinstance(defines, Mapping) else defines
    lines = [f"#define {k} {_define_value(k, v)}" for k, v in sorted(items)]
    return "".join(line + "\n" for line in lines)


@dataclass
class AssembledSource:
    """Assembled GLSL text plus the map from source-string numbers to files."""

    text: str
    files: list[str] = field(default_factory=list)
    sources: dict[str, str] = field(default_factory=dict)

    def locate(self, string_no: int, line_no: int) -> tuple[str, int]:
        """File name and line for a driver-reported (source string, line)."""
        name = self.files[string_no] if 0 <= string_no < len(self.files) else f"<string {string_no}>"
        return name, line_no


def assemble(
    name: str,
    defines: Mapping[str, object] | tuple[tuple[str, str], ...] = (),
    *,
    source: str | None = None,
    loader: Callable[[str], str] = read_shader_file,
    max_depth: int = 8,
) -> AssembledSource:
    """Assemble shader file ``name`` with a define header and inlined includes.

    Parameters
    ----------
    name : str
        Root file, e.g. ``"basic_effect.frag"`` (or a label when ``source`` is given).
    defines : mapping or tuple of pairs
        Permutation switches, emitted as ``#define NAME VALUE`` after ``#version``.
    source : str, optional
        Root source text; read with ``loader(name)`` when omitted.
    loader : callable
        Reads an include path (relative to ``shaders/``) and returns its text.
    max_depth : int
        Deepest allowed include nesting.

    Raises
    ------
    ShaderCompileError
        No ``#version`` first, a missing include, or nesting past ``max_depth``.
    """
    root_text = loader(name) if source is None else source
    lines = root_text.splitlines()
    idx = _first_directive(lines)
    if idx is None or not _VERSION_RE.match(lines[idx]):
        found = lines[idx].strip() if idx is not None else "nothing"
        raise ShaderCompileError(f"{name}: expected '#version' as the first directive, found {found!r}")
    out = AssembledSource("", [name], {name: root_text})
    chunks = [*lines[: idx + 1], define_header(defines).rstrip("\n")] if defines else [*lines[: idx + 1]]
    chunks.append(f"#line {idx + 2} 0")
    included: set[str] = set()
    _expand(lines[idx + 1 :], idx + 2, 0, name, loader, out, included, chunks, [name], max_depth)
    out.text = "\n".join(chunks) + "\n"
    return out


def _first_directive(lines: list[str]) -> int | None:
    in_block = False
    for i, raw in enumerate(lines):
        line = raw.strip()
        if in_block:
            if "*/" in line:
                in_block = False
                line = line.split("*/", 1)[1].strip()
            else:
                continue
        if line.startswith("/*"):
            if "*/" not in line:
                in_block = True
            continue
        if not line or line.startswith("//"):
            continue
        return i
    return None


def _expand(lines, first_line, string_no, name, loader, out, included, chunks, stack, max_depth):
    for offset, line in enumerate(lines):
        m = _INCLUDE_RE.match(line) if "include" in line else None  # most lines: no regex
        if not m:
            chunks.append(line)
            continue
        inc = m.group(1)
        if inc in stack:
            raise ShaderCompileError(
                f"{name}:{first_line + offset}: circular #include of {inc!r} ({' -> '.join(stack)})")
        if inc in included:
            chunks.append(f"// #include \"{inc}\" (already included)")
            continue
        if len(stack) > max_depth:
            raise ShaderCompileError(
                f"{name}:{first_line + offset}: #include nesting deeper than max_depth={max_depth}"
                f" ({' -> '.join(stack)})"
            )
        try:
            text = loader(inc)
        except FileNotFoundError as exc:
            raise ShaderCompileError(f"{name}:{first_line + offset}: cannot #include {inc!r}: {exc}") from None
        included.add(inc)
        inc_no = len(out.files)
        out.files.append(inc)
        out.sources[inc] = text
        chunks.append(f"#line 1 {inc_no}")
        _expand(text.splitlines(), 1, inc_no, inc, loader, out, included, chunks, [*stack, inc], max_depth)
        chunks.append(f"#line {first_line + offset + 1} {string_no}")


def format_compile_error(stage: str, key: object, log: str, assembled: AssembledSource, context: int = 2) -> str:
    """Message for a failed compile: stage, program key, driver log and the source lines around the error."""
    msg = [f"{stage} shader of {key} failed to compile:", log.strip()]
    for raw in log.splitlines():
        for pattern in _LOG_LINE_PATTERNS:
            m = re.match(pattern, raw)
            if m:
                fname, line_no = assembled.locate(int(m.group(1)), int(m.group(2)))
                src = assembled.sources.get(fname)
                if src is not None:
                    src_lines = src.splitlines()
                    lo, hi = max(1, line_no - context), min(len(src_lines), line_no + context)
                    msg.append(f"--> {fname}:{line_no}")
                    for n in range(lo, hi + 1):
                        mark = ">>" if n == line_no else "  "
                        msg.append(f"{mark} {n:4d} | {src_lines[n - 1]}")
                return "\n".join(msg)
    return "\n".join(msg)
