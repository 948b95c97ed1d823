# maglev_sym -- see README.md.  A fresh clone needs only python3 (>= 3.10) and a C compiler.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup test lint codegen check-generated demo clean

setup: $(STAMP)

$(STAMP): pyproject.toml .ci/constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c .ci/constraints.txt -e '.[dev]'
	touch $(STAMP)

codegen: $(STAMP)
	$(PY) -m maglev_sym codegen --out generated

check-generated: $(STAMP)
	@tmp=$$(mktemp -d); \
	$(PY) -m maglev_sym codegen --out $$tmp >/dev/null && \
	if diff -ru generated $$tmp; then echo "generated/ is up to date"; rm -rf $$tmp; \
	else echo "generated/ is STALE: run 'make codegen' and commit" >&2; rm -rf $$tmp; exit 1; fi

lint: $(STAMP)
	$(PY) -m ruff check $(wildcard maglev_sym tests benchmarks)

test: $(STAMP) lint check-generated
	$(PY) -m pytest -q

demo: $(STAMP) codegen
	$(PY) -m maglev_sym demo

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .hypothesis
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
