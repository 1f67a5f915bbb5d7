"""Tests for :class:`shadelab.color.Color` (no GL needed).

Expected values are written out by hand (or taken from an independent table,
Pillow's ``ImageColor``), never computed with the code under test.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from shadelab.color import Color
from shadelab.errors import InvalidArgumentError, ShadelabError

# XNA 4.0's 140 web colours (Transparent comes on top of these).
XNA_NAMES = """
AliceBlue AntiqueWhite Aqua Aquamarine Azure Beige Bisque Black BlanchedAlmond
Blue BlueViolet Brown BurlyWood CadetBlue Chartreuse Chocolate Coral
CornflowerBlue Cornsilk Crimson Cyan DarkBlue DarkCyan DarkGoldenrod DarkGray
DarkGreen DarkKhaki DarkMagenta DarkOliveGreen DarkOrange DarkOrchid DarkRed
DarkSalmon DarkSeaGreen DarkSlateBlue DarkSlateGray DarkTurquoise DarkViolet
DeepPink DeepSkyBlue DimGray DodgerBlue Firebrick FloralWhite ForestGreen
Fuchsia Gainsboro GhostWhite Gold Goldenrod Gray Green GreenYellow Honeydew
HotPink IndianRed Indigo Ivory Khaki Lavender LavenderBlush LawnGreen
LemonChiffon LightBlue LightCoral LightCyan LightGoldenrodYellow LightGreen
LightGray LightPink LightSalmon LightSeaGreen LightSkyBlue LightSlateGray
LightSteelBlue LightYellow Lime LimeGreen Linen Magenta Maroon MediumAquamarine
MediumBlue MediumOrchid MediumPurple MediumSeaGreen MediumSlateBlue
MediumSpringGreen MediumTurquoise MediumVioletRed MidnightBlue MintCream
MistyRose Moccasin NavajoWhite Navy OldLace Olive OliveDrab Orange OrangeRed
Orchid PaleGoldenrod PaleGreen PaleTurquoise PaleVioletRed PapayaWhip PeachPuff
Peru Pink Plum PowderBlue Purple Red RosyBrown RoyalBlue SaddleBrown Salmon
SandyBrown SeaGreen SeaShell Sienna Silver SkyBlue SlateBlue SlateGray Snow
SpringGreen SteelBlue Tan Teal Thistle Tomato Turquoise Violet Wheat White
WhiteSmoke Yellow YellowGreen
""".split()

# Hand-written byte values (XNA / .NET System.Drawing).
KNOWN_BYTES = {
    "Transparent": (0, 0, 0, 0),
    "CornflowerBlue": (100, 149, 237, 255),
    "Green": (0, 128, 0, 255),
    "Lime": (0, 255, 0, 255),
    "Gray": (128, 128, 128, 255),
    "DarkGray": (169, 169, 169, 255),
    "LightGray": (211, 211, 211, 255),
    "Red": (255, 0, 0, 255),
    "Blue": (0, 0, 255, 255),
    "White": (255, 255, 255, 255),
    "Black": (0, 0, 0, 255),
    "Aqua": (0, 255, 255, 255),
    "Cyan": (0, 255, 255, 255),
    "Fuchsia": (255, 0, 255, 255),
    "Magenta": (255, 0, 255, 255),
    "Maroon": (128, 0, 0, 255),
    "Navy": (0, 0, 128, 255),
    "Olive": (128, 128, 0, 255),
    "Teal": (0, 128, 128, 255),
    "Purple": (128, 0, 128, 255),
    "Silver": (192, 192, 192, 255),
    "DarkSeaGreen": (143, 188, 139, 255),  # XNA/.NET value; CSS says 143,188,143
    "LightGoldenrodYellow": (250, 250, 210, 255),
    "MediumPurple": (147, 112, 219, 255),
    "YellowGreen": (154, 205, 50, 255),
    "SeaShell": (255, 245, 238, 255),
}


# --------------------------------------------------------------------------- #
# Construction and basic behaviour
# --------------------------------------------------------------------------- #
def test_fields_and_default_alpha() -> None:
    c = Color(0.25, 0.5, 0.75)
    assert (c.r, c.g, c.b, c.a) == (0.25, 0.5, 0.75, 1.0)
    assert all(type(x) is float for x in (c.r, c.g, c.b, c.a))


def test_components_are_python_floats_even_from_ints_and_numpy() -> None:
    c = Color(1, np.float32(0.5), np.float64(0.25), np.int64(0))
    assert (c.r, c.g, c.b, c.a) == (1.0, 0.5, 0.25, 0.0)
    assert all(type(x) is float for x in c)


def test_hdr_and_negative_values_allowed() -> None:
    c = Color(4.0, -0.5, 1e6, 2.0)
    assert tuple(c) == (4.0, -0.5, 1e6, 2.0)


def test_immutable_and_hashable() -> None:
    c = Color(0.1, 0.2, 0.3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.r = 0.5  # type: ignore[misc]
    assert Color(0.1, 0.2, 0.3) == c
    assert hash(Color(0.1, 0.2, 0.3)) == hash(c)
    assert len({c, Color(0.1, 0.2, 0.3), Color(0.1, 0.2, 0.4)}) == 2
    assert c != (0.1, 0.2, 0.3, 1.0)


def test_sequence_protocol() -> None:
    c = Color(0.1, 0.2, 0.3, 0.4)
    assert len(c) == 4
    assert list(c) == [0.1, 0.2, 0.3, 0.4]
    assert (c[0], c[1], c[2], c[3], c[-1]) == (0.1, 0.2, 0.3, 0.4, 0.4)
    assert c[:3] == (0.1, 0.2, 0.3)
    r, g, b, a = c
    assert (r, g, b, a) == (0.1, 0.2, 0.3, 0.4)
    with pytest.raises(IndexError):
        c[4]


def test_repr_round_trips() -> None:
    c = Color(0.1, 0.2, 1 / 3, 0.5)
    assert repr(c) == "Color(r=0.1, g=0.2, b=0.3333333333333333, a=0.5)"
    assert eval(repr(c), {"Color": Color}) == c


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((float("nan"), 0.0, 0.0), r"^r: expected a finite real number, got nan"),
        ((0.0, float("inf"), 0.0), r"^g: expected a finite real number, got inf"),
        ((0.0, 0.0, -math.inf), r"^b: expected a finite real number, got -inf"),
        ((0.0, 0.0, 0.0, np.float32("nan")), r"^a: expected a finite real number, got nan"),
        (("1", 0.0, 0.0), r"^r: expected a finite real number, got str '1'"),
        ((True, 0.0, 0.0), r"^r: expected a finite real number, got bool True"),
        ((0.0, None, 0.0), r"^g: expected a finite real number, got NoneType None"),
        ((0.0, 0.0, 1j), r"^b: expected a finite real number, got complex 1j"),
    ],
)
def test_constructor_rejects_bad_components(args: tuple, match: str) -> None:
    with pytest.raises(InvalidArgumentError, match=match):
        Color(*args)


def test_errors_are_value_errors_and_shadelab_errors() -> None:
    with pytest.raises(ValueError):
        Color(float("nan"), 0, 0)
    with pytest.raises(ShadelabError):
        Color.from_any("nope")


# --------------------------------------------------------------------------- #
# Bytes
# --------------------------------------------------------------------------- #
def test_exact_uint8_round_trip_every_value_every_channel() -> None:
    for v in range(256):
        for quad in ((v, 0, 0, 255), (0, v, 0, 255), (0, 0, v, 255), (0, 0, 0, v), (v, v, v, v)):
            assert Color.from_bytes(*quad).to_bytes() == quad
            assert Color.from_bytes(quad).to_bytes() == quad


def test_from_bytes_value_is_byte_over_255() -> None:
    c = Color.from_bytes(100, 149, 237)
    assert c == Color(100 / 255, 149 / 255, 237 / 255, 1.0)
    assert c.a == 1.0
    assert Color.from_bytes(0, 0, 0, 0) == Color(0.0, 0.0, 0.0, 0.0)
    assert Color.from_bytes(255, 255, 255, 255) == Color(1.0, 1.0, 1.0, 1.0)


def test_from_bytes_sequence_forms() -> None:
    expected = Color(10 / 255, 20 / 255, 30 / 255, 1.0)
    assert Color.from_bytes((10, 20, 30)) == expected
    assert Color.from_bytes([10, 20, 30, 255]) == expected
    assert Color.from_bytes(np.array([10, 20, 30], dtype=np.uint8)) == expected
    assert Color.from_bytes(bytes([10, 20, 30, 255])) == expected
    assert Color.from_bytes(np.uint8(10), np.uint8(20), np.uint8(30)) == expected


def test_to_bytes_clamps_and_rounds_half_up() -> None:
    assert Color(-1.0, 2.0, 0.5, 10.0).to_bytes() == (0, 255, 128, 255)
    # 0.5/255 rounds up to 1; just below it rounds down to 0.
    assert Color(0.5 / 255, 0.4999 / 255, 1.5 / 255, 254.5 / 255).to_bytes() == (1, 0, 2, 255)
    assert Color(0.2, 0.4, 0.6, 0.8).to_bytes() == (51, 102, 153, 204)
    assert all(type(x) is int for x in Color(0.2, 0.4, 0.6).to_bytes())


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: Color.from_bytes(256, 0, 0), r"^r: expected an int in 0\.\.255, got 256$"),
        (lambda: Color.from_bytes(0, -1, 0), r"^g: expected an int in 0\.\.255, got -1$"),
        (lambda: Color.from_bytes(0, 0, 0.5), r"^b: expected an int in 0\.\.255, got float 0\.5$"),
        (lambda: Color.from_bytes(0, 0, 0, 300), r"^a: expected an int in 0\.\.255, got 300$"),
        (lambda: Color.from_bytes(0, 0, True), r"^b: expected an int in 0\.\.255, got bool True$"),
        (
            lambda: Color.from_bytes((1, 2)),
            r"^bytes: expected 3 or 4 components, got tuple of length 2$",
        ),
        (
            lambda: Color.from_bytes([1, 2, 3, 4, 5]),
            r"^bytes: expected 3 or 4 components, got list of length 5$",
        ),
        (
            lambda: Color.from_bytes(np.zeros((2, 3), dtype=np.uint8)),
            r"^bytes: expected 3 or 4 components, got shape \(2, 3\)$",
        ),
        (
            lambda: Color.from_bytes((1, 2, 999)),
            r"^bytes\[2\]: expected an int in 0\.\.255, got 999$",
        ),
        (
            lambda: Color.from_bytes((0.0, 0.5, 1.0)),
            r"^bytes\[0\]: expected an int in 0\.\.255, got float 0\.0$",
        ),
        (lambda: Color.from_bytes(1, 2), r"^from_bytes: expected \(r, g, b\[, a\]\) ints"),
        (lambda: Color.from_bytes(7), r"^from_bytes: expected .*got only r=int 7$"),
        (lambda: Color.from_bytes("abc"), r"^r: expected an int or a sequence of 3 or 4 ints"),
    ],
)
def test_from_bytes_rejects(call, match: str) -> None:
    with pytest.raises(InvalidArgumentError, match=match):
        call()


# --------------------------------------------------------------------------- #
# Packed value (XNA PackedValue: R in the low byte, A in the high byte)
# --------------------------------------------------------------------------- #
def test_from_packed_byte_order() -> None:
    assert Color.from_packed(0xFF0000FF).to_bytes() == (255, 0, 0, 255)  # opaque red
    assert Color.from_packed(0xFF00FF00).to_bytes() == (0, 255, 0, 255)  # opaque lime
    assert Color.from_packed(0xFFFF0000).to_bytes() == (0, 0, 255, 255)  # opaque blue
    assert Color.from_packed(0x000000FF).to_bytes() == (255, 0, 0, 0)
    assert Color.from_packed(0x80000000).to_bytes() == (0, 0, 0, 128)
    assert Color.from_packed(0x04030201).to_bytes() == (1, 2, 3, 4)
    assert Color.from_packed(0) == Color(0.0, 0.0, 0.0, 0.0)
    assert Color.from_packed(0xFF0000FF) == Color(1.0, 0.0, 0.0, 1.0)
    assert Color.from_packed(np.uint32(0xFFED9564)) == Color(100 / 255, 149 / 255, 237 / 255)


def test_packed_value_property() -> None:
    assert Color(1.0, 0.0, 0.0).packed_value == 0xFF0000FF
    assert Color(0.0, 0.0, 1.0, 0.0).packed_value == 0x00FF0000
    assert Color.from_bytes(1, 2, 3, 4).packed_value == 0x04030201
    # XNA's CornflowerBlue.PackedValue
    assert Color.CornflowerBlue.packed_value == 0xFFED9564
    assert Color.Transparent.packed_value == 0
    assert Color.White.packed_value == 0xFFFFFFFF
    assert type(Color.White.packed_value) is int


def test_packed_round_trip_samples() -> None:
    for v in (0, 1, 0xFF, 0x100, 0x12345678, 0xDEADBEEF, 0x7FFFFFFF, 0xFFFFFFFF):
        assert Color.from_packed(v).packed_value == v


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (-1, r"^packed: expected a packed uint32 in 0\.\.0xFFFFFFFF, got -1$"),
        (2**32, r"^packed: expected a packed uint32 in 0\.\.0xFFFFFFFF, got 0x100000000$"),
        (1.0, r"^packed: expected an int in 0\.\.0xFFFFFFFF, got float 1\.0$"),
        ("0xff", r"^packed: expected an int in 0\.\.0xFFFFFFFF, got str '0xff'$"),
        (True, r"^packed: expected an int in 0\.\.0xFFFFFFFF, got bool True$"),
    ],
)
def test_from_packed_rejects(value: object, match: str) -> None:
    with pytest.raises(InvalidArgumentError, match=match):
        Color.from_packed(value)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- #
# Hex
# --------------------------------------------------------------------------- #
def test_from_hex() -> None:
    assert Color.from_hex("#6495ED").to_bytes() == (100, 149, 237, 255)
    assert Color.from_hex("6495ed").to_bytes() == (100, 149, 237, 255)
    assert Color.from_hex("#ff000080").to_bytes() == (255, 0, 0, 128)
    assert Color.from_hex("FF000080").to_bytes() == (255, 0, 0, 128)
    assert Color.from_hex("  #01020304 ").to_bytes() == (1, 2, 3, 4)
    assert Color.from_hex("#00000000") == Color(0.0, 0.0, 0.0, 0.0)
    assert Color.from_hex("#6495ed") == Color(100 / 255, 149 / 255, 237 / 255, 1.0)


def test_to_hex() -> None:
    assert Color.from_bytes(100, 149, 237).to_hex() == "#6495edff"
    assert Color.from_bytes(100, 149, 237).to_hex(alpha=False) == "#6495ed"
    assert Color(1.0, 0.0, 0.0, 0.5).to_hex() == "#ff000080"
    assert Color(2.0, -1.0, 0.0).to_hex() == "#ff0000ff"


@pytest.mark.parametrize(
    "text",
    [
        "#12345", "#1234567", "#123456789", "#gg0000", "#", "",
        "0x123456", "#+12345", "#12 345", "#1_2345",
    ],
)
def test_from_hex_rejects(text: str) -> None:
    with pytest.raises(
        InvalidArgumentError,
        match=r"^text: expected a '#rrggbb' or '#rrggbbaa' hex string, got ",
    ):
        Color.from_hex(text)


def test_from_hex_rejects_non_string() -> None:
    with pytest.raises(InvalidArgumentError, match=r"^text: expected .* hex string, got int 255$"):
        Color.from_hex(255)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- #
# Named colours
# --------------------------------------------------------------------------- #
def test_named_colour_count_and_names() -> None:
    names = Color.names()
    assert len(names) == 141
    assert len(set(names)) == 141
    assert set(names) == set(XNA_NAMES) | {"Transparent"}
    assert len(XNA_NAMES) == 140
    assert isinstance(names, tuple)
    assert names[0] == "Transparent"
    assert list(names[1:]) == sorted(XNA_NAMES)


@pytest.mark.parametrize(("name", "expected"), sorted(KNOWN_BYTES.items()))
def test_named_colour_values(name: str, expected: tuple[int, int, int, int]) -> None:
    assert getattr(Color, name).to_bytes() == expected
    r, g, b, a = expected
    assert getattr(Color, name) == Color(r / 255, g / 255, b / 255, a / 255)


def test_cornflower_blue_exact() -> None:
    assert Color.CornflowerBlue == Color(100 / 255, 149 / 255, 237 / 255)
    assert Color.CornflowerBlue.r == 100 / 255
    assert Color.CornflowerBlue.a == 1.0


def test_green_is_not_lime() -> None:
    assert Color.Green == Color(0.0, 128 / 255, 0.0)
    assert Color.Lime == Color(0.0, 1.0, 0.0)
    assert Color.Green != Color.Lime
    assert Color.Gray == Color(128 / 255, 128 / 255, 128 / 255)


def test_transparent_is_all_zero() -> None:
    assert Color.Transparent == Color(0.0, 0.0, 0.0, 0.0)
    assert Color.transparent is Color.Transparent


def test_snake_case_and_camel_case_attributes() -> None:
    assert Color.cornflower_blue is Color.CornflowerBlue
    assert Color.light_goldenrod_yellow is Color.LightGoldenrodYellow
    assert Color.sea_shell is Color.SeaShell
    assert Color.firebrick is Color.Firebrick
    assert Color.red is Color.Red
    assert Color.white_smoke is Color.WhiteSmoke


def test_every_name_reachable_both_ways() -> None:
    for name in XNA_NAMES:
        snake = "".join("_" + ch.lower() if ch.isupper() else ch for ch in name).lstrip("_")
        camel = getattr(Color, name)
        assert isinstance(camel, Color)
        assert getattr(Color, snake) is camel
        assert Color.named(name) is camel
        assert Color.named(snake) is camel
        assert Color.named(name.upper()) is camel
        assert Color.from_any(name.lower()) is camel
        assert camel.a == 1.0


@pytest.mark.parametrize(
    "spelling",
    ["CornflowerBlue", "cornflower_blue", "cornflowerblue", "CORNFLOWERBLUE", "Cornflower Blue",
     "cornflower-blue", " CornflowerBlue "],
)
def test_named_lookup_spellings(spelling: str) -> None:
    assert Color.named(spelling).to_bytes() == (100, 149, 237, 255)
    assert Color.from_any(spelling).to_bytes() == (100, 149, 237, 255)


def test_named_unknown_suggests() -> None:
    with pytest.raises(
        InvalidArgumentError,
        match=r"^name: expected a colour name, got unknown name 'CornflowerBlu'; "
        r"did you mean 'CornflowerBlue'",
    ):
        Color.named("CornflowerBlu")
    with pytest.raises(InvalidArgumentError, match=r"^name: .*'qqqqqqqq'; see Color\.names\(\)$"):
        Color.named("qqqqqqqq")
    with pytest.raises(InvalidArgumentError, match=r"^name: expected a colour name, got int 3$"):
        Color.named(3)  # type: ignore[arg-type]


def test_named_colours_match_independent_table() -> None:
    """Cross-check all 140 against Pillow's CSS table (an independent source)."""
    image_color = pytest.importorskip("PIL.ImageColor")
    for name in XNA_NAMES:
        expected = image_color.getrgb(name.lower())
        if name == "DarkSeaGreen":
            # XNA/.NET (143, 188, 139) differs from CSS (143, 188, 143).
            assert expected == (143, 188, 143)
            expected = (143, 188, 139)
        assert getattr(Color, name).to_bytes() == (*expected, 255), name


