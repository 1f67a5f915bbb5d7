"""Vertex normals from adjacent faces: mean (the course's formula), area- and angle-weighted.

A cube whose 8 corners are shared by its 12 triangles: each corner touches
three faces but one or two triangles of each, so the per-triangle mean and the
area weighting lean towards the faces split at that corner, while angle
weighting gives every face the same weight (the symmetric (±1,±1,±1)/√3).
"""

import shadelab as sl

TITLE = "Vertex normals: mean / area / angle weighting on a shared-vertex cube"


def render(renderer):
    cc = sl.color_cube()
    base = sl.Mesh(cc.positions, cc.indices)
    camera = sl.Camera(eye=(2.6, 2.2, 3.4))
    panels = []
    for weighting in ("mean", "area", "angle"):
        mesh = base.compute_vertex_normals(weighting=weighting)
        e = sl.BasicEffect(lighting_enabled=True, shading="phong", diffuse_color=(0.7, 0.7, 0.75), specular_power=20)
        e.directional_light0.direction = (-0.3, -0.8, -0.5)
        e.directional_light0.specular_color = (0.8, 0.8, 0.8)
        e.ambient_light_color = (0.08, 0.08, 0.1)
        panels.append(renderer.render(mesh, e, camera=camera, clear_color=(0.1, 0.1, 0.12, 1.0)).rgba)
    return sl.montage(panels)


if __name__ == "__main__":
    import sys

    with sl.Renderer(size=(256, 256)) as r:
        sl.to_pil(render(r)).save(sys.argv[1] if len(sys.argv) > 1 else "vertex_normals.png")
