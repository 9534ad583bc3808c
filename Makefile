# smoothpath: `make run` serves the API, `make test` runs the whole test suite.
# Both create .venv (python3 -m venv) if it is missing and (re)install the
# project into it whenever pyproject.toml changes (stamp file .venv/.installed).

PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
HOST   ?= 127.0.0.1
PORT   ?= 8000
PYTEST_ARGS ?=

.DEFAULT_GOAL := help
.PHONY: help install run test openapi bench load clean

help:
	@echo "make run      serve the API with uvicorn on $(HOST):$(PORT) (HOST=... PORT=... to change)"
	@echo "make test     run the whole test suite"
	@echo "make openapi  rewrite openapi/openapi.json from the app"
	@echo "make bench    run bench/run.py"
	@echo "make load     run bench/load.py"
	@echo "make install  create .venv and install the project (done by the targets above)"

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -e '.[test]'
	@touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	SMOOTHPATH_HOST=$(HOST) SMOOTHPATH_PORT=$(PORT) $(PY) -m service

# pytest exits 5 when it collected no test: report it, and fail like any other error.
test: $(STAMP)
	@$(PY) -m pytest $(PYTEST_ARGS); status=$$?; \
	if [ $$status -eq 5 ]; then echo "make test: error: pytest collected no tests" >&2; fi; \
	exit $$status

openapi: $(STAMP)
	$(PY) scripts/export_openapi.py openapi/openapi.json

bench: $(STAMP)
	@test -f bench/run.py || { echo "make bench: bench/run.py does not exist yet" >&2; exit 1; }
	$(PY) bench/run.py $(BENCH_ARGS)

load: $(STAMP)
	@test -f bench/load.py || { echo "make load: bench/load.py does not exist yet" >&2; exit 1; }
	$(PY) bench/load.py $(LOAD_ARGS)

clean:
	rm -rf .pytest_cache build dist *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +
