# Two commands on a fresh machine: `make demo` and `make test`.
# Installs come from requirements.lock (exact versions, hashed); `make lock` refreshes it.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
PIP    := $(BIN)/python -m pip --disable-pip-version-check --quiet

.PHONY: demo test check install bench lock clean

# The editable install of a project with mapped package folders (orchestrator.data.*) goes through an
# import hook, and setuptools says so in a notice; that is the intent here, so the notice is filtered.
$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIP) install --require-hashes --no-deps -r requirements.lock
	PYTHONWARNINGS='ignore:Editable installation' $(PIP) install --no-deps --no-build-isolation -e .
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/amrorch demo

check: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

test: check
	$(BIN)/python -m pytest -q

# Every benchmark prints one line per figure, with its target and met/missed (ops/bench/figures.py);
# the README's figures table is rewritten from that output. A subset: make bench BENCHES=ops/bench/x.py
BENCHES ?= $(filter-out ops/bench/figures.py ops/bench/readme_figures.py,$(wildcard ops/bench/*.py))
BENCH_OUT := build/bench-output.txt
bench: SHELL := /bin/bash
bench: $(STAMP)
	@mkdir -p build && : > $(BENCH_OUT)
	@for f in $(BENCHES); do echo "== $$f" | tee -a $(BENCH_OUT); \
	  $(BIN)/python $$f 2>&1 | tee -a $(BENCH_OUT); test $${PIPESTATUS[0]} -eq 0 || exit 1; done
	$(BIN)/python ops/bench/readme_figures.py $(BENCH_OUT) README.md

# Re-resolve every dependency (all platforms, Python >= 3.11) to the newest versions pyproject.toml allows.
lock: $(STAMP)
	$(PIP) install uv
	$(BIN)/uv pip compile pyproject.toml --extra test --extra bench --extra lint --universal \
	  --python-version 3.11 --generate-hashes --quiet -o requirements.lock

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache amrorch.db amrorch.db-* demo.db*
