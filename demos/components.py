"""Light = ambient + diffuse + specular: each term alone, then all three."""

import shadelab as sl

TITLE = "Ambient / diffuse / specular / all three"


def _effect(ambient, diffuse, specular):
    e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.2, 0.5, 0.9), specular_power=24)
    e.ambient_light_color = (0.35, 0.35, 0.35) if ambient else (0.0, 0.0, 0.0)
    light = e.directional_light0
    light.direction = (-0.4, -0.5, -0.75)
    light.diffuse_color = (1.0, 1.0, 1.0) if diffuse else (0.0, 0.0, 0.0)
    light.specular_color = (1.0, 1.0, 1.0) if specular else (0.0, 0.0, 0.0)
    return e


def render(renderer):
    sphere = sl.uv_sphere(stacks=32, slices=64)
    camera = sl.Camera(eye=(0.0, 0.0, 3.2))
    cases = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)]
    return sl.montage([renderer.render(sphere, _effect(*c), camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba
                       for c in cases])


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "components.png")
