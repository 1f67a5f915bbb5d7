"""The program cache: GLSL programs compiled once per :class:`~shadelab.gl.glsl.ProgramKey`.

Compile and link errors are reported with the stage, the key and the offending line
(:func:`~shadelab.gl.glsl.format_compile_error`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import moderngl

from ..errors import ShaderCompileError
from .glsl import AssembledSource, ProgramKey, assemble, format_compile_error

__all__ = ["ProgramCache"]

@dataclass
class Program:
    program: moderngl.Program
    key: ProgramKey
    last: dict[str, bytes] = field(default_factory=dict)   # uniform bytes last uploaded
    last_state: tuple | None = None                         # effect state last applied
    uploads: int = 0                                        # uniform writes (for tests/bench)
    members: dict | None = None                             # name -> program member, looked up once


class ProgramCache:
    """Compiled programs of one context, keyed by :class:`ProgramKey`."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self._ctx = ctx
        self._programs: dict[ProgramKey, Program] = {}
        self.compiles = 0
        self._last: tuple[ProgramKey, Program] | None = None  # the last key looked up (an effect keeps its key)

    def __len__(self) -> int:
        return len(self._programs)

    def __contains__(self, key: ProgramKey) -> bool:
        return key in self._programs

    def keys(self) -> list[ProgramKey]:
        """The keys of the programs compiled so far."""
        return list(self._programs)

    def get(self, key: ProgramKey, vertex: str | None = None, fragment: str | None = None) -> Program:
        """The program for ``key``, compiled from ``<effect>.vert/.frag`` on first use."""
        last = self._last
        if last is not None and last[0] is key:  # the same key object: no hash of its ~30 defines
            return last[1]
        entry = self._programs.get(key)
        if entry is None:
            entry = Program(self.compile(key, vertex, fragment), key)
            self._programs[key] = entry
        self._last = (key, entry)
        return entry

    def compile(self, key: ProgramKey, vertex: str | None = None, fragment: str | None = None) -> moderngl.Program:
        """Compile and link one program; :class:`ShaderCompileError` names the stage, key and line."""
        header = key.defines
        vs = assemble(f"{key.effect}.vert", header, source=vertex)
        fs = assemble(f"{key.effect}.frag", header, source=fragment)
        ctx = self._ctx
        try:
            prog = ctx.program(vertex_shader=vs.text, fragment_shader=fs.text)
        except moderngl.Error as exc:
            raise _compile_error(str(exc), key, vs, fs) from None
        self.compiles += 1
        return prog

    def release(self) -> None:
        """Release every program (the cache is empty after)."""
        for entry in self._programs.values():
            entry.program.release()
        self._programs.clear()
        self._last = None


def _compile_error(log: str, key: ProgramKey, vs: AssembledSource, fs: AssembledSource) -> ShaderCompileError:
    low = log.lower()
    if "fragment_shader" in low or "fragment shader" in low:
        stage, src = "fragment", fs
    elif "vertex_shader" in low or "vertex shader" in low:
        stage, src = "vertex", vs
    else:
        return ShaderCompileError(f"program {key} failed to link:\n{log.strip()}")
    return ShaderCompileError(format_compile_error(stage, key, log, src))
