"""``shadelab bench --shadows``: shadow maps' speed against their error, measured against the exact shadow.

Scenes (:data:`SHADOW_SCENES`): a sphere floating over a floor and a torus lying on it under a
directional light (``sun``), a cube resting on the floor under a spot light at a grazing angle
(``spot_grazing``), and a point light in a box (``point_box``: a room of a floor and three walls, open
to the camera, with a cube on the floor and a floating sphere; its shadows fall on the floor and the
walls, through several faces of the light's cube).  Each is swept over map size x filter x bias;
every configuration is drawn on the GPU (ms per frame with readback, interleaved medians) and
compared with the reference's EXACT shadow of the same meshes (``render_reference(...,
shadows="exact")``: float64 rays to the light), so the figures are the shadow map's approximation
error (the implementation error, GPU against the reference's model of the same map, is held to
1/255 by the tests).

Figures per configuration, on the interior pixels (covered, and their 5 x 5 neighbourhood one draw,
so silhouettes do not count; shadow edges do):

* ``rmse``: RGB root mean square error against the exact shadow, in [0, 1];
* ``wrong``: the fraction of interior pixels wrongly shadowed: truly lit (exact equals the
  unshadowed reference within 1/255) but drawn darker than unshadowed by more than 8/255 (acne,
  spurious shadow), or truly shadowed (exact at least 16/255 darker than unshadowed) but drawn
  nearer the unshadowed value than the exact one (a missing shadow: peter-panning, light leaking);
* ``gap_px``: the contact gap: missing-shadow pixels within ``contact_band`` world units of the
  scene's contact line, divided by that line's length in pixels (the mean width of the lit gap
  along the contact, in pixels).

The advisor picks, per scene, the fastest configuration with ``rmse <= budget`` (1/255 by default).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .report import pareto_front

__all__ = ["ShadowScene", "SHADOW_SCENES", "SHADOW_SWEEP", "shadow_errors", "contact_band", "run_shadow_bench",
           "advise_shadows", "shadow_markdown"]

#: The sweep: map sizes, filters as (shadow_filter, shadow_pcf_size), biases as (constant, slope-scaled).
SHADOW_SWEEP: dict[str, tuple] = {
    "map_size": (256, 512, 1024, 2048),
    "filter": (("hard", 1), ("pcf", 3), ("pcf_poisson", 3)),
    "bias": ((0.0005, 0.0), (0.002, 0.0), (0.008, 0.0), (0.0005, 0.002)),
}
_QUICK: dict[str, tuple] = {"map_size": (256, 1024), "filter": (("hard", 1), ("pcf", 3)),
                            "bias": ((0.0005, 0.0), (0.002, 0.0))}


@dataclass(frozen=True)
class ShadowScene:
    """A shadow benchmark scene: its draws for given light settings, its camera and its contact line."""

    name: str
    title: str
    build: Callable[[dict], list]                 # light shadow settings -> [(mesh, effect), ...]
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    contact: Callable[[], np.ndarray]             # (n, 3) world points along the contact line (closed polyline)
    contact_band: float = 0.15

    def camera(self) -> Any:
        """The scene's camera (45 degrees, +Z up)."""
        from ..camera import Camera

        return Camera(eye=self.eye, target=self.target, up=(0.0, 0.0, 1.0), fov_y=45.0, near=0.5, far=40.0)


def _effect(world: Any, diffuse: tuple, light: Any) -> Any:
    from ..effects import BasicEffect

    e = BasicEffect(lighting_enabled=True, prefer_per_pixel_lighting=True)
    e.world = world
    e.diffuse_color = diffuse
    e.specular_color = (0.3, 0.3, 0.3)
    e.specular_power = 32.0
    e.ambient_light_color = (0.15, 0.15, 0.15)
    e.directional_light0.enabled = False
    if type(light).__name__ == "DirectionalLight":
        e.directional_light0 = light
    elif type(light).__name__ == "PointLight":
        e.point_lights = [light]
    else:
        e.spot_lights = [light]
    return e


def _rot_x90() -> np.ndarray:
    m = np.eye(4)
    m[1, 1] = m[2, 2] = 0.0
    m[1, 2], m[2, 1] = 1.0, -1.0        # row-vector: y -> z, z -> -y (the torus's Y axis becomes +Z)
    return m


