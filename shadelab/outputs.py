"""Output buffers: what a frame reads back besides its colour (docs/SCENES.md, "Output buffers").

GL-free: the names ``Renderer.render(outputs=...)`` takes, their check, the shader switches of the
extra buffers, and how each buffer is written to a file (``shadelab render --outputs``).

==============  ==========================  ==================================================
name            ``Frame`` attribute         what a pixel holds
==============  ==========================  ==================================================
``rgba``        ``frame.rgba``              the colour (as without ``outputs``)
``depth``       ``frame.depth``             window depth, and ``frame.linear_depth`` (as ``with_depth=True``)
``normal``      ``frame.normal``            (H, W, 3) float32 view-space unit shading normal, 0 where empty
``object_id``   ``frame.object_id``         (H, W) int32 the draw's object id (a scene mesh's ``id``, else the
                                            draw's index in the list given), -1 where empty
``triangle_id`` ``frame.triangle_id``       (H, W) int32 triangle, numbered over all draws in the order
                                            given, -1 where empty
==============  ==========================  ==================================================

The normal is the one the variant shades with, as ``ReferenceFrame.normals``: Phong the
interpolated normal renormalised (negated on back faces of a two-sided effect), Gouraud the
same (the variant lights the vertices; this is the normal between them), flat the face normal;
an unlit draw has no shading normal and records 0.  ``normal``, ``object_id`` and
``triangle_id`` are drawn in the same pass as the colour, into extra integer attachments
(blending never touches them), so with blended draws they describe the LAST fragment written
to the pixel (the nearest blended surface in front of the opaque one, drawn back to front).
With MSAA they are those of sample 0 (the first of the driver's sample points; llvmpipe's is
(0.375, 0.125) from the pixel's top-left corner), shaded at the pixel centre: integer ids
cannot be averaged, and a normal of one sample is a real normal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validate import show
from .errors import InvalidArgumentError

__all__ = ["OUTPUT_NAMES", "EXTRA_OUTPUTS", "MAX_OBJECT_ID", "check_object_id", "check_outputs", "output_defines",
           "normal_to_rgb", "ids_to_uint16", "save_output", "parse_outputs", "output_path", "save_outputs"]

#: Every name ``Renderer.render(outputs=...)`` takes, in the order a frame holds them.
OUTPUT_NAMES = ("rgba", "depth", "normal", "object_id", "triangle_id")
#: The outputs drawn into extra attachments (the rest are the colour and depth buffers).
EXTRA_OUTPUTS = ("normal", "object_id", "triangle_id")
#: What :func:`save_output` writes: name -> (rank, what the array must be).
_BUFFER_SHAPES = {"depth": (2, "an (H, W) float array"), "normal": (3, "an (H, W, 3) float array"),
                  "object_id": (2, "an (H, W) integer array"), "triangle_id": (2, "an (H, W) integer array")}
#: The largest object id the ``object_id`` output's R32I attachment holds (-1 marks an empty pixel).
MAX_OBJECT_ID = 2**31 - 1


def check_object_id(name: str, value: Any) -> int:
    """A user object id (:attr:`SceneMesh.id <shadelab.scene.SceneMesh>`): an integer 0 .. :data:`MAX_OBJECT_ID`.

    Parameters
    ----------
    name : str
        What the message calls the value (``"id"``, ``"meshes[2].id"``).
    value : int
        The id.

    Returns
    -------
    int
        The id as a Python int.

    Raises
    ------
    InvalidArgumentError
        A value that is not an integer (a bool, a float, a string) or is out of range.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InvalidArgumentError(
            f"{name}: expected an integer 0 .. {MAX_OBJECT_ID} (the object_id output's), got {show(value)}")
    if not 0 <= int(value) <= MAX_OBJECT_ID:
        raise InvalidArgumentError(
            f"{name}: expected an integer 0 .. {MAX_OBJECT_ID} (the object_id output's int32; -1 marks an "
            f"empty pixel), got {int(value)}")
    return int(value)
_PLAIN = (("rgba",), ("rgba", "depth"))
_DEFINES = {"normal": "OUTPUT_NORMAL", "object_id": "OUTPUT_OBJECT_ID", "triangle_id": "OUTPUT_TRIANGLE_ID"}


