"""Directional, point, spot and hemisphere light on a plane with a sphere (per-pixel lighting)."""

import shadelab as sl

TITLE = "Directional / point / spot / hemisphere light"


def render(renderer):
    floor = sl.plane(size=4.0, segments=8).transformed(sl.rotation_x(-90.0))
    ball = sl.uv_sphere(stacks=24, slices=48, radius=0.6).transformed(sl.translation((0.0, 0.6, 0.0)))
    camera = sl.Camera(eye=(0.0, 3.0, 4.5), target=(0.0, 0.3, 0.0))
    panels = []
    for kind in ("directional", "point", "spot", "hemisphere"):
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.85, 0.85, 0.8),
                           ambient_light_color=(0.05, 0.05, 0.06))
        if kind == "directional":
            e.directional_light0.direction = (-0.6, -1.0, -0.4)
            e.directional_light0.specular_color = (0.6, 0.6, 0.6)
        else:
            e.directional_light0.enabled = False
            if kind == "hemisphere":
                # sky blue from above, warm brown from below (shadelab.HemisphereLight, three.js's)
                e.lights.append(sl.HemisphereLight(sky_color=(0.55, 0.7, 1.0), ground_color=(0.45, 0.3, 0.15)))
            elif kind == "point":
                e.point_lights.append(sl.PointLight(position=(1.2, 1.6, 1.0), attenuation=(1.0, 0.0, 0.15)))
            else:
                e.spot_lights.append(sl.SpotLight(position=(0.0, 3.0, 0.0), direction=(0.0, -1.0, 0.0),
                                                  cutoff=35.0, inner_cutoff=25.0, exponent=2.0,
                                                  diffuse_color=(1.0, 0.95, 0.8)))
        panels.append(renderer.render([(floor, e), (ball, e)], camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "light_types.png")
