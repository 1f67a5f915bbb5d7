"""Target formats: one descriptor per dtype (shadelab/formats.py), GL-free, the only place that
knows dtype names."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import shadelab as sl
import shadelab.reference as R
from shadelab.formats import DTYPES, F2, F4, FORMATS, U1, pixel_format

ROOT = Path(__file__).resolve().parent.parent


def test_formats_is_gl_free():
    # the package __init__ creates contexts (moderngl); the module itself needs only numpy and errors.py:
    # load both from their files into a bare package with moderngl blocked
    code = f"""
import importlib.util, sys, types
sys.modules['moderngl'] = None
pkg = types.ModuleType('slx'); pkg.__path__ = [{str(ROOT / 'shadelab')!r}]; sys.modules['slx'] = pkg
for name in ('errors', 'formats'):
    spec = importlib.util.spec_from_file_location('slx.' + name, {str(ROOT / 'shadelab')!r} + '/' + name + '.py')
    m = importlib.util.module_from_spec(spec); sys.modules['slx.' + name] = m; spec.loader.exec_module(m)
print(sorted(sys.modules['slx.formats'].FORMATS))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "['f2', 'f4', 'u1']"


def test_no_module_compares_dtype_names_outside_formats():
    pat = re.compile(r"""(?<!\w)dtype\s*(==|!=)\s*["'](u1|f2|f4)["']|(?<!\w)dtype\s+(not\s+)?in\s+\(["'](u1|f2|f4)""")
    hits = []
    for p in sorted((ROOT / "shadelab").glob("*.py")):
        if p.name == "formats.py":
            continue
        for n, line in enumerate(p.read_text().splitlines(), 1):
            if pat.search(line):
                hits.append(f"{p.name}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_one_entry_per_dtype_with_its_gl_and_readback_dtypes():
    assert DTYPES == ("u1", "f2", "f4") and list(FORMATS.values()) == [U1, F2, F4]
    assert (U1.gl_dtype, F2.gl_dtype, F4.gl_dtype) == ("f1", "f2", "f4")
    assert (U1.readback, F2.readback, F4.readback) == (np.uint8, np.float32, np.float32)
    assert (U1.readback_gl_dtype, F2.readback_gl_dtype, F4.readback_gl_dtype) == ("f1", "f4", "f4")
    assert [f.shader_defines() for f in (U1, F2, F4)] == [{"HALF_FLOAT_OUTPUT": 0}, {"HALF_FLOAT_OUTPUT": 1},
                                                          {"HALF_FLOAT_OUTPUT": 0}]
    assert [f.keeps_hdr(True) for f in (U1, F2, F4)] == [False, True, True]
    assert not F4.keeps_hdr(False)


def test_clamp_store_and_resolve_by_hand():
    x = np.array([-1.0, 0.5, 2.0, 1e6, np.nan])
    np.testing.assert_array_equal(U1.clamp_output(x), [0.0, 0.5, 1.0, 1.0, 0.0])
    np.testing.assert_array_equal(F2.clamp_output(x[:4]), [-1.0, 0.5, 2.0, 65504.0])
    np.testing.assert_array_equal(F4.clamp_output(x[:4]), x[:4])
    np.testing.assert_array_equal(U1.store([0.5, 1.0 / 510.0 - 1e-9]), [128 / 255, 0.0])
    # float16 spacing at 1 is 2**-10: 1 + 0.75 * 2**-10 rounds to nearest up, toward zero down
    np.testing.assert_array_equal(F2.store([1 + 0.75 * 2**-10, -(1 + 0.75 * 2**-10)]), [1.0, -1.0])
    assert F4.store([0.1])[0] == 0.1
    # u1 resolve: the mean of byte codes, rounded half up
    np.testing.assert_array_equal(U1.resolve(np.array([(0 + 255 + 255 + 255) / 4.0, 1.5])), [191 / 255, 2 / 255])
    np.testing.assert_array_equal(U1.sample_value(np.array([128 / 255])), [128.0])


def test_the_dtype_is_looked_up_at_the_boundary_with_the_old_message():
    assert pixel_format("f2") is F2 and pixel_format(F4) is F4
    with pytest.raises(sl.InvalidArgumentError, match=r"^dtype: expected one of 'u1', 'f2', 'f4', got 'f8'$"):
        pixel_format("f8")
    with pytest.raises(sl.InvalidArgumentError, match=r"^dtype: expected one of 'u1', 'f2', 'f4', got 'f8'$"):
        R.render_reference(sl.plane(), sl.BasicEffect(), size=(4, 4), dtype="f8")
    with pytest.raises(sl.InvalidArgumentError, match=r"^dtype: expected one of 'u1', 'f2', 'f4', got None$"):
        R.render_analytic(R.analytic_sphere(), sl.BasicEffect(), size=(4, 4), dtype=None)
