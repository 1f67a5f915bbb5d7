"""Notebooks: a Frame and a montage show themselves inline (``_repr_png_``), a Frame's repr is one
short line, and a montage saves directly.

IPython's PNG formatter calls ``obj._repr_png_()`` and shows the bytes; the tests decode those
bytes with Pillow and compare them with the frame's own pixels.
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

import shadelab as s
from shadelab.errors import InvalidArgumentError
from shadelab.montage import Montage

CAM = s.Camera(eye=(2.0, 1.5, 3.0))


def _frame(make_renderer, dtype="u1", samples=0, size=(40, 30)):
    r = make_renderer(size, dtype=dtype, samples=samples)
    e = s.BasicEffect(diffuse_color=(0.9, 0.4, 0.2))
    e.enable_default_lighting()
    return r.render(s.icosphere(2), e, camera=CAM, clear_color=(0.1, 0.2, 0.3, 0.5))


def _decode(png: bytes) -> np.ndarray:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return np.asarray(Image.open(io.BytesIO(png)))


@pytest.mark.gl
@pytest.mark.parametrize("dtype", ["u1", "f4"])
def test_a_frame_shows_itself_inline_as_its_8_bit_pixels(make_renderer, dtype):
    f = _frame(make_renderer, dtype)
    got = _decode(f._repr_png_())
    assert got.shape == (30, 40, 4)
    want = f.rgba if dtype == "u1" else np.floor(np.clip(f.rgba.astype(np.float64), 0, 1) * 255 + 0.5)
    assert np.array_equal(got, want.astype(np.uint8))
    assert got[0, 0, 3] == 128                                # the alpha channel is kept (0.5 -> 128)


@pytest.mark.gl
def test_a_frames_repr_is_one_short_line_not_a_pixel_dump(make_renderer):
    f = _frame(make_renderer, "f4", samples=4)
    text = repr(f)
    assert "\n" not in text and len(text) < 160
    assert text.startswith("Frame(40x30, dtype='f4', 4x MSAA, renderer=")
    assert f.renderer in text and "backend='egl'" in text
    assert "array" not in text and "[" not in text             # no pixel values
    g = make_renderer((8, 8)).render(s.cube(), s.BasicEffect(), camera=CAM, with_depth=True)
    assert repr(g).startswith("Frame(8x8, dtype='u1', depth, renderer=")


@pytest.mark.gl
def test_montage_returns_an_image_that_saves_and_shows_itself(make_renderer, tmp_path):
    a, b = _frame(make_renderer), _frame(make_renderer, size=(20, 16))
    m = s.montage([a, b.rgba])                                 # Frames and arrays alike
    assert isinstance(m, np.ndarray) and isinstance(m, Montage)
    assert m.shape == (30 + 8, 4 + 40 + 4 + 20 + 4, 4) and m.dtype == np.uint8
    assert np.array_equal(m[4:34, 4:44], a.rgba) and np.array_equal(m[4:20, 48:68], b.rgba)
    assert np.array_equal(m[20:34, 48:68], np.broadcast_to([24, 24, 24, 255], (14, 20, 4)))
    path = m.save(tmp_path / "sheet.png")
    assert np.array_equal(np.asarray(Image.open(path)), m)
    assert np.array_equal(_decode(m._repr_png_()), m)
    assert np.array_equal(np.asarray(m.image), m)
    assert repr(m) == "Montage(72x38, RGBA uint8)"
    # still the array it was: arithmetic gives a plain array, slices stay images
    assert type(m + 1) is np.ndarray and type(m == 0) is np.ndarray
    assert np.array_equal(m[4:34, 4:44]._repr_png_() and _decode(m[4:34, 4:44]._repr_png_()), a.rgba)


def test_montage_refuses_what_is_not_an_rgba_image():
    with pytest.raises(InvalidArgumentError, match="images: expected at least one image"):
        s.montage([])
    with pytest.raises(InvalidArgumentError,
                       match=r"images\[1\]: expected an \(H, W, 4\) image, got shape \(4, 4, 3\)"):
        s.montage([np.zeros((4, 4, 4)), np.zeros((4, 4, 3))])
