"""Compile and link every shader permutation on the test context (llvmpipe in CI).

``shadelab.effects.all_variant_defines()`` is BasicEffect's covering list of
define combinations (3312 of them at the time of writing).  Linking all of
them through a :class:`ProgramCache` takes 17-30 s on llvmpipe with 2 cores
(up to ~48 s while another test run shares the cores), under the ~60 s budget,
so every one is compiled -- no sampling.  (llvmpipe JIT-compiles machine code
lazily at the first draw, so link time is mostly GLSL front end and NIR:
exactly the part that catches ``#if`` rot.)  Deduplicating the list by its
preprocessed source was tried and saves only ~12 % (2928 distinct sources), not
worth a hand-written preprocessor in the test.

On top of the covering list: every light count 0..MAX_LIGHTS_PER_TYPE of each
type (the list only has 0, 1, 3/2/2 and MAX), every HLSL port with each of its
define combinations, and the error a broken shader produces.
"""

from __future__ import annotations

import itertools
import re

import pytest

import shadelab as s
from shadelab.effects import MAX_LIGHTS_PER_TYPE, TargetFormat, all_variant_defines
from shadelab.errors import ShaderCompileError
from shadelab.gl.glsl import ProgramKey, assemble
from shadelab.gl.renderer import ProgramCache
from shadelab.hlsl_effects import AmbientEffect, DiffuseEffect, SpecularEffect

pytestmark = pytest.mark.gl


def _compile_all(ctx, keys, vertex=None, fragment=None):
    """Compile each key and return the failures.  Programs are released as we go."""
    cache = ProgramCache(ctx)
    failures = []
    for key in keys:
        try:
            cache.compile(key, vertex, fragment).release()
        except ShaderCompileError as exc:
            failures.append(str(exc)[:1500])
    assert cache.compiles == len(keys) - len(failures)
    return failures


# --------------------------------------------------------------------------
# the covering list itself
# --------------------------------------------------------------------------

def _basic_effect_states():
    """A few BasicEffect states spanning its switches (for the define names it emits)."""
    yield s.BasicEffect()
    e = s.BasicEffect(lighting_enabled=True, shading="phong", specular_model="phong", local_viewer=False,
                      vertex_color_enabled=True, fog_enabled=True, fog_mode="exp")
    e.directional_light0.specular_color = (1, 1, 1)
    e.point_lights = [s.PointLight()]
    e.spot_lights = [s.SpotLight()]
    yield e
    yield s.BasicEffect(lighting_enabled=True, shading="flat")


def test_covering_list_uses_every_define_the_effect_emits():
    variants = all_variant_defines()
    names = set(variants[0])
    assert all(set(v) == names for v in variants)
    for e in _basic_effect_states():
        for target in (TargetFormat("u1"), TargetFormat("f2", hdr=True), TargetFormat("f4", hdr=True)):
            assert set(e.defines(target)) == names, "a define the covering list does not know is never compiled"


def test_covering_list_is_distinct_and_spans_every_switch():
    variants = all_variant_defines()
    keys = {ProgramKey.make("basic_effect", v) for v in variants}
    assert len(keys) == len(variants) == 3312
    values = {name: {v[name] for v in variants} for name in variants[0]}
    for name in ("LIGHTING_ENABLED", "FLAT_SHADING", "PER_PIXEL_LIGHTING", "SPECULAR_ENABLED",
                 "SPECULAR_BLINN", "LOCAL_VIEWER", "CLAMP_VERTEX_COLOR", "HALF_FLOAT_OUTPUT"):
        assert values[name] == {0, 1}, name
    assert values["VERTEX_COLOR_ENABLED"] == {0, 1, 2}
    assert values["FOG_MODE"] == {0, 1, 2, 3}
    for name in ("NUM_DIR_LIGHTS", "NUM_POINT_LIGHTS", "NUM_SPOT_LIGHTS"):
        assert {0, 1, MAX_LIGHTS_PER_TYPE} <= values[name]


def test_every_define_is_read_by_the_shaders():
    # A switch no shader reads is #if rot: it multiplies the cache for nothing.
    text = assemble("basic_effect.vert").text + assemble("basic_effect.frag").text
    for name in all_variant_defines()[0]:
        assert re.search(rf"(#\s*(el)?if\b.*\b{name}\b|LIGHT_BIT\({name},)", text), f"{name} is never tested by an #if"
    for stem in ("ambient_effect", "diffuse_effect", "specular_effect"):
        text = assemble(f"{stem}.vert").text + assemble(f"{stem}.frag").text
        for name in AmbientEffect().defines():
            assert re.search(rf"#\s*(el)?if\b.*\b{name}\b", text), f"{stem}: {name} is never tested by an #if"


# --------------------------------------------------------------------------
# compile everything
# --------------------------------------------------------------------------

def test_every_basic_effect_variant_compiles(gl_context):
    keys = [ProgramKey.make("basic_effect", d) for d in all_variant_defines()]
    failures = _compile_all(gl_context.ctx, keys)
    assert not failures, f"{len(failures)} of {len(keys)} variants failed; first:\n" + "\n".join(failures[:3])


