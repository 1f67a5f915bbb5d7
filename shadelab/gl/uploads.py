"""What the renderer keeps on the GPU, cached per object and released with it.

Meshes (one VBO per attribute, VAOs per program, the triangle order of a depth-sorted draw) and textures.
"""

from __future__ import annotations

import sys
import weakref
from dataclasses import dataclass
from typing import Any, Callable, Generic, TypeVar

import moderngl
import numpy as np

from ..formats import pixel_format
from ..mesh import Mesh
from ..plan import triangle_order as _triangle_order
from ..texture import Texture
from .programs import Program
from .rawgl import gl_functions

_ATTR = {"position": ("in_position", "3f"), "normal": ("in_normal", "3f"),
         "color": ("in_color", "4f"), "texcoord": ("in_texcoord", "2f")}


class GpuMesh:
    """A mesh's GL buffers (one VBO per attribute) and its VAOs per program."""

    def __init__(self, ctx: moderngl.Context, mesh: Mesh, owned: bool = False) -> None:
        self.ctx = ctx
        # a user's mesh is held weakly (its death frees these buffers); a derived
        # mesh (the flat copy) belongs to this record
        self._owned = mesh if owned else None
        self._mesh = weakref.ref(mesh)
        self.buffers: dict[str, moderngl.Buffer] = {}
        self.ibo = ctx.buffer(mesh.indices.tobytes()) if mesh.n_triangles else None
        self.sorted_ibo: moderngl.Buffer | None = None  # depth_sort="triangles": rewritten when the view moves
        self._sorted_for: bytes | None = None           # the world_view the sorted buffer holds the order of
        self.vaos: dict[tuple[int, tuple[str, ...], bool], moderngl.VertexArray] = {}
        self.released = False

    def _buffer(self, attr: str) -> moderngl.Buffer:
        buf = self.buffers.get(attr)
        if buf is None:
            mesh = self._mesh()
            assert mesh is not None, "mesh buffers outlived their mesh"
            data = {"position": mesh.positions, "normal": mesh.normals,
                    "color": mesh.colors, "texcoord": mesh.texcoords}[attr]
            if attr == "normal":
                # Normalise in float64 so tiny (1e-20) and huge (1e20) normals behave like
                # unit ones: a plain n / |n| where |n|^2 is a normal float64, a scaled
                # one (divide by the largest component first) for the rare rest.
                n = np.asarray(data, dtype=np.float64)
                sq = np.einsum("ij,ij->i", n, n)
                ok = (sq > 1e-280) & (sq < 1e280)
                with np.errstate(divide="ignore", invalid="ignore"):
                    n = n / np.sqrt(np.where(ok, sq, 1.0))[:, None]
                    if not ok.all():
                        rest = np.asarray(data, dtype=np.float64)[~ok]
                        m = np.max(np.abs(rest), axis=1, keepdims=True)
                        scaled = rest / np.where(m > 0, m, 1.0)
                        length = np.linalg.norm(scaled, axis=1, keepdims=True)
                        n[~ok] = np.where(m > 0, scaled / np.where(length > 0, length, 1.0), 0.0)
                data = n.astype(np.float32)
            buf = self.ctx.buffer(np.ascontiguousarray(data).tobytes())
            self.buffers[attr] = buf
        return buf

    def write_sorted(self, order_mesh: Mesh, world_view: Any) -> None:
        """Fill the sorted index buffer with the triangles back to front for ``world_view``.

        That is :func:`_triangle_order` of ``order_mesh``; nothing to do when that view is the one it holds.
        """
        mesh = self._mesh()
        assert mesh is not None and self.ibo is not None, "mesh buffers outlived their mesh"
        key = np.asarray(_IDENTITY4 if world_view is None else world_view, dtype=np.float64).tobytes()
        if key == self._sorted_for:
            return
        if self.sorted_ibo is None:
            self.sorted_ibo = self.ctx.buffer(reserve=self.ibo.size, dynamic=True)
        order = _triangle_order(order_mesh, world_view)
        self.sorted_ibo.write(np.ascontiguousarray(mesh.indices[order]).tobytes())
        self._sorted_for = key

    def vao(self, entry: Program, attrs: tuple[str, ...], sorted_: bool = False) -> moderngl.VertexArray:
        """The vertex array of ``entry``'s program over ``attrs`` (made on first use)."""
        k = (id(entry), attrs, sorted_)
        vao = self.vaos.get(k)
        if vao is None:
            prog = entry.program
            content = []
            for a in attrs:
                name, fmt = _ATTR[a]
                if name in prog:
                    content.append((self._buffer(a), fmt, name))
            vao = self.ctx.vertex_array(prog, content, self.sorted_ibo if sorted_ else self.ibo,
                                        mode=moderngl.TRIANGLES)
            self.vaos[k] = vao
        return vao

    def release(self) -> None:
        """Release the buffers and vertex arrays (once)."""
        if self.released:
            return
        self.released = True
        for v in self.vaos.values():
            v.release()
        for b in self.buffers.values():
            b.release()
        if self.ibo is not None:
            self.ibo.release()
        if self.sorted_ibo is not None:
            self.sorted_ibo.release()
        self.vaos.clear()
        self.buffers.clear()


