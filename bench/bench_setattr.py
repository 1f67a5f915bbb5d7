"""Cost of setting known attributes (issue 13 item 5: misspelt attributes raise, known ones stay cheap).

    PYTHONPATH=. python bench/bench_setattr.py [--number 20000] [--repeat 7]

Times the assignments a per-frame loop makes -- a BasicEffect's world matrix,
a switch and a material view, a SpecularEffect colour, a light position, a
Camera's eye, a Renderer's ``hdr`` -- plus a BasicEffect ``prepare()`` after a
world change (the library's own private assignments).  Each assignment
alternates between two values so that every set is a real change.  Prints
the best of ``--repeat`` runs in ns per set.  Run it against another
checkout (``PYTHONPATH=/path/to/other/checkout``) to compare; no GL context
is needed except for the Renderer line (skipped when none can be made).
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np

import shadelab as sl


def _cases() -> dict[str, tuple[str, dict]]:
    e = sl.BasicEffect(lighting_enabled=True)
    s = sl.SpecularEffect()
    light = sl.PointLight()
    cam = sl.Camera()
    w0, w1 = np.eye(4), np.diag([2.0, 2.0, 2.0, 1.0])
    cases = {
        "BasicEffect.world = M": ("e.world = w1; e.world = w0", dict(e=e, w0=w0, w1=w1)),
        "BasicEffect.lighting_enabled = b": ("e.lighting_enabled = False; e.lighting_enabled = True", dict(e=e)),
        "BasicEffect.specular_power = p": ("e.specular_power = 8.0; e.specular_power = 16.0", dict(e=e)),
        "BasicEffect.point_lights = [..]": ("e.point_lights = l1; e.point_lights = l0", dict(e=e, l0=[], l1=[light])),
        "SpecularEffect.specular_color = c": ("s.specular_color = (1.0, 0.5, 0.0); s.specular_color = (1.0, 1.0, 1.0)",
                                              dict(s=s)),
        "PointLight.position = p": ("l.position = (1.0, 2.0, 3.0); l.position = (0.0, 0.0, 0.0)", dict(l=light)),
        "Camera.eye = p": ("c.eye = (1.0, 2.0, 5.0); c.eye = (0.0, 0.0, 5.0)", dict(c=cam)),
        "BasicEffect.prepare() after world": ("e.world = w1; e.prepare(); e.world = w0; e.prepare()",
                                              dict(e=e, w0=w0, w1=w1)),
    }
    try:
        r = sl.Renderer((8, 8))
        cases["Renderer.hdr = b"] = ("r.hdr = True; r.hdr = False", dict(r=r))
    except sl.ShadelabError:
        pass
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    print(f"shadelab from {sl.__file__}")
    for name, (stmt, env) in _cases().items():
        best = min(timeit.repeat(stmt, globals=env, number=a.number, repeat=a.repeat))
        print(f"{name:40s} {best / a.number / 2 * 1e9:10.0f} ns per set")


if __name__ == "__main__":
    main()
