"""The defaults of normal-map generation: one definition, read by the API, the CLI and the studio.

``strength`` 8 is chosen for a *typical* input: an 8-bit photo or colour texture of 512² to 2048² used as
height (luminance in [0, 1]). On the base-colour textures of the glTF test assets (DamagedHelmet 2048²,
SheenChair's fabric and wood 512²) it gives median tilts of 5-14° and 90th percentiles of 14-31°, a map
that reads clearly in a render; strength 1 leaves their median tilt under 2° (nearly flat).
See docs/conventions.md ("Height and strength").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class GenerateDefaults:
    strength: float = 8.0
    kernel: str = "sobel"
    edges: str = "wrap"
    source: str = "luminance"
    blur: float = 0.0
    min_z: float = 0.0
    y: str = "opengl"
    bits: int = 8
    compression: int = 1

    def to_dict(self) -> dict:
        return asdict(self)


DEFAULTS = GenerateDefaults()

#: At most this many detail bands (band i blurs with sigma 2^(i-1): 8 bands reach sigma 64;
#: a blur costs O(sigma) per texel).
MAX_BANDS = 8
