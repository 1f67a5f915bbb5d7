"""The course's custom lighting: red diffuse light along +X, yellow specular, ambient 0.2, emissive red."""

import shadelab as sl

TITLE = "Custom lighting from the course: red diffuse +X light, yellow specular, ambient 0.2, emissive red"


def render(renderer):
    sphere = sl.uv_sphere(stacks=32, slices=64)
    camera = sl.Camera(eye=(0.0, 0.0, 3.2))
    panels = []
    for emissive in ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)):
        e = sl.BasicEffect()
        e.lighting_enabled = True
        e.directional_light0.diffuse_color = (1.0, 0.0, 0.0)   # red
        e.directional_light0.direction = (1.0, 0.0, 0.0)
        e.directional_light0.specular_color = (1.0, 1.0, 0.0)  # yellow
        e.directional_light0.enabled = True
        e.ambient_light_color = (0.2, 0.2, 0.2)
        e.emissive_color = emissive
        e.prefer_per_pixel_lighting = True
        panels.append(renderer.render(sphere, e, camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "custom_lighting.png")
