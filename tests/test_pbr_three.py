"""normalkit's PBR path against three.js (npm `three`: GLTFLoader, MeshStandardMaterial, NeutralToneMapping)
and against the Khronos glTF Sample Renderer (npm `@khronosgroup/gltf-viewer`), rendering the same glTF files in
Chromium (SwiftShader WebGL2): same camera, the files' own KHR_lights_punctual lights, no environment. Over
pixels both cover: mean |difference| <= 3/255 and the 99th percentile <= 16/255. three.js's two departures from
the specification are taken out on its side (tests/tools/three_pbr.html, docs/rendering.md); the test also
fails for an altered BRDF or ignored w."""

import base64
import functools
import http.server
import shutil
import threading
from pathlib import Path

import numpy as np
import pytest

from normalkit.mesh import uv_sphere
from normalkit.scene import Instance, Light, Material, Scene

render = pytest.importorskip("normalkit.render")

ROOT = Path(__file__).resolve().parents[1]
NPM = ROOT / ".venv" / "npm" / "node_modules"
THREE = NPM / "three"
KHRONOS = NPM / "@khronosgroup" / "gltf-viewer"
CHROMIUM = shutil.which("chromium")
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu",
        "--disable-background-networking", "--disable-component-update", "--no-first-run"]
SIZE = (400, 300)
MEAN_LIMIT, P99_LIMIT = 3 / 255, 16 / 255


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (make sysdeps installs Debian's chromium)")
    if not (THREE / "build" / "three.module.js").is_file():
        pytest.skip("npm three is not installed (make installs it into .venv/npm)")
    pytest.importorskip("playwright")
    d = tmp_path_factory.mktemp("three")
    (d / "three").symlink_to(THREE)
    (d / "npm").symlink_to(NPM)
    shutil.copy(Path(__file__).parent / "tools" / "three_pbr.html", d / "index.html")
    shutil.copy(Path(__file__).parent / "tools" / "khronos_pbr.html", d / "khronos.html")
    import cv2  # the Khronos renderer's placeholder environment (its image-based light is off)

    cv2.imwrite(str(d / "env.hdr"), np.full((32, 64, 3), 0.5, np.float32))
    cv2.imwrite(str(d / "lut.png"), np.full((32, 32, 3), 128, np.uint8))
    bundle = KHRONOS / "dist" / "gltf-viewer.module.js"
    if bundle.is_file():  # its IBL sampler at a tiny size: the placeholder's light is multiplied by 0 anyway,
        text = bundle.read_text()  # and at the shipped size SwiftShader spends 80 s preparing it
        sizes = ("this.textureSize = 256;", "this.ggxSampleCount = 1024;", "this.lambertianSampleCount = 2048;",
                 "this.lutResolution = 1024;")
        if all(k in text for k in sizes):
            for k, v in zip(sizes, ("this.textureSize = 32;", "this.ggxSampleCount = 8;",
                                    "this.lambertianSampleCount = 8;", "this.lutResolution = 32;"), strict=True):
                text = text.replace(k, v)
        (d / "khronos.module.js").write_text(text)
    return d


@pytest.fixture(scope="module")
def page(folder):
    from playwright.sync_api import sync_playwright

    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    handler.log_message = lambda *a: None  # type: ignore[attr-defined]
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        pg = browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})
        problems: list[str] = []
        pg.on("pageerror", lambda e: problems.append(str(e)))
        pg.goto(f"http://127.0.0.1:{srv.server_address[1]}/index.html")
        pg.wait_for_function("window.ready === true", timeout=60_000)
        pg.problems = problems
        yield pg
        browser.close()
    srv.shutdown()


