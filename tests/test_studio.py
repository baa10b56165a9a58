"""normalkit studio: the routes through FastAPI's test client (security, options, byte-identical downloads),
and the page in Debian's Chromium through Playwright (controls, uploads, reload, the WebGL2 render against
`normalkit render` through moderngl)."""

from __future__ import annotations

import contextlib
import os
import shutil
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from normalkit.io import decode_image_bytes, write_image

from .conftest import periodic_height
from .test_cli import run

fastapi = pytest.importorskip("fastapi")
from fastapi.testclient import TestClient  # noqa: E402

from normalkit.web.app import create_app, webgl_source  # noqa: E402
from normalkit.web.session import Session  # noqa: E402


@pytest.fixture
def images(tmp_path):
    h = periodic_height(64, seed=4)
    rgb = np.stack([h, np.roll(h, 9, 0), np.roll(h, 5, 1)], -1)
    return {
        "grey8": write_image(tmp_path / "grey8.png", np.round(h * 255).astype(np.uint8)),
        "grey16": write_image(tmp_path / "grey16.png", np.round(h * 65535).astype(np.uint16)),
        "rgb": write_image(tmp_path / "rgb.png", np.round(rgb * 255).astype(np.uint8)),
        "rgba": write_image(tmp_path / "rgba.png", np.round(np.dstack([rgb, h]) * 255).astype(np.uint8)),
    }


@pytest.fixture
def client(images):
    session = Session([str(images["rgb"])])
    with TestClient(create_app(session, host="127.0.0.1", port=8765), base_url="http://127.0.0.1:8765",
                    headers={"X-Normalkit-Token": session.token}) as c:  # as the page sends it
        c.session_ = session
        yield c
    session.close()


def post(client, path, data, **headers):
    return client.post(path, content=data, headers={"X-Normalkit-Token": client.session_.token, **headers})


def test_state_lists_the_command_line_image_first_with_the_cli_defaults(client):
    from normalkit.generate import DEFAULTS

    s = client.get("/api/state").json()
    assert s["images"][0]["name"] == "rgb.png" and [i["name"] for i in s["images"][1:]] == ["rocks.png", "bricks.png"]
    options = {o["name"]: o for o in s["options"]}
    assert options["strength"]["default"] == DEFAULTS.strength and options["kernel"]["default"] == "sobel"
    assert "scharr" in options["kernel"]["choices"] and "alpha" in options["source"]["choices"]
    assert "/api/map.png" in client.get("/openapi.json").json()["paths"]


def test_the_map_follows_the_options_and_bad_ones_are_refused_by_name(client):
    """A value the declaration refuses is a 422 naming the field as the query spells it (min_z); one that only
    the image can refuse (a blur larger than it, an unknown image) a 400."""
    weak = decode_image_bytes(client.get("/api/map.png?image=i1&strength=1").content).astype(int)
    strong = decode_image_bytes(client.get("/api/map.png?image=i1&strength=40&kernel=scharr").content).astype(int)
    assert weak.shape == (64, 64, 3) and np.abs(strong[..., :2] - 128).mean() > 5 * np.abs(weak[..., :2] - 128).mean()
    for q, status, word in (("strength=abc", 422, "strength:"), ("strength=nan", 422, "strength:"),
                            ("kernel=laplace", 422, "kernel: expected one of"), ("image=none", 400, "image"),
                            ("blur=1e9", 400, "blur"), ("min_z=1", 422, "min_z: expected a number in [0, 1)"),
                            ("max=7", 400, "max"), ("invert=maybe", 422, "invert:"), ("y=%C3%A9", 422, "y:"),
                            ("scales=1,2&detail=fine", 400, "not allowed with"), ("strenght=3", 422, "strenght")):
        r = client.get(f"/api/map.png?image=i1&{q}")
        assert r.status_code == status and word in r.json()["error"], (q, r.text)
        assert "--" not in r.json()["error"], r.text  # the API's names, not the command line's


@pytest.mark.parametrize("kind", ["grey8", "grey16", "rgb", "rgba"])
@pytest.mark.parametrize("opts", [{}, {"strength": "12", "kernel": "sobel5", "detail": "fine", "y": "directx"},
                                  {"bits": "16", "blur": "1.5", "invert": "1", "edges": "clamp", "min_z": "0.4"}])
def test_the_download_is_the_commands_output_byte_for_byte(client, images, tmp_path, kind, opts):
    up = post(client, f"/api/images?name={kind}.png", images[kind].read_bytes()).json()
    q = "&".join(f"{k}={v}" for k, v in opts.items())
    r = client.get(f"/api/download?image={up['id']}&{q}")
    assert r.status_code == 200 and r.headers["content-disposition"] == f'attachment; filename="{kind}_normal.png"'
    command = client.get(f"/api/command?image={up['id']}&{q}").json()["command"]
    out = tmp_path / f"{kind}_normal.png"
    words = command.split()[1:]
    words[words.index("-o") + 1] = str(out)
    words[1] = str(images[kind])
    assert run(*words)[0] == 0
    assert r.content == out.read_bytes()


def test_other_formats_download_too(client):
    for fmt, magic in (("tga", b""), ("tif", b"II*\x00"), ("exr", b"\x76\x2f\x31\x01")):
        r = client.get(f"/api/download?image=i2&format={fmt}")
        assert r.status_code == 200 and r.content.startswith(magic) and f"rocks_normal.{fmt}" in \
            r.headers["content-disposition"]


