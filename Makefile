VENV ?= .venv
PY := $(VENV)/bin/python

.PHONY: install test lint demo

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $@

install: $(VENV)/.installed

test: install
	$(PY) -m ruff format --check .
	$(PY) -m ruff check .
	$(PY) -m mypy
	$(PY) -m pytest -q -n auto --dist loadscope

# The whole system end to end in a few minutes: everything lands in demo-out/ (report.html).
demo: install
	$(PY) -m understudy.cli.main demo --out demo-out $(DEMO_ARGS)

lint: install
	$(PY) -m ruff format --check .
	$(PY) -m ruff check .
	$(PY) -m mypy
