# The two commands of the README: `make demo` and `make test`. Both set everything up first.
SHELL := /bin/bash
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
EXTRAS := dev,dask,airflow

.PHONY: setup syslibs browser test lint demo bench clean

setup: syslibs $(STAMP)

# open3d links libusb-1.0 at import time; it is a system library, not a Python package.
syslibs:
	@if ! /sbin/ldconfig -p 2>/dev/null | grep -q 'libusb-1\.0\.so\.0'; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing the system library libusb-1.0-0 (needed by open3d)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null; \
	  else \
	    echo "open3d needs the system library libusb-1.0-0: run 'sudo apt-get install libusb-1.0-0'"; \
	    exit 1; \
	  fi; \
	fi

# The report tests open the HTML reports in a real browser: headless Chromium (Debian's package).
browser:
	@if [ ! -x /usr/bin/chromium ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing chromium (the report tests render the HTML reports in it)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else \
	    echo "the report render test needs chromium: run 'sudo apt-get install chromium' (it is skipped until then)"; \
	  fi; \
	fi

$(STAMP): pyproject.toml constraints.txt
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
	  { echo "activity-warehouse needs Python >= 3.11 (found $$($(PYTHON) --version))"; exit 1; }
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[$(EXTRAS)]'
	@touch $(STAMP)

lint: setup
	$(BIN)/ruff check .

test: setup browser
	$(BIN)/ruff check .
	$(BIN)/python -m pytest -n auto --dist loadscope

demo: setup
	$(BIN)/python -m pipeline.demo

bench: setup
	@shopt -s nullglob; for script in benchmarks/[a-z]*.py; do \
	  name=$$(basename $$script .py); echo "== benchmarks.$$name"; \
	  $(BIN)/python -m benchmarks.$$name || exit 1; \
	done

clean:
	rm -rf $(VENV) demo .pytest_cache .ruff_cache
