"""What a user does in a day, end to end and across commands (issue 27): batches that mix commands and chain rows,
interrupts and crashes that `--resume` finishes, a green convention kept through every command, `check` that says
what to do, bakes that say when their rays fall short, and a Python API that checks its arguments like the CLI.
Each test failed before its fix."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from normalkit.io import write_image

from .conftest import periodic_height
from .test_cli import run

LEDGER = ".normalkit-ledger.jsonl"


def _textures(folder: Path, n: int, size: int = 64) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    return [write_image(folder / f"t{i:03d}.png", np.round(periodic_height(size, seed=i) * 255).astype(np.uint8),
                        overwrite=True) for i in range(n)]


def _ledger(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


# ---------------------------------------------------------------- batches
def test_the_help_example_manifest_mixes_commands(tmp_path):
    """The CSV of `batch --help` (and docs/scaling.md) is read as written: an empty cell of another command's
    column says nothing."""
    from normalkit.batch import read_manifest
    from normalkit.cli.batching import _manifest_help

    lines = _manifest_help().split("example (jobs.csv):\n")[1].split("\n\n")[0]
    csv = "\n".join(line.strip() for line in lines.splitlines()) + "\n"
    assert csv == re.search(r"```csv\n(.*?)```", (Path(__file__).parents[1] / "docs" / "scaling.md").read_text(),
                            re.S).group(1)  # the docs show the same manifest
    (tmp_path / "jobs.csv").write_text(csv)
    jobs = read_manifest(tmp_path / "jobs.csv")
    assert [j.command for j in jobs] == ["generate", "bake"]
    assert dict(jobs[0].options) == {"strength": 12.0} and dict(jobs[1].options) == {"size": 2048}
    assert dict(jobs[1].inputs)["high"] == ("hi/a.glb", "hi/b.glb")


def test_rows_wait_for_the_rows_whose_outputs_they_read(tmp_path):
    """Row 2 converts what row 3 generates, row 4 checks row 2's output, row 5 renders a built-in scene: one run
    does all, in order, and each output equals the command run by hand."""
    src = _textures(tmp_path / "in", 1)[0]
    o = tmp_path / "o"
    (tmp_path / "jobs.csv").write_text(
        "command,input,scene,output,strength,to,size\n"
        f"convert,{o / 'n.png'},,{o / 'n_dx.png'},,directx,\n"
        f"generate,{src},,{o / 'n.png'},6,,\n"
        f"check,{o / 'n_dx.png'},,{o / 'n_dx.json'},,,\n"
        f"render,,rocks-sphere,{o / 'rocks.png'},,,64x64\n")
    code, _, err = run("batch", str(tmp_path / "jobs.csv"))
    assert code == 0 and "3 waves" in err, err
    assert {r["row"]: r["status"] for r in _ledger(o / LEDGER)} == {2: "done", 3: "done", 4: "done", 5: "done"}
    assert run("generate", str(src), "-o", str(tmp_path / "n.png"), "--strength", "6")[0] == 0
    assert run("convert", str(tmp_path / "n.png"), "-o", str(tmp_path / "n_dx.png"), "--to", "directx")[0] == 0
    assert (o / "n_dx.png").read_bytes() == (tmp_path / "n_dx.png").read_bytes()
    assert json.loads((o / "n_dx.json").read_text())["convention"] == "directx"
    assert run("render", "rocks-sphere", "-o", str(tmp_path / "rocks.png"), "--size", "64x64")[0] == 0
    assert (o / "rocks.png").read_bytes() == (tmp_path / "rocks.png").read_bytes()


def test_a_row_whose_input_a_failed_row_should_make_fails_and_says_why(tmp_path):
    o = tmp_path / "o"
    (tmp_path / "jobs.jsonl").write_text("\n".join(json.dumps(r) for r in [
        {"command": "generate", "input": str(tmp_path / "gone.png"), "output": str(o / "a.png")},
        {"command": "convert", "input": str(o / "a.png"), "output": str(o / "b.png"), "to": "directx"}]) + "\n")
    code, _, err = run("batch", str(tmp_path / "jobs.jsonl"))
    assert code == 1 and "not made (row 1 failed)" in err, err
    assert [r["status"] for r in _ledger(o / LEDGER)] == ["failed", "failed"] and not list(o.glob("*.png"))


def test_a_circle_of_rows_is_refused_before_anything_runs(tmp_path):
    o = tmp_path / "o"
    (tmp_path / "jobs.csv").write_text("command,input,output,to\n"
                                       f"convert,{o / 'a.png'},{o / 'b.png'},directx\n"
                                       f"convert,{o / 'b.png'},{o / 'a.png'},opengl\n")
    code, _, err = run("batch", str(tmp_path / "jobs.csv"))
    assert code == 2 and "row 2 -> row 3 -> row 2" in err and len(err.strip().splitlines()) == 1, err
    assert not o.exists()


def test_an_empty_value_typed_on_the_command_line_is_refused(tmp_path):
    src = _textures(tmp_path / "in", 1)
    for flag in ("--workers", "--strength", "--retries"):
        code, _, err = run("generate", *map(str, src), str(src[0]), "-o", str(tmp_path / "o"), flag, "")
        assert code == 2 and flag in err and "empty" in err, (flag, err)
    assert not (tmp_path / "o").exists()


def _batch(src: list[Path], out: Path, *more: str) -> list[str]:
    return [sys.executable, "-m", "normalkit", "generate", *map(str, src), "-o", str(out), "--detail", "all",
            "--blur", "2", "--dequantize", *more]


def test_a_torn_ledger_line_or_a_lost_one_is_finished_by_resume(tmp_path):
    """A crash while appending leaves half a line; a crash after an output's rename and before its line leaves an
    output the ledger does not list. `--resume` redoes such a job and finishes the batch."""
    src = _textures(tmp_path / "in", 4)
    out = tmp_path / "out"
    assert run("generate", *map(str, src), "-o", str(out))[0] == 0
    text = (out / LEDGER).read_text()
    lines = text.splitlines(keepends=True)
    (out / LEDGER).write_text("".join(lines[:2]) + lines[2][:len(lines[2]) // 2])  # row 3 torn, row 4 lost
    code, _, err = run("generate", *map(str, src), "-o", str(out), "--resume")
    assert code == 0 and "2 job(s)" in err and "2 already done" in err, err
    lines = (out / LEDGER).read_text().splitlines(keepends=True)
    assert all(line.endswith("\n") for line in lines)  # the torn line was ended, not continued
    torn = lines[2]
    with pytest.raises(json.JSONDecodeError):
        json.loads(torn)
    records = [json.loads(line) for line in lines[:2] + lines[3:]]  # every other line whole
    assert sorted(r["row"] for r in records if r["status"] == "done") == [1, 2, 3, 4]


def test_an_interrupt_says_what_it_waits_for_and_a_second_stops_at_once(tmp_path):
    src = _textures(tmp_path / "in", 12, size=512)
    out = tmp_path / "out"
    proc = subprocess.Popen(_batch(src, out), stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not ((out / LEDGER).exists() and _ledger(out / LEDGER)):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.3)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert "interrupted: waiting for" in err and "--resume" in err, err
    assert "nothing partial was left behind" not in err  # the batch said what it left
    done = {Path(r["output"]).name for r in _ledger(out / LEDGER) if r["status"] == "done"}
    written = {p.name for p in out.iterdir() if not p.name.startswith(".")}
    assert written <= done  # every output on disk is in the ledger
    assert [p.name for p in out.iterdir() if p.name.startswith(".") and p.name != LEDGER] == []
    code, _, err = run(*_batch(src, out, "--resume")[3:])
    assert code == 0, err
    assert len([p for p in out.iterdir() if not p.name.startswith(".")]) == 12


# ---------------------------------------------------------------- the green convention, end to end
@pytest.fixture
def smooth_dx(tmp_path):
    """A DirectX map of a smooth relief, tagged (PNG) and as an untagged BC5 DDS: at the texel scale its 8-bit
    rounding leaves the detector 0.71 sure, below the warning threshold, which is how it went unwarned."""
    h = write_image(tmp_path / "h.png", np.round(periodic_height(256, seed=0) * 255).astype(np.uint8))
    assert run("generate", str(h), "-o", str(tmp_path / "dx.png"), "--y", "directx", "--strength", "4")[0] == 0
    assert run("encode", str(tmp_path / "dx.png"), "-o", str(tmp_path / "dx.dds"))[0] == 0
    return tmp_path / "dx.png", tmp_path / "dx.dds"


def _green_of(path: Path) -> str:
    """The convention a file's texels are in, by the truth of how they were made: compared with the DirectX
    original (reading both as stored: equal green means the same convention)."""
    from normalkit.io import read_normal_map

    n, _ = read_normal_map(path, y="opengl")
    ref, _ = read_normal_map(path.with_name("dx.png"), y="opengl")
    same = float(np.mean(np.abs(n[..., 1] - ref[..., 1]))) < 0.02
    return "directx" if same else "opengl"


def test_encode_keeps_the_tagged_convention(smooth_dx):
    png, dds = smooth_dx
    assert _green_of(dds) == "directx"  # encode of a DirectX-tagged map without --y stays DirectX
    code, out, err = run("encode", str(png), "-o", str(dds.with_name("k.ktx2")))
    assert code == 0 and "green directx (the input's)" in out + err, out + err
    from normalkit.io import read_normal_map

    assert read_normal_map(dds.with_name("k.ktx2"))[1].value == "directx"  # KTX2 records it
    code, out, err = run("encode", str(png), "-o", str(dds.with_name("gl.dds")), "--y", "opengl")  # asked
    assert code == 0 and _green_of(dds.with_name("gl.dds")) == "opengl"


def test_an_untagged_directx_bc5_map_is_warned_of_by_every_reader(smooth_dx):
    _, dds = smooth_dx
    code, out, err = run("convert", str(dds), "-o", str(dds.with_name("y.png")), "--to", "opengl")
    assert code == 0 and "look DirectX" in err and "--from directx" in err, err
    code, out, err = run("render", "rocks-sphere", "--normal-map", str(dds), "-o", str(dds.with_name("r.png")),
                         "--size", "64x64")
    assert code == 0 and "look DirectX" in err, err
    code, out, _ = run("check", str(dds), "--json")
    report = json.loads(out)
    assert report["convention"] == "directx" and report["confidence"] >= 0.8 and report["declared"] is None
    assert any("--from directx" in h for h in report["hints"])


def test_convert_keeps_the_convention_unless_asked_and_check_sees_a_wrong_tag(smooth_dx):
    png, dds = smooth_dx
    code, _, err = run("convert", str(png), "-o", str(png.with_name("d16.png")), "--bits", "16")
    assert code == 0 and _green_of(png.with_name("d16.png")) == "directx"
    # DirectX data tagged OpenGL: what `convert x_dx.dds --to opengl` made of an untagged map before the warning
    code, _, _ = run("convert", str(dds), "-o", str(png.with_name("wrong.png")), "--from", "opengl", "--to", "opengl")
    assert code == 0 and _green_of(png.with_name("wrong.png")) == "directx"
    code, out, _ = run("check", str(png.with_name("wrong.png")))
    assert code == 0 and "the tag and the data disagree" in out and "--from directx" in out, out
    code, _, err = run("check", str(png.with_name("wrong.png")), "--json")
    assert json.loads(_)["tag_disagrees"] is True


# ---------------------------------------------------------------- check on real maps
def test_check_of_several_maps_prints_a_table_each(smooth_dx):
    png, dds = smooth_dx
    code, out, err = run("check", str(png), str(dds))
    assert code == 0 and out.count("valid normal map") == 2 and str(png) in out and str(dds) in out, err
    code, out, _ = run("check", str(png), str(dds), "--json")
    assert [r["file"] for r in json.loads(out)] == [str(png), str(dds)]


def test_bc5_rebuilt_z_is_not_a_defect_and_rounding_has_a_hint(tmp_path):
    """A map whose texels graze the surface: BC5's rounding puts a few at x² + y² >= 1, rebuilt with z = 0.
    Analytic truth: a hemisphere of normals reaching 89.5° from z."""
    size = 128
    yy, xx = (np.mgrid[0:size, 0:size] + 0.5) / size * 2 - 1
    r = np.minimum(np.hypot(xx, yy), 1.0) * np.sin(np.radians(89.5))
    phi = np.arctan2(yy, xx)
    n = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - r * r)], -1).astype(np.float32)
    write_image(tmp_path / "graze.exr", n)
    assert run("encode", str(tmp_path / "graze.exr"), "-o", str(tmp_path / "g.dds"))[0] == 0
    code, out, err = run("check", str(tmp_path / "g.dds"), "--json", "--strict")
    report = json.loads(out)
    assert report["z_zero_rebuilt"] > 0 and report["z_nonpositive_fraction"] == 0 and report["valid"], report
    assert code == 0, err
    # an 8-bit map with shortened vectors (as JPEG leaves them): the hint names the fix, and the fix works
    short = np.round((n * 0.9 * 0.5 + 0.5) * 255).astype(np.uint8)
    write_image(tmp_path / "short.png", short)
    code, out, err = run("check", str(tmp_path / "short.png"), "--strict")
    assert code == 1 and "valid after `normalkit convert" in out and "--renormalize" in err, out + err
    assert run("convert", str(tmp_path / "short.png"), "-o", str(tmp_path / "fixed.png"), "--renormalize")[0] == 0
    assert run("check", str(tmp_path / "fixed.png"), "--strict")[0] == 0


def test_generate_and_check_apply_one_seam_rule(tmp_path):
    """The same file, as generate's input and as check's map: one ratio, one verdict."""
    from normalkit.tiling import seam_ratio

    rng = np.random.default_rng(2)
    ramp = np.linspace(0, 1, 96)[None, :, None] * np.ones((96, 1, 3))  # wraps with a jump: does not tile
    img = np.clip(0.5 + 0.2 * ramp + 0.02 * rng.standard_normal((96, 96, 3)), 0, 1)
    img[..., 2] = 1.0
    write_image(tmp_path / "m.png", np.round(img * 255).astype(np.uint8))
    code, _, err = run("generate", str(tmp_path / "m.png"), "-o", str(tmp_path / "g.png"))
    said_seam = "does not tile" in err
    code, out, _ = run("check", str(tmp_path / "m.png"), "--json")
    report = json.loads(out)
    assert said_seam and not report["seamless"], (err, report)
    ratio = seam_ratio(np.round(img * 255).astype(np.uint8))
    assert report["tileable"] == pytest.approx(ratio) and f"{ratio:.1f}x" in err


def test_a_closed_pipe_is_a_quiet_exit(smooth_dx):
    png, dds = smooth_dx
    proc = subprocess.run(f"{sys.executable} -m normalkit check {png} {dds} {png} | head -1", shell=True,
                          capture_output=True, text=True, timeout=120)
    assert proc.stderr == "" and proc.stdout.count("\n") == 1, proc.stderr


# ---------------------------------------------------------------- bakes that say when rays fall short
def _bolt_on_a_plate(height: float = 0.3):
    """A 2 x 2 plate with a closed cylinder (a bolt, radius 0.3) standing on it, and the plate's two-triangle
    low-poly: the default extrusion (2 % of the diagonal, 0.057) is far below the bolt's top."""
    import trimesh

    from normalkit.mesh import Mesh, plane

    cyl = trimesh.creation.cylinder(radius=0.3, height=height, sections=48)
    cyl.apply_translation((0, 0, height / 2))
    plate = plane(2.0, 2.0)
    high = [Mesh(positions=plate.positions, faces=plate.faces, name="plate_high"),
            Mesh(positions=np.asarray(cyl.vertices, np.float32), faces=np.asarray(cyl.faces), name="bolt_high")]
    return high, plane(2.0, 2.0).with_(name="plate_low")


