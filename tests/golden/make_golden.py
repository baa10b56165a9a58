"""Re-make the golden images of tests/test_render.py (only after a deliberate change of the look):

    .venv/bin/python tests/golden/make_golden.py
"""

from pathlib import Path

import numpy as np

from normalkit import scenes
from normalkit.io import write_image
from normalkit.render import Camera, Light, Renderer, RenderSettings

HERE = Path(__file__).parent
SIZE = (128, 96)


def golden_settings(name: str) -> RenderSettings:
    eye, target = scenes.CAMERAS[name]
    # over black: the RGB of the images is what a viewer shows of the frame on black, edges included
    return RenderSettings(size=SIZE, camera=Camera(eye=eye, target=target), lights=[Light(vector=(-0.6, 0.7, 0.6))],
                          background=(0.0, 0.0, 0.0))


def main() -> None:
    r = Renderer()
    for name in ("rocks-sphere", "brick-wall", "cube"):
        res = r.render(scenes.builtin(name, size=256), golden_settings(name))
        write_image(HERE / f"{name}.png", np.ascontiguousarray(res.pixels[..., :3]), compression=9, overwrite=True)


if __name__ == "__main__":
    main()
