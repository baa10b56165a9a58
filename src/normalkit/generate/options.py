"""The options of normal-map generation, declared once (:mod:`normalkit.options`): the API's defaults, the CLI's
``generate`` options, the batch manifest's columns and the studio's controls all come from :class:`GenerateOptions`.

``strength`` 8 is chosen for a *typical* input: an 8-bit photo or colour texture of 512² to 2048² used as
height (luminance in [0, 1]). On the base-colour textures of the glTF test assets (DamagedHelmet 2048²,
SheenChair's fabric and wood 512²) it gives median tilts of 5-14° and 90th percentiles of 14-31°, a map
that reads clearly in a render; strength 1 leaves their median tilt under 2° (nearly flat).
See docs/conventions.md ("Height and strength").
"""

from __future__ import annotations

from dataclasses import dataclass

from ..options import Options, option

#: At most this many detail bands (band i blurs with sigma 2^(i-1): 8 bands reach sigma 64;
#: a blur costs O(sigma) per texel).
MAX_BANDS = 8
KERNEL_NAMES = ("central", "sobel", "sobel5", "scharr", "prewitt")
SOURCES = ("luminance", "average", "max", "min", "r", "g", "b", "alpha")
EDGES = ("wrap", "clamp")
GREEN = ("opengl", "directx")
#: Named weights for the detail bands; band i is the height blurred with sigma 0, 1, 2, 4, 8 ... texels.
DETAIL_PRESETS: dict[str, tuple[float, ...]] = {
    "none": (1.0,),
    "fine": (0.7, 0.3),
    "medium": (0.4, 0.3, 0.2, 0.1),
    "coarse": (0.1, 0.2, 0.3, 0.4),
    "all": (0.2, 0.2, 0.2, 0.2, 0.2),
}
_SLIDER = "slider"
#: The ranges of the surface maps' options (generate/surface.py checks its arguments against the same numbers)
AO_RADIUS = (1, 1024)
AO_DIRECTIONS = (4, 256)
CURVATURE_BLUR_MAX = 64.0
ROUGHNESS_RADIUS_MAX = 256.0


@dataclass(frozen=True)
class GenerateOptions(Options):
    """How ``normalkit generate`` turns an image into a normal map (docs/conventions.md, "Height and strength")."""

    operation = "generate"

    strength: float = option(8.0, "k: n ~ (-k dh/dx, -k dh/dy, 1), derivatives per texel (negative: as --invert)",
                             control={"widget": _SLIDER, "min": 0, "max": 64, "step": 0.1, "label": "Strength"})
    blur: float = option(0.0, "Gaussian pre-blur sigma (at most the image's size)", lo=0, unit="texels",
                         metavar="SIGMA", stage="height",
                         control={"widget": _SLIDER, "max": 16, "step": 0.1, "label": "Blur"})
    min_z: float = option(0.0, "limit slopes so that n.z >= Z", lo=0, hi=1, hi_open=True, metavar="Z",
                          control={"widget": _SLIDER, "max": 0.99, "step": 0.01, "label": "Min z"})
    kernel: str = option("sobel", "derivative kernel; all have unit gain on a ramp, so they differ in noise, not look",
                         choices=KERNEL_NAMES, control={"label": "Kernel"})
    source: str = option("luminance", "how colour becomes height", choices=SOURCES, stage="height",
                         control={"label": "Height from"})
    detail: str | None = option(None, "detail preset: weights of bands blurred with sigma 0, 1, 2, 4, ...",
                                choices=tuple(DETAIL_PRESETS), exclusive="detail", control={"label": "Detail"})
    scales: tuple[float, ...] | None = option(None, "weights of detail bands (sigma 0, 1, 2, 4, ...)",
                                              metavar="W1,W2,...", exclusive="detail", max_items=MAX_BANDS,
                                              control={"label": "Or band weights (sigma 0, 1, 2, 4 ...)",
                                                       "placeholder": "e.g. 1,0.5,0.25"})
    edges: str = option("wrap", "wrap: tileable (seamless output); clamp: one-sided differences at the border",
                        choices=EDGES, stage="height", control={"label": "Edges"})
    y: str = option("opengl", "green convention written (directx: green down)", choices=GREEN,
                    control={"label": "Green"})
    invert: bool = option(False, "dark is high", stage="height", control={"label": "Invert (dark is high)"})
    seamless: bool = option(False, "make an image that does not tile tile: blend its height with half-shifted copies",
                            stage="height", control={"label": "Make seamless (for photos that do not tile)"})
    dequantize: bool = option(False, "smooth away 8-bit terraces in the height",
                              stage="height", control={"label": "Dequantise 8-bit terraces"})
    dither: bool = option(False, "dither 8-bit output (grain instead of banding)",
                          control={"label": "Dither 8-bit output"})
    bits: int = option(8, "integer output depth", choices=(8, 16), control={"label": "Bits", "panel": "download"})
    compression: int = option(1, "PNG deflate level (0 stores, 1 fast, 9 small)", lo=0, hi=9, metavar="LEVEL")
    # the maps beside the normal map (--height, --ao, --curvature, --roughness: generate/surface.py), of the same relief
    ao_radius: int = option(16, "ambient occlusion: how far a texel looks for its horizon", lo=AO_RADIUS[0],
                            hi=AO_RADIUS[1],
                            unit="texels", metavar="TEXELS",
                            control={"widget": _SLIDER, "max": 128, "step": 1, "label": "AO radius", "panel": "maps"})
    ao_directions: int = option(16, "ambient occlusion: horizon directions per texel", lo=AO_DIRECTIONS[0],
                                hi=AO_DIRECTIONS[1], metavar="N",
                                control={"widget": _SLIDER, "min": 4, "max": 64, "step": 1, "label": "AO directions",
                                         "panel": "maps"})
    curvature_radius: float = option(8.0, "curvature: the bump radius written as full white (mid-grey is flat)",
                                     lo=0, lo_open=True, unit="texels", metavar="TEXELS",
                                     control={"widget": _SLIDER, "min": 0.5, "max": 64, "step": 0.5,
                                              "label": "Curvature radius", "panel": "maps"})
    curvature_blur: float = option(1.0, "curvature: Gaussian smoothing of the relief first (8-bit terraces)", lo=0,
                                   hi=CURVATURE_BLUR_MAX, unit="texels", metavar="SIGMA",
                                   control={"widget": _SLIDER, "max": 8, "step": 0.1, "label": "Curvature smoothing",
                                            "panel": "maps"})
    roughness_radius: float = option(4.0, "roughness: how far the relief's normals are averaged (a Gaussian's "
                                     "sigma): fine relief within it reads as rough", lo=0, lo_open=True,
                                     hi=ROUGHNESS_RADIUS_MAX, unit="texels", metavar="SIGMA",
                                     control={"widget": _SLIDER, "min": 0.5, "max": 32, "step": 0.5,
                                              "label": "Roughness radius", "panel": "maps"})
    roughness_base: float = option(0.4, "roughness: the surface's own roughness where the relief is flat", lo=0,
                                   hi=1, metavar="R",
                                   control={"widget": _SLIDER, "max": 1, "step": 0.01, "label": "Roughness base",
                                            "panel": "maps"})

    @property
    def weights(self) -> str | tuple[float, ...] | None:
        """The detail bands: a preset's name, weights, or None (one band)."""
        return self.detail or self.scales


DEFAULTS = GenerateOptions()