# --------------------------------------------------------------------------- #
# from_any
# --------------------------------------------------------------------------- #
def test_from_any_accepts_every_form() -> None:
    red = Color(1.0, 0.0, 0.0, 1.0)
    c = Color(0.1, 0.2, 0.3, 0.4)
    assert Color.from_any(c) is c
    assert Color.from_any((1.0, 0.0, 0.0)) == red
    assert Color.from_any([1, 0, 0, 1]) == red
    assert Color.from_any((0.1, 0.2, 0.3, 0.4)) == c
    assert Color.from_any(np.array([1.0, 0.0, 0.0])) == red
    assert Color.from_any(np.array([0.1, 0.2, 0.3, 0.4], dtype=np.float64)) == c
    # integer-typed input is bytes 0..255, whatever the integer dtype (docs/CONVENTIONS.md)
    assert Color.from_any(np.array([255, 0, 0], dtype=np.int64)) == red
    assert Color.from_any(np.array([0.5, 0.25, 0.0], dtype=np.float32)) == Color(0.5, 0.25, 0.0)
    assert Color.from_any("#ff0000") == red
    assert Color.from_any("ff0000ff") == red
    assert Color.from_any("#ff000080").to_bytes() == (255, 0, 0, 128)
    assert Color.from_any("Red") == red
    assert Color.from_any("red") == red
    assert Color.from_any(0xFF0000FF) == red
    assert Color.from_any(np.uint32(0xFF0000FF)) == red
    # HDR floats pass through unchanged
    assert Color.from_any((4.0, 0.0, -1.0)) == Color(4.0, 0.0, -1.0)


