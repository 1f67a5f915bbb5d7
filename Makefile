# shadelab quick start: `make demo` renders every demo into renders/, `make test` runs the suite.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
PYTEST_ARGS ?=

.PHONY: demo test bench bench-minimal clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

demo: $(BIN)/python
	$(BIN)/python -m pip install -q '.[mesh]'   # trimesh: the assets demo imports glTF / OBJ / STL files
	$(BIN)/shadelab render all -o renders
	@echo "demos rendered into $(CURDIR)/renders/"

test: $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[test,mesh,metrics,dask,anim,video]'
	$(BIN)/python -m pytest $(PYTEST_ARGS)

bench: $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	$(BIN)/python bench/bench_core.py

# shadelab against the moderngl program a user writes for the same scene (issue 14); QUICK=1 for a smoke test
bench-minimal: $(BIN)/python
	$(BIN)/python -m pip install -q -e .
	$(BIN)/python bench/bench_minimal.py $(if $(QUICK),--quick,)

clean:
	rm -rf $(VENV) renders result_images build *.egg-info
