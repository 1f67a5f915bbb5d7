"""BasicEffect's shader variants: which terms of the equation a draw computes.

The term switches (:data:`TERM_SWITCHES`, :func:`term_defines`) leave out every term
whose inputs are zero in the effect's state; each light type contributes its own
switches (:meth:`shadelab.lights.Light.term_defines`).  :func:`all_variant_defines`
is the covering list the compile-everything test builds.

Premultiplied variants (lit, not two-sided): the light uniforms hold the light colour
times the material colour, multiplied in float64 (:meth:`~shadelab.lights.Light.pack_colors`),
and ``material.emissive`` holds ``M_e + A_global (x) M_a`` (unless a vertex colour replaces
M_a: then ``ambient_light_color`` holds ``A_global (x) M_a`` and the shader multiplies it by
the vertex colour), so the fragment stage does not recompute uniform-only products per pixel.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ._validate import as_f4
from .lights import LIGHT_TYPES, MAX_LIGHTS_PER_TYPE, Light, Material

__all__ = ["TERM_SWITCHES", "term_defines", "premultiplied", "all_variant_defines", "material_uniforms",
           "light_colour_uniforms"]

#: Light types whose count and term switches every variant names (0 when absent); a type
#: added later is named only where the state has one (no such light: the variant is as before).
ALWAYS_DEFINED = ("directional", "point", "spot")

#: The term switches :func:`term_defines` emits (all 0 where lighting is off).
TERM_SWITCHES = ("EMISSIVE", "GLOBAL_AMBIENT",
                 *(sw for name in ALWAYS_DEFINED for sw in LIGHT_TYPES[name].term_switches))


def premultiplied(lit: bool, two_sided: bool) -> bool:
    """Whether the variant's light uniforms are premultiplied by the material (lit, one-sided).

    Parameters
    ----------
    lit, two_sided : bool
        Lighting on; two-sided lighting (a back material needs its own products).

    Returns
    -------
    bool
        ``lit and not two_sided``, as ``PREMULTIPLIED`` in ``chunks/structures.glsl``.
    """
    return bool(lit and not two_sided)


def term_defines(lit: bool, mats: Sequence[Material], m_amb: bool, spec: bool, ambient_light: Any,
                 groups: Sequence[tuple[type[Light], Sequence[Any]]], vertex_color: int = 0) -> dict[str, int]:
    """Which terms of the equation the variant computes: each one whose inputs are not all zero.

    A term left out is exactly zero in this state (a black colour times anything finite,
    attenuation (1, 0, 0) is 1, a 180-degree cutoff is no cone), so the image is the same
    up to FMA contraction (1 LSB); the float64 reference keeps computing every term.

    Parameters
    ----------
    lit : bool
        Lighting on.
    mats : sequence of Material
        The materials the draw lights (the back one too when two-sided).
    m_amb, spec : bool
        M_a is not black; the variant computes specular.
    ambient_light : array_like
        A_global.
    groups : sequence of (type, list)
        Each light type with its lights in the variant (:meth:`BasicEffect.light_groups`).
    vertex_color : int
        VERTEX_COLOR_ENABLED (1: a vertex colour replaces M_a, so A_global (x) M_a is not folded).

    Returns
    -------
    dict
        Define name -> value.
    """
    if not lit:
        return dict.fromkeys(TERM_SWITCHES, 0)
    out: dict[str, int] = {}
    if premultiplied(lit, len(mats) > 1) and vertex_color != 1:
        # M_e + A_global (x) M_a is one constant (material.emissive)
        m = mats[0]
        folded = np.add(m.emissive_color, np.multiply(ambient_light, m.effective_ambient) if m_amb else 0.0)
        out.update(EMISSIVE=int(bool(np.any(folded))), GLOBAL_AMBIENT=0)
    else:
        out.update(EMISSIVE=int(any(any(x.emissive_color) for x in mats)),
                   GLOBAL_AMBIENT=int(m_amb and any(ambient_light)))
    for cls, lights in groups:
        out.update(cls.term_defines(lights, m_amb, spec))
    return out


def material_uniforms(u: dict[str, bytes], m: Material, back: Material | None, ambient_light: Any, lit: bool,
                      two_sided: bool, defines: dict[str, int]) -> None:
    """Write the material's uniforms (and the back material's, two-sided) into ``u``.

    Premultiplied variants (:func:`premultiplied`): ``material.emissive`` holds
    ``M_e + A_global (x) M_a`` (VERTEX_COLOR_ENABLED 1: M_e, and ``ambient_light_color``
    holds ``A_global (x) M_a``), multiplied in float64; unlit: ``M_d + M_e`` (XNA's fold).

    Parameters
    ----------
    u : dict
        Uniform name -> float32 bytes.
    m, back : Material
        The front material; the back one (None: the front one).
    ambient_light : array_like
        A_global.
    lit, two_sided : bool
        Lighting on; two-sided lighting.
    defines : dict
        The variant's switches.
    """
    if premultiplied(lit, two_sided):
        # the light uniforms hold L (x) M (_light_colour_uniforms); M_e + A_global (x) M_a is one
        # constant unless a vertex colour replaces M_a (VERTEX_COLOR_ENABLED 1: A (x) M_a apart)
        ga = np.multiply(ambient_light, m.effective_ambient)
        if defines["VERTEX_COLOR_ENABLED"] == 1:
            u["material.emissive"] = as_f4(m.emissive_color)
            u["ambient_light_color"] = as_f4(ga)
        else:
            u["material.emissive"] = as_f4(np.add(m.emissive_color, ga))
        u["material.specular_power"] = as_f4([m.specular_power])
    elif lit:
        u["material.diffuse"] = as_f4(m.diffuse_color)
        u["material.ambient"] = as_f4(m.effective_ambient)
        u["material.emissive"] = as_f4(m.emissive_color)
        u["material.specular"] = as_f4(m.specular_color)
        u["material.specular_power"] = as_f4([m.specular_power])
        u["ambient_light_color"] = as_f4(ambient_light)
    else:
        # XNA: with lighting off the emissive colour is added to the diffuse.
        u["material.diffuse"] = as_f4(np.add(m.diffuse_color, m.emissive_color))
    u["material.alpha"] = as_f4([m.alpha])
    if two_sided:
        b = m if back is None else back
        u["back_material.diffuse"] = as_f4(b.diffuse_color)
        u["back_material.ambient"] = as_f4(b.effective_ambient)
        u["back_material.emissive"] = as_f4(b.emissive_color)
        u["back_material.specular"] = as_f4(b.specular_color)
        u["back_material.specular_power"] = as_f4([b.specular_power])
        u["back_material.alpha"] = as_f4([b.alpha])

def light_colour_uniforms(u: dict[str, bytes], m: Material, groups: Any, two_sided: bool) -> None:
    """Write the light uniforms that do not move with the view (:meth:`~shadelab.lights.Light.pack_colors`).

    They are multiplied by the material's colours in float64 where the variant is premultiplied.

    Parameters
    ----------
    u : dict
        Uniform name -> float32 bytes.
    m : Material
        The front material.
    groups : sequence of (type, sequence)
        Each light type with its lights in the variant.
    two_sided : bool
        Two-sided lighting (then not premultiplied).
    """
    if premultiplied(True, two_sided):
        ma, md, ms = m.effective_ambient, m.diffuse_color, m.specular_color
    else:
        ma = md = ms = (1.0, 1.0, 1.0)
    for cls, lst in groups:
        for i, light in enumerate(lst):
            cls.pack_colors(light, u, f"{cls.glsl_array}[{i}].", ma, md, ms)


#: The switches added with textures, two-sided lighting, sRGB output and
#: premultiplied alpha, in the bit order all_variant_defines() cycles them.
_EXTRA_SWITCHES = ("TEXTURE_ENABLED", "TWO_SIDED", "SRGB_OUTPUT", "PREMULTIPLY_ALPHA")


def _term_pattern(t: int, lit: int, spec: int, nd: int, np_: int, ns: int) -> dict[str, int]:
    """The term switches of covering-list entry pattern ``t``.

    ``t`` is 0..12, a period of 13, prime and so coprime with every loop length and with
    the 17 of the extra switches: each switch off, on for every light, and on for every
    other light, as :func:`term_defines` can emit them.
    """
    if not lit:
        return dict.fromkeys(TERM_SWITCHES, 0)

    def mask(n: int, kind: int) -> int:   # 0: none, 1: every light, 2: every other light
        full = (1 << n) - 1
        return (0, full, full & 0x55)[kind]

    return {
        "EMISSIVE": t & 1, "GLOBAL_AMBIENT": (t >> 1) & 1,
        "DIR_AMBIENT_MASK": mask(nd, t % 3), "POINT_AMBIENT_MASK": mask(np_, (t + 1) % 3),
        "SPOT_AMBIENT_MASK": mask(ns, (t + 2) % 3),
        "DIR_SPECULAR_MASK": mask(nd, (t + 1) % 3) if spec else 0,
        "POINT_SPECULAR_MASK": mask(np_, t % 3) if spec else 0,
        "SPOT_SPECULAR_MASK": mask(ns, (t + 1) % 3) if spec else 0,
        "POINT_ATTENUATION_MASK": mask(np_, (t >> 2) % 3), "SPOT_ATTENUATION_MASK": mask(ns, (t + 2) % 3),
        "SPOT_CONE_MASK": mask(ns, (t >> 1) % 3),
    }


def all_variant_defines() -> list[dict[str, int]]:
    """A covering set of BasicEffect define combinations (for the compile-everything test).

    The product of the older switches (3312 combinations) is listed in full;
    the four later ones (TEXTURE_ENABLED, TWO_SIDED, SRGB_OUTPUT,
    PREMULTIPLY_ALPHA) are not multiplied in (16x the compile time) but cycled
    through all 16 of their patterns plus all-off, a period of 17 that is
    coprime with every loop length above, so each of their values meets each
    value of every older switch (and each other) many times.  TWO_SIDED is
    cleared where lighting is off, as :meth:`BasicEffect.defines` does.
    TEXTURE_PREMULTIPLIED (meaningful only with a texture) is set on the
    textured patterns of every other period of 17.  The term switches
    (:data:`TERM_SWITCHES`) cycle with a period of 13 (:func:`_term_pattern`).

    Returns
    -------
    list of dict
        Define name -> value, one dict per variant to compile.
    """
    out: list[dict[str, int]] = []
    for lit in (0, 1):
        for flat, ppl in ((0, 0), (1, 0), (0, 1)):
            if ppl and not lit:
                continue
            for nd, np_, ns in ((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (3, 2, 2), (MAX_LIGHTS_PER_TYPE,) * 3):
                if not lit and (nd or np_ or ns):
                    continue
                for spec, blinn, local in ((0, 0, 0), (1, 1, 1), (1, 0, 1), (1, 1, 0), (1, 0, 0)):
                    if spec and not lit:
                        continue
                    for vc in (0, 1, 2):
                        for fog in (0, 1, 2, 3):
                            for clamp, half in ((0, 0), (1, 0), (0, 1)):
                                pattern = len(out) % 17
                                bits = {name: (pattern >> i) & 1 if pattern < 16 else 0
                                        for i, name in enumerate(_EXTRA_SWITCHES)}
                                bits["TWO_SIDED"] &= lit
                                # premultiplied texels ride on TEXTURE_ENABLED, on every other period
                                bits["TEXTURE_PREMULTIPLIED"] = bits["TEXTURE_ENABLED"] & ((len(out) // 17) & 1)
                                out.append({
                                    "LIGHTING_ENABLED": lit, "FLAT_SHADING": flat, "PER_PIXEL_LIGHTING": ppl,
                                    "NUM_DIR_LIGHTS": nd, "NUM_POINT_LIGHTS": np_, "NUM_SPOT_LIGHTS": ns,
                                    "SPECULAR_ENABLED": spec, "SPECULAR_BLINN": blinn, "LOCAL_VIEWER": local,
                                    "VERTEX_COLOR_ENABLED": vc, "FOG_MODE": fog,
                                    "CLAMP_VERTEX_COLOR": clamp, "HALF_FLOAT_OUTPUT": half,
                                    **bits,
                                    **_term_pattern(len(out) % 13, lit, spec, nd, np_, ns),
                                })
    return out


#: The switches besides the light terms that a variant key spells out, by their public name.
EXTRA_SWITCHES = _EXTRA_SWITCHES
