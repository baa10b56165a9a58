"""Bad input as a class: every reader, fed valid files and mutations of them, raises NormalkitError or succeeds.

Strategies build a valid file of each kind (PNG 8/16, JPEG, TGA, TIFF, EXR, NPY, GLB, glTF, OBJ, PLY, HDR), then
mutate it: truncation, bit flips, overwritten byte runs, lying lengths (a large or negative 32-bit number put
at a random offset), and for glTF a random field of the JSON set to a value of the wrong kind. The contract
(never another exception type, bounded time, bounded memory) is asserted, never a message.

``make test`` runs a CI-sized number of cases (FUZZ_EXAMPLES, default 120 per reader); ``make fuzz`` runs
many more (docs/hardening.md has its figures).
"""

from __future__ import annotations

import io
import json
import os
import struct
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Verbosity, given, settings
from hypothesis import strategies as st

from normalkit.errors import NormalkitError

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "120"))
FUZZ = settings(max_examples=EXAMPLES, deadline=10_000, print_blob=False, verbosity=Verbosity.quiet,
                derandomize=not os.environ.get("FUZZ_RANDOM"),
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.data_too_large])
LIMIT = 1 << 20  # a pixel limit small enough that a bomb cannot hurt: NORMALKIT_MAX_PIXELS while fuzzing


# ---------------------------------------------------------------- valid files
def _image(kind: str) -> tuple[str, bytes]:
    import cv2
    from PIL import Image as PILImage

    from normalkit.io.png import encode_png

    rng = np.random.default_rng(len(kind))
    rgb = rng.integers(0, 256, (12, 10, 3), dtype=np.uint8)
    if kind == "png8":
        return ".png", encode_png(rgb, text={"normalkit:convention": "opengl"})
    if kind == "png16":
        return ".png", encode_png((rgb.astype(np.uint16) * 257)[..., :1])
    if kind == "jpg":
        return ".jpg", cv2.imencode(".jpg", rgb)[1].tobytes()
    if kind == "tga":
        buf = io.BytesIO()
        PILImage.fromarray(rgb).save(buf, format="TGA")
        return ".tga", buf.getvalue()
    if kind == "tif":
        return ".tif", cv2.imencode(".tif", (rgb.astype(np.uint16) * 257))[1].tobytes()
    if kind == "dds":
        from normalkit.io.dds import dds_bytes
        from normalkit.maps.compress import compress

        levels, _ = compress(rgb.astype(np.float32) / 127.5 - 1, "bc5", mips=True)
        return ".dds", dds_bytes(levels, "bc5")
    if kind == "ktx2":
        from normalkit.io.ktx2 import ktx2_bytes
        from normalkit.maps.compress import compress

        levels, _ = compress(rgb.astype(np.float32) / 127.5 - 1, "bc7", mips=True)
        return ".ktx2", ktx2_bytes(levels, "bc7", convention="opengl")
    if kind == "npy":
        buf = io.BytesIO()
        np.save(buf, rgb.astype(np.float32) / 255)
        return ".npy", buf.getvalue()
    raise AssertionError(kind)


def _exr(tmp: Path) -> bytes:
    from normalkit.io import write_image

    p = write_image(tmp / "valid.exr", np.random.default_rng(1).random((6, 5, 3)).astype(np.float32), overwrite=True)
    return p.read_bytes()


def _gltf(tmp: Path, suffix: str) -> bytes:
    from normalkit.io import write_gltf
    from normalkit.mesh import uv_sphere
    from normalkit.scene import ImageData, Instance, Light, Material, Scene, TextureRef
    from normalkit.tangents import compute_tangents

    m, _ = compute_tangents(uv_sphere(3, 4))
    m = m.with_(material=0, colors=np.ones((len(m.positions), 4), np.float32))
    moved = TextureRef(0, offset=(0.25, 0.0), rotation=0.5, uv_scale=(2.0, 1.0))
    mat = Material(metallic=0.5, roughness=0.25, emissive=(0.1, 0.2, 0.3), emissive_strength=2.0, alpha_mode="MASK",
                   base_color_texture=moved, normal_texture=TextureRef(0, scale=0.5))
    image = ImageData(b"", "image/png", "t", np.full((2, 2, 3), 128, np.uint8))
    lights = [Light(kind="spot", vector=(0.0, 2.0, 0.0), direction=(0.0, -1.0, 0.0), range=5.0),
              Light(kind="directional")]
    scene = Scene(instances=[Instance(m, np.eye(4))], materials=[mat], lights=lights, images=[image])
    return write_gltf(tmp / f"valid{suffix}", scene, overwrite=True).read_bytes()


