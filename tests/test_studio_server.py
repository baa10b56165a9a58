"""The studio as a server, on 127.0.0.1 only: idle connections cannot lock the page out, every /api/ request needs
the page's token, the responses carry the headers that keep other sites out, and the one-shot tools (check,
convert) and old uploads leave nothing on disk. The server is the one ``normalkit studio`` runs (make_server)."""

from __future__ import annotations

import json
import re
import socket
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest

from normalkit.io import write_image
from normalkit.web import app as web_app
from normalkit.web import session as web_session
from normalkit.web import studio as web_studio
from normalkit.web.session import Session

from .conftest import periodic_height


@pytest.fixture
def running(tmp_path, monkeypatch):
    monkeypatch.setattr(web_app, "HEADER_SECONDS", 1.5)  # the deadline, short so that the test is
    img = write_image(tmp_path / "photo.png", np.round(periodic_height(64, seed=1) * 255).astype(np.uint8))
    session = Session([str(img)], builtins=False)
    srv, sock, port = web_app.make_server(session, host="127.0.0.1", port=0)
    t = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    t.start()
    deadline = time.monotonic() + 30
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    base = f"http://127.0.0.1:{port}"
    with urllib.request.urlopen(base + "/", timeout=10) as r:  # the token as the page gets it
        token = re.search(r'name="normalkit-token" content="([^"]+)"', r.read().decode()).group(1)
    yield base, port, token, session
    srv.should_exit = True
    t.join(timeout=10)
    session.close()


def request(url: str, token: str | None, data: bytes | None = None, timeout: float = 10.0):
    headers = {"X-Normalkit-Token": token} if token is not None else {}
    req = urllib.request.Request(url, data=data, headers=headers, method="POST" if data is not None else "GET")
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, {k.lower(): v for k, v in r.headers.items()}, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, {k.lower(): v for k, v in exc.headers.items()}, exc.read()


def test_idle_and_half_sent_connections_do_not_lock_the_page_out(running):
    base, port, token, _ = running
    crowd = []
    for i in range(300):  # more than uvicorn's old 64-connection limit; half of them send half a request
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        if i % 2:
            s.sendall(b"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1\r\n")  # headers never finished
        crowd.append(s)
    try:
        t = time.monotonic()
        status, _, body = request(base + "/api/state", token)
        assert status == 200 and json.loads(body)["images"][0]["name"] == "photo.png"
        assert time.monotonic() - t < 5  # answered while the crowd is still connected
        time.sleep(web_app.HEADER_SECONDS + 1.5)
        closed = 0
        for s in crowd:  # the server closed them at the header deadline
            s.settimeout(2)
            try:
                closed += s.recv(1024) == b""
            except ConnectionResetError:
                closed += 1
            except TimeoutError:  # still open: counted as not closed
                pass
        assert closed == len(crowd)
    finally:
        for s in crowd:
            s.close()
    assert request(base + "/api/state", token)[0] == 200


def test_a_kept_alive_connection_that_goes_quiet_is_closed_too(running):
    base, port, token, _ = running
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    try:
        s.sendall(f"GET /api/state HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nX-Normalkit-Token: {token}\r\n\r\n".encode())
        first = s.recv(65536)
        assert first.startswith(b"HTTP/1.1 200")
        s.sendall(b"GET /api/state HTTP/1.1\r\n")  # the next request starts and stops
        s.settimeout(web_app.HEADER_SECONDS + 5)
        t = time.monotonic()
        while s.recv(65536):
            pass
        assert time.monotonic() - t < web_app.HEADER_SECONDS + 4
    finally:
        s.close()


def test_every_api_request_needs_the_token_and_every_response_the_headers(running):
    base, _, token, _ = running
    for path in ("/api/state", "/api/map.png?image=i1", "/api/download?image=i1", "/api/command?image=i1"):
        for wrong in (None, "", token[:-1] + ("x" if token[-1] != "x" else "y")):
            status, headers, body = request(base + path, wrong)
            assert status == 403 and "token" in json.loads(body)["error"], (path, wrong)
            assert headers["cache-control"] == "no-store"
        status, headers, _ = request(base + path, token)
        assert status == 200, path
        assert headers["cache-control"] == "no-store" and headers["x-content-type-options"] == "nosniff"
        assert headers["cross-origin-resource-policy"] == "same-origin"
    status, headers, _ = request(base + "/", None)  # the page itself: no token (it holds it), and no framing
    assert status == 200
    csp = headers["content-security-policy"]
    assert "frame-ancestors 'none'" in csp and "script-src 'self'" in csp and "unsafe" not in csp
    assert headers["referrer-policy"] == "no-referrer" and "server" not in headers


