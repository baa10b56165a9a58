# normalkit: `make demo` and `make test` do all the set-up on a fresh Debian/Ubuntu machine.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
NATIVE := $(VENV)/.native
# Debian packages, each installed only when what it provides is missing:
#   EGL + Mesa (headless OpenGL), GEGL (a peer in tests), node + npm (the Khronos glTF validator in tests),
#   Chromium (the studio's page tests, through Playwright with executable_path=/usr/bin/chromium),
#   NVIDIA Texture Tools 2 (nvcompress/nvdecompress: a second DDS reader in tests, a peer in benchmarks),
#   Blender (writes FBX from the shared models in tests, whose licences keep them out of the repository; the
#   bake and mesh benchmarks' peer)
NEED_EGL  := $(shell ls /usr/lib/*/libEGL.so.1 /usr/lib/*/libEGL_mesa.so.0 >/dev/null 2>&1 || echo libegl1 libegl-mesa0 libgl1-mesa-dri)
NEED_GEGL := $(shell command -v gegl >/dev/null || echo gegl)
NEED_NODE := $(shell command -v node >/dev/null && command -v npm >/dev/null || echo nodejs npm)
NEED_VENV := $(shell $(PYTHON) -c 'import ensurepip' 2>/dev/null || echo python3-venv)
NEED_CHROMIUM := $(shell command -v chromium >/dev/null || echo chromium)
NEED_NVTT := $(shell command -v nvdecompress >/dev/null || echo libnvtt-bin)
# the compiled kernels (native/) are built when the package is installed: a C++17 compiler and CMake
NEED_CXX := $(shell command -v g++ >/dev/null || echo g++) $(shell command -v cmake >/dev/null || echo cmake)
# Blender with NumPy for its Python (tests/tools/blender_*.py import it; Debian's blender does not pull it in)
NEED_BLENDER := $(shell command -v blender >/dev/null && [ -d /usr/lib/python3/dist-packages/numpy ] || echo blender python3-numpy)
DEB_MISSING := $(strip $(NEED_EGL) $(NEED_GEGL) $(NEED_NODE) $(NEED_VENV) $(NEED_CHROMIUM) $(NEED_NVTT) $(NEED_CXX))

.PHONY: demo test lint typecheck unit fuzz sanitize bench sysdeps clean

$(STAMP): pyproject.toml | sysdeps
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 10), "normalkit needs Python 3.10+"'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[all,dev]'
	@# node tools used as peers by the tests (Khronos glTF validator, MikkTSpace WASM); optional
	@if command -v npm >/dev/null; then npm install -s --prefix $(VENV)/npm gltf-validator@2.0.0-dev.3.10 \
		mikktspace@1.1.1 three@0.187.0 ktx-parse@1.1.0 @khronosgroup/gltf-viewer@1.1.0 >/dev/null 2>&1 || echo "note: npm tools not installed; their tests will skip"; fi
	@touch $(STAMP) $(NATIVE)

# the compiled kernels again when their sources change (an editable install builds them once)
$(NATIVE): $(STAMP) CMakeLists.txt $(wildcard native/*.cpp native/*.h)
	$(BIN)/pip install -q --no-deps -e .
	@touch $(NATIVE)

# Installs what is missing, where we may (root with apt-get). A failure is reported, not fatal:
# the tests that need a missing tool skip and say why.
sysdeps:
	@if [ -n "$(DEB_MISSING)" ]; then \
		if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
			echo "installing Debian packages: $(DEB_MISSING)"; \
			(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(DEB_MISSING) >/dev/null) \
				|| echo "warning: could not install $(DEB_MISSING); tests that need them will skip"; \
		else echo "note: not installed (tests that need them will skip): $(DEB_MISSING)"; fi; \
	fi
	@# Blender apart: the largest, and only some tests use it (a failure here leaves the others installed)
	@if [ -n "$(NEED_BLENDER)" ]; then \
		if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
			echo "installing Debian packages: $(NEED_BLENDER)"; \
			( (DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(NEED_BLENDER) >/dev/null 2>&1 || (apt-get update -qq && \
			   DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(NEED_BLENDER) >/dev/null)) ) \
				|| echo "warning: could not install blender; the tests that need it will skip"; \
		else echo "note: not installed (tests that need it will skip): blender"; fi; \
	fi

demo: sysdeps $(NATIVE)
	$(BIN)/normalkit demo -o demo-out

lint: $(NATIVE)
	$(BIN)/ruff check src tests benchmarks

typecheck: $(NATIVE)
	$(BIN)/mypy src

unit: $(NATIVE)
	$(BIN)/pytest -q

test: sysdeps lint typecheck unit

# The long run of the property-based reader suite: about 10^5 cases (12 readers x 8,500), random seeds.
fuzz: $(NATIVE)
	FUZZ_EXAMPLES=8500 FUZZ_RANDOM=1 $(BIN)/pytest -q -p no:cacheprovider tests/test_fuzz.py

# native/ under AddressSanitizer and UBSan: the kernels' twin tests and the fuzz suite's quick profile
sanitize: $(NATIVE)
	native/sanitize.sh

bench: $(NATIVE)
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) demo-out bench-out .pytest_cache .mypy_cache .ruff_cache
