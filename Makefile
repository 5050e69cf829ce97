# MesoPack: every target works from a clean clone on Debian 12 as root (installs what is missing).
PYTHON ?= /usr/bin/python3
FREECADCMD ?= freecadcmd
OUT ?= out
DEBS = freecad python3-numpy python3-scipy python3-matplotlib python3-pytest python3-distributed python3-pip python3-petsc4py openmpi-bin gmsh calculix-ccx \
       xvfb xauth
MODDIR ?= $(HOME)/.local/share/FreeCAD/Mod
export PYTHONDONTWRITEBYTECODE = 1

FC1ROOT ?= /var/cache/mesopack/trixie
# the linter: ruff, pinned, installed once from PyPI into a cache folder (not a runtime dependency)
RUFF_VERSION ?= 0.17.7
RUFF_DIR ?= $(HOME)/.cache/mesopack/ruff-$(RUFF_VERSION)
RUFF = $(RUFF_DIR)/bin/ruff

.PHONY: deps install demo lint test test-core test-app test-gui test-roots test-fc1 test-fc11 bench clean

# Install the Debian packages that are missing (needs root or sudo; skipped when all are present).
deps:
	@missing=""; for p in $(DEBS); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -q && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -q $$missing; \
	fi
	@# convenience: a python3 earlier on PATH than Debian's (pyenv, venv) gets numpy/scipy too, so that
	@# `python3 -m freecad.mesopack` works with it; the tests themselves use $(PYTHON)
	@if command -v python3 >/dev/null && ! python3 -c "import numpy, scipy" 2>/dev/null; then \
	  echo "python3 on PATH ($$(command -v python3)) lacks numpy/scipy: pip install"; \
	  python3 -m pip install -q numpy scipy matplotlib || echo "pip failed: use $(PYTHON) -m freecad.mesopack"; \
	fi

# Link this checkout into the user's FreeCAD Mod folder (FreeCAD 0.20 and 1.x look there).
install:
	@mkdir -p $(MODDIR)
	@for d in $(MODDIR) $(HOME)/.FreeCAD/Mod; do mkdir -p $$d; ln -sfn $(CURDIR) $$d/MesoPack; done
	@echo "linked $(CURDIR) into $(MODDIR)/MesoPack (and ~/.FreeCAD/Mod/MesoPack)"

demo: deps install
	@mkdir -p $(OUT)
	$(PYTHON) -m freecad.mesopack pack examples/paper_5_1.toml -o $(OUT)/paper_5_1.json
	$(PYTHON) -m freecad.mesopack report $(OUT)/paper_5_1.json --plot $(OUT)/paper_5_1_grading.png
	MESOPACK_OUT=$(CURDIR)/$(OUT) $(PYTHON) tests/fc_run.py examples/macro_paper_5_1.FCMacro
	@echo "results in $(CURDIR)/$(OUT)/"

test: deps install lint test-core test-app test-gui test-roots

# Style and static checks (ruff.toml): pyflakes, pycodestyle, bugbear, naming, no stale noqa.
lint:
	@[ -x $(RUFF) ] || $(PYTHON) -m pip install -q --disable-pip-version-check --target $(RUFF_DIR) ruff==$(RUFF_VERSION)
	$(RUFF) check .

# the core tests, then the examples in the core's docstrings (a run of their own: --doctest-modules would import
# every file under tests/ as a module, the two conftest.py and the scripts too)
test-core:
	$(PYTHON) -m pytest -q tests/core
	$(PYTHON) -m pytest -q -p no:cacheprovider --doctest-modules freecad/mesopack/core

test-app: install
	@if [ -d tests/app ]; then $(PYTHON) -m pytest -q tests/app; fi

test-gui:
	@if [ -x tests/gui/run.sh ]; then tests/gui/run.sh; fi

# The core, app and GUI tests again on FreeCAD 1.0 (Debian 13 "trixie") and 1.1 (Debian testing "forky"): Debian
# roots made (once, then reused) by tools/fc1root.sh (about 2 minutes and 3 GB each the first time; set FC1ROOT /
# FC11ROOT to place them elsewhere, SKIP_FC1=1 / SKIP_FC11=1 to skip one), run by tools/test_in_root.sh.
# FC1_PARTS / FC11_PARTS choose the parts (core, app, gui; default all three).
FC11ROOT ?= /var/cache/mesopack/forky
FC1_PARTS ?= core,app,gui
FC11_PARTS ?= core,app,gui
# both, as `make test` runs them: the roots' core and app tests side by side, then their GUI tests one by one
test-roots:
	@FC1ROOT=$(FC1ROOT) FC11ROOT=$(FC11ROOT) OUT=$(CURDIR)/$(OUT) bash tools/test_roots.sh

test-fc1:
	@if [ -n "$(SKIP_FC1)" ]; then echo "FreeCAD 1.0 tests skipped (SKIP_FC1)"; else \
	  MESOPACK_OUT=$(CURDIR)/$(OUT)/fc1 bash tools/test_in_root.sh trixie $(FC1ROOT) $(FC1_PARTS); fi

test-fc11:
	@if [ -n "$(SKIP_FC11)" ]; then echo "FreeCAD 1.1 tests skipped (SKIP_FC11)"; else \
	  MESOPACK_OUT=$(CURDIR)/$(OUT)/fc11 bash tools/test_in_root.sh forky $(FC11ROOT) $(FC11_PARTS); fi

bench: deps
	$(PYTHON) bench/run_all.py

clean:
	rm -rf $(OUT) .pytest_cache
