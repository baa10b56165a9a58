"""The same input gives the same bytes on every machine (no fast-math, no CPU-dependent BLAS in the path).

The committed hashes were made on one machine; this suite checks them wherever it runs, and also builds the
compiled kernels (native/) for other CPU targets on this machine (x86-64 and Haswell), which is how a difference
between CPUs shows up without a second machine. Built for Haswell with FMA contraction allowed, 17 of the 31
hashes differ; with ``-ffp-contract=off`` (CMakeLists.txt) none. (When the kernels were numba's, the same leg
compiled them for other ``NUMBA_CPU_NAME`` targets: with the old ``fastmath=True`` 21 of 30 differed.)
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


SWAP = """import importlib.util, runpy, sys
spec = importlib.util.spec_from_file_location("normalkit._native", sys.argv[1])
module = importlib.util.module_from_spec(spec)
spec.loader.exec_module(module)
sys.modules["normalkit._native"] = module
import normalkit
normalkit._native = module
sys.argv = [sys.argv[2], sys.argv[3]]
runpy.run_path(sys.argv[0], run_name="__main__")
"""


@pytest.mark.parametrize("march", ["x86-64", "haswell"])
def test_the_compiled_kernels_give_the_same_bytes_built_for_another_cpu(tmp_path, march):
    """native/ built for the baseline x86-64 and for Haswell (AVX2 and FMA available to the compiler: the
    -ffp-contract=off of CMakeLists.txt is what keeps FMA out), then the same hashes."""
    import shutil

    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("cmake is not installed (pip install cmake, or Debian's)")
    if march == "haswell" and "avx2" not in Path("/proc/cpuinfo").read_text():
        pytest.skip("this CPU cannot run code built for Haswell")
    build = tmp_path / "build"
    env = {**os.environ, "NORMALKIT_MARCH": march}
    root = HERE.parent
    subprocess.run([cmake, "-S", str(root), "-B", str(build), f"-DPython_EXECUTABLE={sys.executable}",
                    "-DCMAKE_BUILD_TYPE=Release"], check=True, capture_output=True, env=env, timeout=300)
    subprocess.run([cmake, "--build", str(build), "-j", "2"], check=True, capture_output=True, env=env, timeout=600)
    (lib,) = build.glob("_native*.so")
    out = subprocess.run([sys.executable, "-c", SWAP, str(lib), str(TOOL), str(tmp_path)], capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout)
    assert got.keys() == EXPECTED.keys()
    assert {k: v for k, v in got.items() if v != EXPECTED[k]} == {}
