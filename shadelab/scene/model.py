"""Scenes: a camera, meshes with transforms and effects, and render settings.

A :class:`Scene` can be built in code or loaded from a TOML or JSON file
(the format is documented in ``docs/SCENES.md``)::

    scene = shadelab.Scene.load("examples/torus.toml")
    frame = scene.render()                 # its own Renderer, released after
    scene.save("copy.json")                # TOML or JSON, by suffix

A scene file is validated as a whole before anything is drawn: every error
names the key path and the problem (``meshes[1].effect.specular_power:
expected >= 0, got -1``), and unknown keys are rejected with a did-you-mean.

The dictionary form (:meth:`Scene.to_dict` / :meth:`Scene.from_dict`) is the
file form; a scene round-trips through it exactly.  :func:`apply_overrides`
sets values in it by key path (``"camera.eye"``, ``"meshes[0].transform.rotate[1]"``,
``"effect.diffuse_color"`` for every mesh's effect), which is how
:func:`shadelab.render_many` varies a scene per job.
"""

from __future__ import annotations

import copy
import json
import numbers
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, cast

from .._validate import MAX_COLOR, flag
from ..camera import Camera
from ..color import Color
from ..errors import InvalidArgumentError
from ..formats import DTYPES
from ..frame_lights import frame_lights
from ..gl.target import check_samples, check_size
from ..lights import Light
from ..outputs import check_outputs
from ..plan import SceneDraw

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10 reads TOML with tomli (a dependency there)
    import tomli as tomllib

from .codec import (
    SCENE_FORMAT_VERSION,
    SCENE_KEYS,
    as_int,
    camera_from_dict,
    camera_to_dict,
    check_keys,
    dumps_scene,
    file_format,
    key_error,
    lights_from_list,
    lights_to_list,
    reprefix,
)
from .imports import ImportedFile, import_file
from .meshes import SceneMesh, Transform
from .overrides import apply_overrides

__all__ = ["Scene", "SceneMesh", "Transform"]

# ----------------------------------------------------------------------------- scene


