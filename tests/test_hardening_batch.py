"""Bad input on the batch surfaces (schedulers, ledgers, manifests) and the readers added with them (KTX2, .npy
of other dtypes): one line naming the file or option, exit status 2, nothing left behind, no input changed.
Servers here listen on 127.0.0.1 only."""

from __future__ import annotations

import json
import socket
import threading
from pathlib import Path

import numpy as np
import pytest

from normalkit.io import write_image

from .conftest import periodic_height
from .test_cli import run


def _inputs(folder: Path, n: int = 2) -> list[Path]:
    folder.mkdir(parents=True, exist_ok=True)
    return [write_image(folder / f"in{i}.png", np.round(periodic_height(32, seed=i) * 255).astype(np.uint8))
            for i in range(n)]


def _refused(code: int, err: str, *words: str) -> None:
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert all(w in err for w in words), err


# ---------------------------------------------------------------- scheduler addresses
@pytest.mark.parametrize("address", ["not a url", "tcp://", "tcp://[::1", "ucx://127.0.0.1:8786",
                                     "inproc://x", "http://127.0.0.1:8786", "127.0.0.1", "tcp://127.0.0.1:0",
                                     "tcp://127.0.0.1:99999", "tcp://h:1/path"])
def test_a_scheduler_address_is_checked_where_parsed(tmp_path, address):
    src = _inputs(tmp_path / "in")
    code, _, err = run("generate", *map(str, src), "-o", str(tmp_path / "out"), "--scheduler", address)
    _refused(code, err, "--scheduler")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("value", ["", "garbage", "ucx://h:1"])
def test_the_environments_scheduler_address_is_checked_too(tmp_path, monkeypatch, value):
    src = _inputs(tmp_path / "in")
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", value)
    code, _, err = run("generate", *map(str, src), "-o", str(tmp_path / "out"))
    _refused(code, err, "DASK_SCHEDULER_ADDRESS")
    assert not (tmp_path / "out").exists()