def _files(session: Session) -> set[str]:
    return {str(p.relative_to(session.folder)) for p in session.folder.rglob("*")}


def test_check_and_convert_leave_nothing_on_disk(running, tmp_path):
    base, _, token, session = running
    rgb = np.dstack([periodic_height(32, seed=s) for s in (3, 4, 5)])
    data = write_image(tmp_path / "m.png", np.round(rgb * 255).astype(np.uint8))
    before = _files(session)
    status, _, body = request(base + "/api/check?name=m.png", token, data.read_bytes())
    assert status == 200 and json.loads(body)["file"] == "m.png"
    status, headers, body = request(base + "/api/convert?name=m.png&to=directx", token, data.read_bytes())
    assert status == 200 and body.startswith(b"\x89PNG") and "m_directx.png" in headers["content-disposition"]
    status, _, _ = request(base + "/api/convert?name=m.png&to=directx", token, b"not a png")
    assert status == 400
    assert _files(session) == before
    images = json.loads(request(base + "/api/state", token)[2])["images"]
    assert [i["name"] for i in images] == ["photo.png"]


def test_old_uploads_go_when_the_budget_is_spent(running, tmp_path, monkeypatch):
    base, _, token, session = running
    monkeypatch.setattr(web_session, "MAX_UPLOADS", 3)
    ids = []
    for k in range(5):
        path = write_image(tmp_path / f"u{k}.png", np.full((16, 16), 40 * k, np.uint8))
        status, _, body = request(base + f"/api/images?name=u{k}.png", token, path.read_bytes())
        assert status == 200
        ids.append(json.loads(body)["id"])
    names = [i["name"] for i in json.loads(request(base + "/api/state", token)[2])["images"]]
    assert names == ["photo.png", "u2.png", "u3.png", "u4.png"]  # the oldest uploads went, the command's stays
    assert request(base + f"/api/map.png?image={ids[0]}", token)[0] == 400  # gone, said as such
    assert request(base + f"/api/map.png?image={ids[4]}", token)[0] == 200
    assert len([p for p in session.folder.iterdir() if p.is_dir()]) == 3  # their files went with them


def test_a_request_too_costly_is_refused_before_any_work(running, tmp_path, monkeypatch):
    """A GET's cost is bounded before it starts: a blur as wide as a large image is a 413 at once (it cost minutes
    before), a reduced preview of the same options is cheap, and over the memory budget is a 413 too."""
    base, _, token, _ = running
    big = write_image(tmp_path / "big.png", np.zeros((4096, 4096), np.uint8))  # a small file, a large image
    status, _, body = request(base + "/api/images?name=big.png", token, big.read_bytes())
    image = json.loads(body)["id"]
    t = time.monotonic()
    status, _, body = request(base + f"/api/map.png?image={image}&blur=4000", token)
    assert status == 413 and "too much work" in json.loads(body)["error"]
    status, _, body = request(base + f"/api/download?image={image}&blur=4000", token)
    assert status == 413 and json.loads(body)["error"].startswith("download:")
    assert time.monotonic() - t < 2
    assert request(base + f"/api/map.png?image={image}&blur=4000&max=256", token)[0] == 200  # blur 250 at 256²
    monkeypatch.setattr(web_studio, "MEMORY_BUDGET", 64 << 20)
    status, _, body = request(base + f"/api/map.png?image={image}", token)
    assert status == 413 and "GiB" in json.loads(body)["error"]
    assert request(base + f"/api/map.png?image={image}&max=1024", token)[0] == 200


def test_the_memory_budget_is_shared_by_the_requests_running():
    studio = web_studio.Studio(Session(builtins=False))
    try:
        half = web_studio.MEMORY_BUDGET // 2 + 1
        with studio.bounded(1.0, half, what="map"):
            with pytest.raises(web_studio.Refused) as busy, studio.bounded(1.0, half, what="map"):
                pass
            assert busy.value.status == 503 and "busy" in str(busy.value)
        with studio.bounded(1.0, half, what="map"):  # released when the first one ended
            pass
    finally:
        studio.session.close()


def test_the_work_estimate_follows_scipys_taps():
    """The blur's cost in the estimate is its real footprint: scipy's Gaussian has 2*int(4*sigma+0.5)+1 taps."""
    from scipy.ndimage import _filters

    from normalkit.generate.options import GenerateOptions

    base = web_studio.map_cost((100, 100), GenerateOptions())[0]
    for sigma in (0.5, 3.0, 40.0):
        taps = len(_filters._gaussian_kernel1d(sigma, 0, int(4 * sigma + 0.5)))
        assert web_studio.map_cost((100, 100), GenerateOptions(blur=sigma))[0] - base == 1e4 * 2 * taps