@dataclass(eq=False)
class Scene:
    """What to render: a camera, meshes and the target's settings.

    Parameters
    ----------
    meshes : list of SceneMesh
    camera : Camera
    size : (width, height), default (256, 256)
    samples : MSAA samples (0 = none)
    dtype : "u1" (RGBA8), "f2" or "f4" (float targets)
    hdr : keep per-vertex lit colours above 1 in float targets
    srgb : an sRGB output target (colour encoded with the sRGB transfer function)
    background : the clear colour (RGBA, linear); default opaque black
    base_dir : folder that relative mesh ``file`` paths are read from
        (the scene file's folder for :meth:`load`)
    lights : list of Light
        Scene lights (``[[lights]]``): they light every mesh whose effect has lighting on,
        after the effect's own lights (docs/LIGHTING.md, "Scene lights"); default none
    outputs : sequence of str, optional
        The buffers :meth:`render` reads back when its call names none (``outputs = [...]`` in a
        file; ``shadelab render`` writes each beside the image); None: the colour
    """

    meshes: list[SceneMesh] = field(default_factory=list)
    camera: Camera = field(default_factory=Camera)
    size: tuple[int, int] = (256, 256)
    samples: int = 0
    dtype: str = "u1"
    hdr: bool = False
    srgb: bool = False
    background: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    base_dir: str | None = field(default=None, compare=False)
    lights: list[Light] = field(default_factory=list)
    outputs: tuple[str, ...] | None = None
    #: what a scene file's ``import`` read (None: nothing), for the file form (shadelab.scene.imports)
    _imported: ImportedFile | None = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self.meshes = list(self.meshes)
        if not isinstance(self.lights, (list, tuple)):
            raise key_error("lights", f"expected a list of shadelab lights, got {type(self.lights).__name__}")
        self.lights = list(self.lights)
        frame_lights(self.lights)   # each a light of a registered type, within the limit per type
        for i, m in enumerate(self.meshes):
            if not isinstance(m, SceneMesh):
                raise key_error(f"meshes[{i}]", f"expected a SceneMesh, got {type(m).__name__}")
        if not isinstance(self.camera, Camera):
            raise key_error("camera", f"expected a shadelab.Camera, got {type(self.camera).__name__}")
        try:
            self.size = check_size(self.size)
        except InvalidArgumentError as exc:
            raise reprefix("size", exc) from None
        self.samples = check_samples(as_int("samples", self.samples))  # 0, 1 or a power of two
        if self.dtype not in DTYPES:
            raise key_error("dtype", f"expected one of {', '.join(map(repr, DTYPES))}, got {self.dtype!r}")
        try:
            self.hdr = flag("hdr", self.hdr)
            self.srgb = flag("srgb", self.srgb)
        except InvalidArgumentError as exc:
            raise reprefix(str(exc).split(":", 1)[0], exc) from None
        try:
            self.background = cast("tuple[float, float, float, float]",
                                   tuple(Color.from_any(self.background, argname="background")))
        except (InvalidArgumentError, TypeError, ValueError) as exc:
            raise reprefix("background", exc) from None
        if not max(abs(c) for c in self.background) <= MAX_COLOR:
            raise key_error("background", f"expected components with |v| <= {MAX_COLOR:g}, got {list(self.background)}")
        if self.base_dir is not None:
            self.base_dir = os.fspath(self.base_dir)
        if self.outputs is not None:
            self.outputs = check_outputs(self.outputs)

    # -- dict / file forms ----------------------------------------------------
    def to_dict(self, full: bool = False) -> dict[str, Any]:
        """The file form (plain lists, numbers, strings; no None).

        ``full`` writes every effect setting, not only those that differ from
        BasicEffect's defaults (what :func:`apply_overrides` needs to index into).

        Parameters
        ----------
        full : bool, optional
            Write every effect setting, not only those that differ from the defaults.

        Returns
        -------
        dict
            The file form.
        """
        return self._to_dict(full=full)

    def _to_dict(self, full: bool = False, arrays: str = "list", rel_to: str | None = None) -> dict[str, Any]:
        rec = self._imported
        head: dict[str, Any] = {}
        meshes = list(enumerate(self.meshes))
        if rec is not None and arrays == "numpy":
            head["import"] = rec           # the in-memory form: the meshes below are already imported
        own_lights = self.lights
        if rec is not None and arrays == "numpy":
            pass
        elif rec is not None and rec.unchanged(self.meshes, self.lights):
            head["import"] = rec.file_form(self.base_dir, rel_to)   # the file is read again on load
            meshes = meshes[len(rec.meshes):]
            own_lights = self.lights[len(rec.lights):]
        return {
            "version": SCENE_FORMAT_VERSION,
            **head,
            "size": list(self.size),
            "samples": self.samples,
            "dtype": self.dtype,
            "hdr": self.hdr,
            "srgb": self.srgb,
            "background": [float(c) for c in self.background],
            "camera": camera_to_dict(self.camera),
            **({"lights": lights_to_list(own_lights, full)} if own_lights else {}),
            **({"outputs": list(self.outputs)} if self.outputs is not None else {}),
            "meshes": [m.to_dict(full=full, arrays=arrays, base_dir=self.base_dir, path=f"meshes[{i}]",
                                 rel_to=rel_to) for i, m in meshes],
        }

    @classmethod
    def from_dict(cls, d: Any, base_dir: str | os.PathLike | None = None) -> "Scene":
        """Validate and build a scene from its file form (raises :class:`InvalidArgumentError`).

        Parameters
        ----------
        d : dict
            The file form (as read from TOML or JSON).
        base_dir : str or path-like, optional
            The folder relative mesh and texture files are read from.

        Returns
        -------
        Scene
            The scene.

        Raises
        ------
        InvalidArgumentError
            Naming the key path of the first value that is not valid.
        """
        d = check_keys("", d, SCENE_KEYS, what="a scene table")
        if "version" in d:
            v = d["version"]
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v != SCENE_FORMAT_VERSION:
                raise key_error("version", f"expected {SCENE_FORMAT_VERSION}, got {d['version']!r}")
        kw: dict[str, Any] = {}
        if "size" in d:
            try:
                kw["size"] = check_size(d["size"])
            except InvalidArgumentError as exc:
                raise reprefix("size", exc) from None
        if "samples" in d:
            kw["samples"] = as_int("samples", d["samples"])
        if "dtype" in d:
            if d["dtype"] not in DTYPES:
                raise key_error("dtype", f"expected one of {', '.join(map(repr, DTYPES))}, got {d['dtype']!r}")
            kw["dtype"] = d["dtype"]
        for k in ("hdr", "srgb"):
            if k in d:
                try:
                    kw[k] = flag(k, d[k])
                except InvalidArgumentError as exc:
                    raise reprefix(k, exc) from None
        if "background" in d:
            try:
                kw["background"] = tuple(Color.from_any(d["background"], argname="background"))
            except (InvalidArgumentError, TypeError, ValueError) as exc:
                raise reprefix("background", exc) from None
        if "camera" in d:
            kw["camera"] = camera_from_dict(d["camera"])
        if "outputs" in d:
            kw["outputs"] = check_outputs(d["outputs"])     # messages name outputs / outputs[i]
        if "lights" in d:
            kw["lights"] = lights_from_list(d["lights"])
            frame_lights(kw["lights"])   # the limit per type, before the meshes are read
        meshes = d.get("meshes", [])
        if not isinstance(meshes, (list, tuple)):
            raise key_error("meshes", f"expected a list of tables ([[meshes]]), got {type(meshes).__name__}")
        rec = None
        if "import" in d:
            rec = d["import"] if isinstance(d["import"], ImportedFile) else import_file(d["import"], base_dir)
        first = 0 if rec is None or isinstance(d["import"], ImportedFile) else len(rec.meshes)
        kw["meshes"] = [SceneMesh.from_dict(m, f"meshes[{first + i}]", base_dir) for i, m in enumerate(meshes)]
        if rec is not None and first:      # read from the file now: its meshes first, its camera unless given
            if "size" not in kw and "camera" not in kw and rec.size is not None:
                kw["size"] = rec.size      # load_scene's: the field of view the file's camera was framed for
            kw["meshes"] = rec.copies() + kw["meshes"]
            kw.setdefault("camera", copy.copy(rec.camera))
            kw["lights"] = rec.light_copies() + kw.get("lights", [])
        scene = cls(base_dir=None if base_dir is None else os.fspath(base_dir), **kw)
        if rec is not None:
            scene._imported = rec
        return scene

    @classmethod
    def from_file(cls, path: str | os.PathLike, **opts: Any) -> "Scene":
        """Import a glTF, OBJ+MTL, PLY or STL file: :func:`shadelab.load_scene` (the same function).

        Parameters
        ----------
        path : str or path-like
            The file.
        **opts
            :func:`shadelab.load_scene`'s keyword arguments (``shading``, ``lighting``, ``size``).

        Returns
        -------
        Scene
            One scene mesh per node instance, with its world matrix, material and texture.

        Raises
        ------
        InvalidArgumentError
            Naming the file and the item (see :func:`shadelab.load_scene`).
        """
        from .importer import load_scene

        return load_scene(path, **opts)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Scene":
        """Read a ``.toml`` or ``.json`` scene file (relative mesh files are read from its folder).

        Parameters
        ----------
        path : str or path-like
            The ``.toml`` or ``.json`` file.

        Returns
        -------
        Scene
            The scene.

        Raises
        ------
        InvalidArgumentError
            When the file is missing, not UTF-8 text, not valid TOML/JSON, or a value is not valid.
        """
        p = Path(path)
        if not p.is_file():
            raise InvalidArgumentError(f"scene: no such file: {str(p)!r}")
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise InvalidArgumentError(f"{str(p)}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
        return cls.loads(text, file_format(p), base_dir=p.parent.resolve(), source=str(p))

    @classmethod
    def loads(cls, text: str, fmt: str = "toml", *, base_dir: str | os.PathLike | None = None,
              source: str = "<string>") -> "Scene":
        """Parse scene text in ``fmt`` ("toml" or "json").

        Parameters
        ----------
        text : str
            The scene text.
        fmt : {"toml", "json"}, optional
            Its format.
        base_dir : str or path-like, optional
            The folder relative mesh and texture files are read from.
        source : str, optional
            What error messages call the text (a file name).

        Returns
        -------
        Scene
            The scene.

        Raises
        ------
        InvalidArgumentError
            When the text does not parse, ``fmt`` is neither format, or a value is not valid.
        """
        if fmt == "toml":
            try:
                d = tomllib.loads(text)
            except tomllib.TOMLDecodeError as exc:
                raise InvalidArgumentError(f"{source}: invalid TOML: {exc}") from None
        elif fmt == "json":
            try:
                d = json.loads(text)
            except json.JSONDecodeError as exc:
                raise InvalidArgumentError(f"{source}: invalid JSON: {exc}") from None
        else:
            raise InvalidArgumentError(f"fmt: expected 'toml' or 'json', got {fmt!r}")
        return cls.from_dict(d, base_dir=base_dir)

    def dumps(self, fmt: str = "toml") -> str:
        """The scene as TOML or JSON text (file paths relative to its ``base_dir``).

        Parameters
        ----------
        fmt : {"toml", "json"}, optional
            The format.

        Returns
        -------
        str
            The text.

        Raises
        ------
        InvalidArgumentError
            When ``fmt`` is neither format.
        """
        return dumps_scene(self.to_dict(), fmt)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the scene as ``.toml`` or ``.json`` (by suffix).

        Mesh and texture files are written relative to the folder it is saved in, so the saved file
        loads from there.

        Parameters
        ----------
        path : str or path-like
            The file to write, ending in ``.toml`` or ``.json``.

        Returns
        -------
        Path
            ``path``.

        Raises
        ------
        InvalidArgumentError
            When the suffix is neither format.
        """
        p = Path(path)
        text = dumps_scene(self._to_dict(rel_to=str(p.parent.resolve())), file_format(p))
        p.write_text(text, encoding="utf-8")
        return p

    def copy(self) -> "Scene":
        """An independent copy (effects and lights are copied, meshes shared: they are immutable).

        Returns
        -------
        Scene
            The copy.
        """
        return Scene.from_dict(self._to_dict(full=True, arrays="numpy"), base_dir=self.base_dir)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scene":
        """A new scene with values set by key path (see :func:`apply_overrides`).

        Parameters
        ----------
        overrides : mapping of str to object
            Key path (``"camera.eye[0]"``, ``"meshes[1].effect.alpha"``) -> value.

        Returns
        -------
        Scene
            The new scene (this one is unchanged).

        Raises
        ------
        InvalidArgumentError
            Naming the key path of the first value that is not valid.
        """
        d = apply_overrides(self._to_dict(full=True, arrays="numpy"), overrides)
        return Scene.from_dict(d, base_dir=self.base_dir)

    # -- rendering ------------------------------------------------------------
    def draws(self) -> list[SceneDraw]:
        """(mesh, effect) pairs with each effect's ``world`` set from its transform.

        Each pair is a :class:`~shadelab.plan.SceneDraw` that also carries the scene's lights and
        camera and the mesh's object id, so that ``renderer.render(scene.draws())`` and
        ``render_reference(scene.draws(), size=scene.size)`` are lit and viewed as
        :meth:`render` draws them (a call's own ``lights=`` / ``camera=`` win; ``lights=[]``
        draws without the scene lights).

        Returns
        -------
        list of SceneDraw
            One pair per scene mesh, in order.

        Raises
        ------
        InvalidArgumentError
            When a mesh file cannot be read.
        """
        out = []
        seen: set[int] = set()
        lights = tuple(self.lights)
        for i, m in enumerate(self.meshes):
            mesh = m.resolve(self.base_dir, f"meshes[{i}]")
            effect = m.effect
            if id(effect) in seen:  # one effect on several meshes: each draw needs its own world
                effect = effect.copy()
            seen.add(id(m.effect))
            effect.world = m.transform.world()
            out.append(SceneDraw(mesh, effect, i if m.id is None else m.id, lights, self.camera))
        return out

    def render(self, renderer: Any = None, *, with_depth: bool = False, outputs: Any = None):
        """Render into a :class:`~shadelab.Frame`.

        Without ``renderer`` a Renderer of the scene's size, samples and dtype
        is created (on the default backend) and released after.  A given
        renderer is resized to the scene's settings (it keeps its context,
        program cache and mesh buffers, which is what makes many frames fast).

        Parameters
        ----------
        renderer : Renderer, optional
            The renderer to draw with (resized to the scene); None: a new one, released after.
        with_depth : bool, optional
            Also read the depth buffer.
        outputs : sequence of str, optional
            The buffers to read back, as :meth:`Renderer.render`'s (``"normal"``, ``"object_id"``:
            the mesh's ``id``, else its index in :attr:`meshes`, ``"triangle_id"`` ...); None: the
            scene's :attr:`outputs` (None there too: the colour).

        Returns
        -------
        Frame
            The frame.

        Raises
        ------
        InvalidArgumentError
            When a mesh file cannot be read or a draw is not valid.
        ContextUnavailable
            When no renderer is given and no GL context can be created.
        """
        from ..gl.renderer import Renderer

        draws = self.draws()
        if outputs is None:
            outputs = self.outputs
        if renderer is None:
            with Renderer(self.size, samples=self.samples, dtype=self.dtype, hdr=self.hdr, srgb=self.srgb,
                          reversed_z=self.camera.reversed_z) as r:
                return r.render(draws, camera=self.camera, clear_color=self.background, with_depth=with_depth,
                                lights=self.lights, outputs=outputs)
        renderer.resize(self.size, self.samples, self.dtype, self.srgb)
        old_hdr = renderer.hdr
        renderer.hdr = self.hdr
        try:
            return renderer.render(draws, camera=self.camera, clear_color=self.background, with_depth=with_depth,
                                   lights=self.lights, outputs=outputs)
        finally:
            renderer.hdr = old_hdr

    def __repr__(self) -> str:
        w, h = self.size
        names = [m.name or m.primitive or (os.path.basename(m.file) if m.file else "mesh") for m in self.meshes]
        return f"Scene({w}x{h}, dtype={self.dtype!r}, samples={self.samples}, meshes={names})"
