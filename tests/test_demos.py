"""Golden images of every demo (and of the colour cube on its own).

Baselines live in ``tests/baseline_images/test_demos/`` with a sidecar naming
the renderer that made them; on that renderer (llvmpipe) the compare is
exact.  Each was looked at by a person when added, and the colour cube is also
held to the independent float64 reference in ``tests/test_reference.py``.
"""

import pytest

import shadelab as sl
from shadelab.demos import list_demos, render_demo

SIZE = (96, 96)


@pytest.fixture(scope="module")
def demo_renderer(gl_context):
    r = sl.Renderer(SIZE, context=gl_context)
    yield r
    r.release()


@pytest.mark.parametrize("name", sorted(list_demos()))
def test_demo_matches_its_golden_image(name, demo_renderer, image_regression, gl_context):
    img = render_demo(name, demo_renderer)
    assert img.shape[0] in (SIZE[1], SIZE[1] + 8)  # one frame, or a montage of panels
    image_regression.check(img, f"demo_{name}", renderer=gl_context.info)


def test_colour_cube_golden(demo_renderer, image_regression, gl_context):
    frame = demo_renderer.render(sl.color_cube(), sl.BasicEffect(vertex_color_enabled=True),
                                 camera=sl.Camera(eye=(3.0, 2.5, 4.0)), clear_color=(0, 0, 0, 1))
    image_regression.check(frame, "color_cube")


def test_every_demo_module_is_a_runnable_script():
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "demos"
    for name in list_demos():
        tree = ast.parse((root / f"{name}.py").read_text())
        assert any(isinstance(n, ast.If) and "__main__" in ast.unparse(n.test) for n in tree.body), name
        assert any(isinstance(n, ast.FunctionDef) and n.name == "render" for n in tree.body), name