@pytest.fixture(scope="module")
def khronos(page, folder):
    """A page with the Khronos glTF Sample Renderer (same browser and server as three.js's page)."""
    if not (KHRONOS / "dist" / "gltf-viewer.module.js").is_file():
        pytest.skip("npm @khronosgroup/gltf-viewer is not installed (make installs it into .venv/npm)")
    pg = page.context.browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})
    problems: list[str] = []
    pg.on("pageerror", lambda e: problems.append(str(e)))
    pg.goto(page.url.replace("index.html", "khronos.html"))
    pg.wait_for_function("window.ready === true", timeout=60_000)
    pg.problems = problems
    yield pg
    pg.close()


def _three(page, name: str, camera, *, spec: bool = True, lights: int = 2) -> np.ndarray:
    from normalkit.io import decode_image_bytes

    out = page.evaluate("(a) => window.renderGLTF(a)", {
        "url": f"/{name}", "width": SIZE[0], "height": SIZE[1], "eye": list(camera.eye),
        "target": list(camera.target), "fov": camera.fov, "near": camera.near, "far": camera.far, "spec": spec})
    assert not page.problems, page.problems
    assert out["lights"] >= lights
    return decode_image_bytes(base64.b64decode(out["png"].split(",", 1)[1]), what="three.js")


def _khronos(page, name: str, camera) -> np.ndarray:
    from normalkit.io import decode_image_bytes

    out = page.evaluate("(a) => window.renderKhronos(a)", {
        "url": f"/{name}", "width": SIZE[0], "height": SIZE[1], "eye": list(camera.eye),
        "target": list(camera.target), "fov": camera.fov, "near": camera.near, "far": camera.far})
    problems = [p for p in page.problems if "DracoDecoderModule" not in p]  # no Draco files here
    assert not problems, problems
    assert out["lights"] >= 2
    img = decode_image_bytes(base64.b64decode(out["png"].split(",", 1)[1]), what="Khronos")
    # its output is pow(c, 1 / 2.2), not the sRGB curve (docs/rendering.md): re-encoded here with sRGB
    from normalkit.shading import linear_to_srgb

    curve = np.round(linear_to_srgb((np.arange(256) / 255.0) ** 2.2) * 255).astype(np.uint8)
    img[..., :3] = curve[img[..., :3]]
    return img


def _ours(renderer, path: Path, camera, *, lights: int = 2, **kw) -> np.ndarray:
    from normalkit.io import load_scene

    scene = load_scene(path)
    assert len(scene.lights) >= lights  # the file's lights, read by our KHR_lights_punctual reader
    s = render.RenderSettings(size=SIZE, camera=camera, shading="pbr", environment=None, tone_mapping="neutral",
                              samples=4, **kw)
    return renderer.render(scene, s).pixels


def _difference(a: np.ndarray, b: np.ndarray) -> tuple[float, float, int]:
    import os

    if os.environ.get("NORMALKIT_THREE_DUMP"):  # look at them: the two renders side by side
        from normalkit.io import write_image

        write_image(os.environ["NORMALKIT_THREE_DUMP"], np.concatenate([a, b], axis=1), overwrite=True)
    both = (a[..., 3] == 255) & (b[..., 3] == 255)
    d = np.abs(a[..., :3].astype(float) - b[..., :3].astype(float))[both] / 255
    return float(d.mean()), float(np.percentile(d, 99)), int(both.sum())


LIGHTS = [Light(kind="directional", vector=(-0.5, 0.6, 0.8), intensity=2.5, name="key"),
          Light(kind="point", vector=(2.5, 1.5, 3.5), color=(1.0, 0.9, 0.8), intensity=12.0, range=30.0,
                name="fill"),
          Light(kind="directional", vector=(0.3, 0.5, -0.8), intensity=3.0, name="rim")]  # grazing: Fresnel shows


