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
# make test runs the suite in one pytest-xdist process per core (auto), each test file wholly in one
# of them (--dist loadfile: a module's fixtures, such as the near-pose reference, set up once): about
# 4 minutes instead of 8 to 9 in one process on the 2-core development machine.  0: one process.
PYTEST_WORKERS ?= auto
# The browser tests (tests/browser) drive this Chromium through Playwright (the test extra).
CHROMIUM ?= /usr/bin/chromium

.DEFAULT_GOAL := help
.PHONY: help install browser-deps run test test-obstacles test-pythons lint openapi bench load verify special-paths fuzz fault clean image image-test

help:
	@echo "make run      serve the API with uvicorn on $(HOST):$(PORT) (HOST=... PORT=... to change)"
	@echo "make test     run the whole test suite (make lint first)"
	@echo "make lint     ruff (lint and format check) and mypy on the whole tree"
	@echo "make test-pythons  the test suite on every supported Python this machine has (PYTHONS=\"3.11 3.12\")"
	@echo "make test-obstacles  the obstacle scenarios of make test, OBSTACLE_SCALE=$(OBSTACLE_SCALE) times as many"
	@echo "make openapi  rewrite openapi/openapi.json from the app"
	@echo "make bench    run bench/run.py"
	@echo "make load     run bench/load.py"
	@echo "make special-paths  what each runtime special path saves (bench/special_paths.py)"
	@echo "make verify   near poses against the independent reference (24 000 pairs), long transitions both ways, random requests and worlds checked independently (bench/verify.py)"
	@echo "make fault    kill one of two uvicorn workers under load (bench/fault.py)"
	@echo "make fuzz     contract fuzzing with many more cases than make test (FUZZ_EXAMPLES=$(FUZZ_EXAMPLES))"
	@echo "make install  create .venv and install the project (done by the targets above)"
	@echo "make browser-deps  install Debian's chromium for the browser tests if $(CHROMIUM) is missing"
	@echo "make image    build the container image $(IMAGE) (BASE=$(BASE); needs a Docker engine with BuildKit)"
	@echo "make image-test  build the image and check it (scripts/image_test.sh; docs/container.md)"

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -e '.[test]'
	@touch $(STAMP)

install: $(STAMP)

# The browser tests need a real Chromium; Playwright's own browser download is not used
# (no network but package registries): take Debian's package when it is missing.
browser-deps:
	@if [ ! -x "$(CHROMIUM)" ]; then \
	  echo "make: $(CHROMIUM) is missing: installing Debian's chromium with apt-get"; \
	  SUDO=; [ "$$(id -u)" -eq 0 ] || SUDO="sudo -n"; \
	  if command -v apt-get >/dev/null 2>&1; then \
	    $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
	    $$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core; \
	  fi; \
	  if [ ! -x "$(CHROMIUM)" ]; then \
	    echo "make: error: could not install chromium ($(CHROMIUM) is still missing); the browser tests need it:" >&2; \
	    echo "  install Debian's chromium package as root (apt-get install chromium), or set CHROMIUM=/path/to/chromium" >&2; \
	    exit 1; \
	  fi; \
	fi

run: $(STAMP)
	SMOOTHPATH_HOST=$(HOST) SMOOTHPATH_PORT=$(PORT) $(VENV)/bin/smoothpath serve

# make lint first (ruff, mypy: a finding fails the run); pytest exits 5 when it collected no test:
# report it, and fail like any other error.
test: $(STAMP) browser-deps
	@PY=$(PY) scripts/lint.sh
	@SMOOTHPATH_TEST_CHROMIUM="$(CHROMIUM)" $(PY) -m pytest -n $(PYTEST_WORKERS) --dist loadfile $(PYTEST_ARGS); status=$$?; \
	if [ $$status -eq 5 ]; then echo "make test: error: pytest collected no tests" >&2; fi; \
	exit $$status

lint: $(STAMP)
	PY=$(PY) scripts/lint.sh

