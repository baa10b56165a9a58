import os
import shutil
from pathlib import Path

import numpy as np
import pytest


def assets_dir() -> Path | None:
    env = os.environ.get("NORMALKIT_ASSETS")
    candidates = [Path(env)] if env else []
    here = Path(__file__).resolve().parents[1]
    candidates += [here.parent / "shared" / "assets", here / "shared" / "assets"]
    for c in candidates:
        if (c / "gltf").is_dir():
            return c
    return None


COMMITTED = Path(__file__).parent / "assets"


@pytest.fixture
def asset():
    """``asset("NormalTangentTest.glb")``: the path of a glTF test model. The small ones are committed in
    tests/assets/; the large ones come from $NORMALKIT_ASSETS or ../shared/assets (skip when absent)."""

    def find(name: str) -> Path:
        for folder in (COMMITTED, assets_dir()):
            if folder is not None and (folder / "gltf" / name).is_file():
                return folder / "gltf" / name
        pytest.skip(f"test model {name} not found (set NORMALKIT_ASSETS or place shared/assets beside the repo)")

    return find


@pytest.fixture(scope="module")
def renderer():
    """One OpenGL renderer per test module (headless EGL); the module's tests skip without one."""
    render = pytest.importorskip("normalkit.render")
    try:
        r = render.Renderer()
    except Exception as exc:  # no EGL on this machine
        pytest.skip(f"no headless OpenGL: {exc}")
    yield r
    r.release()


@pytest.fixture
def gegl() -> str:
    exe = shutil.which("gegl")
    if exe is None:
        pytest.skip("gegl is not installed (apt-get install gegl)")
    return exe


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle in degrees between vectors, in float64 (float32 arccos cannot resolve < 0.02 deg)."""
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))


def periodic_height(size: int = 64, *, seed: int = 0) -> np.ndarray:
    """A smooth tileable height in [0, 1] from a few random Fourier modes (analytic derivatives)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size].astype(np.float64)
    h = np.zeros((size, size))
    for _ in range(6):
        fx, fy = rng.integers(1, 4, 2)
        ph = rng.uniform(0, 2 * np.pi)
        h += rng.uniform(0.2, 1.0) * np.sin(2 * np.pi * (fx * x + fy * y) / size + ph)
    h = (h - h.min()) / (h.max() - h.min())
    return h.astype(np.float32)


def node_tool(package: str) -> Path | None:
    """node_modules folder holding ``package`` (installed by `make` into .venv/npm), or None."""
    import sys

    if shutil.which("node") is None:
        return None
    for base in (Path(sys.prefix) / "npm" / "node_modules", Path(__file__).resolve().parents[1] / ".venv" / "npm" /
                 "node_modules"):
        if (base / package).is_dir():
            return base
    return None


@pytest.fixture
def gltf_validator():
    """A function validate(path) -> report dict, using the Khronos glTF validator through node."""
    import json
    import subprocess

    base = node_tool("gltf-validator")
    if base is None:
        pytest.skip("node or the npm package gltf-validator is missing (make installs it into .venv/npm)")
    script = Path(__file__).parent / "tools" / "validate_gltf.js"

    def validate(path):
        out = subprocess.run(["node", str(script), str(path)], capture_output=True, text=True, check=True,
                             env={**os.environ, "NODE_PATH": str(base)}, timeout=120)
        return json.loads(out.stdout)

    return validate