def test_hostile_requests_are_refused(client, images):
    assert client.get("/api/state", headers={"Host": "evil.example"}).status_code == 400  # DNS rebinding
    assert client.get("/api/state", headers={"Host": "localhost:8765"}).status_code == 200
    data = images["grey8"].read_bytes()
    r = client.post("/api/images", content=data, headers={"Content-Type": "text/plain", "X-Normalkit-Token": ""})
    assert r.status_code == 403  # no token
    for path in ("/api/state", "/api/map.png?image=i1", "/api/download?image=i1"):  # another site's <img>/<script>
        r = client.get(path, headers={"X-Normalkit-Token": "guess"})
        assert r.status_code == 403 and r.headers["content-type"] == "application/json", path
    r = post(client, "/api/images", data, Origin="http://evil.example")
    assert r.status_code == 403
    before = len(client.get("/api/state").json()["images"])
    r = client.get("/api/map.png?image=i1&y=x%0d%0aX-Injected:%20yes")
    assert r.status_code == 422 and "x-injected" not in {k.lower() for k in r.headers}
    r = post(client, "/api/images?name=..%2F..%2Fetc%2Fpasswd", b"not an image")
    assert r.status_code == 400 and "passwd" in r.json()["error"] and "/etc" not in r.json()["error"]
    import struct
    import zlib

    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))

    bomb = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 100000, 100000, 8, 2, 0, 0, 0))
            + chunk(b"IEND", b""))
    r = post(client, "/api/images?name=bomb.png", bomb)
    assert r.status_code == 400 and "over the limit" in r.json()["error"]
    r = post(client, "/api/images", data, **{"Content-Length": str(1 << 40)})
    assert r.status_code in (400, 413)
    assert len(client.get("/api/state").json()["images"]) == before  # a bad upload changes nothing


def test_uploads_get_distinct_ids_and_stay_after_a_reload(client, images):
    a = post(client, "/api/images?name=same.png", images["grey8"].read_bytes()).json()
    b = post(client, "/api/images?name=same.png", images["rgb"].read_bytes()).json()
    assert a["id"] != b["id"]
    listed = {i["id"]: i for i in client.get("/api/state").json()["images"]}  # what a reloaded page asks for
    assert a["id"] in listed and b["id"] in listed
    ma = client.get(f"/api/map.png?image={a['id']}").content
    mb = client.get(f"/api/map.png?image={b['id']}").content
    assert ma != mb


def test_a_superseded_preview_is_dropped(client):
    assert client.get("/api/map.png?image=i1&view=map&seq=5").status_code == 200
    assert client.get("/api/map.png?image=i1&view=map&seq=4").status_code == 204
    assert client.get("/api/map.png?image=i1&view=map&seq=6").status_code == 200


def test_the_pages_shaders_are_the_renderers(client):
    from normalkit.render.programs import shader_source, with_defines

    for name in ("mesh.vert", "mesh.frag"):
        es = client.get(f"/shaders/{name}?defines=HAS_NORMAL_MAP").text
        desktop = with_defines(shader_source(name), ("HAS_NORMAL_MAP",))
        assert es.startswith("#version 300 es\nprecision highp float;\nprecision highp int;\n")
        assert es.split("\n", 3)[3] == desktop.replace("#version 330 core\n", "", 1)
    assert webgl_source("mesh.frag").count("Frame tangent_frame(") == 1  # frame.glsl included once
    assert client.get("/shaders/x.glsl").status_code == 404
    assert client.get("/shaders/mesh.frag?defines=a;b").status_code == 400


def test_check_and_meshes(client, tmp_path):
    from normalkit.generate import normals_from_height
    from normalkit.io.png import encode_png

    n = normals_from_height(periodic_height(96, seed=5), strength=30, y="directx", bits=8)
    r = post(client, "/api/check?name=dx.png", encode_png(n))
    assert r.status_code == 200 and r.json()["convention"] == "directx" and r.json()["file"] == "dx.png"
    r = post(client, "/api/convert?name=dx.png&source_y=directx&to=opengl&bits=16", encode_png(n))
    back = decode_image_bytes(r.content)
    assert r.status_code == 200 and back.dtype == np.uint16 and "dx_opengl.png" in r.headers["content-disposition"]
    assert np.abs(back[..., 1].astype(int) // 257 + n[..., 1].astype(int) - 255).max() <= 1  # green flipped
    r = post(client, "/api/convert?name=dx.png&to=sideways", encode_png(n))
    assert r.status_code == 422 and r.json()["error"].startswith("to: expected one of opengl, directx")
    m = client.get("/api/mesh/torus").json()
    assert m["triangles"] > 1000 and len(m["tangent"]) > 0
    assert client.get("/api/mesh/teapot").status_code == 400
    obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n"
    r = post(client, "/api/mesh?name=tri.obj", obj)
    assert r.status_code == 200 and r.json()["triangles"] == 1
    r = post(client, "/api/mesh?name=nouv.obj", b"v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n")
    assert r.status_code == 400 and "texture coordinates" in r.json()["error"]


def _stored_image(doc, texture: int) -> bytes:
    """The bytes a GLB stores for a texture's image (pygltflib, not normalkit's reader)."""
    view = doc.bufferViews[doc.images[doc.textures[texture].source].bufferView]
    return doc.binary_blob()[view.byteOffset or 0:(view.byteOffset or 0) + view.byteLength]


@pytest.mark.parametrize("name", ["NormalTangentMirrorTest.glb", "DamagedHelmet.glb", "SheenChair.glb"])
def test_a_models_own_materials_come_with_its_images_as_stored(client, asset, name):
    """POST /api/mesh sends the model's parts (index ranges by material), each material's glTF factors and the
    images its slots read, as the file stores them: compared with the GLB read by pygltflib."""
    import base64

    import pygltflib

    path = asset(name)
    r = post(client, f"/api/mesh?name={name}", path.read_bytes())
    assert r.status_code == 200, r.text
    m = r.json()
    doc = pygltflib.GLTF2().load(str(path))
    assert len(m["materials"]) == len(doc.materials)
    assert sum(q["count"] for q in m["parts"]) == 3 * m["triangles"]
    assert [q["first"] for q in m["parts"]] == list(np.cumsum([0] + [q["count"] for q in m["parts"]][:-1]))
    used = {q["material"] for q in m["parts"]}
    assert None not in used and len(used) == len({p.material for mesh in doc.meshes for p in mesh.primitives})
    slots = {"base": lambda g: g.pbrMetallicRoughness.baseColorTexture, "normal": lambda g: g.normalTexture,
             "metallic_roughness": lambda g: g.pbrMetallicRoughness.metallicRoughnessTexture,
             "occlusion": lambda g: g.occlusionTexture, "emissive": lambda g: g.emissiveTexture}
    for ours, theirs in zip(m["materials"], doc.materials, strict=True):
        assert np.allclose(ours["base_color"], theirs.pbrMetallicRoughness.baseColorFactor or [1, 1, 1, 1])
        assert np.isclose(ours["roughness"], 1.0 if theirs.pbrMetallicRoughness.roughnessFactor is None
                          else theirs.pbrMetallicRoughness.roughnessFactor)
        for slot, get in slots.items():
            ref = get(theirs)
            k = ours["textures"][slot]
            assert (k is None) == (ref is None), slot
            if ref is not None:
                assert base64.b64decode(m["images"][k]["data"]) == _stored_image(doc, ref.index), slot


def test_cli_studio_refuses_a_bad_image_before_serving(tmp_path):
    """(A port in use: tests/test_hardening.py.)"""
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"nope")
    code, _, err = run("studio", str(bad))
    assert code == 2 and "bad.png" in err


# ---------------------------------------------------------------- in the browser
CHROMIUM = shutil.which("chromium")
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu",
        "--disable-background-networking", "--disable-component-update", "--no-first-run"]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (make sysdeps installs Debian's chromium)")
    pytest.importorskip("playwright")
    folder = tmp_path_factory.mktemp("studio")
    img = write_image(folder / "photo.png", np.round(periodic_height(128, seed=2) * 255).astype(np.uint8))
    with serving(Session([str(img)])) as url_session:
        yield url_session


@contextlib.contextmanager
def serving(session):
    """The command's server (make_server, as it is configured) for a session, on a free port of 127.0.0.1."""
    from normalkit.web.app import make_server

    srv, sock, port = make_server(session, host="127.0.0.1", port=0)
    t = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    t.start()
    while not srv.started:
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}", session
    finally:
        srv.should_exit = True
        t.join(timeout=10)
        session.close()


@pytest.fixture(scope="module")
def browser(server):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


@pytest.fixture
def page(browser, server):
    # the tests' own scripts (wait_for_function's strings) are evals, which the page's CSP refuses: these pages
    # bypass it; test_the_page_runs_under_its_own_csp loads the page under it
    page = browser.new_page(viewport={"width": 1400, "height": 900}, bypass_csp=True)
    problems: list[str] = []
    page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
    page.on("console", lambda m: problems.append(f"{m.type}: {m.text}") if m.type == "error" else None)
    page.goto(server[0] + "/")
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=90_000)
    page.problems = problems
    yield page
    page.close()


def test_the_page_loads_clean_and_shows_the_command_line_image_first(page, server):
    assert page.locator("#image option").first.inner_text().startswith("photo.png")
    assert page.evaluate("document.documentElement.lang") == "en"
    unlabeled = page.evaluate("""[...document.querySelectorAll('input, select, textarea')].filter(e =>
        !e.labels?.length && !e.getAttribute('aria-label')).map(e => e.id)""")
    assert unlabeled == []
    seq = int(page.evaluate("document.body.dataset.seq"))
    page.select_option("#image", index=1)  # the built-in rocks, for the picture
    page.dispatch_event("#image", "change")
    page.wait_for_function(f"Number(document.body.dataset.seq) > {seq}", timeout=30_000)
    page.wait_for_timeout(500)
    shot = server[1].folder / "studio.png"
    page.screenshot(path=str(shot))
    if os.environ.get("NORMALKIT_WRITE_DOCS"):  # the README's picture, made by this test
        shutil.copy(shot, Path(__file__).parents[1] / "docs" / "img" / "studio.png")
    assert page.problems == []


def test_the_page_runs_under_its_own_csp(browser, server):
    """The Content-Security-Policy the server sends (only this origin's scripts, styles and fetches; blob: and
    data: images) lets the whole page run: it gets ready, draws the 3D view, and logs no violation."""
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    problems: list[str] = []
    page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
    page.on("console", lambda m: problems.append(f"{m.type}: {m.text}")
            if m.type == "error" or "Content Security Policy" in m.text else None)
    try:
        response = page.goto(server[0] + "/")
        assert "script-src 'self'" in response.headers["content-security-policy"]
        page.wait_for_selector("body[data-ready='1']", state="attached", timeout=90_000)
        page.select_option("#image", index=1)
        page.wait_for_timeout(1500)
    finally:
        page.close()
    assert problems == []


def test_a_control_changes_the_map_and_the_command(page):
    seq = int(page.evaluate("document.body.dataset.seq"))
    page.fill("#strength_n", "30")
    page.dispatch_event("#strength_n", "input")
    page.wait_for_function(f"Number(document.body.dataset.seq) > {seq}", timeout=30_000)
    page.wait_for_function("document.getElementById('command').value.includes('--strength 30')", timeout=30_000)
    assert page.input_value("#strength") == "30"
    page.reload()  # a new page counts its requests afresh: none of them may be taken for a stale one
    page.wait_for_function("document.body.dataset.ready === '1' && Number(document.body.dataset.seq) >= 1",
                           timeout=90_000)
    assert page.problems == []


def test_upload_reload_and_a_bad_upload(page, tmp_path):
    p = write_image(tmp_path / "mine.png", np.round(periodic_height(32, seed=8) * 255).astype(np.uint8))
    page.set_input_files("#file", str(p))
    page.wait_for_function("[...document.querySelectorAll('#image option')].some(o => o.text.startsWith('mine.png'))",
                           timeout=30_000)
    page.reload()
    page.wait_for_function("document.body.dataset.ready === '1'", timeout=90_000)
    assert any(t.startswith("mine.png") for t in page.locator("#image option").all_inner_texts())
    n = page.locator("#image option").count()
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nbroken")
    page.set_input_files("#file", str(bad))
    page.wait_for_function("document.getElementById('message').className === 'error'", timeout=30_000)
    assert "broken.png" in page.inner_text("#message") and page.locator("#image option").count() == n


def _canvas(page) -> np.ndarray:
    import base64

    url = page.evaluate("document.getElementById('gl').toDataURL('image/png')")
    return decode_image_bytes(base64.b64decode(url.split(",", 1)[1]))


