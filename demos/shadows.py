"""Shadow maps: hard against PCF, a bias too small (acne), right and too large (peter-panning); a point light."""

import shadelab as sl

TITLE = ("Shadows: hard, PCF 3x3 (bias right); bias 0 (acne), bias 0.002 + slope 0.004, bias 0.025 (peter-panning); "
         "a point light (a cube of six faces, PCF 3x3)")

PANELS = (  # (shadow_filter, shadow_bias, shadow_slope_bias)
    ("hard", 0.002, 0.004),
    ("pcf", 0.002, 0.004),
    ("hard", 0.0, 0.0),
    ("hard", 0.025, 0.0),
)


def _scene(light):
    """A floor, a torus lying on it and a sphere floating above it, all lit by ``light``."""
    items = [(sl.plane(size=7.0), sl.rotation_x(-90.0), (0.8, 0.8, 0.8)),
             (sl.torus(0.8, 0.25, 48, 16), sl.translation((0.7, 0.25, 0.6)), (0.3, 0.6, 0.9)),
             (sl.uv_sphere(16, 32, 0.5), sl.translation((-1.0, 1.3, -0.5)), (0.9, 0.4, 0.3))]
    draws = []
    for mesh, world, colour in items:
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=colour,
                           specular_color=(0.3, 0.3, 0.3), ambient_light_color=(0.15, 0.15, 0.15))
        if isinstance(light, sl.PointLight):
            e.directional_light0.enabled = False
            e.point_lights = [light]
        else:
            e.directional_light0 = light
        e.world = world
        draws.append((mesh, e))
    return draws


def render(renderer):
    camera = sl.Camera(eye=(0.0, 4.5, 5.0), target=(0.0, 0.3, 0.0))
    panels = []
    for filt, bias, slope in PANELS:
        sun = sl.DirectionalLight(direction=(0.5, -0.8, -0.35), diffuse_color=(1.0, 0.95, 0.85),
                                  cast_shadows=True, shadow_map_size=512, shadow_filter=filt,
                                  shadow_bias=bias, shadow_slope_bias=slope)
        panels.append(renderer.render(_scene(sun), camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    bulb = sl.PointLight(position=(0.3, 2.2, 0.2), diffuse_color=(1.0, 0.9, 0.75), specular_color=(0.6, 0.6, 0.6),
                         cast_shadows=True, shadow_map_size=256, shadow_filter="pcf", shadow_bias=0.002,
                         shadow_slope_bias=0.008, shadow_range=(0.5, 6.0))
    panels.append(renderer.render(_scene(bulb), camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "shadows.png")
