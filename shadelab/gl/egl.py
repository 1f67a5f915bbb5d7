"""EGL contexts: one on a given device, and the device selection of ``require_gpu=True``.

Split out of ``shadelab/gl/context.py`` (issue 11); :func:`~shadelab.gl.context.create_context`
calls these.  glcontext's EGL backend makes the context; a device index at or beyond the number
of devices is :class:`NoSuchDevice` (the scan of ``require_gpu=True`` stops there).
"""

from __future__ import annotations

import ctypes
import re
from typing import Any

import moderngl

from ..errors import ContextUnavailable
from .context import Context
from .current import EGL_LIBRARY_ENV, egl_library

__all__ = ["MAX_EGL_DEVICES", "NO_SUCH_DEVICE", "EGL_FIX", "GPU_FIX", "NoSuchDevice", "load_error", "egl_context",
           "software_error", "egl_gpu_context"]

# How many EGL devices require_gpu=True scans for a hardware one.
MAX_EGL_DEVICES = 16
# glcontext's EGL backend: "requested device index %d, but found %d devices".
NO_SUCH_DEVICE = re.compile(r"requested device index (-?\d+), but found (\d+) devices")

EGL_FIX = (
    "install libEGL, libGL and the Mesa drivers "
    "(Debian/Ubuntu: apt-get install libegl1 libgl1 libgl1-mesa-dri), "
    f"or point {EGL_LIBRARY_ENV} at a working libEGL.so.1, or use backend='osmesa'"
)

GPU_FIX = (
    "run on a machine with a GPU and its OpenGL/EGL driver (NVIDIA: the driver's "
    "libEGL_nvidia.so.0; AMD/Intel: libgl1-mesa-dri with /dev/dri/renderD* readable), "
    "choose that GPU with device_index=N, or pass require_gpu=False to accept "
    "software rendering"
)


class NoSuchDevice(ContextUnavailable):
    """An EGL device index at or beyond the number of devices."""

    def __init__(self, message: str, count: int) -> None:
        super().__init__(message)
        self.count = count


def load_error(path: str) -> str | None:
    """Why the dynamic loader cannot load *path* (glcontext only says ``<lib> not loaded``), or None."""
    try:
        ctypes.CDLL(path)
    except OSError as exc:
        return str(exc)
    return None


def egl_context(device_index: int | None, gl_version: int) -> Context:
    """A context on EGL device *device_index* (None: the default device); the error names the library and the fix."""
    libegl, origin = egl_library()
    shown = 0 if device_index is None else device_index
    tried = (
        f"EGL backend: moderngl.create_context(standalone=True, backend='egl', "
        f"device_index={shown}) with libEGL {libegl!r}{origin}"
    )
    settings: dict[str, Any] = {"backend": "egl", "libegl": libegl}
    if device_index is not None:
        settings["device_index"] = device_index
    try:
        ctx = moderngl.create_context(require=gl_version, standalone=True, **settings)
    except Exception as exc:  # glcontext and moderngl raise bare Exception
        text = str(exc) or type(exc).__name__
        no_device = NO_SUCH_DEVICE.search(text)
        if no_device:
            count = int(no_device.group(2))
            valid = f"valid indices are 0..{count - 1}" if count else "there are none"
            raise NoSuchDevice(
                f"{tried} failed: EGL device index {shown} does not exist, "
                f"{count} EGL device(s) found ({valid}; glcontext said: {text}). "
                f"Fix: pass device_index=None or an index below {count}.",
                count,
            ) from exc
        not_loaded = re.fullmatch(r"(.+) not loaded", text)
        if not_loaded:
            why = load_error(not_loaded.group(1))
            if why:
                text = f"{text} ({why})"
        raise ContextUnavailable(f"{tried} failed: {text}. Fix: {EGL_FIX}.") from exc
    return Context(ctx, "egl")


def software_error(backend: str, renderers: list[str], extra: str = "") -> ContextUnavailable:
    """The error of ``require_gpu=True`` when only software renderers were found."""
    found = "; ".join(renderers)
    return ContextUnavailable(
        f"require_gpu=True but the {backend} backend found only a software renderer "
        f"({found}){extra}. Fix: {GPU_FIX}."
    )


def egl_gpu_context(device_index: int | None, gl_version: int) -> Context:
    """``require_gpu=True`` on EGL: the given device, or the first hardware one of up to :data:`MAX_EGL_DEVICES`."""
    if device_index is not None:
        context = egl_context(device_index, gl_version)
        if context.info.is_software:
            context.release()
            raise software_error(
                "egl", [f"device {device_index}: {context.info.renderer!r}"]
            )
        return context
    renderers: list[str] = []
    failures: list[str] = []
    for index in range(MAX_EGL_DEVICES):
        try:
            context = egl_context(index, gl_version)
        except NoSuchDevice:
            break
        except ContextUnavailable as exc:
            if index == 0:
                raise
            failures.append(f"device {index}: {exc}")
            continue
        if not context.info.is_software:
            return context
        renderers.append(f"device {index}: {context.info.renderer!r}")
        context.release()
    extra = f"; devices that failed: {' | '.join(failures)}" if failures else ""
    raise software_error("egl", renderers, f" on every EGL device{extra}")