def _with_lights(src: Path, dst: Path, lights: list[Light] = LIGHTS) -> Path:
    """A copy of a glTF file with lights (LIGHTS) added as KHR_lights_punctual nodes (the rest untouched)."""
    import pygltflib

    from normalkit.io.gltf import light_def, light_matrix

    doc = pygltflib.GLTF2().load(str(src))
    doc.extensionsUsed = [*(doc.extensionsUsed or []), "KHR_lights_punctual"]
    doc.extensions = {**(doc.extensions or {}), "KHR_lights_punctual": {"lights": [light_def(lt) for lt in lights]}}
    root = doc.scenes[doc.scene or 0]
    for i, lt in enumerate(lights):
        doc.nodes.append(pygltflib.Node(name=lt.name, matrix=light_matrix(lt),
                                        extensions={"KHR_lights_punctual": {"light": i}}))
        root.nodes.append(len(doc.nodes) - 1)
    doc.save(str(dst))
    return dst


def _grid(path: Path, min_roughness: float = 0.0, lights: list[Light] = LIGHTS) -> Path:
    """5 x 5 spheres, metallic 0..1 (rows, top to bottom) x roughness 0..1 (columns), on a glossy floor seen
    at a grazing angle (where Fresnel matters), written by normalkit."""
    from normalkit.io.gltf import write_gltf
    from normalkit.mesh import plane

    mesh = uv_sphere(48, 96)
    scene = Scene(lights=list(lights))
    for i in range(5):
        for j in range(5):
            world = np.diag([0.42, 0.42, 0.42, 1.0])
            world[:3, 3] = (j - 2.0, 2.0 - i, 0.0)
            scene.materials.append(Material(name=f"m{i}r{j}", base_color=(0.9, 0.45, 0.2, 1.0), metallic=i / 4,
                                            roughness=max(j / 4, min_roughness)))
            scene.instances.append(Instance(mesh.with_(material=len(scene.materials) - 1), world))
    floor = np.array([[14.0, 0, 0, 0], [0, 0, 14.0, -3.4], [0, -14.0, 0, -4.0], [0, 0, 0, 1]])  # XY plane turned up
    scene.materials.append(Material(name="floor", base_color=(0.5, 0.5, 0.5, 1.0), metallic=0.0, roughness=0.35))
    scene.instances.append(Instance(plane(1, 1).with_(material=len(scene.materials) - 1), floor))
    return write_gltf(path, scene)


@pytest.fixture(scope="module")
def sphere_grid(folder) -> Path:
    return _grid(folder / "spheres.glb")


@pytest.fixture(scope="module")
def sphere_grid_from_005(folder) -> Path:
    """The Khronos renderer has no roughness floor (roughness 0 is a zero-width highlight there): from 0.05."""
    return _grid(folder / "spheres005.glb", 0.05)


@pytest.fixture(scope="module")
def with_tangents(folder):
    """A published asset with MikkTSpace tangents written in (so both renderers use the same frame) and LIGHTS."""
    def make(path: Path, lights: list[Light] = LIGHTS, prefix: str = "lit") -> Path:
        from normalkit.io import load_scene
        from normalkit.io.gltf import write_gltf
        from normalkit.tangents import compute_tangents

        scene = load_scene(path)
        for inst in scene.instances:
            if inst.mesh.tangents is None and inst.mesh.uvs:
                inst.mesh, _ = compute_tangents(inst.mesh)
        tmp = write_gltf(folder / f"t_{path.name}", scene, overwrite=True)
        return _with_lights(tmp, folder / f"{prefix}_{path.name}", lights)
    return make


GRID_CAMERA = render.Camera(eye=(0.0, 0.0, 7.6), target=(0.0, 0.0, 0.0), fov=40.0, near=0.5, far=40.0)


def _agrees(label: str, ours: np.ndarray, theirs: np.ndarray) -> None:
    mean, p99, n = _difference(ours, theirs)
    print(f"{label}: mean {mean * 255:.2f}/255, p99 {p99 * 255:.2f}/255 over {n} pixels")
    assert n > 20000
    assert mean <= MEAN_LIMIT and p99 <= P99_LIMIT, (mean * 255, p99 * 255)