OBJ = (b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
       b"f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")
PLY = (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
       b"element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")


# ---------------------------------------------------------------- mutations
@st.composite
def mutated(draw, blob: bytes) -> bytes:
    data = bytearray(blob)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["truncate", "flip", "overwrite", "lie", "keep"]))
        if not data:
            break
        at = draw(st.integers(0, len(data) - 1))
        if kind == "truncate":
            del data[at:]
        elif kind == "flip":
            data[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == "overwrite":
            run = draw(st.binary(min_size=1, max_size=16))
            data[at:at + len(run)] = run
        elif kind == "lie":
            value = draw(st.sampled_from([0, 1, 0x7FFFFFFF, 0xFFFFFFFF, 100000, 1 << 24]))
            data[at:at + 4] = struct.pack(draw(st.sampled_from([">I", "<I"])), value)
    return bytes(data)


def _contract(read, path: Path, blob: bytes) -> None:
    """read(path) succeeds or raises NormalkitError; memory stays within a bounded multiple of the file."""
    path.write_bytes(blob)
    tracemalloc.start()
    try:
        read(path)
    except NormalkitError:
        pass
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert peak <= 64 * 2**20 + 64 * len(blob), f"peak {peak} bytes for a file of {len(blob)}"


@pytest.fixture(autouse=True)
def small_pixel_limit(monkeypatch):
    monkeypatch.setenv("NORMALKIT_MAX_PIXELS", str(LIMIT))


@pytest.mark.parametrize("kind", ["png8", "png16", "jpg", "tga", "tif", "npy", "dds", "ktx2"])
def test_image_readers(kind, tmp_path_factory):
    from normalkit.io import read_image, read_normal_map

    suffix, valid = _image(kind)
    folder = tmp_path_factory.mktemp(kind)

    @FUZZ
    @given(mutated(valid))
    def check(blob):
        _contract(read_image, folder / f"f{suffix}", blob)
        _contract(read_normal_map, folder / f"g{suffix}", blob)

    check()


def test_exr_reader(tmp_path_factory):
    from normalkit.io import read_image

    folder = tmp_path_factory.mktemp("exr")
    valid = _exr(folder)

    @FUZZ
    @given(mutated(valid))
    def check(blob):
        _contract(read_image, folder / "f.exr", blob)

    check()


def test_environment_reader(tmp_path_factory):
    import cv2

    from normalkit.environment import read_environment

    folder = tmp_path_factory.mktemp("hdr")
    env = np.random.default_rng(3).random((8, 16, 3)).astype(np.float32) * 3
    valid = cv2.imencode(".hdr", env)[1].tobytes()

    @FUZZ
    @given(mutated(valid))
    def check(blob):
        _contract(read_environment, folder / "f.hdr", blob)

    check()


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_gltf_reader_bytes(suffix, tmp_path_factory):
    from normalkit.io import load_scene

    folder = tmp_path_factory.mktemp(suffix[1:])
    valid = _gltf(folder, suffix)

    @FUZZ
    @given(mutated(valid))
    def check(blob):
        _contract(load_scene, folder / f"f{suffix}", blob)

    check()


_VALUES = st.one_of(st.integers(-3, 3), st.sampled_from([2**31, 2**53, -(2**31), 10**12]), st.floats(),
                    st.text(max_size=4), st.none(), st.lists(st.integers(-2, 5), max_size=4), st.booleans())


def _paths(doc, prefix=()):
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


def test_gltf_reader_fields(tmp_path_factory):
    """The accessor decoder and every reference: one JSON field of a valid glTF set to a value of any kind."""
    from normalkit.io import load_scene

    folder = tmp_path_factory.mktemp("fields")
    doc = json.loads(_gltf(folder, ".gltf"))
    paths = [p for p in _paths(doc) if "uri" not in p and "asset" not in p]

    @FUZZ
    @given(st.lists(st.tuples(st.sampled_from(paths), _VALUES), min_size=1, max_size=3))
    def check(edits):
        d = json.loads(json.dumps(doc))
        for path, value in edits:
            node = d
            try:
                for k in path[:-1]:
                    node = node[k]
                node[path[-1]] = value
            except (KeyError, IndexError, TypeError):
                continue
        _contract(load_scene, folder / "f.gltf", json.dumps(d, allow_nan=True).encode())

    check()


@pytest.mark.parametrize("suffix, valid", [(".obj", OBJ), (".ply", PLY)])
def test_mesh_text_readers(suffix, valid, tmp_path_factory):
    from normalkit.io import load_scene

    folder = tmp_path_factory.mktemp(suffix[1:])

    @FUZZ
    @given(mutated(valid))
    def check(blob):
        _contract(load_scene, folder / f"f{suffix}", blob)

    check()


# ---------------------------------------------------------------- what the terminal shows
def _damaged(blob: bytes) -> list[bytes]:
    """Fixed damage of each kind the generator draws: cut at a half and near the end, a flipped bit mid-file,
    a header byte overwritten."""
    mid = len(blob) // 2
    flipped, header = bytearray(blob), bytearray(blob)
    flipped[mid] ^= 0x40
    header[min(12, len(blob) - 1)] ^= 0xFF
    return [blob[:mid], blob[: len(blob) - 7], bytes(flipped), bytes(header)]


def test_a_damaged_file_is_one_line_on_the_terminal(tmp_path):
    """Through the real command in its own process, so that what C++ libraries print (OpenCV logs its decoder
    errors to stderr) and Python warnings (Pillow's, on damaged metadata) count too: a damaged file is refused
    with one line that names it and exit status 2, or read."""
    import subprocess
    import sys

    import cv2

    env_map = cv2.imencode(".hdr", np.random.default_rng(3).random((8, 16, 3)).astype(np.float32) * 3)[1].tobytes()
    cases = [(s, b, ["check"]) for s, b in map(_image, ["png8", "png16", "jpg", "tga", "tif", "npy", "dds", "ktx2"])]
    cases += [(".exr", _exr(tmp_path), ["check"]), (".glb", _gltf(tmp_path, ".glb"), ["info"]),
              (".gltf", _gltf(tmp_path, ".gltf"), ["info"]), (".obj", OBJ, ["info"]), (".ply", PLY, ["info"]),
              (".hdr", env_map, ["render", "cube", "--size", "16x16", "-o", str(tmp_path / "r.png"), "--force",
                                 "--environment"])]
    procs = []
    for i, (suffix, valid, argv) in enumerate(cases):
        for j, blob in enumerate(_damaged(valid)):
            path = tmp_path / f"d{i}_{j}{suffix}"
            path.write_bytes(blob)
            procs.append((path, subprocess.Popen([sys.executable, "-m", "normalkit", *argv, str(path)],
                                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)))
    refused, bad = 0, []
    for path, proc in procs:
        _, err = proc.communicate(timeout=120)
        lines = err.strip().splitlines()
        if proc.returncode != 0:
            refused += 1
            if not (proc.returncode == 2 and len(lines) == 1 and path.name in lines[0]):
                bad.append(f"{path.name}: exit {proc.returncode}: {err.strip()}")
        elif not all("note:" in ln or "warning:" in ln for ln in lines):
            bad.append(f"{path.name}: read, but printed: {err.strip()}")
    assert not bad, "\n".join(bad)
    assert refused >= len(procs) // 2  # most of this damage is fatal: the test is not passing on reads alone


# ---------------------------------------------------------------- the batch surfaces (issue 22)
_TEXT = st.text(alphabet=st.characters(codec="utf-8"), max_size=40)
_VALUE = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | _TEXT,
                       lambda inner: st.lists(inner, max_size=3) | st.dictionaries(_TEXT, inner, max_size=3),
                       max_leaves=8)