def test_every_light_count_compiles(gl_context):
    base = dict(all_variant_defines()[0], LIGHTING_ENABLED=1, SPECULAR_ENABLED=1, SPECULAR_BLINN=1, LOCAL_VIEWER=1)
    keys = []
    for kind, n, ppl in itertools.product(("NUM_DIR_LIGHTS", "NUM_POINT_LIGHTS", "NUM_SPOT_LIGHTS"),
                                          range(MAX_LIGHTS_PER_TYPE + 1), (0, 1)):
        keys.append(ProgramKey.make("basic_effect", {**base, kind: n, "PER_PIXEL_LIGHTING": ppl}))
    failures = _compile_all(gl_context.ctx, keys)
    assert not failures, "\n".join(failures[:3])


@pytest.mark.parametrize("cls", [AmbientEffect, DiffuseEffect, SpecularEffect])
def test_every_hlsl_port_variant_compiles(gl_context, cls):
    e = cls()
    keys = {e.prepare(TargetFormat(dtype, hdr)).key for dtype in ("u1", "f2", "f4") for hdr in (False, True)}
    keys |= {ProgramKey.make(cls.shader_name, {"CLAMP_VERTEX_COLOR": c, "HALF_FLOAT_OUTPUT": h})
             for c in (0, 1) for h in (0, 1)}
    assert len(keys) == 4
    failures = _compile_all(gl_context.ctx, sorted(keys, key=str))
    assert not failures, "\n".join(failures)


def test_hlsl_ports_declare_the_uniforms_their_effects_upload(gl_context):
    # Names match across the boundary: every uniform prepare() computes exists in the program
    # (the renderer silently skips names a program lacks, so a typo would go unnoticed).
    cache = ProgramCache(gl_context.ctx)
    for cls in (AmbientEffect, DiffuseEffect, SpecularEffect):
        p = cls().prepare(TargetFormat("f4"))
        prog = cache.get(p.key).program
        missing = [name for name in p.uniforms if name not in prog]
        assert not missing, f"{cls.__name__}: uniforms not in the program: {missing}"
        assert set(cls.property_names()) <= set(p.uniforms)        # each HLSL parameter is a uniform
    cache.release()


# --------------------------------------------------------------------------
# compile errors explain themselves
# --------------------------------------------------------------------------

KEY = ProgramKey.make("ambient_effect", {"CLAMP_VERTEX_COLOR": 1, "HALF_FLOAT_OUTPUT": 0})

BROKEN_FRAGMENT = """#version 330 core
// a fragment stage with a misspelt varying on line 7
#include "chunks/fog.glsl"
in vec4 v_color;
out vec4 f_color;
void main() {
    f_color = v_colour;
}
"""

BROKEN_VERTEX = """#version 330 core
in vec3 in_position;
out vec4 v_color;
void main() {
    v_color = vec4(1.0);
    gl_Position = vec4(in_position, 1.0)
}
"""


def test_fragment_compile_error_names_stage_key_and_line(gl_context):
    cache = ProgramCache(gl_context.ctx)
    with pytest.raises(ShaderCompileError) as info:
        cache.compile(KEY, fragment=BROKEN_FRAGMENT)
    msg = str(info.value)
    assert msg.startswith(f"fragment shader of {KEY} failed to compile")
    assert "ambient_effect[CLAMP_VERTEX_COLOR=1, HALF_FLOAT_OUTPUT=0]" in msg
    assert "v_colour" in msg
    # the line after an #include still maps back to the root file's own numbering
    assert "--> ambient_effect.frag:7" in msg
    assert re.search(r"^>>\s+7 \|\s+f_color = v_colour;$", msg, re.M)
    assert re.search(r"^\s+6 \| void main\(\) \{$", msg, re.M)      # context around it
    assert cache.compiles == 0


def test_compile_error_line_is_right_after_a_blank_line(gl_context):
    source = BROKEN_FRAGMENT.replace("out vec4 f_color;\n", "out vec4 f_color;\n\n")    # error now on line 8
    with pytest.raises(ShaderCompileError) as info:
        ProgramCache(gl_context.ctx).compile(KEY, fragment=source)
    assert "--> ambient_effect.frag:8" in str(info.value)
    assert re.search(r"^>>\s+8 \|\s+f_color = v_colour;$", str(info.value), re.M)


def test_vertex_compile_error_names_stage_key_and_line(gl_context):
    cache = ProgramCache(gl_context.ctx)
    with pytest.raises(ShaderCompileError) as info:
        cache.compile(KEY, vertex=BROKEN_VERTEX)
    msg = str(info.value)
    assert msg.startswith(f"vertex shader of {KEY} failed to compile")
    m = re.search(r"^--> ambient_effect\.vert:(\d+)$", msg, re.M)
    assert m and int(m.group(1)) in (6, 7)            # the missing ';' is reported on 6 or at the next token
    assert re.search(r"^>>\s+\d+ \|", msg, re.M)
    assert "gl_Position = vec4(in_position, 1.0)" in msg


def test_link_error_names_the_key(gl_context):
    vertex = ("#version 330 core\nin vec3 in_position;\nuniform float x;\n"
              "void main() { gl_Position = vec4(in_position, x); }\n")
    fragment = "#version 330 core\nuniform vec3 x;\nout vec4 f_color;\nvoid main() { f_color = vec4(x, 1.0); }\n"
    with pytest.raises(ShaderCompileError, match=rf"program {re.escape(str(KEY))} failed to link"):
        ProgramCache(gl_context.ctx).compile(KEY, vertex=vertex, fragment=fragment)


def test_missing_version_is_reported_before_the_driver(gl_context):
    with pytest.raises(ShaderCompileError, match=r"expected '#version' as the first directive"):
        ProgramCache(gl_context.ctx).compile(KEY, vertex="void main() {}\n")