def test_from_any_uint8_array_and_bytes_are_bytes() -> None:
    pixel = np.array([100, 149, 237, 255], dtype=np.uint8)  # e.g. an RGBA8 readback pixel
    assert Color.from_any(pixel) == Color(100 / 255, 149 / 255, 237 / 255, 1.0)
    assert Color.from_any(np.array([255, 0, 0], dtype=np.uint8)) == Color(1.0, 0.0, 0.0)
    assert Color.from_any(bytes([255, 0, 0, 128])).to_bytes() == (255, 0, 0, 128)


def test_from_any_result_is_python_floats() -> None:
    c = Color.from_any(np.array([0.5, 0.25, 0.0], dtype=np.float32))
    assert all(type(x) is float for x in c)


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (np.zeros(5), r"^color: expected 3 or 4 components, got shape \(5,\)$"),
        (np.zeros((2, 4)), r"^color: expected 3 or 4 components, got shape \(2, 4\)$"),
        (np.zeros((1, 4)), r"^color: expected 3 or 4 components, got shape \(1, 4\)$"),
        (np.zeros(()), r"^color: expected 3 or 4 components, got shape \(\)$"),
        ((1.0, 0.0), r"^color: expected 3 or 4 components, got tuple of length 2$"),
        ([0, 0, 0, 0, 0], r"^color: expected 3 or 4 components, got list of length 5$"),
        ([[1.0, 0.0, 0.0]], r"^color: expected 3 or 4 components, got list of length 1$"),
        ((1.0, float("nan"), 0.0), r"^color\[1\]: expected a finite real number, got nan$"),
        ((1.0, 0.0, 0.0, math.inf), r"^color\[3\]: expected a finite real number, got inf$"),
        ((1.0, "0", 0.0), r"^color\[1\]: expected a finite real number, got str '0'$"),
        ((1.0, None, 0.0), r"^color\[1\]: expected a finite real number, got NoneType None$"),
        (np.array([0.0, np.nan, 0.0]), r"^color\[1\]: expected a finite real number, got nan$"),
        (
            np.array([0, 1, 0], dtype=bool),
            r"^color: expected a real \(int or float\) array, got dtype bool$",
        ),
        (
            np.array([1j, 0, 0]),
            r"^color: expected a real \(int or float\) array, got dtype complex128$",
        ),
        (bytes([1, 2]), r"^color: expected 3 or 4 bytes, got 2 bytes$"),
        ("#12345", r"^color: expected a '#rrggbb' or '#rrggbbaa' hex string, got '#12345'$"),
        ("#zzzzzz", r"^color: expected a '#rrggbb' or '#rrggbbaa' hex string, got '#zzzzzz'$"),
        (
            "cornflowerblu",
            r"^color: expected a '#rrggbb' / '#rrggbbaa' hex string or a colour name, "
            r"got 'cornflowerblu'; did you mean 'CornflowerBlue'",
        ),
        ("", r"^color: expected a '#rrggbb' / '#rrggbbaa' hex string or a colour name, got ''$"),
        (-1, r"^color: expected a packed uint32 in 0\.\.0xFFFFFFFF, got -1$"),
        (2**32, r"^color: expected a packed uint32 in 0\.\.0xFFFFFFFF, got 0x100000000$"),
        (0.5, r"^color: expected a Color, a sequence of 3 or 4 floats, .*got float 0\.5$"),
        (True, r"^color: expected a Color, .*got bool True$"),
        (None, r"^color: expected a Color, .*got NoneType None$"),
        ({"r": 1}, r"^color: expected a Color, .*got dict \{'r': 1\}$"),
        (object, r"^color: expected a Color, .*a packed uint32 int, got type "),
    ],
)
def test_from_any_rejects(value: object, match: str) -> None:
    with pytest.raises(InvalidArgumentError, match=match):
        Color.from_any(value)