def _browser_frame(page, **changes) -> np.ndarray:
    page.evaluate("""(c) => { const s = window.studio; s.fixedSize = [320, 240];
        Object.assign(s.camera, {azimuth: 20, elevation: 15, distance: 3.4, target: [0, 0, 0], fov: 40});
        document.getElementById('azimuth').value = -40; document.getElementById('elevation').value = 40;
        s.overrides = c; }""", changes)
    page.wait_for_timeout(300)
    page.evaluate("window.studio.draw()")
    page.wait_for_timeout(500)
    return _canvas(page)


#: fetch()'s init for a test's own /api/ request from the page: the token the page's meta tag holds
TOKEN_HEADERS = "{headers: {'X-Normalkit-Token': document.querySelector('meta[name=normalkit-token]').content}}"


def _mesh(payload):
    import base64

    from normalkit.mesh import Mesh

    def arr(k, dtype, cols):
        return np.frombuffer(base64.b64decode(payload[k]), dtype).reshape(-1, cols)

    return Mesh(positions=arr("position", "<f4", 3), normals=arr("normal", "<f4", 3), uvs=[arr("uv", "<f4", 2)],
                tangents=arr("tangent", "<f4", 4), faces=arr("index", "<u4", 3).astype(np.int64), material=0)


def _moderngl_frame(session, mesh, *, pbr: dict | None = None, scene=None, nmap=None, **options: bool) -> np.ndarray:
    """The same scene through `normalkit render`'s renderer: the mesh the page drew, its textures, camera, light
    (``scene``: a scene of its own instead, the mesh and the generated map left out)."""
    pytest.importorskip("moderngl")
    from normalkit.render import Camera, Light, Renderer, RenderSettings
    from normalkit.scene import ImageData, Instance, Material, Scene, TextureRef
    from normalkit.web.session import normals

    entry = session.images["i2"]
    nmap = normals(entry) if nmap is None else nmap  # the default options
    albedo = entry.pixels[..., :3]
    a, e = np.radians(20), np.radians(15)
    eye = (3.4 * np.sin(a) * np.cos(e), 3.4 * np.sin(e), 3.4 * np.cos(a) * np.cos(e))
    la, le = np.radians(-40), np.radians(40)
    light = (np.sin(la) * np.cos(le), np.sin(le), np.cos(la) * np.cos(le))
    uv = TextureRef(0, uv_scale=(2.0, 2.0))
    mat = Material(base_color_texture=uv, normal_texture=TextureRef(1, uv_scale=(2.0, 2.0)), **(pbr or {}))
    if scene is None:
        scene = Scene(instances=[Instance(mesh, np.eye(4))], materials=[mat],
                      images=[ImageData(b"", "", "albedo", albedo), ImageData(b"", "", "normal", nmap)])
    settings = RenderSettings(size=(320, 240), camera=Camera(eye=eye, target=(0, 0, 0), fov=40.0),
                              lights=[Light(vector=light)], samples=1)
    if pbr is not None:  # the studio's PBR view: its slider's 1 is the default key light, the studio environment
        from normalkit.render import default_lights

        settings.shading = "pbr"
        for name, value in options.items():  # energy_compensation, specular_aa
            setattr(settings, name, value)
        settings.lights = [Light(vector=light, intensity=default_lights("pbr")[0].intensity)]
    return Renderer().render(scene, settings).pixels


def _compare(ref, got):
    both = (ref[..., 3] > 0) & (got[..., 3] > 0)
    diff = np.abs(ref[..., :3].astype(int) - got[..., :3].astype(int))[both]
    return both.mean(), diff.mean(), np.mean(diff.max(axis=1) <= 8)


def _use_rocks(page):
    page.select_option("#image", index=1)  # rocks
    page.dispatch_event("#image", "change")
    page.wait_for_timeout(2000)


def test_the_webgl2_render_agrees_with_normalkit_render(page, server):
    _use_rocks(page)
    sphere = _mesh(page.evaluate(f"fetch('/api/mesh/sphere', {TOKEN_HEADERS}).then(r => r.json())"))
    ref = _moderngl_frame(server[1], sphere)
    covered, mean, within = _compare(ref, _browser_frame(page))
    assert covered > 0.3 and mean <= 2.0 and within >= 0.99, (covered, mean, within)
    covered, mean, within = _compare(ref, _browser_frame(page, yFlip=True))  # green flipped: the check fails
    assert mean > 2.0 or within < 0.99, (mean, within)
    assert page.problems == []


def test_the_webgl2_pbr_render_agrees_with_normalkit_render(page, server):
    """The same chunk files (brdf, ibl, tonemap) in the browser: PBR with the studio environment."""
    _use_rocks(page)
    sphere = _mesh(page.evaluate(f"fetch('/api/mesh/sphere', {TOKEN_HEADERS}).then(r => r.json())"))
    ref = _moderngl_frame(server[1], sphere, pbr={"metallic": 0.6, "roughness": 0.35})
    got = _browser_frame(page, lighting="pbr", metallic=0.6, roughness=0.35)
    covered, mean, within = _compare(ref, got)
    assert covered > 0.3 and mean <= 2.0 and within >= 0.99, (covered, mean, within)
    phong = _moderngl_frame(server[1], sphere)  # and it is not the Blinn-Phong picture
    assert _compare(phong, got)[1] > 4.0
    rough = {"metallic": 1.0, "roughness": 0.9}  # energy compensation: the same GLSL, the same picture
    ref = _moderngl_frame(server[1], sphere, pbr=rough, energy_compensation=True)
    got = _browser_frame(page, lighting="pbr", energyCompensation=True, **rough)
    covered, mean, within = _compare(ref, got)
    assert covered > 0.3 and mean <= 2.0 and within >= 0.99, (covered, mean, within)
    plain = _browser_frame(page, lighting="pbr", **rough)
    assert _compare(plain, got)[1] > 2.0  # and it changes the rough metal
    smooth = {"metallic": 1.0, "roughness": 0.2}  # specular anti-aliasing: the same derivatives, the same picture
    ref = _moderngl_frame(server[1], sphere, pbr=smooth, specular_aa=True)
    got = _browser_frame(page, lighting="pbr", specularAa=True, **smooth)
    covered, mean, within = _compare(ref, got)
    assert covered > 0.3 and mean <= 2.0 and within >= 0.99, (covered, mean, within)
    plain = _browser_frame(page, lighting="pbr", **smooth)
    assert _compare(plain, got)[1] > 0.4  # and it widens the smooth metal's highlights (0.63 here)
    assert page.problems == []


