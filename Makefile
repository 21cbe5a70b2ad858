# Two commands set everything up on a fresh machine: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= runs/default
export MUJOCO_GL ?= egl
# Byte-code caches on (some environments set PYTHONDONTWRITEBYTECODE): each test worker imports
# ~200 modules, and pytest rewrites every test module's asserts; without __pycache__ each worker
# compiles all of them from source again (collection 12.8 s instead of 7.3 s on this machine).
unexport PYTHONDONTWRITEBYTECODE

.PHONY: run test test-slow lint format clean

$(BIN)/python:
	@echo "creating $(VENV)"
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	@echo "installing distalnav and its dependencies into $(VENV) (the first time takes minutes)"
	$(BIN)/python -m pip install --quiet -e '.'
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	@echo "installing distalnav with its test tools into $(VENV) (the first time takes minutes)"
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@ $(VENV)/.installed

run: $(VENV)/.installed
	$(BIN)/distalnav run --out $(OUT) --rerun

lint: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# One compute thread per test worker: two workers already fill this project's two cores, and
# OpenBLAS's and numba's extra threads only spin against each other (186 s against 198 s here).
THREADS_1 := OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMBA_NUM_THREADS=1

test: lint
	$(THREADS_1) $(BIN)/python -m pytest -q

test-slow: $(VENV)/.installed-test
	$(BIN)/python -m pytest -q -s -m slow

format: $(VENV)/.installed-test
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