_TORUS = (1.0, 0.3)                       # major, minor radius
_TORUS_AT = (1.1, 0.6, 0.3)               # lying flat on the floor (its tube touches z = 0)


def _sun_scene(settings: dict) -> list:
    from ..lights import DirectionalLight
    from ..primitives import plane, torus, uv_sphere
    from ..transforms import translation

    sun = DirectionalLight(direction=(0.45, 0.35, -0.82), diffuse_color=(1.0, 1.0, 1.0),
                           specular_color=(1.0, 1.0, 1.0), **settings)
    return [(plane(size=10.0), _effect(np.eye(4), (0.8, 0.8, 0.8), sun)),
            (uv_sphere(24, 48, radius=0.7), _effect(translation((-1.4, -0.6, 1.3)), (0.9, 0.4, 0.3), sun)),
            (torus(_TORUS[0], _TORUS[1], 64, 24), _effect(_rot_x90() @ translation(_TORUS_AT), (0.3, 0.6, 0.9), sun))]


def _sun_contact() -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, 257)
    return np.stack([_TORUS_AT[0] + _TORUS[0] * np.cos(a), _TORUS_AT[1] + _TORUS[0] * np.sin(a),
                     np.zeros_like(a)], axis=1)


def _spot_scene(settings: dict) -> list:
    from ..lights import SpotLight
    from ..primitives import cube, plane
    from ..transforms import translation

    spot = SpotLight(position=(-5.0, -1.0, 1.0), direction=(1.0, 0.2, -0.2), cutoff=30.0,
                     diffuse_color=(1.0, 1.0, 1.0), specular_color=(1.0, 1.0, 1.0), **settings)
    return [(plane(size=10.0), _effect(np.eye(4), (0.8, 0.8, 0.8), spot)),
            (cube(1.0), _effect(translation((0.0, 0.0, 0.5)), (0.9, 0.7, 0.3), spot))]


def _spot_contact() -> np.ndarray:
    c = np.array([[-0.5, -0.5, 0.0], [0.5, -0.5, 0.0], [0.5, 0.5, 0.0], [-0.5, 0.5, 0.0]])
    return np.concatenate([c, c[:1]])


_ROOM = 2.5          # the room's half-width; its walls are 3 high
_BOX_CUBE = (0.6, 0.5, 0.4)


def _room() -> Any:
    """Three inward-facing walls (back y = +R, sides x = -R and +R), z in [0, 3]."""
    from ..mesh import Mesh

    R, h = _ROOM, 3.0
    quads = [([-R, R, 0], [R, R, 0], [R, R, h], [-R, R, h], [0, -1, 0]),
             ([-R, -R, 0], [-R, R, 0], [-R, R, h], [-R, -R, h], [1, 0, 0]),
             ([R, R, 0], [R, -R, 0], [R, -R, h], [R, R, h], [-1, 0, 0])]
    pos = [p for q in quads for p in q[:4]]
    nrm = [q[4] for q in quads for _ in range(4)]
    idx = [[4 * i + a for a in t] for i in range(3) for t in ((0, 1, 2), (0, 2, 3))]
    return Mesh(positions=pos, normals=nrm, indices=idx)


def _point_scene(settings: dict) -> list:
    from ..lights import PointLight
    from ..primitives import cube, plane, uv_sphere
    from ..transforms import translation

    bulb = PointLight(position=(0.0, 0.3, 2.0), diffuse_color=(1.0, 1.0, 1.0), specular_color=(1.0, 1.0, 1.0),
                      **settings)
    return [(plane(size=2 * _ROOM), _effect(np.eye(4), (0.8, 0.8, 0.8), bulb)),
            (_room(), _effect(np.eye(4), (0.7, 0.7, 0.6), bulb)),
            (cube(0.8), _effect(translation(_BOX_CUBE), (0.9, 0.7, 0.3), bulb)),
            (uv_sphere(24, 48, radius=0.4), _effect(translation((-0.8, -0.2, 1.0)), (0.3, 0.6, 0.9), bulb))]