def test_with_mirrored_uvs_ignoring_w_fails_the_check(page, server, tmp_path):
    """A sphere whose UVs run the other way round has w = -1: the frame rule must use it."""
    from normalkit.io import write_gltf
    from normalkit.mesh import uv_sphere
    from normalkit.scene import Instance, Scene

    m = uv_sphere(48, 96)
    m = m.with_(uvs=[np.stack([1.0 - m.uvs[0][:, 0], m.uvs[0][:, 1]], -1)])
    glb = write_gltf(tmp_path / "mirrored.glb", Scene(instances=[Instance(m, np.eye(4))]))
    _use_rocks(page)
    page.set_input_files("#mesh_file", str(glb))
    page.wait_for_function("document.getElementById('message').textContent.includes('mirrored.glb')", timeout=60_000)
    assert page.input_value("#mesh") == "user" and "mirrored.glb" in page.inner_text("#mesh option[value=user]")
    assert "MikkTSpace" in page.inner_text("#message")  # the file has no tangents of its own
    payload = page.evaluate("""fetch('/api/mesh?name=m.glb', {method: 'POST', body: %s,
        headers: {'X-Normalkit-Token': document.querySelector('meta[name=normalkit-token]').content}})
        .then(r => r.json())""" % ("new Uint8Array(" + str(list(glb.read_bytes())) + ")"))
    mesh = _mesh(payload)
    assert (mesh.tangents[:, 3] < 0).mean() > 0.9
    ref = _moderngl_frame(server[1], mesh)
    covered, mean, within = _compare(ref, _browser_frame(page))
    assert covered > 0.2 and mean <= 2.0 and within >= 0.99, (covered, mean, within)
    covered, mean, within = _compare(ref, _browser_frame(page, ignoreW=True))
    assert mean > 2.0 or within < 0.99, (mean, within)


def test_a_loaded_model_is_drawn_with_its_own_materials_as_normalkit_render_draws_it(page, server, asset):
    """Materials "the model's own": each part with its file's material (base colour, normal map with its scale,
    metallic-roughness, occlusion, emission), the same picture as normalkit's renderer given the view's mesh
    and the file's materials and images; "the model's, with the generated normal map" differs from both."""
    from normalkit.io import load_scene
    from normalkit.scene import Instance

    path = asset("NormalTangentMirrorTest.glb")
    _use_rocks(page)
    page.set_input_files("#mesh_file", str(path))
    page.wait_for_function("document.getElementById('message').textContent.includes('material(s)')", timeout=60_000)
    assert page.is_enabled("#materials")
    payload = page.evaluate("window.studio.model()")
    mesh = _mesh(payload)
    scene = load_scene(path)
    scene.lights = []
    scene.instances = [Instance(mesh.with_(faces=mesh.faces[q["first"] // 3:(q["first"] + q["count"]) // 3],
                                           material=q["material"]), np.eye(4)) for q in payload["parts"]]
    ref = _moderngl_frame(server[1], None, pbr={}, scene=scene)
    page.select_option("#materials", "own")
    own = _browser_frame(page, lighting="pbr")
    covered, mean, within = _compare(ref, own)  # mean 0.61; the asset's fine maps are minified here, and where
    # llvmpipe and SwiftShader pick other mip levels a highlight speckles (1 % of the pixels beyond 8 steps)
    assert covered > 0.1 and mean <= 1.0 and within >= 0.98, (covered, mean, within)
    page.select_option("#materials", "generated")
    assert _compare(ref, _browser_frame(page, lighting="pbr"))[1] > 4.0  # the generated map and the image's colour
    page.select_option("#materials", "own-generated")
    mixed = _browser_frame(page, lighting="pbr")
    assert _compare(own, mixed)[1] > 1.0  # its own colours, another normal map
    assert "materials:" in page.inner_text("#gl_caption") and page.problems == []


def test_a_checked_map_file_is_shown_in_3d_as_convert_reads_it(page, server, tmp_path):
    """Check a map, Show it in 3D: a DirectX TGA (which the browser cannot decode) is drawn as its OpenGL
    version, the same picture as normalkit's renderer with that map; and back to the generated map."""
    from normalkit.generate import normals_from_height

    dx = normals_from_height(periodic_height(128, seed=11), strength=12, y="directx", bits=8)
    f = write_image(tmp_path / "theirs.tga", dx)
    _use_rocks(page)
    page.click("[role=tab][data-view='3d']")
    page.set_input_files("#check_file", str(f))
    page.wait_for_function("!document.getElementById('show_checked').disabled", timeout=30_000)
    page.select_option("#conv_from", "directx")
    page.click("#show_checked")
    page.wait_for_function("document.getElementById('message').textContent.includes('shows theirs.tga')",
                           timeout=30_000)
    sphere = _mesh(page.evaluate(f"fetch('/api/mesh/sphere', {TOKEN_HEADERS}).then(r => r.json())"))
    gl = dx.copy()
    gl[..., 1] = 255 - gl[..., 1]  # the same map in OpenGL's convention, flipped here
    ref = _moderngl_frame(server[1], sphere, nmap=gl)
    covered, mean, within = _compare(ref, _browser_frame(page))
    assert covered > 0.3 and mean <= 2.0 and within >= 0.99, (covered, mean, within)
    assert "normal map: theirs.tga" in page.inner_text("#gl_caption")
    page.click("#show_checked")  # back to the generated map
    page.wait_for_function("document.getElementById('message').textContent.includes('generated map')", timeout=30_000)
    assert _compare(ref, _browser_frame(page))[1] > 2.0
    assert page.problems == []


def test_displacement_moves_the_silhouette_by_the_relief_the_map_shows(page, tmp_path):
    """A uniform grey image is a relief of constant height h: displaced by factor k, the unit sphere is a sphere
    of radius 1 + k strength h worldPerUv / (width uvScale), and its silhouette (a circle of radius
    f tan(asin(R / D)) pixels, D the camera's distance) covers the area that radius gives."""
    import base64

    from normalkit.io import decode_image_bytes as decode

    grey = write_image(tmp_path / "grey.png", np.full((128, 128), 128, np.uint8))
    before = int(page.evaluate("document.body.dataset.painted || 0"))
    page.set_input_files("#file", str(grey))
    _painted(page, before)
    _set(page, "#strength_n", "30")
    page.click("[role=tab][data-view='3d']")
    sphere = page.evaluate(f"fetch('/api/mesh/sphere', {TOKEN_HEADERS}).then(r => r.json())")
    m = _mesh(sphere)
    tri = m.positions[m.faces]
    world = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum() / 2
    uv = m.uvs[0][m.faces]
    flat = np.abs(np.cross(uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0])).sum() / 2
    img = page.evaluate("document.getElementById('image').value")
    h = decode(base64.b64decode(page.evaluate(
        f"fetch('/api/height.png?image={img}', {TOKEN_HEADERS}).then(r => r.arrayBuffer()).then(b => "
        "btoa(String.fromCharCode(...new Uint8Array(b))))")))
    h = float(np.asarray(h, float).mean()) / (65535 if h.dtype == np.uint16 else 255)
    assert 0.3 < h < 0.7

    def area(k: float) -> int:
        page.fill("#displacement", str(k))
        page.dispatch_event("#displacement", "input")
        page.wait_for_timeout(800)
        frame = _browser_frame(page)  # 320 x 240, distance 3.4, fov 40
        return int((frame[..., 3] > 127).sum())

    focal = 120 / np.tan(np.radians(20))
    for k in (0.0, 0.5, 1.0):  # the silhouette within the frame
        radius = 1 + k * 30 * h * np.sqrt(world / flat) / (128 * 2)  # UV scale 2
        want = np.pi * (focal * np.tan(np.arcsin(radius / 3.4))) ** 2
        got = area(k)
        assert abs(got / want - 1) < 0.03, (k, radius, got, want)
    assert "displaced by up to" in page.inner_text("#gl_caption") and page.problems == []


