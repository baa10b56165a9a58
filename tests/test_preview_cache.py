"""The studio's preview and the command make one map (issue 29's bug: the preview's height cache left out
`seamless`, so ticking "Make seamless" after a preview showed the old map). The cache key is the options that
feed the height stage, tagged where they are declared (`stage="height"`); these tests derive that set from
behaviour and compare the page's map with the command's file."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("fastapi")

from fastapi.testclient import TestClient  # noqa: E402

from normalkit.generate import DEFAULTS, GenerateOptions  # noqa: E402
from normalkit.io import read_image, write_image  # noqa: E402
from normalkit.ops.maps import height_for  # noqa: E402
from normalkit.web.app import create_app  # noqa: E402
from normalkit.web.session import Session  # noqa: E402

from .conftest import periodic_height  # noqa: E402

#: a value other than the default for each option (the test fails when an option is added without one)
OTHER = {"strength": 3.0, "blur": 1.5, "min_z": 0.2, "kernel": "scharr", "source": "max", "detail": "fine",
         "scales": (0.5, 0.5), "edges": "clamp", "y": "directx", "invert": True, "seamless": True, "dequantize": True,
         "dither": True, "bits": 16, "compression": 6, "ao_radius": 4, "ao_directions": 8, "curvature_radius": 2.0,
         "curvature_blur": 0.5, "roughness_radius": 2.0, "roughness_base": 0.7}


def _photo() -> np.ndarray:
    """An RGB image that does not tile (a ramp added), so seamless and edges change its height."""
    h = periodic_height(48, seed=2) + np.linspace(0, 0.5, 48)[None, :]
    rgb = np.stack([h, np.roll(h, 7, 0), 0.5 * h], -1) / 1.6
    return np.round(rgb * 255).astype(np.uint8)


def _height_or_error(pixels, options):
    try:
        return height_for(pixels, options)
    except Exception as exc:  # noqa: BLE001 - a refusal is an answer too (source alpha of a grey image)
        return type(exc).__name__


def _differ(a, b) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return a != b
    return a.shape != b.shape or not np.array_equal(a, b)


def test_the_options_tagged_height_are_exactly_those_the_height_stage_reads():
    """Each option changed alone, on an RGB photo and its grey, from the defaults and from a base with blur and
    dequantisation on (some options matter only with others): the ones that ever change the height are the
    ones tagged."""
    rgb = _photo()
    grey = rgb[..., 0].copy()
    bases = [DEFAULTS, DEFAULTS.replace(blur=1.0, dequantize=True)]
    assert set(OTHER) == set(GenerateOptions.names())
    for o in GenerateOptions.declarations():
        reads = False
        for pixels in (rgb, grey):
            for base in bases:
                value = OTHER[o.name] if OTHER[o.name] != getattr(base, o.name) else getattr(DEFAULTS, o.name)
                reads |= _differ(_height_or_error(pixels, base.replace(**{o.name: value})),
                                 _height_or_error(pixels, base))
        assert reads == (o.spec.stage == "height"), o.name


@pytest.fixture
def studio(tmp_path):
    src = write_image(tmp_path / "photo.png", _photo())
    session = Session([str(src)])
    with TestClient(create_app(session, host="127.0.0.1", port=8765), base_url="http://127.0.0.1:8765",
                    headers={"X-Normalkit-Token": session.token}) as c:
        yield c, src
    session.close()


@pytest.mark.parametrize("name", ["seamless", "invert", "blur", "dequantize", "edges", "source", "strength",
                                  "kernel", "min_z", "y", "detail"])
def test_the_page_map_after_a_preview_is_the_commands_file(studio, tmp_path, name):
    """A preview first (it fills the height cache), then the option changed: the full-size map the page gets is
    the file `normalkit generate` writes with that option, texel for texel."""
    from normalkit.ops import generate

    client, src = studio
    image = client.get("/api/state").json()["images"][0]["id"]
    assert client.get(f"/api/map.png?image={image}").status_code == 200
    value = OTHER[name]
    text = str(value).lower() if isinstance(value, bool) else str(value)
    page = client.get(f"/api/map.png?image={image}&{name}={text}")
    assert page.status_code == 200
    (tmp_path / "page.png").write_bytes(page.content)
    generate(src, tmp_path / "cli.png", DEFAULTS.replace(**{name: value}))
    assert np.array_equal(read_image(tmp_path / "page.png").pixels, read_image(tmp_path / "cli.png").pixels)
