"""Shadow maps on GL: one depth-only framebuffer per map, drawn before the colour pass.

Each map of a frame's :class:`~shadelab.shadows.ShadowFrame` is a GL_DEPTH_COMPONENT32F
texture (compare mode off: the shader reads it with ``texelFetch`` and compares itself,
``shaders/chunks/shadows.glsl``; its storage allocated once, on GL 4.3 and later), cleared to 1
and drawn with every caster's triangles (``shaders/shadow_depth.*``: no culling, depth test LESS,
no colour).  Textures and framebuffers
are kept per size and reused from frame to frame; a receiving draw binds its maps to texture
units 1.. (unit 0 is the effect's texture) and gets its per-frame shadow uniforms.

A point light's cube (:mod:`shadelab.shadow_cube`) is one texture of ``6 n x n`` texels: cleared
once, then each face drawn with the viewport and scissor of its columns ``f n .. f n + n - 1``
(the casters' per-face matrices of the plan), so a cube takes one texture unit.

A map is drawn only when what it would hold changed: each texture remembers the casters it was
last drawn with (their meshes, which are immutable, and the float32 matrices uploaded for them,
in order), and a frame whose map would be drawn from exactly those is given the texture as it is
(the depth pass is deterministic, so the texels are the ones a redraw would store).  A scene whose
casters and light stay put -- a camera moving around it, a benchmark's repeated frame -- draws
its maps once.
"""

from __future__ import annotations

import weakref
from typing import Any, Callable, cast

import moderngl

from ..shadows import ShadowFrame, depth_matrix_bytes
from .glsl import ProgramKey
from .programs import Program, ProgramCache
from .rawgl import gl_functions

__all__ = ["ShadowMaps"]

_DEPTH_KEY = ProgramKey.make("shadow_depth", {})