_GL_SRGB8_ALPHA8 = 0x8C43
BLEND_FUNCS = {
    # rgb: straight alpha weights the source by its alpha; alpha: always "over" (ONE, 1 - a_s)
    "alpha": (moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA),
    "premultiplied": (moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA),
}


def upload_texture(ctx: moderngl.Context, texture: Texture) -> moderngl.Texture:
    """``texture`` as a GL texture of ``ctx`` (its sampler state, mipmaps and sRGB format set)."""
    data = texture.upload_rows()
    kw = {"internal_format": _GL_SRGB8_ALPHA8} if texture.srgb else {}
    t = ctx.texture(texture.size, 4, data.tobytes(), dtype=pixel_format(texture.dtype).gl_dtype, **kw)
    try:
        near = texture.filter == "nearest"
        mag = moderngl.NEAREST if near else moderngl.LINEAR
        if texture.mipmaps:
            t.build_mipmaps()
            t.filter = (moderngl.NEAREST_MIPMAP_NEAREST if near else moderngl.LINEAR_MIPMAP_LINEAR, mag)
        else:
            t.filter = (mag, mag)
        if all(w in ("repeat", "clamp") for w in texture.wrap):
            t.repeat_x = texture.wrap[0] == "repeat"
            t.repeat_y = texture.wrap[1] == "repeat"
        else:
            gl_functions(ctx).set_texture_wrap(t.glo, *texture.wrap)  # moderngl has no mirrored repeat
    except Exception:
        t.release()
        raise
    return t


K = TypeVar("K")
V = TypeVar("V")


class WeakGLCache(Generic[K, V]):
    """GL resources per Python object, keyed by identity and held weakly.

    An entry is freed (``on_drop(payload)``) when its object is garbage
    collected, on :meth:`drop`, or on :meth:`clear`.  The weak reference also
    guards against ``id()`` reuse: an entry whose object has died is rebuilt.
    """

    def __init__(self, on_drop: Callable[[V], None]) -> None:
        self._items: dict[int, tuple[weakref.ref[Any], V]] = {}
        self._on_drop = on_drop

    def get(self, obj: K, make: Callable[[K], V]) -> V:
        """The entry of ``obj``, made with ``make(obj)`` on first use."""
        key = id(obj)
        rec = self._items.get(key)
        if rec is None or rec[0]() is not obj:
            if rec is not None:
                self.drop(key)
            # At interpreter shutdown nothing is released (the process exit frees it; module globals may be None).
            ref = weakref.ref(obj, lambda _r, k=key, fin=sys.is_finalizing: None if fin() else self.drop(k))  # type: ignore[misc]
            rec = (ref, make(obj))
            self._items[key] = rec
        return rec[1]

    def drop(self, key: int) -> None:
        """Forget the entry of the object with id ``key`` (its GL objects released)."""
        rec = self._items.pop(key, None)
        if rec is not None:
            self._on_drop(rec[1])

    def clear(self) -> None:
        """Drop every entry."""
        for key in list(self._items):
            self.drop(key)

    def __len__(self) -> int:
        return len(self._items)


@dataclass
class MeshRecord:
    """A mesh's buffers as given (smooth) and, once flat shading asks, its de-indexed copy."""

    smooth: GpuMesh
    flat: GpuMesh | None = None

    def release(self) -> None:
        """Release both forms of the mesh."""
        self.smooth.release()
        if self.flat is not None:
            self.flat.release()


_IDENTITY4 = np.eye(4)
