"""The studio's page in Debian's Chromium (SwiftShader WebGL2 on the CPU), measured where a person feels it:

- a control change to the new map painted, for a 1024² source (2D map view, and the 3D view) and a 4096² source;
- a 2 s Strength drag on the 4096² source: the first reduced preview, how many were painted, and the full map
  after the drag stops;
- upload of a 4096² PNG to its first preview painted;
- the 3D view orbiting a 65,024-triangle sphere with a normal map at 1280x720 (and at the half resolution the
  page uses while the view moves), in each shading model beside three.js's (npm `three`, the same maps, sphere,
  camera path and size, in the same browser and run, interleaved in three rounds, medians): Blinn-Phong against
  MeshPhongMaterial, metallic-roughness with image-based light against MeshStandardMaterial with a PMREM
  environment (RoomEnvironment).

    .venv/bin/python benchmarks/studio_page.py [--frames 40] [--only-3d]
"""

from __future__ import annotations

import argparse
import functools
import http.server
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu",
        "--disable-background-networking", "--disable-component-update", "--no-first-run"]
ROOT = Path(__file__).resolve().parents[1]

LATENCY = """async ([values]) => {
  const out = [];
  const el = document.getElementById('strength_n');
  for (const v of values) {
    const n = Number(document.body.dataset.seq || 0) + 1;
    const t0 = performance.now();
    el.value = String(v); el.dispatchEvent(new Event('input'));
    await new Promise((ok) => {
      const f = (e) => { if (e.detail >= n) { document.removeEventListener('painted', f); ok(); } };
      document.addEventListener('painted', f);
    });
    out.push(performance.now() - t0);
  }
  return out;
}"""

DRAG = """async ([steps]) => {
  // a Strength drag: one input event per frame (16 ms) for steps frames, as a mouse drag sends them
  const el = document.getElementById('strength');
  const paints = [];
  const f = () => paints.push([performance.now(), document.body.dataset.reduced === '1']);
  document.addEventListener('painted', f);
  const handler = [];
  const t0 = performance.now();
  for (let i = 0; i < steps; i++) {
    el.value = String(6 + i * 0.2);
    const t = performance.now(); el.dispatchEvent(new Event('input')); handler.push(performance.now() - t);
    await new Promise((r) => setTimeout(r, 16));
  }
  el.dispatchEvent(new Event('change'));  // the mouse let go, as a real drag ends
  const stop = performance.now();
  await new Promise((ok) => {
    const g = () => {
      if (document.body.dataset.reduced === '0') { document.removeEventListener('painted', g); ok(); }
    };
    document.addEventListener('painted', g);
  });
  document.removeEventListener('painted', f);
  const reduced = paints.filter((p) => p[1] && p[0] <= stop + 1000);
  return { first: reduced.length ? reduced[0][0] - t0 : null, full: paints[paints.length - 1][0] - stop,
           reducedPaints: reduced.length, inputs: steps, maxHandler: Math.max(...handler) };
}"""

ORBIT = """async ([frames, half, lighting]) => {
  const s = window.studio, gl = document.getElementById('gl').getContext('webgl2');
  s.fixedSize = half ? [640, 360] : [1280, 720];
  s.overrides = { lighting, roughness: 0.6, metallic: 0 };
  await s.draw();
  const px = new Uint8Array(4);
  const t0 = performance.now();
  for (let i = 0; i < frames; i++) {
    s.camera.azimuth += 2; await s.draw(); gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
  }
  return frames / ((performance.now() - t0) / 1000);
}"""