@pytest.mark.parametrize("control, action, word", [
    ("#kernel", ("select", "scharr"), "--kernel scharr"),
    ("#source", ("select", "max"), "--source max"),
    ("#detail", ("select", "fine"), "--detail fine"),
    ("#edges", ("select", "clamp"), "--edges clamp"),
    ("#y", ("select", "directx"), "--y directx"),
    ("#invert", ("check", None), "--invert"),
    ("#blur_n", ("fill", "2"), "--blur 2"),
    ("#min_z_n", ("fill", "0.5"), "--min-z 0.5"),
])
def test_each_control_changes_its_option_and_only_that(page, control, action, word):
    page.select_option("#image", index=1)  # rocks: an RGB image, so every source differs
    page.dispatch_event("#image", "change")
    page.wait_for_function("document.getElementById('command').value.includes('rocks.png')", timeout=30_000)
    before = page.input_value("#command")
    seq = int(page.evaluate("document.body.dataset.painted || 0"))
    kind, value = action
    if kind == "select":
        page.select_option(control, value)
    elif kind == "check":
        page.check(control)
    else:
        page.fill(control, value)
    page.dispatch_event(control, "input")
    page.wait_for_function(f"Number(document.body.dataset.painted) > {seq}", timeout=30_000)
    page.wait_for_function(f"document.getElementById('command').value.includes({word!r})", timeout=30_000)
    after = page.input_value("#command")
    assert after.replace(" " + word, "") == before.replace(" " + word, "")  # nothing else changed
    assert page.problems == []


def test_the_pages_download_is_the_commands_output(page, server, tmp_path):
    page.select_option("#image", index=0)
    page.dispatch_event("#image", "change")
    page.fill("#strength_n", "11")
    page.dispatch_event("#strength_n", "input")
    page.select_option("#bits", "16")
    page.dispatch_event("#bits", "input")
    page.wait_for_function("document.getElementById('command').value.includes('--bits 16')", timeout=30_000)
    with page.expect_download(timeout=60_000) as info:
        page.click("#download")
    got = Path(info.value.path()).read_bytes()
    assert info.value.suggested_filename == "photo_normal.png"
    out = tmp_path / "photo_normal.png"
    src = server[1].images["i1"].path
    assert run("generate", str(src), "-o", str(out), "--strength", "11", "--bits", "16")[0] == 0
    assert got == out.read_bytes()


# ------------------------------------------------------------------ layout and feedback
MAIN_CONTROLS = ["#image", "#file", "#strength_n", "#kernel", "#source", "#edges", "#y", "#dither", "#check_file",
                 "#convert", "#format", "#bits", "#command", "#download", "#message"]
GL_CONTROLS = ["#mesh", "#lighting", "#roughness", "#debug", "#uv_scale", "#specular", "#ignore_w"]


def _box(page, selector):
    return page.evaluate("""(s) => { const e = document.querySelector(s);
        const t = e.type === 'checkbox' || e.type === 'file' ? (e.labels[0] || e) : e;
        const r = t.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; }""", selector)


