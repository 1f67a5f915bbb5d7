"""Imported assets: a glTF, an OBJ + MTL and an STL, each read as a scene and drawn side by side.

The files are the project's own examples (``examples/assets``, written by ``make_assets.py`` and
``make_stl.py`` with trimesh; shipped beside the installed demos): ``toys.gltf`` (four nodes, three
materials, a textured floor with its sampler, the file's camera), ``pair.obj`` + ``pair.mtl`` (two
materials, one textured; no camera in the file, so the framing camera) and ``part.stl`` (a
triangle soup, welded, with hard edges at 30 degrees and a smooth boss).
"""

from pathlib import Path

import shadelab as sl
from shadelab.scene import SceneMesh

TITLE = "Imported assets: a glTF (nodes, materials, texture), an OBJ + MTL and a welded STL"


def asset_folder() -> Path:
    """The example assets: beside the installed demos (``_assets``), else the source tree's ``examples/assets``."""
    here = Path(__file__).resolve().parent
    for folder in (here / "_assets", here.parent / "examples" / "assets"):
        if (folder / "toys.gltf").is_file():
            return folder
    raise FileNotFoundError(f"the example assets (toys.gltf ...) are neither in {here / '_assets'} nor in "
                            f"{here.parent / 'examples' / 'assets'}")


def scenes(size):
    try:
        import trimesh  # noqa: F401 - load_scene reads the files through it
    except ImportError:
        raise sl.ShadelabError("demo assets: reading glTF / OBJ / STL files needs trimesh: "
                               "pip install 'shadelab[mesh]'") from None
    assets = asset_folder()
    toys = sl.load_scene(assets / "toys.gltf", size=size)     # the file's camera, materials and texture
    pair = sl.load_scene(assets / "pair.obj", size=size)      # no camera in the file: the framing camera
    metal = sl.BasicEffect(shading="phong", diffuse_color=(0.62, 0.66, 0.72), specular_color=(0.5, 0.5, 0.5),
                           specular_power=24.0)
    metal.enable_default_lighting()
    part = sl.Scene(meshes=[SceneMesh(file=str(assets / "part.stl"), weld=True, effect=metal)],  # crease 30
                    camera=sl.Camera(eye=(3.2, 1.4, 2.6), target=(0.0, 0.0, 0.55), up=(0.0, 0.0, 1.0), fov_y=40.0),
                    size=size, background=(0.1, 0.1, 0.12, 1.0))
    toys.background, pair.background = (0.05, 0.06, 0.09, 1.0), (0.08, 0.08, 0.1, 1.0)
    return [toys, pair, part]


def render(renderer):
    # scene.draws() carries each scene's camera and lights: the renderer keeps its own size and samples
    return sl.montage([renderer.render(s.draws(), clear_color=s.background) for s in scenes(renderer.size)])


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 192)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "assets.png")