def test_from_any_uses_given_argument_name() -> None:
    with pytest.raises(
        InvalidArgumentError, match=r"^background: expected 3 or 4 components, got shape \(5,\)$"
    ):
        Color.from_any(np.zeros(5), argname="background")
    with pytest.raises(InvalidArgumentError, match=r"^tint\[0\]: expected a finite real number"):
        Color.from_any((math.nan, 0, 0), "tint")


# --------------------------------------------------------------------------- #
# Vectors and NumPy
# --------------------------------------------------------------------------- #
def test_vectors_and_rgb() -> None:
    c = Color(0.1, 0.2, 0.3, 0.4)
    v3 = c.to_vector3()
    v4 = c.to_vector4()
    assert v3.dtype == np.float64 and v3.shape == (3,)
    assert v4.dtype == np.float64 and v4.shape == (4,)
    assert v3.tolist() == [0.1, 0.2, 0.3]
    assert v4.tolist() == [0.1, 0.2, 0.3, 0.4]
    assert c.rgb == (0.1, 0.2, 0.3)
    v4[0] = 9.0  # a fresh array: mutating it leaves the colour alone
    assert c.r == 0.1


def test_numpy_asarray() -> None:
    c = Color(0.1, 0.2, 0.3, 0.4)
    arr = np.asarray(c)
    assert arr.dtype == np.float64
    assert arr.shape == (4,)
    assert arr.tolist() == [0.1, 0.2, 0.3, 0.4]
    f32 = np.asarray(c, dtype=np.float32)
    assert f32.dtype == np.float32
    np.testing.assert_array_equal(f32, np.array([0.1, 0.2, 0.3, 0.4], dtype=np.float32))
    assert np.array(c).tolist() == [0.1, 0.2, 0.3, 0.4]
    stacked = np.array([Color(1.0, 0.0, 0.0), Color(0.0, 1.0, 0.0, 0.5)])
    assert stacked.shape == (2, 4)
    assert stacked.tolist() == [[1.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.5]]


