"""BasicEffect.EnableDefaultLighting(): XNA's key / fill / back rig on a torus."""

import shadelab as sl

TITLE = "enable_default_lighting(): XNA's key / fill / back lights"


def render(renderer):
    torus = sl.torus(major_radius=1.0, minor_radius=0.4, major_segments=64, minor_segments=32)
    camera = sl.Camera(eye=(0.0, 2.2, 3.2))
    e = sl.BasicEffect(diffuse_color=(0.9, 0.9, 0.9))
    e.enable_default_lighting()
    e.prefer_per_pixel_lighting = True
    return renderer.render(torus, e, camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "default_lighting.png")