def _server(answer: bytes | None):
    """A TCP server on 127.0.0.1 that accepts and then says nothing (None) or answers every request."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(8)
    held: list[socket.socket] = []

    def serve():
        while True:
            try:
                conn, _ = sock.accept()
            except OSError:
                return
            held.append(conn)
            if answer is not None:
                try:
                    conn.recv(65536)
                    conn.sendall(answer)
                    conn.close()
                except OSError:
                    pass

    threading.Thread(target=serve, daemon=True).start()
    return sock, held


@pytest.mark.parametrize("answer", [None, b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n"],
                         ids=["silent", "http"])
def test_a_server_that_is_no_scheduler_is_named_in_bounded_time(tmp_path, monkeypatch, answer):
    pytest.importorskip("distributed")
    import time

    from normalkit.batch import executors

    monkeypatch.setattr(executors, "CONNECT_SECONDS", 3.0)
    sock, held = _server(answer)
    src = _inputs(tmp_path / "in")
    try:
        t = time.monotonic()
        code, _, err = run("generate", *map(str, src), "-o", str(tmp_path / "out"),
                           "--scheduler", f"tcp://127.0.0.1:{sock.getsockname()[1]}")
        assert time.monotonic() - t < 20
    finally:
        sock.close()
        for c in held:
            c.close()
    _refused(code, err, "no Dask scheduler at tcp://127.0.0.1:")
    assert "out of memory" not in err and not (tmp_path / "out").exists()


# ---------------------------------------------------------------- ledgers
def test_ledger_lines_that_are_not_records_are_skipped_and_counted(tmp_path):
    src = _inputs(tmp_path / "in")
    out = tmp_path / "out"
    assert run("generate", *map(str, src), "-o", str(out))[0] == 0
    ledger = out / ".normalkit-ledger.jsonl"
    good = ledger.read_text()
    bad = ['{"key": [1]}', '{"key": "x", "status": "done", "inputs": [1, 2]}', '{"key": "y", "status": "done", '
           '"inputs": "a string"}', "[" * 3000, "not json", '"a string"']
    ledger.write_text("\n".join(bad) + "\n" + good)
    code, _, err = run("generate", *map(str, src), "-o", str(out), "--resume")
    assert code == 0 and "6 line(s) that are not records were skipped" in err and "2 already done" in err, err


@pytest.mark.parametrize("which", ["input", "manifest", "output"])
def test_a_ledger_that_is_an_input_the_manifest_or_an_output_is_refused(tmp_path, which):
    src = _inputs(tmp_path / "in")
    manifest = tmp_path / "jobs.csv"
    manifest.write_text("command,input,output\n" + "".join(f"generate,{s},{tmp_path / 'o' / s.name}\n" for s in src))
    target = {"input": src[0], "manifest": manifest, "output": tmp_path / "o" / src[1].name}[which]
    before = target.read_bytes() if target.exists() else None
    code, _, err = run("batch", str(manifest), "--ledger", str(target))
    _refused(code, err, "--ledger", which if which != "input" else "an input")
    assert (target.read_bytes() if target.exists() else None) == before and not (tmp_path / "o").exists()


def test_a_ledger_that_cannot_be_written_stops_the_batch_before_any_work(tmp_path):
    src = _inputs(tmp_path / "in")
    code, _, err = run("generate", *map(str, src), "-o", str(tmp_path / "out"), "--ledger", "/proc/l.jsonl")
    _refused(code, err, "--ledger /proc/l.jsonl", "cannot be written")
    assert not any((tmp_path / "out").glob("*.png"))


# ---------------------------------------------------------------- manifests
def _manifest(tmp_path: Path, rows: list[dict], suffix: str = ".jsonl") -> Path:
    p = tmp_path / f"jobs{suffix}"
    if suffix == ".jsonl":
        p.write_text("".join(json.dumps(r) + "\n" for r in rows))
    else:
        cols = list(rows[0])
        p.write_text(",".join(cols) + "\n" + "".join(",".join(str(r[c]) for c in cols) + "\n" for r in rows))
    return p


def test_the_same_output_by_another_spelling_is_refused(tmp_path):
    src = _inputs(tmp_path / "in")
    (tmp_path / "X" / "sub").mkdir(parents=True)
    for a, b in (("X/same.png", "X/./same.png"), ("X/same.png", "X/sub/../same.png")):
        rows = [{"command": "generate", "input": str(src[0]), "output": str(tmp_path / a)},
                {"command": "generate", "input": str(src[1]), "output": str(tmp_path / b)}]
        code, _, err = run("batch", str(_manifest(tmp_path, rows)))
        _refused(code, err, "row 2", "also written by row 1")


@pytest.mark.parametrize("cell, words", [
    ("OUT/", ["output", "is a folder"]),
    ("OUT", ["output", "is a folder"]),
    ("bad\x00name.png", ["output", "control character"]),
    ("foo://bucket/x.png", ["foo", "no filesystem knows"]),
])
def test_bad_output_cells_are_refused_before_anything_runs(tmp_path, cell, words):
    src = _inputs(tmp_path / "in")
    (tmp_path / "OUT").mkdir()
    rows = [{"command": "generate", "input": str(src[0]), "output": cell.replace("OUT", str(tmp_path / "OUT"))}]
    code, _, err = run("batch", str(_manifest(tmp_path, rows)))
    _refused(code, err, *words)
    assert list((tmp_path / "OUT").iterdir()) == []


def test_a_url_whose_driver_is_missing_is_refused(tmp_path):
    import importlib.util

    if importlib.util.find_spec("s3fs") is not None:
        pytest.skip("s3fs is installed here")
    src = _inputs(tmp_path / "in")
    rows = [{"command": "generate", "input": str(src[0]), "output": "s3://bucket/x.png"}]
    code, _, err = run("batch", str(_manifest(tmp_path, rows)))
    _refused(code, err, "s3://", "not installed")


def test_huge_cells_deep_rows_and_nul_bytes_are_one_line(tmp_path):
    src = _inputs(tmp_path / "in")
    big = tmp_path / "big.csv"
    big.write_text("command,input,output,strength\n" f"generate,{src[0]},{tmp_path / 'a.png'},{'1' * 200_000}\n")
    _refused(*run("batch", str(big))[::2], "big.csv", "row 2")
    deep = tmp_path / "deep.jsonl"
    deep.write_text('{"command": "generate", "input": ' + "[" * 3000 + "]" * 3000 + "}\n")
    _refused(*run("batch", str(deep))[::2], "deep.jsonl", "row 1")
    nul = tmp_path / "nul.csv"
    nul.write_text("command,input,output,strength\n" f"generate,{src[0]},{tmp_path / 'a.png'},4\x00\n")
    _refused(*run("batch", str(nul))[::2], "nul.csv")
    assert not (tmp_path / "a.png").exists()


def test_a_csv_with_a_bom_as_excel_writes_it_runs(tmp_path):
    src = _inputs(tmp_path / "in")
    p = tmp_path / "excel.csv"
    p.write_bytes(b"\xef\xbb\xbf" + f"command,input,output\ngenerate,{src[0]},{tmp_path / 'o.png'}\n".encode())
    code, _, err = run("batch", str(p))
    assert code == 0 and (tmp_path / "o.png").exists(), err


# ---------------------------------------------------------------- readers and silent results
def test_a_ktx2_whose_key_value_data_lies_past_the_end_is_refused(tmp_path):
    import struct

    n = tmp_path / "n.png"
    assert run("generate", str(_inputs(tmp_path / "in", 1)[0]), "-o", str(n))[0] == 0
    out = tmp_path / "n.ktx2"
    assert run("encode", str(n), "-o", str(out), "--format", "rgba8")[0] == 0
    blob = bytearray(out.read_bytes())
    dfd, dfd_len, kvd, kvd_len = struct.unpack_from("<4I", blob, 48)
    struct.pack_into("<2I", blob, 56, len(blob) - 4, kvd_len)  # the key/value data now runs past the end
    bad = tmp_path / "bad.ktx2"
    bad.write_bytes(bytes(blob))
    _refused(*run("check", str(bad))[::2], "bad.ktx2", "kvdByteOffset")


@pytest.mark.parametrize("command", [["check"], ["convert", "-o", "OUT.png"], ["height", "-o", "OUT.png"],
                                     ["mips", "-o", "OUT"], ["encode", "-o", "OUT.dds"]])
@pytest.mark.parametrize("dtype", [bool, np.int64])
def test_a_map_of_another_dtype_is_refused_naming_the_file(tmp_path, command, dtype):
    bad = tmp_path / "odd.npy"
    np.save(bad, np.ones((8, 8, 3), dtype))
    argv = [command[0], str(bad)] + [a.replace("OUT", str(tmp_path / "o")) for a in command[1:]]
    _refused(*run(*argv)[::2], "odd.npy")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["odd.npy"]


def test_weights_that_overflow_are_refused_not_flat(tmp_path):
    src = _inputs(tmp_path / "in", 1)[0]
    code, _, err = run("generate", str(src), "-o", str(tmp_path / "n.png"), "--scales", "1e308,1e308")
    _refused(code, err, "--scales")
    assert not (tmp_path / "n.png").exists()


def test_mips_on_a_full_disk_leaves_no_folder(tmp_path, monkeypatch):
    import errno

    from normalkit.io import images

    n = tmp_path / "n.png"
    assert run("generate", str(_inputs(tmp_path / "in", 1)[0]), "-o", str(n))[0] == 0
    real, calls = images.write_image, []

    def full(*a, **k):
        calls.append(1)
        if len(calls) > 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(a[0]))
        return real(*a, **k)

    monkeypatch.setattr(images, "write_image", full)
    code, _, err = run("mips", str(n), "-o", str(tmp_path / "deep" / "mips"))
    _refused(code, err, "No space left")
    assert not (tmp_path / "deep").exists()