# --------------------------------------------------------------------------- #
# Operations
# --------------------------------------------------------------------------- #
def test_lerp_endpoints_and_midpoint() -> None:
    # Chosen so that the naive ``a + (b - a) * t`` misses b at t == 1
    # (e.g. 0.2 + (0.9 - 0.2) != 0.9 in binary floating point).
    a = Color(0.2, 0.4, 0.8, 1.0)
    b = Color(0.9, 0.1, 0.3, 0.0)
    assert Color.lerp(a, b, 0.0) == a
    assert Color.lerp(a, b, 1.0) == b
    assert Color.lerp(Color(0.0, 0.0, 0.0, 0.0), Color(1.0, 0.5, 0.25, 1.0), 0.5) == Color(
        0.5, 0.25, 0.125, 0.5
    )
    assert Color.lerp(Color(0.0, 0.0, 0.0, 0.0), Color(1.0, 1.0, 1.0, 1.0), 0.25) == Color(
        0.25, 0.25, 0.25, 0.25
    )
    mid = Color.lerp(Color.Black, Color.White, 0.5)
    assert mid == Color(0.5, 0.5, 0.5, 1.0)  # floats: no rounding to 127/128 bytes


def test_lerp_clamps_amount_like_xna() -> None:
    a = Color(0.0, 0.0, 0.0, 0.0)
    b = Color(1.0, 1.0, 1.0, 1.0)
    assert Color.lerp(a, b, -1.0) == a
    assert Color.lerp(a, b, 2.0) == b


