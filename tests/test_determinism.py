"""The same input gives the same bytes on every machine (no fast-math, no CPU-dependent BLAS in the path).

The committed hashes were made on one machine; this suite checks them wherever it runs, and also compiles
the kernels for other CPU targets on this machine (numba's ``NUMBA_CPU_NAME``, each with its own cache),
which is how a difference between CPUs shows up without a second machine. With the old ``fastmath=True``
kernels, 21 of the 30 hashes differed between the host target and ``generic``.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).parent
TOOL = HERE / "tools" / "determinism.py"
EXPECTED = json.loads((HERE / "fixtures" / "determinism.json").read_text())


def _load_tool():
    import importlib.util

    spec = importlib.util.spec_from_file_location("determinism_tool", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_outputs_match_the_committed_hashes(tmp_path):
    got = _load_tool().run(tmp_path)
    assert got.keys() == EXPECTED.keys()
    assert {k: v for k, v in got.items() if v != EXPECTED[k]} == {}


@pytest.mark.parametrize("cpu", ["generic", "haswell"])
def test_outputs_are_the_same_when_compiled_for_another_cpu(tmp_path, cpu):
    env = {**os.environ, "NUMBA_CPU_NAME": cpu, "NUMBA_CPU_FEATURES": "", "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, str(TOOL), str(tmp_path)], capture_output=True, text=True, env=env,
                         timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout)
    assert {k: v for k, v in got.items() if v != EXPECTED[k]} == {}