def test_detail_above_the_rays_start_is_a_warning_that_names_the_option():
    """The bolt's top is 0.3 above the plate: the rays start at 0.057 inside the bolt, hit its bottom cap and
    bake a hole (no miss, no fall-back). The bake says so and gives the extrusion to set; with it, the texel at
    the bolt's centre holds the bolt's top (height 0.3, normal straight up: the geometry's answer)."""
    from normalkit.bake import MapSettings, bake_normals

    high, low = _bolt_on_a_plate()
    bad = bake_normals(high, low, size=64, max_distance=0.1, maps=MapSettings(maps=("height",)))
    assert bad.report.misses == 0 and sum(bad.report.fallbacks.values()) == 0  # what used to be all it said
    text = " ".join(bad.report.warnings)
    assert "above where the rays start" in text and "--extrusion" in text and "started inside" in text
    top = 0.5 * 48 * 0.3**2 * np.sin(2 * np.pi / 48)  # the 48-gon's area: the bolt's top
    share = top / (4.0 + top)  # over all the area that faces up: the plate's and the top's
    assert bad.report.reach["above_share"] == pytest.approx(share, rel=0.02)
    fix = float(re.search(r"--extrusion\) to at least ([0-9.]+)", text).group(1))
    assert 0.3 < fix < 0.4
    good = bake_normals(high, low, size=64, extrusion=fix, max_distance=0.1, maps=MapSettings(maps=("height",)))
    assert good.report.warnings == []
    assert good.maps["height"][32, 32, 0] == pytest.approx(0.3, abs=1e-5)
    np.testing.assert_allclose(good.normals[32, 32], [0, 0, 1], atol=1e-6)