def test_lerp_accepts_colour_likes() -> None:
    assert Color.lerp("black", (1.0, 1.0, 1.0), 0.5) == Color(0.5, 0.5, 0.5)


def test_lerp_rejects() -> None:
    with pytest.raises(InvalidArgumentError, match=r"^t: expected a finite real number, got nan$"):
        Color.lerp(Color.Black, Color.White, math.nan)
    with pytest.raises(InvalidArgumentError, match=r"^t: expected a finite real number, got str"):
        Color.lerp(Color.Black, Color.White, "0.5")  # type: ignore[arg-type]
    with pytest.raises(InvalidArgumentError, match=r"^a: expected 3 or 4 components"):
        Color.lerp((1.0, 2.0), Color.White, 0.5)
    with pytest.raises(InvalidArgumentError, match=r"^b: expected a Color"):
        Color.lerp(Color.White, None, 0.5)


def test_premultiplied() -> None:
    assert Color(1.0, 0.5, 0.25, 0.5).premultiplied() == Color(0.5, 0.25, 0.125, 0.5)
    assert Color(0.8, 0.6, 0.4, 1.0).premultiplied() == Color(0.8, 0.6, 0.4, 1.0)
    assert Color(0.8, 0.6, 0.4, 0.0).premultiplied() == Color(0.0, 0.0, 0.0, 0.0)