@settings(max_examples=300, deadline=None)
@given(st.one_of(_TEXT, st.from_regex(r"(tcp|tls|ucx|http)?(://)?[a-z0-9.\[\]:]{0,20}(:[0-9]{0,6})?",
                                        fullmatch=True)))
def test_any_scheduler_address_is_taken_or_refused_in_one_line(text):
    from normalkit.batch.options import scheduler_address
    from normalkit.errors import NormalkitError

    try:
        out = scheduler_address(text)
    except NormalkitError as exc:
        assert "\n" not in str(exc) and exc.option == "scheduler"
        return
    assert out.split("://")[0] in ("tcp", "tls") and out.rsplit(":", 1)[1].isdigit()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.one_of(_VALUE.map(json.dumps), _TEXT), max_size=8))
def test_any_ledger_lines_are_records_or_counted(tmp_path_factory, lines):
    from normalkit.batch.ledger import Ledger

    p = tmp_path_factory.mktemp("ledger") / "l.jsonl"
    p.write_text("\n".join(ln.replace("\n", " ") for ln in lines) + "\n", encoding="utf-8", errors="replace")
    ledger = Ledger(p)
    kept = [ln for ln in p.read_text(encoding="utf-8", errors="replace").splitlines() if ln.strip()]
    assert ledger.skipped <= len(kept) and len(ledger.records) <= len(kept) - ledger.skipped  # each line one or
    # the other (a key seen twice is one record)
    for rec in ledger.records.values():
        assert isinstance(rec["key"], str) and isinstance(rec.get("inputs", {}), dict)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(["command", "input", "output", "strength", "high", "low", "size",
                                          "scene", "kernel", "bits", "min-z", "force"]) | _TEXT,
                        _VALUE, max_size=6))