def test_the_cli_prints_the_reach_warning_and_verify_writes_an_error_image(tmp_path):
    from normalkit.io import read_image, write_gltf
    from normalkit.scene import Instance, Scene

    high, low = _bolt_on_a_plate()
    write_gltf(tmp_path / "high.glb", Scene(instances=[Instance(m, np.eye(4)) for m in high]))
    write_gltf(tmp_path / "low.glb", Scene(instances=[Instance(low, np.eye(4))]))
    out, err_png = tmp_path / "n.png", tmp_path / "err.png"
    code, text, err = run("bake", "--high", str(tmp_path / "high.glb"), "--low", str(tmp_path / "low.glb"), "-o",
                          str(out), "--size", "64", "--max-distance", "0.1", "--verify-image", str(err_png),
                          "--verify-points", "20000", "--report", str(tmp_path / "r.json"))
    assert code == 0, err
    assert "warning:" in err and "--extrusion" in err
    assert "worst texels" in text and "verify (" in text
    picture = read_image(err_png).pixels
    assert picture.shape == (64, 64, 3) and picture.dtype == np.uint8
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["warnings"] and len(report["verify"]["worst"]) == 5
    worst = report["verify"]["worst"][0]
    col, row = worst["texel"]
    assert worst["mean_deg"] == max(t["mean_deg"] for t in report["verify"]["worst"])
    assert tuple(picture[row, col]) != (0, 0, 0) or worst["mean_deg"] == 0  # the image shows what it names
    code, _, err = run("bake", "--high", str(tmp_path / "high.glb"), "--low", str(tmp_path / "low.glb"), "-o",
                       str(tmp_path / "m.png"), "--size", "8", "--verify-image", str(tmp_path / "e.txt"))
    assert code == 2 and "e.txt" in err and not (tmp_path / "m.png").exists()


