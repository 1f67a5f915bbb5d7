"""The one accessor for files shipped with shadelab (the GLSL under ``shaders/``).

In a built wheel the top-level ``shaders/`` folder is mapped into the package
as ``shadelab.shaders`` (see ``pyproject.toml``).  Running from a source checkout
(``PYTHONPATH``, an editable install, or ``python -m pytest`` in the repository
root) there is no such folder, and the accessor reads the ``shaders/`` folder
beside the package.  Either is read as plain files; only an install that has
neither on disk (a zip) goes through :mod:`importlib.resources`.  Where the files
are is decided once per process.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Callable

__all__ = ["read_shader_file", "shader_exists", "register_generated_shader"]

#: Shader files made in Python (name -> a function returning the text), read like shipped ones.
_GENERATED: dict[str, Callable[[], str]] = {}

_SOURCE_TREE_SHADERS = Path(__file__).resolve().parents[2] / "shaders"
_PACKAGE_SHADERS = Path(__file__).resolve().parents[1] / "shaders"  # where a wheel puts them


@functools.lru_cache(maxsize=None)
def _root():
    # Found once per process: asking importlib.resources on every read cost ~1.5 ms a file (a failed
    # import of shadelab.shaders in a source tree), and importing it ~25 ms of a cold start.
    for folder in (_PACKAGE_SHADERS, _SOURCE_TREE_SHADERS):  # a wheel; a source tree or an editable install
        if (folder / "basic_effect.vert").is_file():
            return folder
    import importlib.resources  # an install that is not plain files (a zip)

    try:
        root = importlib.resources.files("shadelab.shaders")
        if root.joinpath("basic_effect.vert").is_file():
            return root
    except (ModuleNotFoundError, TypeError):
        pass
    return _SOURCE_TREE_SHADERS


def _resolve(name: str):
    node = _root()
    for part in name.split("/"):
        node = node.joinpath(part)
    return node


def shader_exists(name: str) -> bool:
    """Whether ``name`` (e.g. ``"chunks/lighting.glsl"``) is a shipped shader file."""
    if ".." in name.split("/"):
        return False
    return name in _GENERATED or _resolve(name).is_file()


def read_shader_file(name: str) -> str:
    """Return the text of the shipped shader file ``name`` (``/``-separated, relative).

    Raises
    ------
    FileNotFoundError
        If no such file ships with shadelab.
    """
    if ".." in name.split("/") or name.startswith("/"):
        raise FileNotFoundError(f"shader {name!r}: only paths inside shadelab's shaders/ are allowed")
    make = _GENERATED.get(name)
    if make is not None:
        return make()
    root = _root()
    if isinstance(root, Path):  # plain files (a wheel, a source tree): one open(), no Path per part
        try:
            with open(os.path.join(root, *name.split("/")), encoding="utf-8") as f:
                return f.read()
        except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
            raise FileNotFoundError(f"shader {name!r} not found in shadelab's shaders/ ({root})") from None
    node = _resolve(name)
    if not node.is_file():
        raise FileNotFoundError(f"shader {name!r} not found in shadelab's shaders/ ({root})")
    return node.read_text(encoding="utf-8")


def register_generated_shader(name: str, make: Callable[[], str]) -> None:
    """Serve ``name`` (an include path) from ``make()`` instead of a file under ``shaders/``.

    Parameters
    ----------
    name : str
        The ``/``-separated path an ``#include`` names, e.g. ``"chunks/lights/all.glsl"``.
    make : callable
        Returns the file's text (called on each read: it may depend on a registry).
    """
    _GENERATED[name] = make