def test_any_manifest_row_is_a_job_or_one_line(row):
    from normalkit.batch.manifest import job_from_row
    from normalkit.errors import NormalkitError

    try:
        job = job_from_row(2, row, where="m.jsonl")
    except NormalkitError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("m.jsonl: row 2")
        return
    json.dumps(job.option_values)  # what the ledger and the worker get is JSON
    assert job.command in ("generate", "convert", "check", "blend", "height", "encode", "tangents", "bake", "render")


def test_fbx_reader_bytes(tmp_path_factory):
    """Blender's FBX, mutated: refused with NormalkitError (a crash of ufbx in its child process included) or
    read. Each example parses in a child process, so this runs fewer of them."""
    pytest.importorskip("ufbx")
    from normalkit.io import load_scene

    folder = tmp_path_factory.mktemp("fbx")
    valid = (Path(__file__).parent / "assets" / "fbx" / "rock_low.fbx").read_bytes()

    @settings(FUZZ, max_examples=max(10, EXAMPLES // 6))
    @given(mutated(valid))
    def check(blob):
        _contract(load_scene, folder / "f.fbx", blob)

    check()


@pytest.mark.parametrize("name", ["rock_low.usdz", "quad.usda"])
def test_usd_reader_bytes(name, tmp_path_factory):
    """three.js's USDZ and a USD text layer, mutated: refused with NormalkitError or read."""
    pytest.importorskip("pxr")
    from normalkit.io import load_scene

    folder = tmp_path_factory.mktemp("usd")
    if name.endswith(".usdz"):
        valid = (Path(__file__).parent / "assets" / "usd" / name).read_bytes()
    else:
        from .test_usd import QUAD

        valid = QUAD.format(up="Z", mpu=0.01, orientation="rightHanded").encode()

    @settings(FUZZ, max_examples=max(20, EXAMPLES // 3))
    @given(mutated(valid))
    def check(blob):
        _contract(load_scene, folder / name, blob)

    check()
