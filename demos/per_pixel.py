"""Per-vertex (Gouraud) vs per-pixel (Phong) lighting: a point light close to a coarse plane."""

import shadelab as sl

TITLE = "Per-vertex vs per-pixel lighting (prefer_per_pixel_lighting)"


def render(renderer):
    floor = sl.plane(size=4.0, segments=4).transformed(sl.rotation_x(-90.0))
    ball = sl.uv_sphere(stacks=10, slices=16, radius=0.7).transformed(sl.translation((0.0, 0.7, 0.0)))
    camera = sl.Camera(eye=(0.0, 2.8, 3.6), target=(0.0, 0.3, 0.0))
    panels = []
    for per_pixel in (False, True):
        e = sl.BasicEffect(lighting_enabled=True, prefer_per_pixel_lighting=per_pixel,
                           diffuse_color=(0.6, 0.75, 0.9), specular_power=40)
        e.directional_light0.enabled = False
        e.point_lights.append(sl.PointLight(position=(0.9, 1.6, 0.9), attenuation=(0.5, 0.0, 0.3)))
        panels.append(renderer.render([(floor, e), (ball, e)], camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "per_pixel.png")