def test_with_alpha() -> None:
    assert Color(0.1, 0.2, 0.3).with_alpha(0.25) == Color(0.1, 0.2, 0.3, 0.25)
    assert Color.Red.with_alpha(0) == Color(1.0, 0.0, 0.0, 0.0)
    with pytest.raises(InvalidArgumentError, match=r"^a: expected a finite real number, got inf$"):
        Color.Red.with_alpha(math.inf)


def test_scalar_multiplication() -> None:
    c = Color(0.5, 0.25, 1.0, 0.5)
    expected = Color(1.0, 0.5, 2.0, 1.0)
    assert c * 2 == expected
    assert 2 * c == expected
    assert c * 2.0 == expected
    assert np.float32(2.0) * c == expected  # NumPy scalar defers to Color
    assert isinstance(np.float64(2.0) * c, Color)
    assert c * 0 == Color(0.0, 0.0, 0.0, 0.0)


def test_scalar_multiplication_rejects() -> None:
    c = Color(0.5, 0.25, 1.0, 0.5)
    with pytest.raises(TypeError):
        c * "2"  # type: ignore[operator]
    with pytest.raises(TypeError):
        c * c  # type: ignore[operator]
    with pytest.raises(
        InvalidArgumentError, match=r"^scale: expected a finite real number, got nan$"
    ):
        c * math.nan


