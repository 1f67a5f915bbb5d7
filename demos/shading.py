"""Flat vs Gouraud vs Phong shading on a low-poly sphere under one white light."""

import shadelab as sl

TITLE = "Flat vs Gouraud vs Phong shading on a low-poly sphere"


def render(renderer):
    sphere = sl.uv_sphere(stacks=8, slices=12)
    camera = sl.Camera(eye=(0.0, 0.0, 3.2))
    panels = []
    for shading in ("flat", "gouraud", "phong"):
        effect = sl.BasicEffect(lighting_enabled=True, shading=shading, diffuse_color=(0.8, 0.3, 0.2),
                                ambient_light_color=(0.1, 0.1, 0.1), specular_power=32)
        effect.directional_light0.direction = (-0.5, -0.6, -0.6)
        effect.directional_light0.specular_color = (1.0, 1.0, 1.0)
        panels.append(renderer.render(sphere, effect, camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "shading.png")
