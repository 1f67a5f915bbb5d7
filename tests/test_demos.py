"""Golden images of every demo (and of the colour cube on its own).

Baselines live in ``tests/baseline_images/test_demos/`` with a sidecar naming
the renderer that made them; on that renderer (llvmpipe) the compare is
exact.  Each was looked at by a person when added, and every frame of every
demo is also held to the independent float64 reference here (interior pixels
within 1 LSB, edges through the 3x3 neighbourhood compare at 2/255).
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


class _Recorder:
    """A Renderer stand-in that renders and records every call (draws, camera, clear colour, frame)."""

    def __init__(self, renderer):
        self.renderer, self.calls = renderer, []

    def __getattr__(self, name):
        return getattr(self.renderer, name)

    def render(self, mesh, effect=None, **kw):
        frame = self.renderer.render(mesh, effect, **kw)
        self.calls.append((mesh if effect is None else [(mesh, effect)], kw, frame))
        return frame


def _held_to_reference(rgba, ref, label):
    """A demo frame against its float64 reference, as ``shadelab verify`` holds it.

    Interior pixels within 1 LSB, the rest through the 3x3 neighbourhood compare at 2/255; shadow
    knife edges (``ref.shadow_knife``: a shadow-map comparison within float32 rounding, either answer
    right) are left out of both, as verify leaves them out.
    """
    import numpy as np

    from shadelab.reference import interior_mask, to_uint8
    from shadelab.testing.compare import neighborhood_compare

    want = to_uint8(ref.rgba)
    knife = ref.shadow_knife if ref.shadow_knife is not None else np.zeros(ref.coverage.shape, dtype=bool)
    inner = interior_mask(ref.fragment_ids()) & ref.coverage & ~knife   # (few on dense meshes at this size)
    assert np.abs(rgba.astype(int) - want.astype(int))[inner].max(initial=0) <= 1, label
    assert neighborhood_compare(rgba, want, threshold=2 / 255, mask=~knife).passed, label
    assert ref.coverage.any() and not np.array_equal(want, np.broadcast_to(want[0, 0], want.shape))


def _reference_frames(renderer, name):
    """Each frame demo ``name`` renders and its reference, re-rendered from the same draws, camera and clear colour."""
    from shadelab.reference import render_reference

    rec = _Recorder(renderer)
    render_demo(name, rec)
    assert rec.calls
    for pairs, kw, frame in rec.calls:
        yield frame, render_reference(pairs, size=renderer.target.size, camera=kw.get("camera"),
                                      lights=kw.get("lights"), clear_color=kw.get("clear_color", (0, 0, 0, 0)),
                                      dtype=renderer.target.dtype)


@pytest.mark.parametrize("name", sorted(list_demos()))
def test_every_frame_of_every_demo_matches_the_float64_reference(name, demo_renderer):
    # the golden images are also checked by the independent reference: every frame a demo
    # renders, re-rendered by shadelab.reference from the same draws, camera and clear colour
    for i, (frame, ref) in enumerate(_reference_frames(demo_renderer, name)):
        _held_to_reference(frame.rgba, ref, f"{name} frame {i}")


def test_the_reference_check_leaves_out_shadow_knife_edges(gl_context):
    # At 144 x 144 the shadows demo's acne panel (bias 0) has interior pixels where the GPU's float32
    # lookup lands on the other side of a depth comparison within rounding of equality: shadow knife
    # edges, where either answer is right.  _held_to_reference must leave them out (as verify does; at
    # 96 x 96 the demo's own check passed without it by luck) and still hold every other pixel.
    import numpy as np

    from shadelab.reference import interior_mask, to_uint8

    r = sl.Renderer((144, 144), context=gl_context)
    try:
        frames = list(_reference_frames(r, "shadows"))
        frame, ref = frames[2]
        off = np.abs(frame.rgba.astype(int) - to_uint8(ref.rgba).astype(int)).max(axis=2) > 1
        off &= interior_mask(ref.fragment_ids()) & ref.coverage
        assert off.any()                                 # the GPU answers otherwise on interior pixels ...
        assert not (off & ~ref.shadow_knife).any()       # ... only where a comparison is a knife edge
        for i, (frame, ref) in enumerate(frames):
            _held_to_reference(frame.rgba, ref, f"shadows at 144x144, frame {i}")
    finally:
        r.release()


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


def test_the_assets_demo_without_trimesh_says_which_extra_it_needs(monkeypatch, capsys, tmp_path):
    import sys

    from shadelab.cli import main

    monkeypatch.setitem(sys.modules, "trimesh", None)     # import trimesh now raises ImportError
    assert main(["render", "assets", "-o", str(tmp_path / "a.png"), "--size", "16x16"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "shadelab: error: demo assets: reading glTF / OBJ / STL files needs trimesh: " \
                  "pip install 'shadelab[mesh]'", err
