"""The GL side: contexts (EGL, OSMesa), raw GL, render targets, GLSL assembly, the renderer.

Everything that needs moderngl or a GL library lives here; the model a user builds
(:mod:`shadelab.mesh`, :mod:`shadelab.effects`, :mod:`shadelab.camera` ...) and the frame plan
(:mod:`shadelab.plan`) do not.  The public names are re-exported by :mod:`shadelab`
(``Renderer``, ``RenderTarget``, ``Context``, ``create_context``).
"""