# Each interpreter from requires-python up to 3.13 in a venv of its own (.venv-py3.X): scripts/test_pythons.sh.
test-pythons: browser-deps
	PYTEST_ARGS="-n $(PYTEST_WORKERS) --dist loadfile $(PYTEST_ARGS)" CHROMIUM="$(CHROMIUM)" scripts/test_pythons.sh

# The seeded obstacle scenarios of tests/core/test_obstacle_planner.py, OBSTACLE_SCALE times as many as
# make test runs (every answer checked against an independent dense distance).
OBSTACLE_SCALE ?= 10
test-obstacles: $(STAMP)
	SMOOTHPATH_OBSTACLE_SCENARIOS=$(OBSTACLE_SCALE) $(PY) -m pytest -q tests/core/test_obstacle_planner.py tests/core/test_world.py


openapi: $(STAMP)
	$(PY) scripts/export_openapi.py openapi/openapi.json

bench: $(STAMP)
	@test -f bench/run.py || { echo "make bench: bench/run.py does not exist yet" >&2; exit 1; }
	$(PY) bench/run.py $(BENCH_ARGS)

# Near poses against the independent reference of tests/reference (bench/verify.py, VERIFY_ARGS=...):
# 24 000 seeded pairs through POST /plan, the result in bench/results/verify.json; make test runs 3000.
verify: $(STAMP)
	$(PY) bench/verify.py $(VERIFY_ARGS)

load: $(STAMP)
	@test -f bench/load.py || { echo "make load: bench/load.py does not exist yet" >&2; exit 1; }
	$(PY) bench/load.py $(LOAD_ARGS)

# What each runtime special path saves: bench/load.py with each switched off in turn (SPECIAL_ARGS=...).
special-paths: $(STAMP)
	$(PY) bench/special_paths.py $(SPECIAL_ARGS)

# Contract fuzzing (tests/service/test_fuzz.py, schemathesis): make test runs it with 25 cases per
# operation and generation mode and a fixed seed; this runs FUZZ_EXAMPLES with a new seed each
# time (printed, with the case counts in bench/results/fuzz.json; FUZZ_SEED=... to replay one).
FUZZ_EXAMPLES ?= 2000
FUZZ_SEED ?= $(shell date +%s)
fuzz: $(STAMP)
	@mkdir -p bench/results
	SMOOTHPATH_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) SMOOTHPATH_FUZZ_SEED=$(FUZZ_SEED) SMOOTHPATH_FUZZ_REPORT=bench/results/fuzz.json \
	  $(PY) -m pytest -q -p no:cacheprovider tests/service/test_fuzz.py

# Fault check: kill one of two uvicorn workers during a load run (bench/fault.py, FAULT_ARGS=...);
# make test runs a shorter one (tests/service/test_fault.py).
fault: $(STAMP)
	$(PY) bench/fault.py $(FAULT_ARGS)

clean:
	rm -rf .pytest_cache build dist *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

# The container image (Dockerfile; docs/container.md). BASE is the build's base image; CA_BUNDLE,
# when set (by default the host's system bundle, where there is one), reaches pip in the build as
# a BuildKit secret only: it is in no layer of the image.
VERSION   := $(shell sed -n 's/^version = "\(.*\)"/\1/p' pyproject.toml)
DOCKER    ?= docker
IMAGE     ?= smoothpath:$(VERSION)
BASE      ?= python:3.11-slim
CA_BUNDLE ?= $(wildcard /etc/ssl/certs/ca-certificates.crt)
BUILD_NETWORK ?= host

image:
	@secret=; if [ -n "$(CA_BUNDLE)" ]; then secret="--secret id=ca,src=$(CA_BUNDLE)"; fi; \
	set -x; DOCKER_BUILDKIT=1 $(DOCKER) build --network $(BUILD_NETWORK) --build-arg BASE=$(BASE) $$secret -t $(IMAGE) .

# Builds the image and runs tests/image/check_image.py against it; on a machine without Docker it
# installs Debian's docker.io (and mmdebstrap for a bookworm base), starts dockerd, and stops and
# removes all it started at the end. The last run's figures go to docs/container.md.
image-test:
	scripts/image_test.sh