def _point_contact() -> np.ndarray:
    x, y, r = _BOX_CUBE[0], _BOX_CUBE[1], 0.4
    c = np.array([[x - r, y - r, 0.0], [x + r, y - r, 0.0], [x + r, y + r, 0.0], [x - r, y + r, 0.0]])
    return np.concatenate([c, c[:1]])


SHADOW_SCENES: dict[str, ShadowScene] = {s.name: s for s in (
    ShadowScene("sun", "sphere over a floor and a torus lying on it, directional light", _sun_scene,
                (0.0, -7.0, 6.0), (0.0, 0.0, 0.3), _sun_contact),
    ShadowScene("spot_grazing", "cube on a floor, spot light 11 degrees above the floor", _spot_scene,
                (3.0, -6.0, 4.0), (0.5, 0.0, 0.2), _spot_contact),
    ShadowScene("point_box", "point light in a box: a room with a cube on the floor and a floating sphere",
                _point_scene, (0.0, -6.5, 4.0), (0.0, 0.4, 0.9), _point_contact),
)}


def _light_settings(size: int, filt: tuple[str, int], bias: tuple[float, float], on: bool = True) -> dict:
    return {"cast_shadows": on, "shadow_map_size": size, "shadow_filter": filt[0], "shadow_pcf_size": filt[1],
            "shadow_bias": bias[0], "shadow_slope_bias": bias[1]}


def _interior(draw_id: np.ndarray, margin: int = 2) -> np.ndarray:
    """Covered pixels whose (2 margin + 1)^2 neighbourhood is all the same draw."""
    h, w = draw_id.shape
    ok = draw_id >= 0
    p = np.pad(draw_id, margin, constant_values=-2)
    for dy in range(-margin, margin + 1):
        for dx in range(-margin, margin + 1):
            ok &= p[margin + dy:margin + dy + h, margin + dx:margin + dx + w] == draw_id
    return ok


def _screen(points: np.ndarray, cam: Any, size: tuple[int, int]) -> np.ndarray:
    W, H = size
    clip = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ cam.view @ cam.projection_for(W / H)
    ndc = clip[:, :2] / clip[:, 3:4]
    return np.stack([(ndc[:, 0] + 1) * 0.5 * W, (1 - ndc[:, 1]) * 0.5 * H], axis=1)