def test_sphere_grid_matches_three(page, renderer, sphere_grid):
    _agrees("sphere grid", _ours(renderer, sphere_grid, GRID_CAMERA), _three(page, sphere_grid.name, GRID_CAMERA))


@pytest.mark.parametrize("name, camera", [
    ("DamagedHelmet.glb", render.Camera(eye=(0.6, 0.5, 3.6), target=(0.0, 0.0, 0.0), fov=40.0, near=0.3, far=30.0)),
    ("NormalTangentMirrorTest.glb", render.Camera(eye=(0.0, 0.0, 2.6), target=(0.0, 0.0, 0.0), fov=40.0, near=0.2,
                                                  far=20.0)),
])
def test_published_assets_match_three(page, renderer, asset, with_tangents, name, camera):
    path = with_tangents(asset(name))
    _agrees(name, _ours(renderer, path, camera), _three(page, path.name, camera))


@pytest.mark.parametrize("change", [
    ("s.alpha = s.roughness * s.roughness;", "s.alpha = s.roughness;"),  # roughness not squared
    ("return f0 + (1.0 - f0) * (x2 * x2 * x);", "return f0;"),  # Fresnel removed
])
def test_an_altered_brdf_fails_the_comparison(page, sphere_grid, monkeypatch, change):
    from normalkit.render import programs

    original = programs.shader_source
    assert change[0] in original("brdf.glsl")
    monkeypatch.setattr(programs, "shader_source", lambda name: original(name).replace(*change))
    altered = render.Renderer()
    try:
        ours = _ours(altered, sphere_grid, GRID_CAMERA)
        mean, p99, _ = _difference(ours, _three(page, sphere_grid.name, GRID_CAMERA))
    finally:
        altered.release()
    assert mean > MEAN_LIMIT or p99 > P99_LIMIT, (mean * 255, p99 * 255)


def test_ignoring_w_fails_the_comparison(page, renderer, asset, with_tangents):
    path = with_tangents(asset("NormalTangentMirrorTest.glb"))
    camera = render.Camera(eye=(0.0, 0.0, 2.6), target=(0.0, 0.0, 0.0), fov=40.0, near=0.2, far=20.0)
    mean, p99, _ = _difference(_ours(renderer, path, camera, ignore_handedness=True), _three(page, path.name, camera))
    assert mean > MEAN_LIMIT or p99 > P99_LIMIT, (mean * 255, p99 * 255)


def test_sphere_grid_matches_the_khronos_sample_renderer(khronos, renderer, sphere_grid_from_005):
    _agrees("Khronos, sphere grid", _ours(renderer, sphere_grid_from_005, GRID_CAMERA),
            _khronos(khronos, sphere_grid_from_005.name, GRID_CAMERA))


HELMET_CAMERA = render.Camera(eye=(0.6, 0.5, 3.6), target=(0.0, 0.0, 0.0), fov=40.0, near=0.3, far=30.0)
MIRROR_CAMERA = render.Camera(eye=(0.0, 0.0, 2.6), target=(0.0, 0.0, 0.0), fov=40.0, near=0.2, far=20.0)


def test_mirror_asset_matches_the_khronos_sample_renderer_but_for_the_roughness_floor(
        khronos, asset, with_tangents, monkeypatch):
    """NormalTangentMirrorTest has quads of roughness 0: with normalkit's floor (0.045, as three.js) they show
    the lights' highlights, which the Khronos renderer (no floor) does not. Without the floor the two agree."""
    from normalkit.render import programs

    path = with_tangents(asset("NormalTangentMirrorTest.glb"))
    theirs = _khronos(khronos, path.name, MIRROR_CAMERA)
    original = programs.shader_source
    monkeypatch.setattr(programs, "shader_source",
                        lambda name: original(name).replace("#define MIN_ROUGHNESS 0.045", "#define MIN_ROUGHNESS 0.0"))
    floorless = render.Renderer()
    try:
        _agrees("Khronos, NormalTangentMirrorTest without the floor", _ours(floorless, path, MIRROR_CAMERA), theirs)
    finally:
        floorless.release()


