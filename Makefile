# europa-nav: `make demo` runs the console on a built-in site, `make test` runs the checks.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml scripts/bootstrap.sh | sha1sum | cut -c1-12)
export PYTHONPATH := $(CURDIR)

.PHONY: bootstrap demo test lint typecheck pytest check clean

bootstrap: $(STAMP)

$(STAMP): pyproject.toml scripts/bootstrap.sh
	VENV=$(VENV) bash scripts/bootstrap.sh
	touch $(STAMP)

demo: bootstrap
	$(PY) -m server.cli.main demo

lint: bootstrap
	$(VENV)/bin/ruff check server tests

typecheck: bootstrap
	$(VENV)/bin/mypy

pytest: bootstrap
	$(PY) -m pytest

test: lint typecheck pytest

clean:
	rm -rf $(VENV)

# The three checks without the bootstrap step (for an existing venv: make check VENV=...).
check:
	$(VENV)/bin/ruff check server tests
	$(VENV)/bin/mypy
	$(PY) -m pytest