def test_match_names_names_high_poly_parts_without_a_low_poly_partner():
    from normalkit.bake import bake_normals

    high, low = _bolt_on_a_plate(height=0.02)
    res = bake_normals(high, [low], size=16, extrusion=0.05, max_distance=0.05, match_names=True)
    assert any("bolt_high" in n and "not baked" in n for n in res.report.notes), res.report.notes


# ---------------------------------------------------------------- the Python API checks like the command line
@pytest.mark.parametrize("call, option", [
    (lambda nk, h: nk.normals_from_height(h, strength="8"), "strength"),
    (lambda nk, h: nk.normals_from_height(h, kernel="sobel7"), "kernel"),
    (lambda nk, h: nk.normals_from_height(h, edges="mirror"), "edges"),
    (lambda nk, h: nk.normals_from_height(h, min_z=1.5), "min_z"),
    (lambda nk, h: nk.normals_from_height(h, y="up"), "y"),
    (lambda nk, h: nk.normals_from_height(h, bits=12), "bits"),
    (lambda nk, h: nk.height_from_image(h, blur="1"), "blur"),
    (lambda nk, h: nk.renormalize("not an array"), "normals"),
    (lambda nk, h: nk.flip_green(h), "normals"),
    (lambda nk, h: nk.write_normal_map("b12.png", np.dstack([h, h, h + 1]), bits=12), "bits"),
    (lambda nk, h: nk.GenerateOptions(strength="8"), "strength"),
    (lambda nk, h: nk.ops.generate("in.png", "out.png", {"strenght": 3}), "strenght"),
    (lambda nk, h: nk.ops.generate("in.png", "out.png", ["strength", 3]), "options"),
])
def test_every_bad_argument_is_a_normalkit_error_naming_the_option(call, option, tmp_path, monkeypatch):
    import normalkit as nk

    monkeypatch.chdir(tmp_path)
    with pytest.raises(nk.NormalkitError) as caught:
        call(nk, np.zeros((8, 8), np.float32))
    assert caught.value.option == option and str(caught.value).startswith(option + ":")
    assert not list(tmp_path.iterdir())  # nothing written


