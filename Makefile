# normalkit: `make demo` and `make test` do all the set-up on a fresh Debian/Ubuntu machine.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# Debian packages: EGL/Mesa for headless OpenGL, GEGL as a peer in tests, node for the glTF validator
DEB_PACKAGES := libegl1 libgl1-mesa-dri libgles2 gegl nodejs npm

.PHONY: demo test lint typecheck unit bench sysdeps clean

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 10), "normalkit needs Python 3.10+"'
	@$(PYTHON) -m venv $(VENV) || { $(MAKE) sysdeps && $(PYTHON) -m venv $(VENV); }
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[all,dev]'
	@touch $(STAMP)

# Installs what is missing, where we may (root with apt-get); otherwise says what to install.
sysdeps:
	@missing=$$(for p in $(DEB_PACKAGES) python3-venv; do dpkg -s $$p >/dev/null 2>&1 || echo $$p; done); \
	if [ -z "$$missing" ]; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		echo "installing Debian packages: $$missing"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing >/dev/null; \
	else echo "note: not installed (tests that need them will skip): $$missing"; fi

demo: sysdeps $(STAMP)
	$(BIN)/normalkit demo -o demo-out

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks

typecheck: $(STAMP)
	$(BIN)/mypy src

unit: $(STAMP)
	$(BIN)/pytest -q

test: sysdeps lint typecheck unit

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

clean:
	rm -rf $(VENV) demo-out bench-out .pytest_cache .mypy_cache .ruff_cache
