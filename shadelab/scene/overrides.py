"""Overrides: key paths into a scene's dict form, and :func:`apply_overrides`.

Key paths such as ``"camera.eye"`` or ``"meshes[0].transform.rotate[1]"``; :func:`apply_overrides` is how
:func:`shadelab.render_many` varies a scene per job.
"""

from __future__ import annotations

import copy
import difflib
import re
import sys
from typing import Any, Mapping

import numpy as np

from ..errors import InvalidArgumentError
from ..texture import Texture

if sys.version_info >= (3, 11):
    pass
else:  # pragma: no cover - Python 3.10 reads TOML with tomli (a dependency there)
    pass

from .codec import plain_value, texture_table

__all__ = ["apply_overrides"]

# ----------------------------------------------------------------------------- overrides

_TOKEN = re.compile(r"([A-Za-z_]\w*)((?:\[\d+\])*)$")


def parse_path(path: str) -> list[str | int]:
    """The keys of an override path: ``"meshes[1].effect.alpha"`` is ``["meshes", 1, "effect", "alpha"]``.

    Parameters
    ----------
    path : str
        A dotted key path; ``name[i]`` indexes a list.

    Returns
    -------
    list of str or int
        The keys in order.

    Raises
    ------
    InvalidArgumentError
        If ``path`` is not a non-empty string of ``name`` / ``name[i]`` parts.
    """
    if not isinstance(path, str) or not path:
        raise InvalidArgumentError(f"overrides: expected key paths such as 'camera.eye', got {path!r}")
    out: list[str | int] = []
    for part in path.split("."):
        m = _TOKEN.match(part)
        if not m:
            raise InvalidArgumentError(f"overrides[{path!r}]: cannot parse {part!r} (expected name or name[i])")
        out.append(m.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return out


def _set_path(d: Any, keys: list[str | int], value: Any, full: str) -> None:
    cur = d
    for j, k in enumerate(keys):
        last = j == len(keys) - 1
        where = "".join(f"[{x}]" if isinstance(x, int) else f".{x}" for x in keys[: j + 1]).lstrip(".")
        if isinstance(k, int):
            if not isinstance(cur, (list, np.ndarray)):
                raise InvalidArgumentError(f"overrides[{full!r}]: {where} indexes something that is not a list")
            if k >= len(cur):
                raise InvalidArgumentError(f"overrides[{full!r}]: {where} is out of range (length {len(cur)})")
            if last:
                cur[k] = value
            else:
                if isinstance(cur[k], tuple):
                    cur[k] = list(cur[k])  # a tuple inside a list (e.g. a list of colours) becomes settable
                cur = cur[k]
        else:
            if not isinstance(cur, dict):
                raise InvalidArgumentError(f"overrides[{full!r}]: {where} is inside something that is not a table")
            if last:
                cur[k] = value
            else:
                if k not in cur and isinstance(keys[j + 1], int):
                    # indexing a key the table lacks: a misspelling (camera.eyes[0]), not a new table
                    close = difflib.get_close_matches(k, [str(x) for x in cur], n=1, cutoff=0.6)
                    hint = f"; did you mean {close[0]!r}?" if close else ""
                    raise InvalidArgumentError(f"overrides[{full!r}]: {where}: unknown key{hint}")
                if k not in cur:
                    cur[k] = {}
                elif isinstance(cur[k], tuple):
                    cur[k] = list(cur[k])
                elif isinstance(cur[k], Texture):
                    cur[k] = texture_table(cur[k])  # texture.filter, texture.mipmaps ... overridable
                cur = cur[k]


def apply_overrides(d: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of scene dict ``d`` with ``overrides`` set by key path.

    Paths are dotted with list indices: ``"camera.eye"``, ``"camera.eye[0]"``,
    ``"meshes[1].effect.diffuse_color"``, ``"meshes[0].transform.rotate[1]"``.
    A path starting with ``effect.`` or ``transform.`` applies to every mesh.
    Setting ``effect.default_lighting = true`` replaces that effect's lights
    (and ambient light colour) with XNA's rig.  The result is validated by
    :meth:`Scene.from_dict`, so a misspelt key fails there with a did-you-mean.
    """
    if not isinstance(overrides, Mapping):
        raise InvalidArgumentError(
            f"overrides: expected a mapping of key path -> value, got {type(overrides).__name__}")
    out = copy.deepcopy(dict(d))
    for path, value in overrides.items():
        keys = parse_path(path)
        value = plain_value(value)
        targets: list[list[str | int]]
        if keys[0] in ("effect", "transform"):
            n = len(out.get("meshes", []))
            if n == 0:
                raise InvalidArgumentError(f"overrides[{path!r}]: the scene has no meshes")
            targets = [["meshes", i, *keys] for i in range(n)]
        else:
            targets = [keys]
        for t in targets:
            if t[-1] == "default_lighting" and len(t) >= 2 and t[-2] == "effect" and value is True:
                eff: Any = out
                try:
                    for k in t[:-1]:
                        eff = eff[k]
                except (KeyError, IndexError, TypeError):
                    eff = None
                if isinstance(eff, dict):
                    for k in ("directional_light0", "directional_light1", "directional_light2",
                              "ambient_light_color", "lighting_enabled"):
                        eff.pop(k, None)
            _set_path(out, t, value, path)
    return out