def test_a_missing_file_is_named_as_data_and_options_come_as_a_mapping(tmp_path):
    import normalkit as nk

    for call in (lambda: nk.read_image(tmp_path / "nope.png"), lambda: nk.load_scene(tmp_path / "nope.glb")):
        with pytest.raises(nk.NormalkitError) as caught:
            call()
        assert caught.value.file is not None and caught.value.file.endswith(("nope.png", "nope.glb"))
    src = write_image(tmp_path / "h.png", np.round(periodic_height(32) * 255).astype(np.uint8))
    by_mapping = nk.ops.generate(src, tmp_path / "a.png", {"strength": 3, "kernel": "scharr"})
    nk.ops.generate(src, tmp_path / "b.png", nk.GenerateOptions(strength=3, kernel="scharr"))
    nk.ops.generate(src, tmp_path / "c.png")  # the defaults: another map, so the mapping was not ignored
    assert by_mapping.outputs and (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert (tmp_path / "a.png").read_bytes() != (tmp_path / "c.png").read_bytes()


def test_help_of_an_options_class_shows_each_option_with_its_default_and_range():
    import pydoc

    from normalkit.ops import BakeOptions, GenerateOptions

    for cls in (GenerateOptions, BakeOptions):
        text = pydoc.render_doc(cls, renderer=pydoc.plaintext)
        for o in cls.declarations():
            line = next(x for x in text.splitlines() if x.lstrip(" |").startswith(f"{o.name}: "))
            assert o.spec.help in line and f"default {o.default!r}" in line
            if o.range_text():
                assert o.range_text() in line
    assert "range [0, 1)" in GenerateOptions.__doc__  # min_z


# ---------------------------------------------------------------- models as artists export them
def test_the_files_materials_decide_the_default_lighting_whatever_the_format(tmp_path):
    """FBX and USD read into metallic-roughness materials render as glTF does (pbr) unless told; OBJ (MTL is
    Blinn-Phong) and the lecture's scenes with phong."""
    assets = Path(__file__).parent / "assets"
    for model, shading in ((assets / "fbx" / "NormalTangentMirrorTest.fbx", "pbr"),
                           (assets / "usd" / "NormalTangentMirrorTest.usdz", "pbr"),
                           (assets / "gltf" / "NormalTangentMirrorTest.glb", "pbr"), ("cube", "phong")):
        outs = []
        for extra in ([], ["--shading", shading]):
            out = tmp_path / f"{Path(str(model)).name}{len(extra)}.png"
            code, _, err = run("render", str(model), "-o", str(out), "--size", "48x48", *extra)
            assert code == 0, err
            outs.append(out.read_bytes())
        assert outs[0] == outs[1], model


def _quad_obj(folder: Path, mtl: str) -> Path:
    """Two quads side by side, each with its material (usemtl), and their .mtl."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "q.obj").write_text(
        "mtllib q.mtl\nv -1 -1 0\nv 0 -1 0\nv 0 1 0\nv -1 1 0\nv 1 -1 0\nv 1 1 0\n"
        "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
        "usemtl red\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
        "usemtl tiles\nf 2/1/1 5/2/1 6/3/1\nf 2/1/1 6/3/1 3/4/1\n")
    (folder / "q.mtl").write_text(mtl)
    return folder / "q.obj"


def test_an_obj_renders_with_its_mtl_materials_as_the_same_textures_given_by_hand(tmp_path):
    """Kd colours its part; map_Kd and Blender's `map_Bump -bm 1.0` normal map draw as `--albedo` and
    `--normal-map` draw the same files (the tested path); a grey bump (height) map is not taken as normals."""
    from normalkit.generate import normals_from_height
    from normalkit.io import read_image, write_normal_map

    tex = tmp_path / "m" / "tex"
    tex.mkdir(parents=True)
    rgb = (np.stack([periodic_height(32, seed=s) for s in (1, 2, 3)], -1) * 255).round().astype(np.uint8)
    write_image(tex / "albedo.png", rgb)
    write_normal_map(tex / "n.png", normals_from_height(periodic_height(32, seed=4), strength=6))
    textured = _quad_obj(tmp_path / "m", "newmtl red\nKd 0.8 0.1 0.1\nnewmtl tiles\nKd 1 1 1\n"
                         "map_Kd tex/albedo.png\nmap_Bump -bm 1.0 tex/n.png\n")
    code, _, err = run("render", str(textured), "-o", str(tmp_path / "mtl.png"), "--size", "96x48",
                       "--camera", "0,0,2.2:0,0,0")
    assert code == 0, err
    shown = read_image(tmp_path / "mtl.png").pixels[..., :3].astype(float)
    left, right = shown[12:36, 8:40], shown[12:36, 56:88]
    assert left[..., 0].mean() > 1.8 * left[..., 1].mean() > 1.8 * 0.9 * left[..., 2].mean()  # Kd 0.8 0.1 0.1
    by_hand = _quad_obj(tmp_path / "h", "newmtl red\nKd 1 1 1\nnewmtl tiles\nKd 1 1 1\n")
    code, _, err = run("render", str(by_hand), "-o", str(tmp_path / "hand.png"), "--size", "96x48",
                       "--camera", "0,0,2.2:0,0,0", "--albedo", str(tex / "albedo.png"), "--normal-map",
                       str(tex / "n.png"))
    assert code == 0, err
    hand = read_image(tmp_path / "hand.png").pixels[..., :3].astype(float)[12:36, 56:88]
    # the same up to filtering (a texture given by hand is uploaded as read: 8-bit texels or floats)
    assert np.abs(right - hand).mean() < 0.5 and np.abs(right - hand).max() <= 4
    code, _, err = run("render", str(by_hand), "-o", str(tmp_path / "flat.png"), "--size", "96x48",
                       "--camera", "0,0,2.2:0,0,0", "--albedo", str(tex / "albedo.png"))
    flat = read_image(tmp_path / "flat.png").pixels[..., :3].astype(float)[12:36, 56:88]
    assert np.abs(right - flat).mean() > 10 * np.abs(right - hand).mean()  # the normal map was drawn
    write_image(tex / "bump.png", np.round(periodic_height(32, seed=5) * 255).astype(np.uint8))
    grey = _quad_obj(tmp_path / "g", "newmtl tiles\nmap_Bump tex/bump.png\n")
    (tmp_path / "g" / "tex").mkdir()
    (tmp_path / "g" / "tex" / "bump.png").write_bytes((tex / "bump.png").read_bytes())
    from normalkit.io import load_scene

    scene = load_scene(grey)
    assert all(m.normal_texture is None for m in scene.materials)
    outside = _quad_obj(tmp_path / "o", "newmtl tiles\nmap_Kd ../m/tex/albedo.png\n")
    code, _, err = run("render", str(outside), "-o", str(tmp_path / "o.png"), "--size", "16x16")
    assert code == 2 and "outside the model's folder" in err and not (tmp_path / "o.png").exists()


def test_usd_written_by_tangents_keeps_the_names_of_materials_and_objects(tmp_path):
    """The names an artist gave come back from the USD file (what Blender's USD export keeps); names USD cannot
    hold become valid identifiers (as Blender's exporter makes them: `.` -> `_`), equal ones get a suffix."""
    from normalkit.io import load_scene, write_gltf
    from normalkit.io.usd import write_usd
    from normalkit.mesh import plane
    from normalkit.scene import Instance, Material, Scene

    quad = plane(1.0, 1.0)
    moved = np.eye(4)
    moved[0, 3] = 2.0
    scene = Scene(instances=[Instance(quad.with_(material=0), np.eye(4), name="wheel.001"),
                             Instance(quad.with_(material=1), moved, name="wheel.001")],
                  materials=[Material(name="Material_MR"), Material(name="")])
    write_gltf(tmp_path / "in.glb", scene)
    code, _, err = run("tangents", str(tmp_path / "in.glb"), "-o", str(tmp_path / "out.usda"))
    assert code == 0, err
    back = load_scene(tmp_path / "out.usda")
    assert [m.name for m in back.materials] == ["Material_MR", "material1"]
    assert [i.name for i in back.instances] == ["wheel_001", "wheel_001_2"]
    again = write_usd(tmp_path / "again.usda", back)  # names already valid stay as they are
    assert [i.name for i in load_scene(again).instances] == ["wheel_001", "wheel_001_2"]
