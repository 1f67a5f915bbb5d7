"""``shadelab verify``: a scene on the GPU held to the float64 reference, with the verdict printed."""

from __future__ import annotations

from pathlib import Path

from ..errors import InvalidArgumentError

__all__ = ["verify_scene"]


def verify_scene(scene_file: str, *, size: tuple[int, int] | None = None, backend: str = "auto",
                 threshold: float = 2 / 255, out: str | None = None) -> int:
    """Render a scene file on the GPU and with the float64 reference, print how they compare.

    ``shadelab verify``: interior pixels must be within ``threshold``, the others pass the 3x3
    neighbourhood compare; texel knife edges are left out (``docs/TESTING_IMAGES.md``).

    Parameters
    ----------
    scene_file : str
        A ``.toml`` or ``.json`` scene file.
    size : (int, int), optional
        Overrides the scene's size.
    backend : str
        The GL backend (``"auto"``, ``"egl"``, ``"osmesa"``).
    threshold : float
        The largest difference (0..1 scale) of an interior pixel.
    out : str, optional
        A folder for gpu.png, reference.png and diff.png (and .npy for float targets).

    Returns
    -------
    int
        0 when they agree, 1 when they do not.

    Raises
    ------
    InvalidArgumentError
        If the file is not a scene file, the scene's samples are not 0 or 4, or ``out`` cannot be a folder.
    """
    import numpy as np

    import shadelab as sl

    from ..formats import pixel_format
    from ..reference import interior_mask, render_reference, texel_knife_edges, to_uint8
    from .compare import diff_image, neighborhood_compare

    if not scene_file.lower().endswith((".toml", ".json")):
        raise InvalidArgumentError(f"scene: expected a .toml or .json file, got {scene_file!r}")
    scene = sl.Scene.load(scene_file)
    if size is not None:
        scene.size = size
    if scene.samples not in (0, 4):
        raise InvalidArgumentError(f"samples: the reference models 0 or 4 samples, the scene has {scene.samples}")
    out_dir = None if out is None else Path(out)
    if out_dir is not None:  # created as render-many and bench create theirs
        if out_dir.exists() and not out_dir.is_dir():
            raise InvalidArgumentError(f"--out: expected a folder, got the file {out!r}")
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            first = (str(exc).splitlines() or [type(exc).__name__])[0]
            raise InvalidArgumentError(f"--out: cannot create the folder {out!r}: {first}") from None
    with sl.Renderer(scene.size, backend=backend, samples=scene.samples, dtype=scene.dtype, hdr=scene.hdr,
                     srgb=scene.srgb, reversed_z=scene.camera.reversed_z) as r:
        gpu = scene.render(r).rgba
        renderer = r.info.renderer
    draws = scene.draws()
    ref = render_reference(draws, size=scene.size, camera=scene.camera, clear_color=scene.background,
                           dtype=scene.dtype, hdr=scene.hdr, srgb=scene.srgb, samples=scene.samples,
                           reversed_z=scene.camera.reversed_z, driver=renderer, lights=scene.lights)
    drv = ref.driver
    assert drv is not None
    # a driver the reference has not measured is held with its model's tolerance (docs/HARD_CASES.md)
    threshold = threshold if drv.exact else max(threshold, drv.tolerance)
    fmt = pixel_format(scene.dtype)
    want = to_uint8(ref.rgba) if fmt.unorm8 else ref.rgba
    if ref.layers is None:
        # interior: the 3x3 neighbourhood is one draw (its shading is continuous across its
        # triangles), or one triangle of a flat-shaded draw
        flat = np.array([e.shading == "flat" for _, e in draws] + [False])
        ids = np.where(flat[ref.draw_id], ref.triangle_id + 1, 0) * (len(draws) + 1) + ref.draw_id + 1
    else:  # blended: pixels that saw the same sequence of triangles
        ids = ref.fragment_ids()
    inner = interior_mask(ids) & ref.coverage
    if scene.samples:
        inner &= ref.coverage_fraction == 1.0
    # texel knife edges: float32 texcoords may pick the other texel there (or, under a threshold of
    # 2/255, the other 8-bit bilinear weight: a one-code flip)
    bilinear = threshold < 2 / 255 - 1e-12
    knife = texel_knife_edges(ref, draws, bilinear)
    opaque = [(m, e) for m, e in draws if e.blend == "opaque"]
    if len(opaque) < len(draws):  # what blended draws cover: the opaque surface beneath is sampled too
        under = render_reference(opaque, size=scene.size, camera=scene.camera, dtype=scene.dtype,
                                 hdr=scene.hdr, srgb=scene.srgb, reversed_z=scene.camera.reversed_z, driver=drv,
                                 lights=scene.lights)
        knife |= texel_knife_edges(under, opaque, bilinear)
    shadow_knife = ref.shadow_knife if ref.shadow_knife is not None else np.zeros_like(knife)
    texel_knife, knife = knife, knife | shadow_knife   # shadow maps: the lookup's knife edges, left out too
    alpha_knife = ref.alpha_knife if ref.alpha_knife is not None else np.zeros_like(knife)
    knife = knife | alpha_knife   # alpha == alpha_cutoff within float32 rounding: kept or discarded (alpha_test.py)
    inner &= ~knife
    scale = 255.0 if fmt.unorm8 else 1.0
    d = np.abs(gpu.astype(np.float64) - want.astype(np.float64)).max(axis=-1) / scale
    inner_bad = inner & (d > threshold + 1e-12)
    nb = neighborhood_compare(gpu, want, threshold=threshold, mask=~inner & ~knife)
    w, h = scene.size
    print(f"renderer:  {renderer}")
    print(f"reference: shadelab.reference (float64), {w}x{h}, dtype {scene.dtype}, samples {scene.samples}, "
          f"driver model {drv.name}" + ("" if drv.exact else f" (not measured: threshold {threshold:.6g})"))
    print(f"interior:  {int(inner.sum())} pixels, largest difference {d[inner].max(initial=0.0) * scale:.6g}"
          f"{'/255' if scale == 255.0 else ''}, {int(inner_bad.sum())} over {threshold:.6g}")
    print(f"edges:     {int((~inner & ~knife).sum())} pixels, {nb.n_failed} fail the 3x3 neighbourhood compare")
    if texel_knife.any():
        print(f"left out:  {int(texel_knife.sum())} texel knife-edge pixels (either texel or weight is right)")
    if shadow_knife.any():
        print(f"left out:  {int(shadow_knife.sum())} shadow knife-edge pixels (a shadow-map comparison within "
              "rounding: either answer is right)")
    if alpha_knife.any():
        print(f"left out:  {int(alpha_knife.sum())} alpha-test knife-edge pixels (alpha within 2**-16 of alpha_cutoff)")
    if out_dir is not None:
        sl.to_pil(gpu).save(out_dir / "gpu.png")
        sl.to_pil(want).save(out_dir / "reference.png")
        sl.to_pil(diff_image(gpu, want)).save(out_dir / "diff.png")
        if fmt.is_float:
            np.save(out_dir / "gpu.npy", gpu)
            np.save(out_dir / "reference.npy", ref.rgba)
        print(f"images:    {out_dir}/gpu.png, reference.png, diff.png")
    ok = not inner_bad.any() and nb.passed
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1
