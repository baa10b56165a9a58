"""Write glTF files as USDZ with three.js's USDZExporter, in Debian's Chromium (the tests' USD files):

    .venv/bin/python tests/tools/three_usdz.py MODEL.glb OUT.usdz [MODEL.glb OUT.usdz ...]
"""

from __future__ import annotations

import base64
import functools
import http.server
import shutil
import sys
import tempfile
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
THREE = ROOT / ".venv" / "npm" / "node_modules" / "three"
ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu"]


def main(pairs: list[str]) -> int:
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        (folder / "three").symlink_to(THREE)
        shutil.copy(Path(__file__).with_name("three_usdz.html"), folder / "index.html")
        for i, src in enumerate(pairs[::2]):
            shutil.copy(src, folder / f"model{i}.glb")
        handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
        handler.log_message = lambda *a: None  # type: ignore[attr-defined]
        srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=srv.serve_forever, daemon=True).start()
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=shutil.which("chromium"), args=ARGS)
            page = browser.new_page()
            page.goto(f"http://127.0.0.1:{srv.server_address[1]}/index.html")
            page.wait_for_function("window.ready === true", timeout=60_000)
            for i, out in enumerate(pairs[1::2]):
                data = base64.b64decode(page.evaluate(f"window.toUSDZ('/model{i}.glb')"))
                Path(out).write_bytes(data)
                print(f"wrote {out}: {len(data)} bytes")
            browser.close()
        srv.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
