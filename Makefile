# Set-up is part of every target: a fresh machine needs nothing but python3 (>= 3.11) and make.
VENV ?= .venv
PY := $(VENV)/bin/python
OUT ?= results/paper

.PHONY: reproduce test lint bench clean

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e ".[dev]"
	touch $@

reproduce: $(VENV)/.installed
	$(PY) -m experiments reproduce --out $(OUT)

test: $(VENV)/.installed
	$(PY) -m pytest -q

lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .

bench: $(VENV)/.installed
	$(PY) -m experiments bench

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache
