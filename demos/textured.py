"""A textured, lit sphere and cube: texel x (emissive + ambient + diffuse), then specular on top."""

import numpy as np

import shadelab as sl

TITLE = "Textures (texture_enabled): a lit sphere and cube"


def checker_texture(size=64, squares=8):
    """A checkerboard whose light squares run through a colour gradient (made in code, bytes, row 0 = top)."""
    v, u = (np.indices((size, size)) + 0.5) / size
    light = ((np.floor(u * squares) + np.floor(v * squares)) % 2) == 0
    rgb = np.stack([0.95 - 0.7 * u, 0.35 + 0.5 * v, 0.25 + 0.7 * u], axis=2)   # gradient across the image
    rgb = np.where(light[..., None], rgb, 0.12)
    rgb[: size // squares, : size // squares] = (1.0, 0.9, 0.1)                   # mark the top-left square
    return sl.Texture((rgb * 255 + 0.5).astype(np.uint8), mipmaps=True, name="checker")


def render(renderer):
    tex = checker_texture()
    camera = sl.Camera(eye=(1.6, 1.3, 2.6), target=(0.0, 0.0, 0.0))
    panels = []
    for mesh in (sl.uv_sphere(stacks=24, slices=48, radius=1.0), sl.cube(size=1.4)):
        e = sl.BasicEffect(texture_enabled=True, texture=tex, prefer_per_pixel_lighting=True, specular_power=24)
        e.enable_default_lighting()
        panels.append(renderer.render(mesh, e, camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "textured.png")