def check_outputs(outputs: Any, with_depth: bool = False, argname: str = "outputs") -> tuple[str, ...]:
    """The outputs asked for, checked, in :data:`OUTPUT_NAMES` order.

    Parameters
    ----------
    outputs : sequence of str or None
        Names from :data:`OUTPUT_NAMES`; None: ``("rgba",)``.  A lone string is one name.
    with_depth : bool, optional
        Add ``"depth"`` (``render(with_depth=True)``).
    argname : str, optional
        The argument's name in messages (``--outputs`` for the command line).

    Returns
    -------
    tuple of str
        The names, each once, in :data:`OUTPUT_NAMES` order.

    Raises
    ------
    InvalidArgumentError
        An unknown name (with a did-you-mean), a name given twice, or not a sequence of strings.
    """
    if outputs is None:
        return ("rgba", "depth") if with_depth else ("rgba",)
    if type(outputs) is tuple and outputs in _PLAIN and not with_depth:
        return outputs  # what render() hands plan_frame for a frame without extra outputs: no work per frame
    else:
        if isinstance(outputs, str):
            outputs = (outputs,)
        if not isinstance(outputs, (list, tuple)):
            raise InvalidArgumentError(
                f"{argname}: expected a sequence of names from {', '.join(OUTPUT_NAMES)}, "
                f"got {type(outputs).__name__}")
        names = []
        for i, name in enumerate(outputs):
            if not isinstance(name, str):
                raise InvalidArgumentError(
                    f"{argname}[{i}]: expected a name from {', '.join(OUTPUT_NAMES)}, got {type(name).__name__}")
            if name not in OUTPUT_NAMES:
                import difflib  # only for the message (a cold render imports none of it)

                near = difflib.get_close_matches(name, OUTPUT_NAMES, n=1)
                hint = f" (did you mean {near[0]!r}?)" if near else ""
                raise InvalidArgumentError(
                    f"{argname}[{i}]: unknown output {name!r}{hint}; expected some of {', '.join(OUTPUT_NAMES)}")
            if name in names:
                raise InvalidArgumentError(f"{argname}[{i}]: {name!r} is given twice")
            names.append(name)
    if with_depth and "depth" not in names:
        names.append("depth")
    return tuple(n for n in OUTPUT_NAMES if n in names)


def output_defines(outputs: tuple[str, ...]) -> dict[str, int]:
    """The shader switches of the extra outputs: each one's fragment output location (1, 2, 3).

    Empty without extra outputs, so such a frame compiles exactly the programs it did before.

    Parameters
    ----------
    outputs : tuple of str
        Checked names (:func:`check_outputs`).

    Returns
    -------
    dict
        ``OUTPUT_NORMAL`` / ``OUTPUT_OBJECT_ID`` / ``OUTPUT_TRIANGLE_ID`` -> location, for those asked for.
    """
    extra = [n for n in EXTRA_OUTPUTS if n in outputs]
    return {_DEFINES[n]: loc for loc, n in enumerate(extra, start=1)}


def normal_to_rgb(normal: NDArray) -> NDArray[np.uint8]:
    """A normal buffer as an 8-bit RGB picture: ``(n + 1) / 2`` per axis, black where there is no normal.

    Parameters
    ----------
    normal : numpy.ndarray
        (H, W, 3) unit normals, 0 where empty.

    Returns
    -------
    numpy.ndarray
        (H, W, 3) uint8 (x -> red, y -> green, z -> blue, so a surface facing the camera is light blue).
    """
    n = np.asarray(normal, dtype=np.float64)
    rgb = np.floor(np.clip((n + 1.0) * 0.5, 0.0, 1.0) * 255.0 + 0.5)
    rgb[~np.any(n != 0.0, axis=-1)] = 0.0
    return rgb.astype(np.uint8)


def ids_to_uint16(ids: NDArray, argname: str = "ids") -> NDArray[np.uint16]:
    """Ids as 16-bit codes for a PNG: ``id + 1`` (0 where empty, -1).

    Parameters
    ----------
    ids : numpy.ndarray
        (H, W) integer ids, -1 where empty.
    argname : str, optional
        The buffer's name in messages.

    Returns
    -------
    numpy.ndarray
        (H, W) uint16.

    Raises
    ------
    InvalidArgumentError
        When an id is above 65534 (write ``.npy`` instead).
    """
    a = np.asarray(ids, dtype=np.int64)
    top = int(a.max(initial=-1))
    if top > 65534:
        raise InvalidArgumentError(
            f"{argname}: ids up to {top} do not fit a 16-bit PNG (id + 1 <= 65535); write .npy instead")
    return (a + 1).astype(np.uint16)


