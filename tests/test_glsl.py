"""Shader source assembly, without a GL context."""

import pytest

from shadelab.errors import ShaderCompileError
from shadelab.gl.glsl import ProgramKey, assemble, define_header, format_compile_error
from shadelab.gl.resources import read_shader_file, shader_exists


def _loader(files):
    def load(name):
        if name not in files:
            raise FileNotFoundError(name)
        return files[name]

    return load


def test_define_header_sorted_and_bools_as_ints():
    assert define_header({"NUM_POINT_LIGHTS": 2, "FOG_MODE": 0, "LIGHTING_ENABLED": True}) == (
        "#define FOG_MODE 0\n#define LIGHTING_ENABLED 1\n#define NUM_POINT_LIGHTS 2\n"
    )


@pytest.mark.parametrize("name", ["lower", "1ABC", "A-B", ""])
def test_define_header_rejects_bad_names(name):
    with pytest.raises(ValueError, match="SCREAMING_SNAKE_CASE"):
        define_header({name: 1})


def test_define_value_rejects_code_injection():
    with pytest.raises(ValueError, match="expected bool, int or a token"):
        define_header({"X": "1\n#define Y 2"})


def test_header_after_version_and_line_directive():
    src = "// comment\n#version 330 core\nvoid main() {}\n"
    out = assemble("a.vert", {"FOO": 1}, source=src, loader=_loader({}))
    lines = out.text.splitlines()
    assert lines[0] == "// comment"
    assert lines[1] == "#version 330 core"
    assert lines[2] == "#define FOO 1"
    # the next line of the body is line 3 of the file, source string 0
    assert lines[3] == "#line 3 0"
    assert lines[4] == "void main() {}"


def test_version_must_come_first():
    with pytest.raises(ShaderCompileError,
                       match=r"a.frag: expected '#version' as the first directive, found '#define X 1'"):
        assemble("a.frag", source="#define X 1\n#version 330\n", loader=_loader({}))
    with pytest.raises(ShaderCompileError, match="found 'nothing'"):
        assemble("b.frag", source="/* only a comment */\n", loader=_loader({}))


def test_block_comment_before_version_is_skipped():
    out = assemble("a.vert", source="/* multi\n line */\n#version 330 core\n", loader=_loader({}))
    assert "#version 330 core" in out.text


def test_includes_resolve_recursively_once_with_line_numbers():
    files = {
        "chunks/a.glsl": 'float a;\n#include "chunks/b.glsl"\nfloat a2;\n',
        "chunks/b.glsl": "float b;\n",
    }
    src = '#version 330 core\n#include "chunks/a.glsl"\n#include "chunks/b.glsl"\nvoid main(){}\n'
    out = assemble("root.frag", source=src, loader=_loader(files))
    text = out.text
    assert text.count("float b;") == 1  # de-duplicated
    assert out.files == ["root.frag", "chunks/a.glsl", "chunks/b.glsl"]
    lines = text.splitlines()
    i = lines.index("float a;")
    assert lines[i - 1] == "#line 1 1"
    j = lines.index("float b;")
    assert lines[j - 1] == "#line 1 2"
    # after b.glsl, back in a.glsl at its line 3
    assert lines[j + 1] == "#line 3 1"
    assert lines[j + 2] == "float a2;"
    # after a.glsl, back in the root at line 3 (the duplicate include is commented out)
    k = lines.index("float a2;")
    assert lines[k + 1] == "#line 3 0"
    assert "already included" in lines[k + 2]


def test_circular_include_is_an_error():
    files = {"x.glsl": '#include "y.glsl"\n', "y.glsl": '#include "x.glsl"\n'}
    with pytest.raises(ShaderCompileError, match="circular #include of 'x.glsl'"):
        assemble("r.vert", source='#version 330\n#include "x.glsl"\n', loader=_loader(files))


def test_include_depth_guard():
    files = {f"f{i}.glsl": f'#include "f{i + 1}.glsl"\n' for i in range(20)}
    with pytest.raises(ShaderCompileError, match="nesting deeper than max_depth=4"):
        assemble("r.vert", source='#version 330\n#include "f0.glsl"\n', loader=_loader(files), max_depth=4)


def test_missing_include_names_file_and_line():
    with pytest.raises(ShaderCompileError, match=r"r.vert:2: cannot #include 'nope.glsl'"):
        assemble("r.vert", source='#version 330\n#include "nope.glsl"\n', loader=_loader({}))


def test_program_key_is_frozen_sorted_and_hashable():
    k1 = ProgramKey.make("basic_effect", {"B": 1, "A": True})
    k2 = ProgramKey.make("basic_effect", {"A": 1, "B": 1})
    assert k1 == k2 and hash(k1) == hash(k2)
    assert k1.defines == (("A", "1"), ("B", "1"))
    with pytest.raises(AttributeError):
        k1.effect = "x"  # type: ignore[misc]
    assert str(k1) == "basic_effect[A=1, B=1]"


def test_compile_error_message_shows_the_failing_line():
    files = {"chunks/c.glsl": "float ok;\nfloat broken = ;\nfloat after;\n"}
    out = assemble("r.frag", source='#version 330\n#include "chunks/c.glsl"\n', loader=_loader(files))
    log = "0:2(16): error: syntax error, unexpected ';'"  # Mesa's format, string 0 = root... use string 1
    log = log.replace("0:2", "1:2")
    msg = format_compile_error("fragment", ProgramKey.make("r", {}), log, out)
    assert "fragment shader of r[] failed to compile" in msg
    assert "--> chunks/c.glsl:2" in msg
    assert ">>    2 | float broken = ;" in msg
    assert "     1 | float ok;" in msg


def test_shipped_shaders_are_found_and_assemble():
    for name in ("basic_effect.vert", "basic_effect.frag", "chunks/lighting.glsl", "chunks/structures.glsl",
                 "chunks/fog.glsl"):
        assert shader_exists(name)
        assert read_shader_file(name)
    out = assemble("basic_effect.frag", {"LIGHTING_ENABLED": 1, "PER_PIXEL_LIGHTING": 1, "NUM_DIR_LIGHTS": 1})
    assert "#include" not in out.text.replace('// #include', '')
    assert "float guarded_pow" in out.text


def test_accessor_refuses_paths_outside_shaders():
    assert not shader_exists("../pyproject.toml")
    with pytest.raises(FileNotFoundError, match="only paths inside"):
        read_shader_file("../pyproject.toml")
    with pytest.raises(FileNotFoundError, match="not found"):
        read_shader_file("nope.vert")
