#!/usr/bin/env bash
# `make sanitize`: native/ built with AddressSanitizer and UBSan, then the kernels' twin tests and the fuzz suite's
# quick profile run against that build (the module swapped in by a sitecustomize; libasan preloaded into Python).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
B=$(mktemp -d /tmp/normalkit-asan.XXXXXX)
trap 'rm -rf "$B"' EXIT
NORMALKIT_SANITIZE=1 cmake -S . -B "$B/build" -DPython_EXECUTABLE="$PWD/$PY" -DCMAKE_BUILD_TYPE=Release >/dev/null
NORMALKIT_SANITIZE=1 cmake --build "$B/build" -j 2 >/dev/null
LIB=$(ls "$B"/build/_native*.so)
mkdir -p "$B/site"
cat > "$B/site/sitecustomize.py" <<PY
import importlib.util, sys
spec = importlib.util.spec_from_file_location("normalkit._native", "$LIB")
module = importlib.util.module_from_spec(spec)
spec.loader.exec_module(module)
sys.modules["normalkit._native"] = module
PY
export PYTHONPATH="$B/site" ASAN_OPTIONS=detect_leaks=0:halt_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
export LD_PRELOAD="$(gcc -print-file-name=libasan.so) $(gcc -print-file-name=libubsan.so)"
"$PY" -c "import normalkit._native as n; assert n.__file__ == '$LIB', n.__file__; print('sanitized:', n.__file__)"
# -s: a sanitizer's report goes to the terminal before it stops the process (pytest would hold it back)
"$PY" -m pytest -q -s -p no:cacheprovider tests/test_native.py tests/test_native_bake.py tests/test_fuzz.py "$@"
