"""One map written three ways, for every format the studio offers and several option sets: by the command line,
by the studio's download and by a batch job on a worker's code path. The bytes are the same (one operation
behind all three)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from normalkit.io import write_image

from .conftest import periodic_height
from .test_cli import run

pytest.importorskip("fastapi")
OPTION_SETS = [{}, {"strength": "12", "kernel": "sobel5", "detail": "fine", "y": "directx"},
               {"bits": "16", "blur": "1.5", "invert": "1", "edges": "clamp", "min_z": "0.4", "dither": "1"}]


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    h = periodic_height(48, seed=7)
    rgb = np.round(np.dstack([h, np.roll(h, 5, 0), np.roll(h, 3, 1)]) * 255).astype(np.uint8)
    return write_image(tmp_path_factory.mktemp("three") / "src.png", rgb)


@pytest.mark.parametrize("fmt", ["png", "tga", "tif", "exr", "dds", "ktx2"])
@pytest.mark.parametrize("opts", OPTION_SETS, ids=["defaults", "directx-fine", "16-bit-clamp-dither"])
def test_cli_studio_and_batch_write_the_same_bytes(tmp_path, source, fmt, opts):
    from fastapi.testclient import TestClient

    from normalkit.batch import Job, run_job
    from normalkit.ops import GenerateOptions
    from normalkit.web.app import create_app
    from normalkit.web.session import Session

    if fmt == "tga" and opts.get("bits") == "16":
        pytest.skip("TGA holds 8 bits")
    words = [w for k, v in opts.items() for w in ([f"--{k.replace('_', '-')}"] if v == "1" and k in
                                                    ("invert", "dither") else [f"--{k.replace('_', '-')}", v])]
    by_cli = tmp_path / f"cli.{fmt}"
    code, _, err = run("generate", str(source), "-o", str(by_cli), *words)
    assert code == 0, err

    session = Session([str(source)], builtins=False)
    try:
        with TestClient(create_app(session), base_url="http://127.0.0.1:8765",
                        headers={"X-Normalkit-Token": session.token}) as client:
            q = "&".join(f"{k}={v}" for k, v in opts.items())
            r = client.get(f"/api/download?image=i1&format={fmt}&{q}")
            assert r.status_code == 200, r.text
            by_studio = r.content
    finally:
        session.close()

    by_batch = tmp_path / f"batch.{fmt}"
    result = run_job(Job.make(1, "generate", {"input": str(source)}, str(by_batch),
                              GenerateOptions.from_mapping(opts)))
    assert result.status == "done", result.error
    assert by_cli.read_bytes() == by_studio == Path(by_batch).read_bytes()
