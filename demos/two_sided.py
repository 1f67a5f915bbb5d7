"""Two-sided lighting: an open half-cylinder seen from outside and from inside."""

import math

import numpy as np

import shadelab as sl

TITLE = "Two-sided lighting (two_sided, back_material)"


def half_cylinder(segments=24, radius=1.0, height=1.6):
    """The z >= 0 half of a cylinder about Y: an open surface, outward normals, CCW seen from outside."""
    theta = np.linspace(0.0, math.pi, segments + 1)
    pos, nrm = [], []
    for y in (-height / 2, height / 2):
        for t in theta:
            pos.append((radius * math.cos(t), y, radius * math.sin(t)))
            nrm.append((math.cos(t), 0.0, math.sin(t)))
    n = segments + 1
    idx = []
    for i in range(segments):
        a, b, c, d = i, i + 1, n + i, n + i + 1          # bottom i, bottom i+1, top i, top i+1
        idx += [(a, c, b), (b, c, d)]                    # counter-clockwise seen from outside
    return sl.Mesh(pos, idx, normals=nrm, name="half_cylinder")


def render(renderer):
    shell = half_cylinder()
    back = sl.Material(diffuse_color=(0.95, 0.55, 0.2), specular_color=(0.3, 0.3, 0.3), specular_power=32)
    panels = []
    for eye, two_sided in (((1.2, 1.4, 3.2), True), ((0.9, 1.2, -3.0), True), ((0.9, 1.2, -3.0), False)):
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.3, 0.6, 0.95),
                           ambient_light_color=(0.06, 0.06, 0.08), two_sided=two_sided, back_material=back)
        e.directional_light0.direction = (-0.4, -0.6, -0.7) if eye[2] > 0 else (-0.4, -0.6, 0.7)
        e.directional_light0.specular_color = (0.5, 0.5, 0.5)
        camera = sl.Camera(eye=eye, target=(0.0, 0.0, 0.3))
        panels.append(renderer.render(shell, e, camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "two_sided.png")
