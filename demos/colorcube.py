"""The colour cube: 8 vertices with XNA's named colours, unlit; Gouraud (left) and flat (right)."""

import shadelab as sl

TITLE = "Colour cube (vertex colours): Gouraud vs flat (first vertex's colour)"


def render(renderer):
    cube = sl.color_cube()
    camera = sl.Camera(eye=(3.0, 2.5, 4.0))
    panels = []
    for shading in ("gouraud", "flat"):
        effect = sl.BasicEffect(vertex_color_enabled=True, shading=shading)
        panels.append(renderer.render(cube, effect, camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "colorcube.png")
