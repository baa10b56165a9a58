"""normalkit studio --bake REPORT.json: a bake's maps in the Baked tab and its low-poly with its normal map in
the 3D view (the routes through FastAPI's test client, the page in Chromium)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from normalkit.bake.examples import bumpy_sphere_pair
from normalkit.io import decode_image_bytes, read_image, write_gltf
from normalkit.scene import Instance, Scene

from .test_cli import run

pytest.importorskip("fastapi")
pytest.importorskip("embreex")
from fastapi.testclient import TestClient  # noqa: E402

from normalkit.web.app import create_app  # noqa: E402
from normalkit.web.session import Session  # noqa: E402

MAPS = {"ao": "ao.png", "curvature": "c.exr", "height": "h.png"}


@pytest.fixture(scope="module")
def baked(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bake")
    high, low = bumpy_sphere_pair(subdivisions=5)
    write_gltf(folder / "high.glb", Scene(instances=[Instance(high, np.eye(4))]))
    write_gltf(folder / "rock_low.glb", Scene(instances=[Instance(low, np.eye(4))]))
    args = ["bake", "--high", str(folder / "high.glb"), "--low", str(folder / "rock_low.glb"), "-o",
            str(folder / "n.png"), "--size", "128", "--extrusion", "0.1", "--max-distance", "0.2", "--ao-rays", "8",
            "--report", str(folder / "bake.json"), "--y", "directx"]
    for name, file in MAPS.items():
        args += [f"--{name}", str(folder / file)]
    code, _, err = run(*args)
    assert code == 0, err
    return folder


@pytest.fixture
def client(baked):
    session = Session(bake=str(baked / "bake.json"), builtins=False)
    with TestClient(create_app(session, host="127.0.0.1", port=8765), base_url="http://127.0.0.1:8765",
                    headers={"X-Normalkit-Token": session.token}) as c:
        yield c
    session.close()


def test_the_bake_report_names_its_inputs_and_outputs(baked):
    report = json.loads((baked / "bake.json").read_text())
    assert report["inputs"]["low"] == str((baked / "rock_low.glb").resolve()) and report["inputs"]["y"] == "directx"
    assert set(report["outputs"]) == {"normal", *MAPS}


def test_the_studio_serves_the_bakes_maps_and_its_low_poly(client, baked):
    state = client.get("/api/state").json()
    assert state["bake"]["name"] == "rock_low.glb" and state["bake"]["maps"][0] == "normal"
    assert set(state["bake"]["maps"]) == {"normal", *MAPS}
    ao = decode_image_bytes(client.get("/api/bake/map.png", params={"map": "ao"}).content)
    assert np.array_equal(ao[..., 0], read_image(baked / "ao.png").pixels)  # an 8-bit file as it is
    normal = decode_image_bytes(client.get("/api/bake/map.png", params={"map": "normal"}).content)
    stored = read_image(baked / "n.png").pixels
    assert np.array_equal(normal[..., 1], 255 - stored[..., 1])  # DirectX on disk, OpenGL for the 3D view
    curv = decode_image_bytes(client.get("/api/bake/map.png", params={"map": "curvature"}).content)[..., 0]
    radius = json.loads((baked / "bake.json").read_text())["maps"]["curvature"]["radius"]
    h = read_image(baked / "c.exr").pixels
    assert np.abs(curv.astype(int) - np.round((0.5 + 0.5 * np.clip(h * radius, -1, 1)) * 255)).max() <= 1
    mesh = client.get("/api/bake/mesh").json()
    assert mesh["name"] == "rock_low.glb" and mesh["triangles"] == len(bumpy_sphere_pair()[1].faces)
    r = client.get("/api/bake/map.png", params={"map": "thickness"})
    assert r.status_code == 400 and "map" in r.json()["error"]


def test_a_studio_without_a_bake_says_so(tmp_path):
    session = Session(builtins=True)
    with TestClient(create_app(session, host="127.0.0.1", port=8765), base_url="http://127.0.0.1:8765",
                    headers={"X-Normalkit-Token": session.token}) as c:
        assert c.get("/api/state").json()["bake"] is None
        r = c.get("/api/bake/mesh")
        assert r.status_code == 400 and "--bake" in r.json()["error"]
    session.close()


def test_cli_refuses_what_is_not_a_bake_report_before_serving(tmp_path, baked):
    for content, word in (("{", "not JSON"), ('{"inputs": {}}', "not a bake report"),
                          (json.dumps({"inputs": {"low": "x.glb"}, "outputs": {"normal": str(tmp_path / "gone.png")}}),
                           "is not there")):
        p = tmp_path / "r.json"
        p.write_text(content)
        code, _, err = run("studio", "--bake", str(p))
        assert code == 2 and word in err and "r.json" in err and len(err.strip().splitlines()) == 1, err


# ---------------------------------------------------------------- in the browser
@pytest.fixture(scope="module")
def server(baked):
    from .test_studio import CHROMIUM, serving

    if CHROMIUM is None:
        pytest.skip("chromium is not installed (make sysdeps installs Debian's chromium)")
    pytest.importorskip("playwright")
    with serving(Session(bake=str(baked / "bake.json"))) as url_session:
        yield url_session


def test_the_page_shows_the_baked_maps_and_the_low_poly_with_its_normal_map(server, baked):
    from playwright.sync_api import sync_playwright

    from .test_studio import ARGS, CHROMIUM, _canvas

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        page = b.new_page(viewport={"width": 1400, "height": 900}, bypass_csp=True)
        problems: list[str] = []
        page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
        page.goto(server[0] + "/")
        page.wait_for_function("document.body.dataset.ready === '1'", timeout=90_000)
        page.click('[data-view="baked"]')
        page.select_option("#baked_map", "ao")
        # waits for what the page shows, not for a fixed time (a busy machine took longer than 1.5 s here)
        page.wait_for_function("document.querySelector('#flat_caption').innerText.includes('ao map')",
                               timeout=60_000)
        page.click('[data-view="3d"]')
        page.select_option("#mesh", "bake")
        page.wait_for_function("document.querySelector('#gl_caption').innerText.startsWith('rock_low.glb')",
                               timeout=60_000)
        page.evaluate("window.studio.fixedSize = [320, 240]; window.studio.draw()")
        page.wait_for_timeout(800)
        assert page.inner_text("#gl_caption").startswith("rock_low.glb")
        mapped = _canvas(page)
        # the bake's own map, not the generated one: a new Strength repaints the map and leaves this view alone
        before = int(page.evaluate("document.body.dataset.painted || 0"))
        page.fill("#strength_n", "40")
        page.dispatch_event("#strength_n", "input")
        page.wait_for_function(f"Number(document.body.dataset.painted || 0) > {before}", timeout=30_000)
        page.evaluate("window.studio.draw()")
        page.wait_for_timeout(800)
        same = _canvas(page)
        page.select_option("#shading", "vertex")
        page.dispatch_event("#shading", "change")
        page.wait_for_timeout(800)
        smooth = _canvas(page)
        b.close()
    both = (mapped[..., 3] > 0) & (smooth[..., 3] > 0)
    assert both.mean() > 0.2
    # the bumps of the baked map show on the low-poly (and only where the map is applied)
    diff = np.abs(mapped[..., :3].astype(int) - smooth[..., :3].astype(int)).max(axis=2)[both]
    assert (diff > 12).mean() > 0.05, (diff > 12).mean()
    assert np.abs(mapped.astype(int) - same.astype(int)).max() <= 1
    assert problems == []