def contact_band(exact: Any, scene: ShadowScene, cam: Any) -> tuple[np.ndarray, float]:
    """The floor pixels within ``scene.contact_band`` of its contact line, and that line's length in pixels.

    Parameters
    ----------
    exact : ReferenceFrame
        A reference frame of the scene (its ``position`` and ``draw_id``; draw 0 is the floor).
    scene : ShadowScene
        The scene (its contact line and band).
    cam : Camera
        Its camera.

    Returns
    -------
    band : numpy.ndarray
        (H, W) bool.
    length : float
        The contact line's length on screen, pixels.
    """
    line = scene.contact()
    H, W = exact.draw_id.shape
    px = _screen(line, cam, (W, H))
    length = float(np.sum(np.linalg.norm(np.diff(px, axis=0), axis=1)))
    P = exact.position.reshape(-1, 3)
    Pw = (np.concatenate([P, np.ones((len(P), 1))], axis=1) @ np.linalg.inv(cam.view))[:, :3]
    dist = np.full(len(Pw), np.inf)
    for a, b in zip(line[:-1], line[1:], strict=True):     # distance to the polyline, segment by segment
        ab = b - a
        t = np.clip(((Pw - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
        dist = np.minimum(dist, np.linalg.norm(Pw - (a + t[:, None] * ab), axis=1))
    return (dist.reshape(H, W) < scene.contact_band) & (exact.draw_id == 0), length


def shadow_errors(img: np.ndarray, exact: Any, unshadowed: Any, scene: ShadowScene | None = None,
                  cam: Any = None, contact: tuple[np.ndarray, float] | None = None) -> dict[str, Any]:
    """``rmse``, ``wrong`` and ``gap_px`` (module docstring) of a GPU image against the exact shadow.

    Parameters
    ----------
    img : numpy.ndarray
        (H, W, 4) uint8 or float GPU image.
    exact, unshadowed : ReferenceFrame
        The reference with ``shadows="exact"`` and with ``shadows="none"``.
    scene : ShadowScene, optional
        For ``gap_px`` (its contact line); None: no gap figure.
    cam : Camera, optional
        The scene's camera (with ``scene``).
    contact : (numpy.ndarray, float), optional
        :func:`contact_band`'s answer, computed once per scene (instead of ``scene`` and ``cam``).

    Returns
    -------
    dict
        ``rmse``, ``wrong``, ``gap_px`` (None without a scene), ``n_pixels``.
    """
    a = img[..., :3].astype(np.float64) / (255.0 if img.dtype == np.uint8 else 1.0)
    ex = np.clip(exact.rgba[..., :3], 0.0, 1.0)
    un = np.clip(unshadowed.rgba[..., :3], 0.0, 1.0)
    inner = _interior(exact.draw_id)
    d = (np.clip(a, 0, 1) - ex)[inner]
    rmse = float(np.sqrt(np.mean(d * d))) if d.size else float("nan")
    lum = lambda x: x.mean(axis=-1)   # noqa: E731
    g, e, u = lum(a), lum(ex), lum(un)
    truly_lit = np.abs(u - e) <= 1 / 255
    truly_dark = (u - e) >= 16 / 255
    spurious = truly_lit & (u - g > 8 / 255)
    missing = truly_dark & (np.abs(u - g) < np.abs(g - e))
    wrong = (spurious | missing) & inner
    out = {"rmse": rmse, "wrong": float(wrong.sum() / max(int(inner.sum()), 1)), "gap_px": None,
           "n_pixels": int(inner.sum())}
    if contact is None and scene is not None and cam is not None:
        contact = contact_band(exact, scene, cam)
    if contact is not None:
        band, length = contact
        out["gap_px"] = float((missing & band).sum() / length) if length > 0 else None
    return out


def run_shadow_bench(scenes: Sequence[str] = tuple(SHADOW_SCENES), size: tuple[int, int] = (256, 256),
                     quick: bool = False, frames: int = 5, warmup: int = 1, backend: str = "auto",
                     progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The sweep: per scene and configuration, ms per frame and the errors against the exact shadow.

    Parameters
    ----------
    scenes : sequence of str, optional
        Keys of :data:`SHADOW_SCENES`.
    size : (int, int), optional
        The frame size of the error sweep.
    quick : bool, optional
        A small sweep (2 map sizes x 2 filters x 2 biases).
    frames, warmup : int, optional
        Timed and warm-up frames per configuration (shadows on and off interleaved).
    backend : str, optional
        The context backend.
    progress : callable, optional
        Called with a line per finished configuration.

    Returns
    -------
    dict
        ``configs`` (one record per scene x configuration), ``off`` (ms with shadows off per scene),
        ``machine``, ``size``.
    """
    from ..gl.renderer import Renderer
    from ..reference import render_reference
    from .run import machine_info, summarize

    sweep = _QUICK if quick else SHADOW_SWEEP
    configs: list[dict] = []
    off_ms: dict[str, dict] = {}
    with Renderer(size=tuple(size), backend=backend) as r:
        info = machine_info(r)
        for name in scenes:
            sc = SHADOW_SCENES[name]
            cam = sc.camera()
            base = _light_settings(1024, ("hard", 1), (0.002, 0.0))
            t0 = time.perf_counter()
            exact = render_reference(sc.build(base), size=size, camera=cam, dtype="f4", shadows="exact")
            none = render_reference(sc.build(base), size=size, camera=cam, dtype="f4", shadows="none")
            ref_s = time.perf_counter() - t0
            contact = contact_band(exact, sc, cam)
            off = sc.build({**base, "cast_shadows": False})
            off_ms[name] = summarize(_frame_ms(r, off, cam, frames, warmup))
            for ms_ in sweep["map_size"]:
                for filt in sweep["filter"]:
                    for bias in sweep["bias"]:
                        draws = sc.build(_light_settings(ms_, filt, bias))
                        t = _frame_ms(r, draws, cam, frames, warmup)
                        img = r.render(draws, camera=cam).rgba
                        err = shadow_errors(img, exact, none, contact=contact)
                        rec = {"scene": name, "map_size": ms_, "filter": filt[0], "kernel": filt[1],
                               "bias": bias[0], "slope_bias": bias[1], "ms": summarize(t), **err,
                               "reference_s": ref_s}
                        configs.append(rec)
                        if progress is not None:
                            progress(_label(rec) + f": {rec['ms']['median']:.2f} ms, rmse {err['rmse']:.4g}")
    for name in scenes:
        recs = [c for c in configs if c["scene"] == name]
        for i in pareto_front([(c["ms"]["median"], c["rmse"]) for c in recs]):
            recs[i]["pareto"] = True
    return {"configs": configs, "off": off_ms, "machine": info, "size": list(size)}


def _frame_ms(r: Any, draws: list, cam: Any, frames: int, warmup: int) -> list[float]:
    """Milliseconds per ``r.render(draws)`` (readback included) after ``warmup`` frames."""
    from .run import interleave

    return interleave({"frame": lambda: r.render(draws, camera=cam)}, frames, warmup)["frame"]


def _label(c: dict) -> str:
    f = c["filter"] if c["filter"] == "hard" else f"{c['filter']} {c['kernel']}"
    b = f"bias {c['bias']:g}" + (f" + slope {c['slope_bias']:g}" if c["slope_bias"] else "")
    return f"{c['scene']} {c['map_size']} {f} {b}"


def advise_shadows(results: dict, budget: float = 1 / 255) -> list[dict]:
    """Per scene: the fastest configuration with ``rmse <= budget`` (``config`` None when none meets it).

    Parameters
    ----------
    results : dict
        :func:`run_shadow_bench`'s result.
    budget : float, optional
        The RMSE budget (default 1/255).

    Returns
    -------
    list of dict
        ``scene``, ``budget``, ``config`` and, when nothing meets it, ``closest`` (the lowest RMSE).
    """
    out = []
    for name in dict.fromkeys(c["scene"] for c in results["configs"]):
        recs = [c for c in results["configs"] if c["scene"] == name]
        ok = [c for c in recs if c["rmse"] <= budget]
        best = min(ok, key=lambda c: (c["ms"]["median"], c["rmse"])) if ok else None
        out.append({"scene": name, "budget": budget, "config": best,
                    "closest": None if ok else min(recs, key=lambda c: c["rmse"])})
    return out


def shadow_markdown(results: dict, advice: list[dict] | None = None) -> str:
    """The sweep as a markdown table (Pareto points starred) and the advice.

    Parameters
    ----------
    results : dict
        :func:`run_shadow_bench`'s result.
    advice : list of dict, optional
        :func:`advise_shadows`'s answers.

    Returns
    -------
    str
        Markdown.
    """
    lines = ["| scene | map | filter | bias | slope | ms | rmse | wrong | gap px | pareto |",
             "|---|---:|---|---:|---:|---:|---:|---:|---:|:-:|"]
    for c in results["configs"]:
        f = c["filter"] if c["filter"] == "hard" else f"{c['filter']} {c['kernel']}"
        gap = "" if c["gap_px"] is None else f"{c['gap_px']:.2f}"
        lines.append(f"| {c['scene']} | {c['map_size']} | {f} | {c['bias']:g} | {c['slope_bias']:g} | "
                     f"{c['ms']['median']:.2f} | {c['rmse']:.4f} | {c['wrong']:.4f} | {gap} | "
                     f"{'*' if c.get('pareto') else ''} |")
    for name, off in results.get("off", {}).items():
        lines.append(f"\n{name}: shadows off {off['median']:.2f} ms per frame")
    for a in advice or []:
        if a["config"] is not None:
            c = a["config"]
            lines.append(f"\nadvice {a['scene']} @ rmse <= {a['budget']:.5g}: {_label(c)} "
                         f"({c['ms']['median']:.2f} ms, rmse {c['rmse']:.4g})")
        else:
            c = a["closest"]
            lines.append(f"\nadvice {a['scene']} @ rmse <= {a['budget']:.5g}: nothing measured meets it; closest "
                         f"{_label(c)} (rmse {c['rmse']:.4g}, {c['ms']['median']:.2f} ms)")
    return "\n".join(lines)

