"""Transparency: a glass ball blended by object and by triangle, and a pane of premultiplied texels."""

import numpy as np

import shadelab as sl

TITLE = "Transparency (blend, depth_sort='triangles', premultiplied texels)"


def soft_disc(n=64):
    """An (n, n, 4) premultiplied RGBA image: a warm disc fading to transparent at its rim."""
    y, x = (np.mgrid[0:n, 0:n] + 0.5) / n * 2.0 - 1.0
    a = np.clip(1.5 - 1.5 * np.hypot(x, y), 0.0, 1.0)[..., None]
    rgb = np.stack([np.full_like(x, 1.0), 0.55 + 0.35 * y, 0.15 + 0.2 * x], axis=-1)
    return np.concatenate([rgb * a, a], axis=-1).astype(np.float32)   # colour already times alpha


def render(renderer):
    camera = sl.Camera(eye=(0.0, 0.9, 3.2), target=(0.0, 0.0, 0.0))
    floor = sl.plane(4.0, 8)
    e_floor = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.55, 0.55, 0.5))
    e_floor.enable_default_lighting()
    e_floor.world = sl.rotation_x(-90.0) @ sl.translation((0.0, -0.8, 0.0))
    ball = sl.uv_sphere(16, 32, radius=0.75)
    panels = []
    for sort in ("object", "triangles"):
        glass = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.3, 0.55, 0.95), alpha=0.4,
                               specular_power=48.0, blend="alpha", two_sided=True, depth_sort=sort,
                               back_material=sl.Material(diffuse_color=(0.95, 0.45, 0.2), alpha=0.4))
        glass.enable_default_lighting()
        panels.append(renderer.render([(floor, e_floor), (ball, glass)], camera=camera,
                                      clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    pane = sl.BasicEffect(texture_enabled=True, blend="premultiplied",
                          texture=sl.Texture(soft_disc(), premultiplied=True, mipmaps=True))
    pane.world = sl.scaling(0.9) @ sl.translation((0.0, 0.05, 1.0))   # in front of the ball
    opaque_ball = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.3, 0.55, 0.95))
    opaque_ball.enable_default_lighting()
    panels.append(renderer.render([(floor, e_floor), (ball, opaque_ball), (sl.plane(2.0), pane)], camera=camera,
                                  clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "transparency.png")