THREE_PAGE = """<!doctype html><html lang="en"><head><meta charset="utf-8"><title>three.js peer</title>
<script type="importmap">{"imports": {"three": "/three/build/three.module.js",
                          "three/addons/": "/three/examples/jsm/"}}</script>
</head><body style="margin:0">
<script type="module">
import * as THREE from "three";
import { RoomEnvironment } from "three/addons/environments/RoomEnvironment.js";
const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
renderer.setSize(1280, 720);
document.body.append(renderer.domElement);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(40, 1280 / 720, 0.034, 44);
const load = (url) => new Promise((ok) => new THREE.TextureLoader().load(url, ok));
const [albedo, normal] = await Promise.all([load("/albedo.png"), load("/normal.png")]);
albedo.colorSpace = THREE.SRGBColorSpace;
for (const t of [albedo, normal]) { t.wrapS = t.wrapT = THREE.RepeatWrapping; t.repeat.set(2, 2); }
// the studio's two shading models: Blinn-Phong (MeshPhongMaterial, one light and an ambient term) and
// metallic-roughness with image-based light (MeshStandardMaterial, PMREM of three.js's RoomEnvironment)
const materials = {
  phong: new THREE.MeshPhongMaterial({ map: albedo, normalMap: normal, shininess: 48 }),
  pbr: new THREE.MeshStandardMaterial({ map: albedo, normalMap: normal, roughness: 0.6, metalness: 0 }),
};
const sphere = new THREE.Mesh(new THREE.SphereGeometry(1, 256, 128), materials.phong);
scene.add(sphere);
const sun = new THREE.DirectionalLight(0xffffff, 3); sun.position.set(-0.5, 0.6, 0.8); scene.add(sun);
const ambient = new THREE.AmbientLight(0xffffff, 0.15);
scene.add(ambient);
const environment = new THREE.PMREMGenerator(renderer).fromScene(new RoomEnvironment(), 0.04).texture;
window.orbit = async (frames, kind) => {
  sphere.material = materials[kind];
  scene.environment = kind === "pbr" ? environment : null;
  ambient.visible = kind === "phong";
  const gl = renderer.getContext(), px = new Uint8Array(4);
  // the studio's camera: 3.4 from the centre, 15 degrees up, 2 degrees of azimuth a frame from 20
  let a = 20 * Math.PI / 180;
  const e = 15 * Math.PI / 180;
  const draw = () => {
    a += 2 * Math.PI / 180;
    camera.position.set(3.4 * Math.sin(a) * Math.cos(e), 3.4 * Math.sin(e), 3.4 * Math.cos(a) * Math.cos(e));
    camera.lookAt(0, 0, 0);
    renderer.render(scene, camera); gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
  };
  draw();
  const t0 = performance.now();
  for (let i = 0; i < frames; i++) draw();
  return frames / ((performance.now() - t0) / 1000);
};
window.ready = true;
</script></body></html>"""


