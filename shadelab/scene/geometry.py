"""A scene mesh's geometry steps after it is read: ``weld`` and the normals (``crease_angle``).

The ``[[meshes]]`` keys (docs/SCENES.md)::

    weld = true                     # merge duplicate positions (Mesh.weld(); false: the default)
    weld = { tolerance = 1e-5 }     # ... within a grid of that spacing
    crease_angle = 30               # hard edges above 30 degrees (Mesh.compute_vertex_normals)

Order: the mesh as read (file, primitive or inline), then ``weld`` (which drops normals), then
the normals -- computed when ``compute_normals`` asks, when the mesh has none, or when
``crease_angle`` is given.  The crease angle's default is :data:`FILE_CREASE_ANGLE` (30 degrees)
for a ``file`` mesh and none (smooth) for the others.
"""

from __future__ import annotations

from typing import Any, Literal

from ..creases import crease_angle_arg, tolerance_arg
from ..errors import InvalidArgumentError
from ..mesh import Mesh
from .codec import check_keys, join_path, key_error, reprefix

__all__ = ["FILE_CREASE_ANGLE", "weld_arg", "weld_from_file", "weld_to_file", "crease_from_file", "finish"]

#: The crease angle (degrees) of a mesh read from a file whose normals are computed.
FILE_CREASE_ANGLE = 30.0


def weld_arg(value: Any) -> float | None:
    """``SceneMesh.weld`` as a tolerance: False -> None (no weld), True -> 0.0, a number -> itself.

    Parameters
    ----------
    value : bool or float
        The scene mesh's ``weld``.

    Returns
    -------
    float or None
        The tolerance, or None for no weld.

    Raises
    ------
    InvalidArgumentError
        Anything else (naming ``weld``).
    """
    if value is True or value is False:
        return 0.0 if value else None
    try:
        return tolerance_arg(value)
    except InvalidArgumentError as exc:
        raise InvalidArgumentError(f"weld: expected true, false or a tolerance >= 0 ({str(exc).split(': ', 1)[1]})"
                                   ) from None


def weld_from_file(value: Any, path: str) -> bool | float:
    """The ``weld`` key of a scene file: ``true`` / ``false`` or ``{ tolerance = x }``.

    Parameters
    ----------
    value : Any
        The key's value.
    path : str
        The key path (for errors).

    Returns
    -------
    bool or float
        True / False, or the tolerance.

    Raises
    ------
    InvalidArgumentError
        Naming the key path.
    """
    if isinstance(value, bool):
        return value
    if isinstance(value, dict):
        d = check_keys(path, value, ("tolerance",), what="true, false or a table { tolerance = ... }")
        try:
            return tolerance_arg(d.get("tolerance", 0.0))
        except InvalidArgumentError as exc:
            raise reprefix(join_path(path, "tolerance"), exc) from None
    raise key_error(path, f"expected true, false or a table {{ tolerance = ... }}, got {value!r}")


def weld_to_file(value: bool | float) -> bool | dict[str, float]:
    """The file form of ``SceneMesh.weld`` (the inverse of :func:`weld_from_file`).

    Parameters
    ----------
    value : bool or float
        The scene mesh's ``weld``.

    Returns
    -------
    bool or dict
        ``true`` / ``false`` or ``{"tolerance": x}``.
    """
    return value if isinstance(value, bool) else {"tolerance": float(value)}


def crease_from_file(value: Any, path: str) -> float:
    """The ``crease_angle`` key of a scene file: degrees in [0, 180].

    Parameters
    ----------
    value : Any
        The key's value.
    path : str
        The key path (for errors).

    Returns
    -------
    float
        The angle.

    Raises
    ------
    InvalidArgumentError
        Naming the key path.
    """
    try:
        return float(crease_angle_arg(value))  # type: ignore[arg-type]
    except InvalidArgumentError as exc:
        raise reprefix(path, exc) from None
    except TypeError:
        raise key_error(path, f"expected a number of degrees in [0, 180], got {value!r}") from None


def finish(mesh: Mesh, weighting: Literal["mean", "area", "angle"] | None, weld: float | None,
           crease_angle: float | None, from_file: bool) -> Mesh:
    """The drawn mesh: ``mesh`` welded (``weld`` a tolerance), then its normals computed.

    Parameters
    ----------
    mesh : Mesh
        The mesh as read.
    weighting : {"mean", "area", "angle"} or None
        The weighting asked for (None: compute normals only where needed, see the module docstring;
        ``compute_normals = false`` is handled by the caller: no normals are computed).
    weld : float or None
        The weld tolerance (None: no weld).
    crease_angle : float or None
        The crease angle given (None: the default).
    from_file : bool
        The mesh was read from a file (the default crease angle is then :data:`FILE_CREASE_ANGLE`).

    Returns
    -------
    Mesh
        The mesh to draw.
    """
    if weld is not None:
        mesh = mesh.weld(weld)
    if weighting is None and mesh.has_normals and crease_angle is None:
        return mesh
    crease = crease_angle if crease_angle is not None else (FILE_CREASE_ANGLE if from_file else None)
    return mesh.compute_vertex_normals(weighting or "mean", crease_angle=crease)