def save_output(name: str, array: NDArray, path: str | Path) -> list[Path]:
    """Write one output buffer; the files written (a ``.png`` normal also gets its ``.npy`` beside it).

    ``.npy`` stores the array as it is.  ``.png``: ``normal`` as :func:`normal_to_rgb` (and the
    float32 array in ``<stem>.npy`` beside it), ``object_id`` / ``triangle_id`` as 16-bit
    grey ``id + 1`` (:func:`ids_to_uint16`: 0 is empty), ``depth`` as 16-bit grey
    ``round(depth * 65535)``.

    Parameters
    ----------
    name : str
        The output's name (:data:`OUTPUT_NAMES`, not ``"rgba"``).
    array : numpy.ndarray
        The buffer (``frame.normal``, ``frame.object_id`` ...).
    path : str or Path
        A ``.png`` or ``.npy`` file.

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    InvalidArgumentError
        A name that is not a buffer's (``"rgba"`` included: the colour is written as an image), an array
        whose shape is not that buffer's, another extension, or ids that do not fit 16 bits in a PNG.
    """
    if not isinstance(name, str) or name not in _BUFFER_SHAPES:
        raise InvalidArgumentError(f"name: expected one of {', '.join(_BUFFER_SHAPES)} (the colour is written "
                                   f"as an image, Frame.save), got {show(name)}")
    a = np.asarray(array)
    rank, want = _BUFFER_SHAPES[name]
    if a.ndim != rank or (rank == 3 and a.shape[2] != 3) or (name.endswith("_id") and a.dtype.kind not in "iu") \
            or (name in ("depth", "normal") and a.dtype.kind != "f"):
        raise InvalidArgumentError(f"{name}: expected {want}, got a {a.dtype} array of shape {a.shape}")
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in (".png", ".npy"):
        raise InvalidArgumentError(f"{name}: expected a .png or .npy file, got {str(p)!r}")
    if ext == ".npy":
        np.save(p, array)
        return [p]
    from PIL import Image

    if name == "normal":
        img = normal_to_rgb(array)
        Image.fromarray(np.ascontiguousarray(img)).save(p, format="PNG")
        raw = p.with_suffix(".npy")
        np.save(raw, array)
        return [p, raw]
    if name == "depth":
        code = np.floor(np.clip(np.asarray(array, dtype=np.float64), 0.0, 1.0) * 65535.0 + 0.5).astype(np.uint16)
    else:
        code = ids_to_uint16(array, name)
    Image.fromarray(np.ascontiguousarray(code)).save(p, format="PNG")
    return [p]


def parse_outputs(text: str, argname: str = "--outputs") -> tuple[str, ...]:
    """``"normal,object_id"`` (the command line's form) as checked names, ``"rgba"`` always among them.

    Parameters
    ----------
    text : str
        Comma-separated names from :data:`OUTPUT_NAMES`.
    argname : str, optional
        The option's name in messages.

    Returns
    -------
    tuple of str
        The names, in :data:`OUTPUT_NAMES` order.

    Raises
    ------
    InvalidArgumentError
        An unknown name (did-you-mean), a name given twice, or an empty list.
    """
    parts = [p.strip() for p in str(text).split(",")]
    if not any(parts) or not all(parts):
        raise InvalidArgumentError(f"{argname}: expected names separated by commas (e.g. normal,object_id), "
                                   f"got {text!r}")
    names = check_outputs(parts, argname=argname)
    return names if "rgba" in names else check_outputs(("rgba", *names), argname=argname)


def output_path(out: str | Path, name: str) -> Path:
    """Where ``shadelab render -o OUT --outputs`` writes buffer ``name``: ``<stem>.<name><suffix>`` beside OUT.

    A ``.npy`` OUT gives ``.npy`` buffers; any other gives ``.png`` (the normal's ``.npy`` beside it).

    Parameters
    ----------
    out : str or Path
        The colour image's path (``-o``).
    name : str
        The buffer's name.

    Returns
    -------
    Path
        ``frame.png`` -> ``frame.normal.png``; ``frame.npy`` -> ``frame.normal.npy``.
    """
    p = Path(out)
    suffix = ".npy" if p.suffix.lower() == ".npy" else ".png"
    return p.with_name(f"{p.stem}.{name}{suffix}")


def save_outputs(frame: Any, names: tuple[str, ...], out: str | Path) -> list[Path]:
    """Write every buffer of ``names`` but the colour beside ``out`` (:func:`output_path`, :func:`save_output`).

    Parameters
    ----------
    frame : Frame
        A frame rendered with these outputs.
    names : tuple of str
        Checked names (``"rgba"`` is skipped: the caller writes the colour to ``out``).
    out : str or Path
        The colour image's path.

    Returns
    -------
    list of Path
        The files written, in :data:`OUTPUT_NAMES` order.
    """
    arrays = {name: getattr(frame, name) for name in names if name != "rgba"}   # a missing one: nothing written
    written: list[Path] = []
    for name, array in arrays.items():
        written += save_output(name, array, output_path(out, name))
    return written