def serve(folder: Path) -> tuple[str, http.server.ThreadingHTTPServer]:
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    handler.log_message = lambda *a: None  # type: ignore[attr-defined]
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return f"http://127.0.0.1:{srv.server_address[1]}", srv


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--only-3d", action="store_true", help="only the 3D orbit beside three.js")
    a = ap.parse_args()
    from playwright.sync_api import sync_playwright

    from normalkit.io import write_image
    from normalkit.textures import value_noise

    tmp = Path(tempfile.mkdtemp(prefix="nk-page-"))
    src1k = write_image(tmp / "src1k.png", np.round(value_noise(1024, 16, 3) * 255).astype(np.uint8))
    src4k = write_image(tmp / "src4k.png", np.round(value_noise(4096, 32, 4) * 255).astype(np.uint8))
    port = 8793
    proc = subprocess.Popen([str(Path(sys.executable).with_name("normalkit")), "studio", str(src1k), str(src4k),
                             "--port", str(port)], stdout=subprocess.PIPE, text=True)
    proc.stdout.readline()
    try:
        with sync_playwright() as p:
            b = p.chromium.launch(executable_path="/usr/bin/chromium", args=ARGS)
            page = b.new_page(viewport={"width": 1600, "height": 1000}, bypass_csp=True)  # evaluate() evals
            page.goto(f"http://127.0.0.1:{port}/")
            page.wait_for_function("document.body.dataset.ready === '1'", timeout=120_000)
            if not a.only_3d:
                page.click('[data-view="map"]')
                page.wait_for_timeout(500)
                lat1k = page.evaluate(LATENCY, [[8 + (i % 9) * 0.5 + i * 0.01 for i in range(30)]])
                page.click('[data-view="3d"]')  # the same changes with the 3D view on screen (its canvas size)
                page.wait_for_timeout(2000)
                lat1k3d = page.evaluate(LATENCY, [[8 + (i % 9) * 0.5 + i * 0.013 for i in range(30)]])
                page.click('[data-view="map"]')
                page.wait_for_timeout(500)
                page.select_option("#image", index=1)
                page.dispatch_event("#image", "change")
                page.wait_for_timeout(3000)
                lat4k = page.evaluate(LATENCY, [[6 + i * 0.37 for i in range(10)]])
                drag = page.evaluate(DRAG, [120])  # 2 s of a Strength drag on the 4096² source
                painted = int(page.evaluate("document.body.dataset.painted"))
                t = page.evaluate("performance.now()")
                page.set_input_files("#file", str(src4k))
                page.wait_for_function(f"Number(document.body.dataset.painted) > {painted}", timeout=60_000)
                first = page.evaluate("performance.now()") - t
            page.click('[data-view="3d"]')
            page.wait_for_timeout(3000)
            page.select_option("#image", index=2)  # rocks, as the three.js page gets them
            page.dispatch_event("#image", "change")
            page.wait_for_timeout(3000)
            ours_half = page.evaluate(ORBIT, [a.frames, True, "phong"])
            import urllib.request

            peer = tmp / "peer"
            peer.mkdir()
            (peer / "three").symlink_to(ROOT / ".venv" / "npm" / "node_modules" / "three")
            (peer / "index.html").write_text(THREE_PAGE)
            token = page.evaluate("document.querySelector('meta[name=normalkit-token]').content")
            for name, url in (("albedo.png", "/api/albedo.png?image=i3"), ("normal.png", "/api/map.png?image=i3")):
                request = urllib.request.Request(f"http://127.0.0.1:{port}{url}", headers={"X-Normalkit-Token": token})
                (peer / name).write_bytes(urllib.request.urlopen(request).read())
            base, srv = serve(peer)
            tp = b.new_page(viewport={"width": 1400, "height": 800})
            tp.goto(base + "/index.html")
            tp.wait_for_function("window.ready === true", timeout=120_000)
            # interleaved, three rounds, medians: the machine's speed drifts by more than the difference
            runs: dict[str, dict[str, list[float]]] = {w: {"phong": [], "pbr": []} for w in ("ours", "three")}
            for _ in range(3):
                for k in ("phong", "pbr"):
                    runs["ours"][k].append(page.evaluate(ORBIT, [a.frames, False, k]))
                    runs["three"][k].append(tp.evaluate("([n, k]) => window.orbit(n, k)", [a.frames, k]))
            ours = {k: statistics.median(v) for k, v in runs["ours"].items()}
            three = {k: statistics.median(v) for k, v in runs["three"].items()}
            srv.shutdown()
            b.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    q = lambda v, k: statistics.quantiles(v, n=10)[k - 1] if len(v) > 1 else v[0]  # noqa: E731
    if a.only_3d:
        lat1k = lat1k3d = lat4k = [float("nan")]
        drag = {"inputs": 0, "first": float("nan"), "reducedPaints": 0, "full": float("nan"), "maxHandler": 0.0}
        first = float("nan")
    print(f"control change -> map painted, 1024² source: p50 {statistics.median(lat1k):.0f} ms, "
          f"p90 {q(lat1k, 9):.0f} ms ({len(lat1k)} changes)")
    print(f"control change -> 3D view painted, 1024² source: p50 {statistics.median(lat1k3d):.0f} ms, "
          f"p90 {q(lat1k3d, 9):.0f} ms ({len(lat1k3d)} changes)")
    print(f"control change -> map painted, 4096² source: p50 {statistics.median(lat4k):.0f} ms, "
          f"p90 {q(lat4k, 9):.0f} ms ({len(lat4k)} changes)")
    print(f"2 s Strength drag on the 4096² source ({drag['inputs']} input events, one per 16 ms): first reduced "
          f"preview painted {drag['first']:.0f} ms after the drag began, {drag['reducedPaints']} reduced paints, "
          f"full map {drag['full']:.0f} ms after the drag stopped; longest input handler {drag['maxHandler']:.1f} ms")
    print(f"upload of a 4096² PNG -> first map painted: {first:.0f} ms")
    print(f"3D orbit, 65,024-triangle sphere with a normal map at 1280x720: Blinn-Phong ours {ours['phong']:.1f} fps, "
          f"three.js MeshPhongMaterial {three['phong']:.1f} fps ({ours['phong'] / three['phong']:.2f}x); PBR with "
          f"image-based light ours {ours['pbr']:.1f} fps, three.js MeshStandardMaterial + PMREM {three['pbr']:.1f} fps "
          f"({ours['pbr'] / three['pbr']:.2f}x); ours while moving (640x360) {ours_half:.1f} fps")


if __name__ == "__main__":
    main()
