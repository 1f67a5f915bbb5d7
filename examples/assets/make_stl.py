"""Write ``part.stl``: a machined part as an STL writes it -- a triangle soup with hard edges.

A 2 x 2 x 0.5 base plate with a 64-sided round boss (radius 0.6, height 1.2) standing on it and a
hexagonal nut-like prism beside it, made with trimesh and joined into one mesh; every triangle
is written with its own three vertices (STL has no shared vertices), so the file needs
``weld = true`` and a crease angle (scene ``examples/stl_part.toml``) to render with sharp edges
and smooth sides.  No download: run ``python examples/assets/make_stl.py`` (needs shadelab[mesh]).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent


def part() -> trimesh.Trimesh:
    """The part, as separate bodies concatenated (they touch but are not booleaned)."""
    base = trimesh.creation.box(extents=(2.0, 2.0, 0.5))
    boss = trimesh.creation.cylinder(radius=0.6, height=1.2, sections=64)
    boss.apply_translation((-0.3, 0.3, 0.25 + 0.6))
    nut = trimesh.creation.cylinder(radius=0.35, height=0.4, sections=6)
    nut.apply_translation((0.55, -0.55, 0.25 + 0.2))
    return trimesh.util.concatenate([base, boss, nut])


def main() -> Path:
    """Write the soup to ``part.stl`` next to this script and return its path."""
    mesh = part()
    soup = trimesh.Trimesh(mesh.vertices[mesh.faces].reshape(-1, 3),
                           np.arange(3 * len(mesh.faces)).reshape(-1, 3), process=False)
    out = HERE / "part.stl"
    soup.export(out)     # binary STL: float32 positions, one face normal per triangle
    return out


if __name__ == "__main__":
    print(main())
