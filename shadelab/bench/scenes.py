"""The standard scenes of ``shadelab bench``.

Sphere, plane and colour cube at their tessellation levels, built on shadelab's public API.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .raw import RawScene

__all__ = ["Scene", "SCENES", "RESOLUTIONS", "SHADINGS"]

RESOLUTIONS = {"256": (256, 256), "512": (512, 512), "1080p": (1920, 1080)}
SHADINGS = ("flat", "gouraud", "phong")

# ---------------------------------------------------------------------------
# standard scenes
# ---------------------------------------------------------------------------

@dataclass
class Scene:
    """A benchmark scene: geometry per tessellation level, an effect per shading, and its raw twin."""

    name: str
    title: str
    lit: bool
    levels: tuple[Any, ...]                      # argument(s) of make_mesh per level
    make_mesh: Callable[[Any], Any]
    eye: tuple[float, float, float] = (0.0, 0.0, 3.0)
    material: dict = field(default_factory=dict)
    ambient_light: tuple[float, float, float] = (0.0, 0.0, 0.0)
    dir_light: dict | None = None
    point_light: dict | None = None
    spot_light: dict | None = None
    analytic: str | None = None                  # name of the reference's analytic scene, if any
    shadings: tuple[str, ...] = SHADINGS

    def camera(self):
        """The scene's perspective camera (40 degrees, looking at the origin from ``eye``)."""
        from ..camera import Camera

        return Camera(eye=self.eye, fov_y=40.0, near=0.5, far=20.0)

    def effect(self, shading: str):
        """A :class:`~shadelab.BasicEffect` with the scene's material and lights, shaded per ``shading``."""
        from ..effects import BasicEffect
        from ..lights import DirectionalLight, PointLight, SpotLight

        if not self.lit:
            return BasicEffect(vertex_color_enabled=True, shading="flat" if shading == "flat" else "gouraud")
        m = self.material
        e = BasicEffect(lighting_enabled=True, shading=shading)
        e.diffuse_color = m.get("diffuse", (1.0, 1.0, 1.0))
        e.specular_color = m.get("specular", (1.0, 1.0, 1.0))
        e.specular_power = m.get("power", 16.0)
        e.emissive_color = m.get("emissive", (0.0, 0.0, 0.0))
        e.ambient_light_color = self.ambient_light
        if self.dir_light is not None:
            L = self.dir_light
            e.directional_light0 = DirectionalLight(direction=L["direction"], diffuse_color=L.get("diffuse", (1, 1, 1)),
                                                    specular_color=L.get("specular", (1, 1, 1)), enabled=True)
        else:
            e.directional_light0.enabled = False
        if self.point_light is not None:
            L = self.point_light
            e.point_lights = [PointLight(position=L["position"], diffuse_color=L.get("diffuse", (1, 1, 1)),
                                         specular_color=L.get("specular", (1, 1, 1)),
                                         attenuation=L.get("attenuation", (1, 0, 0)))]
        if self.spot_light is not None:
            L = self.spot_light
            e.spot_lights = [SpotLight(position=L["position"], direction=L["direction"],
                                       diffuse_color=L.get("diffuse", (1, 1, 1)),
                                       specular_color=L.get("specular", (1, 1, 1)),
                                       attenuation=L.get("attenuation", (1, 0, 0)), cutoff=L.get("cutoff", 45.0),
                                       exponent=L.get("exponent", 0.0))]
        return e

    def raw(self, ctx: Any, size: tuple[int, int], mesh: Any, samples: int = 0, dtype: str = "u1",
            clear_color=(0.0, 0.0, 0.0, 0.0)) -> RawScene:
        """The hand-written moderngl twin of this scene on ``ctx``, drawing ``mesh``."""
        cam = self.camera()
        return RawScene(ctx, size, mesh, world=np.eye(4), view=cam.view,
                        projection=cam.projection_for(size[0] / size[1]),
                        lit=self.lit, material=self.material, ambient_light=self.ambient_light,
                        dir_light=self.dir_light, point_light=self.point_light, spot_light=self.spot_light,
                        samples=samples, dtype=dtype, clear_color=clear_color)


def _sphere(level):
    from ..primitives import uv_sphere

    stacks, slices = level
    return uv_sphere(stacks=stacks, slices=slices)


def _plane(segments):
    from ..primitives import plane

    return plane(size=4.0, segments=segments)


def _cube(_level):
    from ..primitives import color_cube

    return color_cube()


#: uv-sphere (stacks, slices): 48, 224, 960, 3968, 16128, 65024, 261632, 1046528 triangles
SPHERE_LEVELS = ((4, 8), (8, 16), (16, 32), (32, 64), (64, 128), (128, 256), (256, 512), (512, 1024))
#: plane segments: 8, 128, 2048, 32768, 524288 triangles
PLANE_LEVELS = (2, 8, 32, 128, 512)

SCENES: dict[str, Scene] = {s.name: s for s in (
    Scene("sphere", "lit sphere, one directional light", True, SPHERE_LEVELS, _sphere,
          material={"diffuse": (0.8, 0.3, 0.2), "specular": (0.5, 0.5, 0.5), "power": 16.0},
          ambient_light=(0.1, 0.1, 0.1),
          dir_light={"direction": (-0.5, -0.7, -0.5), "diffuse": (1, 1, 1), "specular": (1, 1, 1)},
          analytic="sphere"),
    Scene("point_spot", "sphere under a point and a spot light", True, SPHERE_LEVELS, _sphere,
          material={"diffuse": (0.3, 0.6, 0.9), "specular": (0.6, 0.6, 0.6), "power": 32.0},
          ambient_light=(0.05, 0.05, 0.05),
          point_light={"position": (2.0, 2.0, 2.0), "diffuse": (1.0, 0.9, 0.8), "specular": (1, 1, 1),
                       "attenuation": (1.0, 0.1, 0.02)},
          spot_light={"position": (-2.0, 1.0, 2.5), "direction": (0.6, -0.3, -0.75), "diffuse": (0.8, 0.8, 1.0),
                      "specular": (1, 1, 1), "attenuation": (1.0, 0.0, 0.01), "cutoff": 30.0, "exponent": 8.0},
          analytic="sphere"),
    Scene("highlight", "high-shininess highlight (p = 256)", True, SPHERE_LEVELS, _sphere,
          material={"diffuse": (0.2, 0.2, 0.25), "specular": (1.0, 1.0, 1.0), "power": 256.0},
          ambient_light=(0.05, 0.05, 0.05),
          dir_light={"direction": (-0.3, -0.4, -1.0), "diffuse": (0.8, 0.8, 0.8), "specular": (1, 1, 1)},
          analytic="sphere"),
    Scene("colorcube", "the colour cube (unlit vertex colours)", False, (None,), _cube, eye=(3.0, 2.5, 4.0),
          shadings=("flat", "gouraud")),
    Scene("plane_point", "plane under a close point light", True, PLANE_LEVELS, _plane, eye=(0.0, -2.5, 2.5),
          material={"diffuse": (0.7, 0.7, 0.7), "specular": (0.8, 0.8, 0.8), "power": 64.0},
          point_light={"position": (0.2, 0.3, 0.35), "diffuse": (1, 1, 1), "specular": (1, 1, 1),
                       "attenuation": (1.0, 0.0, 1.0)},
          analytic="plane"),
)}


def n_triangles(scene: Scene, level: Any) -> int:
    if scene.make_mesh is _sphere:
        return 2 * level[1] * (level[0] - 1)
    if scene.make_mesh is _plane:
        return 2 * level * level
    return 12
