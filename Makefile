# airwayfsi — quick start:  make run   |   make test
# Both create a virtual environment in .venv, install the package into it, and install the
# Debian runtime libraries that gmsh's wheel needs when `import gmsh` fails (needs root or sudo),
# and compile the numba kernels into their on-disk cache (`airwayfsi compile`).

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
OUT    ?= results
GMSH_DEBS := libglu1-mesa libgl1 libxrender1 libxcursor1 libxfixes3 libxext6 libxft2 \
             libfontconfig1 libxinerama1 libx11-6 libgomp1

.PHONY: install run test test-fast lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install -e '.[dev]'
	@$(BIN)/python -c "import gmsh" 2>/dev/null || { \
	  echo "gmsh cannot load its X/GL runtime libraries; installing: $(GMSH_DEBS)"; \
	  SUDO=$$( [ "$$(id -u)" -eq 0 ] || echo sudo ); \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $(GMSH_DEBS); \
	  $(BIN)/python -c "import gmsh"; }
	$(BIN)/airwayfsi compile
	touch $@

install: $(VENV)/.installed

# The paper's in-vitro case at Table 1 (Δp = 600 Pa, c = 1.05, hc = 1.1 mm, E = 8e5 Pa,
# ν = 0.499), a sweep of Δp (rigid and deformable walls), then the reproduction report.
run: install
	$(BIN)/airwayfsi init invitro --out $(OUT)/invitro.toml --force
	$(BIN)/airwayfsi run $(OUT)/invitro.toml --out $(OUT)/invitro-table1
	$(BIN)/airwayfsi sweep $(OUT)/invitro.toml --out $(OUT)/invitro-sweep
	$(BIN)/airwayfsi reproduce --out $(OUT)/reproduction
	@echo "Results: $(OUT)/invitro-table1 (one steady state), $(OUT)/invitro-sweep (Δp sweep),"
	@echo "         $(OUT)/reproduction/report.html (the paper's section 3, checked)"

# Lint, type-check and the whole test suite (slow convergence studies included).
test: install
	$(BIN)/ruff check src tests benchmarks examples docs
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

# The default suite without the slow convergence studies.
test-fast: install
	$(BIN)/python -m pytest -q -m "not slow"

bench: install
	$(BIN)/python benchmarks/bench_coupling.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
