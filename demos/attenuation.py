"""Point-light attenuation 1 / (k0 + k1 d + k2 d^2): none, inverse square, and a mix."""

import shadelab as sl

TITLE = "Attenuation: none (1,0,0), inverse square (0,0,1), k0+k1d+k2d^2 (1,0.5,0.25)"


def render(renderer):
    floor = sl.plane(size=6.0, segments=16).transformed(sl.rotation_x(-90.0))
    camera = sl.Camera(eye=(0.0, 4.0, 4.0), target=(0.0, 0.0, 0.0))
    panels = []
    for k in ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.5, 0.25)):
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", specular_color=(0.0, 0.0, 0.0))
        e.directional_light0.enabled = False
        e.point_lights.append(sl.PointLight(position=(0.0, 1.0, 0.0), attenuation=k, diffuse_color=(1.0, 0.9, 0.7)))
        panels.append(renderer.render(floor, e, camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "attenuation.png")
