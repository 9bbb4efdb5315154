# gpfem-fenicsx set-up and entry points.  `make run` and `make test` are the two
# commands a fresh machine needs: both create .venv (Python >= 3.12 found by
# scripts/find_python.sh) and install the pinned stack first.
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
CASE    ?= strip_footing
OUT     ?= results/$(subst /,_,$(CASE))
NP      ?= 2

# Compiled-form and numba caches inside the checkout (CI starts from a clean clone).
export XDG_CACHE_HOME   := $(CURDIR)/.cache
export NUMBA_CACHE_DIR  := $(CURDIR)/.cache/numba
export NUMBA_NUM_THREADS := 1
export OMP_NUM_THREADS  := 1
export MPLBACKEND       := Agg

.PHONY: install run run-mpi test test-slow bench lint clean

install: $(STAMP)

$(STAMP): pyproject.toml constraints.txt scripts/find_python.sh
	@py=$$(sh scripts/find_python.sh) || exit 1; \
	 if [ ! -x $(BIN)/python ]; then echo "creating $(VENV) with $$py"; $$py -m venv $(VENV) || exit 1; fi
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e ".[wheel,test]"
	$(BIN)/python -c "import gpfem_fenicsx.compat as c; c.check_stack()"
	$(BIN)/gpfem compile
	@touch $(STAMP)

run: install
	$(BIN)/gpfem run $(CASE) --out $(OUT)

run-mpi: install
	$(BIN)/mpiexec -n $(NP) $(BIN)/gpfem run $(CASE) --out $(OUT)_np$(NP)

test: install
	$(BIN)/python -m pytest -m "not slow" $(PYTEST_ARGS)

# error against run time, stability and scaling (about an hour on 2 cores), then docs/benchmarks.md
bench: install
	$(BIN)/gpfem bench accuracy
	$(BIN)/gpfem bench stability
	$(BIN)/gpfem bench scaling
	$(BIN)/gpfem bench footing
	$(BIN)/gpfem bench remesh
	$(BIN)/gpfem bench docs

test-slow: install
	$(BIN)/python -m pytest -m slow $(PYTEST_ARGS)

lint: install
	$(BIN)/ruff check .

clean:
	rm -rf results .cache .pytest_cache