# -- the clear colour's fast path (shadelab._validate.plain_rgba): Color.from_any's result, no Color import --

@pytest.mark.parametrize("value", [(0.1, 0.1, 0.12, 1.0), (0.25, 0.5, 0.75), (-0.0, 1e9, 2.5, 0.0),
                                   (1.0, 0.0, 0.0, 0.5), (5e-324, -3.5, 1e300, 1.0)])
def test_plain_rgba_is_what_color_from_any_makes_of_a_float_tuple(value):
    from shadelab._validate import plain_rgba

    got = plain_rgba(value)
    want = tuple(Color.from_any(value))
    assert got == want and [type(c) for c in got] == [float] * 4
    assert [math.copysign(1.0, c) for c in got] == [math.copysign(1.0, c) for c in want]   # -0.0 stays -0.0


@pytest.mark.parametrize("value", [(1, 0, 0), (np.float32(1.0), 0.0, 0.0), [0.1, 0.2, 0.3], (math.nan, 0.0, 0.0, 1.0),
                                   (0.0, math.inf, 0.0), (0.1, 0.2), (0.1,) * 5, (True, 0.0, 0.0), "red",
                                   np.array([0.1, 0.2, 0.3]), Color(0.1, 0.2, 0.3), (0.1, 0.2, "0.3")])
def test_plain_rgba_leaves_every_other_form_to_color(value):
    from shadelab._validate import plain_rgba

    assert plain_rgba(value) is None


def test_a_non_finite_clear_colour_is_still_refused_by_color():
    from shadelab.plan import encode_clear

    with pytest.raises(InvalidArgumentError, match=r"clear_color\[1\]: expected a finite real number, got nan"):
        encode_clear((0.0, math.nan, 0.0, 1.0))
    assert encode_clear((0.1, 0.1, 0.12, 1.0)) == (0.1, 0.1, 0.12, 1.0)
    assert encode_clear((0.25, 0.5, 0.75)) == (0.25, 0.5, 0.75, 1.0)
