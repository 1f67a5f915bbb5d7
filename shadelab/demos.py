"""Find and run the demos under ``demos/`` (shipped in the wheel as ``shadelab._demos``).

Each demo is a module with ``TITLE`` (one line) and ``render(renderer) ->
numpy (H, W, 4) image or Frame``, written against the public API only, and
runnable as a script (``python demos/colorcube.py out.png``).
"""

from __future__ import annotations

import importlib
import importlib.util
import os
from pathlib import Path
from types import ModuleType

from .errors import InvalidArgumentError

__all__ = ["demo_names", "list_demos", "load_demo", "render_demo", "DEFAULT_SIZE"]

DEFAULT_SIZE = (256, 256)
_SOURCE_TREE = Path(__file__).resolve().parent.parent / "demos"


def _modules() -> dict[str, ModuleType | Path]:
    found: dict[str, ModuleType | Path] = {}
    try:
        pkg = importlib.import_module("shadelab._demos")
        for folder in pkg.__path__:   # the demos are plain modules: their files name them (no pkgutil)
            for entry in os.listdir(folder):
                if entry.endswith(".py") and not entry.startswith("_"):
                    found.setdefault(entry[:-3], Path(folder) / entry)
    except ModuleNotFoundError:
        pass
    if not found and _SOURCE_TREE.is_dir():
        for p in sorted(_SOURCE_TREE.glob("*.py")):
            if not p.name.startswith("_"):
                found[p.stem] = p
    return dict(sorted(found.items()))


def demo_names() -> list[str]:
    """Every demo's name, sorted, without importing the demos (:func:`list_demos` imports each for its title).

    Returns
    -------
    list of str
        The names :func:`load_demo` and :func:`render_demo` take.
    """
    return list(_modules())


def list_demos() -> dict[str, str]:
    """Every demo's title, by name.

    Returns
    -------
    dict of str to str
        Demo name -> its one-line ``TITLE``, sorted by name.
    """
    return {name: load_demo(name).TITLE for name in _modules()}


def load_demo(name: str) -> ModuleType:
    """Import demo ``name``: from the installed ``shadelab._demos``, else from the source tree's ``demos/``.

    Parameters
    ----------
    name : str
        The demo's name, one of :func:`list_demos`.

    Returns
    -------
    types.ModuleType
        The demo module (``TITLE`` and ``render(renderer)``).

    Raises
    ------
    InvalidArgumentError
        When there is no demo of that name; the message lists those there are.
    """
    mods = _modules()
    if name not in mods:
        raise InvalidArgumentError(f"demo: expected one of {', '.join(mods)}, got {name!r}")
    path = mods[name]
    try:
        return importlib.import_module(f"shadelab._demos.{name}")
    except ModuleNotFoundError:
        spec = importlib.util.spec_from_file_location(f"shadelab_demo_{name}", path)
        mod = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
        spec.loader.exec_module(mod)  # type: ignore[union-attr]
        return mod


def render_demo(name: str, renderer):
    """Run demo ``name`` on ``renderer``.

    Parameters
    ----------
    name : str
        The demo's name, one of :func:`list_demos`.
    renderer : Renderer
        The renderer it draws with (its size is the image's).

    Returns
    -------
    numpy.ndarray
        The ``(H, W, 4)`` uint8 image (float frames quantised like the GL).

    Raises
    ------
    InvalidArgumentError
        When there is no demo of that name.
    """
    import numpy as np

    from .frame import Frame, to_uint8

    out = load_demo(name).render(renderer)
    if isinstance(out, Frame):
        out = out.rgba
    return to_uint8(np.asarray(out))
