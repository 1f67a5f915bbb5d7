"""shadelab's one error hierarchy.

Every error shadelab raises on purpose derives from :class:`ShadelabError`.
Errors about bad arguments also derive from :class:`ValueError` so that
generic callers can catch them the usual way.  Messages name the argument,
what was expected and what was given.
"""

from __future__ import annotations

__all__ = [
    "ShadelabError",
    "ContextUnavailable",
    "ShaderCompileError",
    "InvalidArgumentError",
    "InvalidMeshError",
    "LimitExceededError",
]


class ShadelabError(Exception):
    """Base class of every error shadelab raises on purpose."""


class ContextUnavailable(ShadelabError, RuntimeError):
    """No OpenGL context could be created (names what was tried and the fix)."""


class ShaderCompileError(ShadelabError, RuntimeError):
    """A GLSL stage failed to compile or a program failed to link."""


class InvalidArgumentError(ShadelabError, ValueError):
    """An argument has the wrong type, shape, range or value."""


class InvalidMeshError(InvalidArgumentError):
    """Mesh arrays are mis-shaped, non-finite or index out of range."""


class LimitExceededError(InvalidArgumentError):
    """A size, sample count or light count exceeds a documented/GL limit."""