def test_helmet_against_the_khronos_sample_renderer(khronos, renderer, asset, with_tangents):
    """The mean holds; the 99th percentile does not (30/255): away from geometric edges three.js and normalkit
    agree to 5/255 and both differ from the Khronos renderer by 23-24/255, following the metallic-roughness
    texture (its roughness-0 texels have no highlight there); docs/rendering.md has the variants measured."""
    path = with_tangents(asset("DamagedHelmet.glb"))
    mean, p99, n = _difference(_ours(renderer, path, HELMET_CAMERA), _khronos(khronos, path.name, HELMET_CAMERA))
    print(f"Khronos, DamagedHelmet: mean {mean * 255:.2f}/255, p99 {p99 * 255:.2f}/255 over {n} pixels")
    assert n > 20000 and mean <= MEAN_LIMIT, mean * 255


def test_three_as_shipped_departs_from_the_specification(page, sphere_grid, renderer):
    """three.js without the two changes fails the comparison: the changes are needed, not cosmetic (measured for
    docs/rendering.md)."""
    ours = _ours(renderer, sphere_grid, GRID_CAMERA)
    mean, p99, _ = _difference(ours, _three(page, sphere_grid.name, GRID_CAMERA, spec=False))
    print(f"three.js as shipped vs normalkit: mean {mean * 255:.2f}/255, p99 {p99 * 255:.2f}/255")
    assert mean > MEAN_LIMIT or p99 > P99_LIMIT, (mean * 255, p99 * 255)


#: the issue's bar for "three.js as shipped": one directional light of pi lux, no environment, neutral tone mapping
BAR_LIGHTS = [Light(kind="directional", vector=(-0.5, 0.6, 0.8), intensity=float(np.pi), name="key")]


@pytest.mark.parametrize("name", ["spheres", "DamagedHelmet.glb", "NormalTangentMirrorTest.glb"])
def test_three_as_shipped_is_normalkit_with_energy_compensation_and_specular_aa(page, renderer, folder, asset,
                                                                               with_tangents, name):
    """three.js as shipped (its multiple-scattering compensation and geometric specular anti-aliasing kept) is
    reproduced by --energy-compensation --specular-aa: mean <= 3/255, p99 <= 32/255; without the two options
    normalkit is glTF's model and departs from it (figures in docs/rendering.md)."""
    if name == "spheres":
        path, camera = _grid(folder / "bar_spheres.glb", lights=BAR_LIGHTS), GRID_CAMERA
    else:
        path = with_tangents(asset(name), BAR_LIGHTS, "bar")
        camera = HELMET_CAMERA if name.startswith("Damaged") else MIRROR_CAMERA
    theirs = _three(page, path.name, camera, spec=False, lights=1)
    mean, p99, n = _difference(_ours(renderer, path, camera, lights=1, energy_compensation=True, specular_aa=True),
                               theirs)
    spec_mean, spec_p99, _ = _difference(_ours(renderer, path, camera, lights=1), theirs)
    print(f"three.js as shipped, {name}: with the options mean {mean * 255:.2f}/255, p99 {p99 * 255:.2f}/255; "
          f"glTF's model mean {spec_mean * 255:.2f}/255, p99 {spec_p99 * 255:.2f}/255 over {n} pixels")
    assert n > 20000
    assert mean <= 3 / 255 and p99 <= 32 / 255, (mean * 255, p99 * 255)
    assert spec_mean > mean and spec_p99 > p99  # the options are what closes the gap
    if name == "spheres":  # and each of them: one alone leaves 1.63/255 (energy) or 2.75/255 (anti-aliasing)
        for alone in ({"energy_compensation": True}, {"specular_aa": True}):
            one = _difference(_ours(renderer, path, camera, lights=1, **alone), theirs)[0]
            assert one > mean + 1 / 255, (alone, one * 255, mean * 255)
