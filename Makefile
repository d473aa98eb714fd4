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

bench: $(STAMP)
	for f in ops/bench/*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

# Re-resolve every dependency (all platforms, Python >= 3.11) to the newest versions pyproject.toml allows.
lock: $(STAMP)
	$(PIP) install uv
	$(BIN)/uv pip compile pyproject.toml --extra test --extra bench --extra lint --universal \
	  --python-version 3.11 --generate-hashes --quiet -o requirements.lock

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache amrorch.db amrorch.db-* demo.db*
