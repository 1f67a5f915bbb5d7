"""The float64 NumPy reference every GPU image is held to, independent of GL.

It implements the same algorithm as ``shaders/basic_effect.*`` and ``shaders/chunks/*.glsl`` in
float64, so that the GPU image minus the reference image is float32 rounding; and it ray-casts exact
analytic surfaces lit with the very same :func:`shade`.  The modules, in the order of one frame:

* :mod:`.lighting` -- the GLSL lighting twins and the effect state in view space
* :mod:`.raster` -- clipping, triangle set-up, the fill rule, fragments, interpolation
* :mod:`.textures` -- texels, wrap modes, filtering, the mip chain and level of detail
* :mod:`.shading` -- per-draw preparation and per-fragment shading, the fragment tail
* :mod:`.output` -- blending, draw order, the target's clamps, :class:`ReferenceFrame`, masks
* :mod:`.pipeline` -- :func:`render_reference` executing a :class:`~shadelab.plan.FramePlan`
* :mod:`.shadowmap` -- the per-light visibility hook and the model of the GPU's shadow maps
* :mod:`.analytic` -- analytic surfaces and :func:`render_analytic`
* :mod:`.drivers` -- what GL leaves to the implementation (:data:`LLVMPIPE`, :class:`DriverModel`)
* :mod:`.visibility` -- the exact shadow: float64 rays from shaded points to a light (:class:`Occluders`)
* :mod:`.exact_shadows` -- ``render_reference(shadows="exact")``: that shadow as a visibility model

Every public name is re-exported here (``from shadelab.reference import render_reference``).
"""

from ..formats import HALF_MAX, to_half
from ..lights import LightingState, ViewDirectionalLight, ViewPointLight, ViewSpotLight
from .analytic import (
                       AnalyticSurface,
                       analytic_box,
                       analytic_ellipsoid,
                       analytic_plane,
                       analytic_sphere,
                       render_analytic,
)
from .drivers import GENERIC, LLVMPIPE, DriverModel, as_driver, detect_driver
from .exact_shadows import exact_model, plan_occluders  # registers render_reference(shadows="exact")
from .lighting import (
                       ATTENUATION_MIN_DENOM,
                       ShadeMaterial,
                       add_light,
                       apply_fog,
                       attenuation_factor,
                       effect_material,
                       fog_visibility,
                       guarded_pow,
                       lambert,
                       light_vector,
                       lighting_state,
                       material_with_color,
                       safe_normalize,
                       shade,
                       shade_parts,
                       smoothstep,
                       specular_term,
                       spot_factor,
                       view_vector,
)
from .output import (
                       ReferenceFrame,
                       blend_over,
                       draw_order,
                       interior_mask,
                       output_clamp,
                       texel_knife_edges,
                       to_uint8,
                       triangle_order,
)
from .pipeline import MSAA4_POSITIONS, render_reference
from .shadowmap import (
                       VISIBILITY_MODELS,
                       ReferenceShadowMap,
                       map_visibility,
                       rasterize_shadow_map,
                       register_visibility_model,
)
from .textures import (
                       TEXTURE_FILTER_BITS,
                       fast_log2,
                       mip_chain,
                       sample_texture,
                       sample_texture_mipmapped,
                       texture_texels,
                       unpremultiply,
)
from .visibility import Occluders, light_visibility, segments_occluded, triangles_of

__all__ = [
    # GLSL twins (chunks/lighting.glsl, chunks/structures.glsl, chunks/fog.glsl)
    "ATTENUATION_MIN_DENOM",
    "HALF_MAX",
    "safe_normalize",
    "guarded_pow",
    "lambert",
    "specular_term",
    "attenuation_factor",
    "smoothstep",
    "spot_factor",
    "add_light",
    "light_vector",
    "view_vector",
    "shade",
    "shade_parts",
    "material_with_color",
    "fog_visibility",
    "apply_fog",
    # state
    "ShadeMaterial",
    "ViewDirectionalLight",
    "ViewPointLight",
    "ViewSpotLight",
    "LightingState",
    "lighting_state",
    "effect_material",
    # rendering
    "ReferenceFrame",
    "render_reference",
    # shadows (the per-light visibility hook and the shadow-map model)
    "VISIBILITY_MODELS",
    "register_visibility_model",
    "ReferenceShadowMap",
    "rasterize_shadow_map",
    "map_visibility",
    "to_uint8",
    "output_clamp",
    "interior_mask",
    "draw_order",
    "blend_over",
    # textures
    "TEXTURE_FILTER_BITS",
    "texture_texels",
    "sample_texture",
    "texel_knife_edges",
    "MSAA4_POSITIONS",
    "triangle_order",
    "sample_texture_mipmapped",
    "mip_chain",
    "fast_log2",
    "to_half",
    "unpremultiply",
    # analytic
    "AnalyticSurface",
    "analytic_sphere",
    "analytic_ellipsoid",
    "analytic_plane",
    "analytic_box",
    "render_analytic",
    # driver models
    "DriverModel",
    "LLVMPIPE",
    "GENERIC",
    "as_driver",
    "detect_driver",
    # the exact shadow
    "Occluders",
    "light_visibility",
    "segments_occluded",
    "triangles_of",
    "exact_model",
    "plan_occluders",
]