class ShadowMaps:
    """A renderer's shadow-map textures, framebuffers and depth program.

    Parameters
    ----------
    ctx : moderngl.Context
        The renderer's context.
    programs : ProgramCache
        The renderer's program cache (the depth program is compiled there once).
    """

    def __init__(self, ctx: moderngl.Context, programs: ProgramCache) -> None:
        self.ctx = ctx
        self.programs = programs
        self._pool: dict[tuple[int, int], list[tuple[moderngl.Texture, moderngl.Framebuffer]]] = {}
        self.textures: list[moderngl.Texture] = []   # the current frame's maps, by map index
        self.passes = 0                              # maps drawn so far (tests, the benchmark)
        self.reused = 0                              # maps kept from an earlier frame (nothing changed)
        self._drawn: dict[tuple[tuple[int, int], int], tuple] = {}   # (texels, slot) -> (faces, casters held)
        self._gl = gl_functions(ctx)
        #: Whether a map's texture is allocated once (GL >= 4.3: empty framebuffers), not twice.
        self.single_allocation = ctx.version_code >= 430
        self._owned: set[int] = set()      # texture names made here (moderngl does not delete external ones)

    def _maps_of_size(self, wh: tuple[int, int], count: int) -> list[tuple[moderngl.Texture, moderngl.Framebuffer]]:
        pool = self._pool.setdefault(wh, [])
        while len(pool) < count:
            pool.append(self._new_map(wh))
        return pool[:count]

    def _new_map(self, wh: tuple[int, int]) -> tuple[moderngl.Texture, moderngl.Framebuffer]:
        """A GL_DEPTH_COMPONENT32F texture of ``wh`` texels and a framebuffer with it as its depth.

        GL 4.3 and later: the texture's storage is allocated once, as 32F (``GLFunctions.new_depth32f_texture``),
        wrapped for binding by ``ctx.external_texture`` (released here: moderngl leaves external
        textures alone) and attached to a ``ctx.empty_framebuffer`` (GL 4.3's framebuffer without
        attachments, which moderngl manages).  Older GLs: moderngl's depth texture re-specified as
        32F, a second allocation of the same size (at 16384^2 the two were 7.6 s of the first frame).
        """
        ctx, gl = self.ctx, self._gl
        if not self.single_allocation:
            tex = ctx.depth_texture(wh)
            gl.make_depth32f_texture(tex.glo, wh)
            tex.compare_func = ""             # plain depth values: the shader compares (texelFetch)
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            return tex, ctx.framebuffer(depth_attachment=tex)
        glo = gl.new_depth32f_texture(wh)     # NEAREST, compare mode off
        fbo = None
        try:
            tex = ctx.external_texture(glo, wh, 1, 0, "f4")
            fbo = ctx.empty_framebuffer(wh)
            gl.attach_depth_texture(fbo.glo, glo)
        except BaseException:
            if fbo is not None:
                fbo.release()
            gl.delete_texture(glo)
            raise
        self._owned.add(glo)
        return tex, fbo

    def render(self, shadows: ShadowFrame, gpu_mesh: Callable[[Any], Any]) -> None:
        """Draw every map of ``shadows`` (``gpu_mesh(mesh)``: the renderer's buffers of a mesh).

        Parameters
        ----------
        shadows : ShadowFrame
            The frame's maps.
        gpu_mesh : callable
            Mesh -> its :class:`~shadelab.gl.uploads.GpuMesh`.
        """
        ctx = self.ctx
        entry: Program = self.programs.get(_DEPTH_KEY)
        member = cast(moderngl.Uniform, entry.program["to_light_clip"])
        used: dict[tuple[int, int], int] = {}
        self.textures = []
        state_set = False
        for m in shadows.maps:
            wh, n = m.texels, m.size
            k = used.get(wh, 0)
            used[wh] = k + 1
            tex, fbo = self._maps_of_size(wh, k + 1)[k]
            self.textures.append(tex)
            # what this pass would draw: each caster's mesh and its float32 matrices (a cube: one per face),
            # made with the plan (shadelab.shadows.depth_matrix_bytes: once per map the plan cache keeps)
            faces = len(m.faces) or 1
            drawn = [(c.mesh, c.clip_f32 or depth_matrix_bytes(c.to_light_clip, c.face_clip))
                     for c in m.casters if c.mesh.n_triangles > 0]
            held = self._drawn.get((wh, k))
            if held is not None and held[0] == faces and len(held[1]) == len(drawn) and all(
                    a[0]() is b[0] and a[1] == b[1] for a, b in zip(held[1], drawn, strict=True)):
                self.reused += 1       # the texture holds what this pass would draw
                continue
            if not state_set:
                ctx.enable_only(moderngl.DEPTH_TEST)
                ctx.depth_func = "<"
                state_set = True
            self._drawn.pop((wh, k), None)   # (a failed draw leaves the texture unknown)
            fbo.use()
            ctx.scissor = None
            ctx.viewport = (0, 0, *wh)
            fbo.depth_mask = True
            fbo.clear(depth=1.0)
            for f in range(faces):
                if m.faces:    # a cube: face f's columns only
                    ctx.viewport = ctx.scissor = (f * n, 0, n, n)
                for mesh, matrices in drawn:
                    member.write(matrices[64 * f:64 * (f + 1)])
                    gpu_mesh(mesh).vao(entry, ("position",)).render()
            ctx.scissor = None
            self._drawn[(wh, k)] = (faces, tuple((weakref.ref(mesh), matrices) for mesh, matrices in drawn))
            self.passes += 1

    def bind(self, shadows: ShadowFrame, index: int, entry: Program) -> None:
        """Bind the maps of draw ``index`` (if it receives) and write its shadow uniforms into ``entry``.

        Parameters
        ----------
        shadows : ShadowFrame
            The frame's maps.
        index : int
            The draw's place in the frame as given.
        entry : Program
            The draw's program.
        """
        rec = shadows.receivers.get(index)
        if rec is None:
            return
        for k, i in enumerate(rec.maps):
            self.textures[i].use(location=1 + k)
        members, last = entry.members, entry.last
        if members is None:
            prog = entry.program
            members = entry.members = {name: prog[name] for name in prog}
        for name, data in rec.uniforms.items():
            u = members.get(name)
            if u is not None and last.get(name) != data:
                u.write(data)
                last[name] = data

    def release(self) -> None:
        """Release every texture and framebuffer (safe to call twice)."""
        for pool in self._pool.values():
            for tex, fbo in pool:
                fbo.release()
                tex.release()
                if tex.glo in self._owned:
                    self._owned.discard(tex.glo)
                    self._gl.delete_texture(tex.glo)
        self._pool.clear()
        self._drawn.clear()
        self.textures = []