@pytest.mark.parametrize("size", [(1280, 800), (1920, 1080)])
def test_one_screen_no_page_scroll_every_control_reachable_in_its_panel(browser, server, size):
    """The page never scrolls: the preview fills the main area and stays whole on screen while the options
    panel (and, in 3D, the view's own panel) scroll by themselves; Export and the status line never leave."""
    w, h = size
    page = browser.new_page(viewport={"width": w, "height": h}, bypass_csp=True)
    try:
        page.goto(server[0] + "/")
        page.wait_for_function("document.body.dataset.ready === '1'", timeout=90_000)
        for view, controls, preview in (("3d", MAIN_CONTROLS + GL_CONTROLS, "#gl_box"), ("map", MAIN_CONTROLS, "#pan")):
            page.click(f"button[data-view='{view}']")
            page.wait_for_timeout(300)
            doc = page.evaluate("[document.documentElement.scrollWidth, document.documentElement.scrollHeight]")
            assert doc[0] <= w and doc[1] <= h, (view, doc)
            x0, y0, x1, y1 = _box(page, preview)
            assert x0 >= 0 and y0 >= 0 and x1 <= w and y1 <= h and (x1 - x0) * (y1 - y0) > 0.3 * w * h, (view, preview)
            for sel in ("#download", "#command", "#message"):  # not in a scrolling panel: always on screen
                x0, y0, x1, y1 = _box(page, sel)
                assert 0 <= x0 and x1 <= w and 0 <= y0 and y1 <= h, (view, sel)
            for sel in controls:
                page.evaluate("(s) => (document.querySelector(s).labels?.[0] || document.querySelector(s))"
                              ".scrollIntoView({block: 'nearest'})", sel)
                x0, y0, x1, y1 = _box(page, sel)
                assert 0 <= x0 < x1 <= w + 0.5 and 0 <= y0 and y1 <= h + 0.5, (view, sel, (x0, y0, x1, y1))
                assert page.evaluate("[scrollX, scrollY]") == [0, 0], (view, sel)  # its panel scrolled, not the page
            page.screenshot(path=str(server[1].folder / f"layout_{w}_{view}.png"))
    finally:
        page.close()


def _painted(page, before):
    page.wait_for_function(f"Number(document.body.dataset.painted || 0) > {before}", timeout=30_000)


def test_a_typed_value_is_the_one_the_map_and_the_command_use(page):
    before = int(page.evaluate("document.body.dataset.painted || 0"))
    page.fill("#strength_n", "128")  # beyond the slider's end (64), within the option's range
    page.dispatch_event("#strength_n", "input")
    _painted(page, before)
    page.wait_for_function("document.getElementById('command').value.includes('--strength 128')", timeout=30_000)
    assert page.input_value("#strength_n") == "128" and page.input_value("#strength") == "64"
    assert page.problems == []


def test_an_error_shows_beside_its_control_and_in_the_status_line_without_a_server_path(page, server):
    page.fill("#blur_n", "100000")  # more than the image's size: the operation refuses it
    page.dispatch_event("#blur_n", "input")
    page.wait_for_function("document.getElementById('blur_err').textContent !== ''", timeout=30_000)
    beside, status = page.inner_text("#blur_err"), page.inner_text("#message")
    assert beside.startswith("blur:") and status == beside and page.get_attribute("#blur_n", "aria-invalid") == "true"
    for text in (beside, status):
        assert str(server[1].folder) not in text and "/tmp" not in text and "normalkit-" not in text
    before = int(page.evaluate("document.body.dataset.painted || 0"))
    page.fill("#blur_n", "1")
    page.dispatch_event("#blur_n", "input")
    _painted(page, before)
    assert page.inner_text("#blur_err") == "" and page.get_attribute("#blur_n", "aria-invalid") is None
    page.select_option("#format", "tga")  # TGA holds 8 bits: 16 is not offered
    page.dispatch_event("#format", "input")
    assert page.evaluate("document.querySelector('#bits option[value=\"16\"]').disabled")
    assert page.input_value("#bits") == "8"
    page.select_option("#format", "exr")  # a float format: no depth to choose
    page.dispatch_event("#format", "input")
    assert page.is_disabled("#bits")


def _set(page, selector, value):
    before = int(page.evaluate("document.body.dataset.painted || 0"))
    if selector.endswith("_n"):
        page.fill(selector, value)
        page.dispatch_event(selector, "input")
    else:
        page.select_option(selector, value)
        page.dispatch_event(selector, "input")
    page.dispatch_event(selector, "change")
    _painted(page, before)


def test_undo_and_redo_step_through_option_changes(page):
    _set(page, "#strength_n", "20")
    _set(page, "#kernel", "scharr")
    command = lambda: page.input_value("#command")  # noqa: E731
    page.wait_for_function("document.getElementById('command').value.includes('--kernel scharr')", timeout=30_000)
    page.locator("#pan, #gl").first.focus()
    for keys, strength, kernel in (("Control+z", "20", "sobel"), ("Control+z", "8", "sobel"),
                                   ("Control+Shift+z", "20", "sobel"), ("Control+Shift+z", "20", "scharr")):
        before = int(page.evaluate("document.body.dataset.painted || 0"))
        page.keyboard.press(keys)
        _painted(page, before)
        assert page.input_value("#strength_n") == strength and page.input_value("#kernel") == kernel, keys
        page.wait_for_function("(k) => document.getElementById('command').value.includes('scharr') === "
                               "(k === 'scharr')", arg=kernel, timeout=30_000)
    assert ("--strength 20" in command()) and page.problems == []


def test_the_same_upload_twice_is_one_image_and_an_upload_can_be_removed(page, tmp_path):
    p = write_image(tmp_path / "twice.png", np.round(periodic_height(32, seed=9) * 255).astype(np.uint8))
    count = lambda: page.evaluate("[...document.querySelectorAll('#image option')].filter(o => "  # noqa: E731
                                  "o.text.startsWith('twice.png')).length")
    for _ in range(2):
        before = int(page.evaluate("document.body.dataset.painted || 0"))
        page.set_input_files("#file", str(p))
        _painted(page, before)
    assert count() == 1 and page.is_enabled("#remove_image")
    page.click("#remove_image")
    page.wait_for_function("![...document.querySelectorAll('#image option')].some(o => o.text.startsWith('twice.png'))",
                           timeout=30_000)
    assert page.is_disabled("#remove_image")  # the command line's image is not an upload
    assert page.problems == []


