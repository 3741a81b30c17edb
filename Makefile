# make demo / make test work on a fresh machine with only Python 3.11 and make:
# the virtual environment is created and filled when missing or stale.
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
EXTRAS ?= all,dev

.PHONY: install demo test lint typecheck bench clean chromium

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[$(EXTRAS)]'
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/freewalk demo

lint: $(STAMP)
	$(PY) -m ruff check .
	$(PY) -m ruff format --check .

typecheck: $(STAMP)
	$(PY) -m mypy

# The suite on every core (pytest-xdist); --dist loadgroup keeps each test file (each docs
# page) on one worker, long files first (tests/conftest.py). PYTEST_ARGS adds -x, -k ...
test: $(STAMP) lint typecheck
	$(PY) -m pytest -n auto --dist loadgroup $(PYTEST_ARGS)

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[$(EXTRAS),peers]'
	for b in benchmarks/*.py; do $(PY) $$b || exit 1; done

# The browser tests (tests/viz/test_web.py) drive Debian's Chromium with playwright
# (never `playwright install`: no browser download). Installs it when missing (root).
chromium:
	@command -v chromium >/dev/null 2>&1 || { \
	  if [ "$$(id -u)" = 0 ]; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	  else echo "chromium missing: run 'sudo apt-get install -y chromium' for the browser tests"; fi; }

clean:
	rm -rf $(VENV) build dist .pytest_cache .mypy_cache .ruff_cache
