# Two commands do all the set-up: `make serve` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# npm writes node_modules/.package-lock.json on every install: newer than package-lock.json
# means node_modules matches the lock file, so `npm ci` runs only after the lock changes.
NPM_STAMP := node_modules/.package-lock.json
NPM    ?= npm
HOST   ?= 127.0.0.1
PORT   ?= 8000

.PHONY: serve test test-fast test-durations lint jscheck api-types bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

$(NPM_STAMP): package.json package-lock.json tools/api-types/package.json
	@command -v $(NPM) >/dev/null 2>&1 || { \
	  echo "error: npm is not installed; the pages need KaTeX and uPlot from npm." >&2; \
	  echo "       Install Node.js 20+ with npm (e.g. apt-get install nodejs npm), then rerun." >&2; \
	  exit 1; }
	$(NPM) ci --no-audit --no-fund
	@touch $(NPM_STAMP)

serve: $(STAMP) $(NPM_STAMP)
	$(BIN)/lagrangelab serve --host $(HOST) --port $(PORT)

# ruff, the import contracts of pyproject.toml ([tool.importlinter]: the pipeline's layers,
# function-level imports included) and mypy on the engine ([tool.mypy]: mechanics/,
# numeric/, mathtext/, scenes/viser_backend.py)
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports
	$(BIN)/mypy

# the ES modules of web/ type-checked against KaTeX's and uPlot's own .d.ts and the API's
# types (jsconfig.json)
jscheck: $(NPM_STAMP)
	node_modules/.bin/tsc -p jsconfig.json

# the API's request and response types for the pages, from the app's OpenAPI schema
# (`lagrangelab openapi`), by openapi-typescript (tools/api-types: it needs TypeScript 5's
# compiler API, which tsc 7 does not have). tests/test_api_types.py fails when the
# committed file is stale. Defaults make a field optional: what a request may leave out.
# (The test runs this recipe with API_TYPES and OPENAPI_JSON in a temporary folder.)
API_TYPES    := web/js/api-types.d.ts
OPENAPI_JSON := .cache/openapi.json
api-types: $(STAMP) $(NPM_STAMP)
	@mkdir -p $(dir $(OPENAPI_JSON))
	$(BIN)/python -m lagrangelab.cli openapi > $(OPENAPI_JSON)
	tools/api-types/node_modules/.bin/openapi-typescript $(OPENAPI_JSON) \
	  --default-non-nullable=false -o $(API_TYPES)

# pytest-xdist over both cores, work-stealing: a worker that runs out of tests takes
# pending ones from the other, so the long browser tests at the end do not leave a core
# idle. The derivations and kernels of the runs are kept in a folder of their own
# (git-ignored); its keys hash the engine's code, so a change of mechanics/ or numeric/
# re-derives instead of loading an old entry.
PYTEST_WORKERS ?= 2
TEST_CACHE := $(CURDIR)/.cache/test-derivations
PYTEST := LAGRANGELAB_TEST_RUN_CACHE=$(TEST_CACHE) $(BIN)/python -m pytest

test: lint jscheck $(NPM_STAMP)
	$(PYTEST) -n $(PYTEST_WORKERS) --dist worksteal --durations=30

# the part a developer runs while working: no browser, nothing marked slow (under a minute)
test-fast: $(STAMP)
	$(PYTEST) -n $(PYTEST_WORKERS) -m "not browser and not slow" -q

# the 30 slowest tests, one process (no xdist), to see where the time goes
test-durations: $(STAMP) $(NPM_STAMP)
	$(PYTEST) -p no:xdist --durations=30 -q

bench: $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	$(BIN)/python bench/derive.py
	$(BIN)/python bench/dynamics.py
	$(BIN)/python bench/checks.py
	$(BIN)/python bench/sessions.py
	$(BIN)/python bench/pages.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .hypothesis .cache node_modules