def test_a_slider_moving_on_a_large_image_paints_a_reduced_preview_then_the_full_map(page, tmp_path):
    """Live at production sizes: while a slider moves, the map on screen is a reduced preview (every k-th texel),
    laid out at the full map's size; when it stops, the full-resolution map replaces it."""
    big = write_image(tmp_path / "big.png", np.round(periodic_height(2048, seed=3) * 255).astype(np.uint8))
    before = int(page.evaluate("document.body.dataset.painted || 0"))
    page.set_input_files("#file", str(big))
    _painted(page, before)
    page.click("button[data-view='map']")
    before = int(page.evaluate("document.body.dataset.painted || 0"))
    page.evaluate("""() => { const el = document.getElementById('strength'); el.value = '20';
        el.dispatchEvent(new Event('input')); }""")
    page.wait_for_function(f"Number(document.body.dataset.painted || 0) > {before} && "
                           "document.body.dataset.reduced === '1'", timeout=30_000)
    assert "reduced preview (512×512)" in page.inner_text("#message")
    assert "2048×2048 texels" in page.inner_text("#flat_caption")  # laid out as the full map
    page.wait_for_function("document.body.dataset.reduced === '0'", timeout=60_000)
    assert page.inner_text("#message").startswith("2048×2048 map on screen")
    page.wait_for_function("document.getElementById('command').value.includes('--strength 20')", timeout=30_000)
    assert page.problems == []


def test_the_lit_planes_wipe_runs_across_the_plane_with_a_divider(page):
    """The wipe's 0..1 spans the plane as drawn (not the canvas): at 0 all of the plane is mapped, at 1 none of
    it, and a white divider marks where the halves meet."""
    _use_rocks(page)
    page.click("button[data-view='lit']")
    page.wait_for_timeout(1500)

    def at(value):
        page.evaluate(f"() => {{ const w = document.getElementById('wipe'); w.value = '{value}';"
                      " w.dispatchEvent(new Event('input')); }")
        page.wait_for_timeout(600)
        return _canvas(page).astype(int)

    mapped, flat, half = at(0), at(1), at(0.5)
    w = flat.shape[1]
    cols = np.flatnonzero((flat[..., 3] > 0).any(0))  # the plane's columns (the background is transparent)
    left, right = cols.min(), cols.max()
    assert right - left > 0.3 * w
    quarter = slice(left, left + (right - left) // 4)  # the plane's left quarter: the map shows there at 0
    assert np.abs(mapped[:, quarter, :3] - flat[:, quarter, :3]).mean() > 2.0
    white = np.flatnonzero((half[..., :3] > 250).all(2).mean(0) > 0.9)  # a full-height white line
    assert white.size and abs(white.mean() - (left + right) / 2) < 0.02 * w, (white, left, right)
    assert page.problems == []


def _flat(page) -> np.ndarray:
    import base64

    page.evaluate("window.studio.draw()")
    url = page.evaluate("document.getElementById('flat').toDataURL('image/png')")
    return decode_image_bytes(base64.b64decode(url.split(",", 1)[1])).astype(int)


def test_ab_compare_shows_a_kept_option_set_beside_the_current_one_and_swaps(page):
    """Keep as A, change an option: split shows A's map left of the middle and the current (B) right of it, the
    same pixels as "A only" and "off" there, in the 2D map view and in 3D; Swap makes A's options current."""
    page.click("[role=tab][data-view=map]")
    command = "(s) => document.getElementById('command').value.includes(s)"
    _set(page, "#strength_n", "2")
    page.wait_for_function(command, arg="--strength 2", timeout=30_000)
    assert page.is_disabled("#compare")
    page.click("#keep_a")
    page.wait_for_function("!document.getElementById('compare').disabled", timeout=30_000)
    _set(page, "#strength_n", "20")
    page.wait_for_function(command, arg="--strength 20", timeout=30_000)
    views = {}
    for mode in ("off", "a", "split"):
        page.select_option("#compare", mode)
        views[mode] = _flat(page)
    b, a, split = views["off"], views["a"], views["split"]
    mid = round(split.shape[1] / 2)
    assert np.abs(a - b).mean() > 1.0  # strength 2 against 20
    assert np.array_equal(split[30:, :mid - 1], a[30:, :mid - 1])  # below the letters, left of the divider: A
    assert np.array_equal(split[30:, mid + 1:], b[30:, mid + 1:])  # right of it: B
    assert "strength 2 / 20" in page.inner_text("#flat_caption")

    page.click("[role=tab][data-view='3d']")
    frames = {}
    for mode in ("off", "a", "split"):
        page.select_option("#compare", mode)
        frames[mode] = _browser_frame(page).astype(int)
    mid = frames["split"].shape[1] // 2
    assert np.abs(frames["a"] - frames["off"]).mean() > 0.5
    assert np.abs(frames["split"][:, :mid - 1] - frames["a"][:, :mid - 1]).max() <= 1
    assert np.abs(frames["split"][:, mid + 1:] - frames["off"][:, mid + 1:]).max() <= 1

    before = int(page.evaluate("document.body.dataset.painted || 0"))
    page.click("#swap_ab")  # A's options are current again, and the strength-20 map is A now
    _painted(page, before)
    assert page.input_value("#strength_n") == "2"
    page.wait_for_function(command, arg="--strength 2", timeout=30_000)
    page.click("[role=tab][data-view=map]")
    page.select_option("#compare", "a")
    assert np.array_equal(_flat(page), b)
    assert page.problems == []


@pytest.mark.parametrize("tab, words", [("ao", "Ambient occlusion"), ("curvature", "Curvature"),
                                        ("roughness", "roughness estimate")])
def test_a_surface_maps_tab_shows_the_map_its_download_holds(page, tab, words):
    """The AO, curvature and roughness tabs show the server's map of the same relief (what the download holds,
    as 8-bit grey) fitted into the view; the Export row offers it with its command."""
    _use_rocks(page)
    page.click(f"[role=tab][data-view='{tab}']")
    page.wait_for_function("(w) => document.getElementById('flat_caption').textContent.includes(w)", arg=words,
                           timeout=30_000)
    shown = _flat(page)[..., :3]
    assert shown.std() > 2.0  # a map, not an empty view
    assert np.abs(shown[..., 0] - shown[..., 1]).max() <= 1  # a grey map (and grey background), not the normal map
    page.select_option("#map", tab)
    page.dispatch_event("#map", "change")
    page.wait_for_function("(t) => document.getElementById('command').value.includes('--' + t + ' ')", arg=tab,
                           timeout=30_000)
    assert page.problems == []
