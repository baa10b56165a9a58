
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest

from normalkit.io import decode_image_bytes, write_image
from normalkit.web.server import Studio, make_server

from .conftest import periodic_height


@pytest.fixture
def studio_url():
    studio = Studio()
    server = make_server(studio, port=0)  # loopback, a free port
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    host, port = server.server_address[:2]
    yield f"http://{host}:{port}"
    server.shutdown()
    server.server_close()
    studio.close()


def get(url, timeout=60):
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return r.status, r.read(), dict(r.headers)


def test_page_and_preview_follow_the_options(studio_url):
    status, page, _ = get(studio_url + "/")
    assert status == 200 and b"Generate normal map" in page and b"/api/preview" in page
    _, weak, _ = get(studio_url + "/api/preview?texture=bricks&strength=1")
    _, strong, headers = get(studio_url + "/api/preview?texture=bricks&strength=40&kernel=scharr&detail=fine")
    a, b = decode_image_bytes(weak), decode_image_bytes(strong)
    assert a.shape == b.shape and a.shape[1] > a.shape[0]  # map and lit preview side by side
    w = a.shape[0]  # the map tile is square: its left part; more strength tilts the normals more
    assert np.abs(b[:, :w, :2].astype(int) - 128).mean() > 3 * np.abs(a[:, :w, :2].astype(int) - 128).mean()
    assert "plane" in headers["X-Normalkit-Info"]


def test_directx_download_is_tagged_and_flipped(studio_url):

    _, gl, _ = get(studio_url + "/api/download?texture=rocks&strength=8")
    _, dx, _ = get(studio_url + "/api/download?texture=rocks&strength=8&y=directx")
    a, b = decode_image_bytes(gl).astype(int), decode_image_bytes(dx).astype(int)
    assert a.shape == (512, 512, 3) and np.abs(a[..., 1] + b[..., 1] - 255).max() <= 1
    assert b"normalkit:convention" in dx and b"directx" in dx



def test_upload_and_bad_requests(studio_url, tmp_path):
    p = write_image(tmp_path / "h.png", np.round(periodic_height(64) * 255).astype(np.uint8))
    req = urllib.request.Request(studio_url + "/api/image", data=p.read_bytes(), method="POST")
    with urllib.request.urlopen(req, timeout=60) as r:
        assert b"loaded 64x64" in r.read()
    status, png, _ = get(studio_url + "/api/preview?texture=upload&strength=12")
    assert status == 200 and decode_image_bytes(png).shape[0] == 64
    for query, word in (("strength=abc", b"strength"), ("kernel=laplace", b"kernel"), ("texture=none", b"texture")):
        with pytest.raises(urllib.error.HTTPError) as info:
            get(studio_url + "/api/preview?" + query)
        assert info.value.code == 400 and word in info.value.read()
    bad = urllib.request.Request(studio_url + "/api/image", data=b"not an image", method="POST")
    with pytest.raises(urllib.error.HTTPError) as info:
        urllib.request.urlopen(bad, timeout=60)
    assert info.value.code == 400



def test_sphere_preview_renders_on_the_worker_thread(studio_url):
    pytest.importorskip("moderngl")
    status, png, headers = get(studio_url + "/api/preview?texture=rocks&preview=sphere&light=90", timeout=120)
    img = decode_image_bytes(png)
    assert status == 200 and "OpenGL" in headers["X-Normalkit-Info"] and img.shape[0] == 384
