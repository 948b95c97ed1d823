# maglev_sym -- see README.md.  A fresh clone needs only python3 (>= 3.10) and a C compiler.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: setup test lint codegen check-generated demo clean bench sweeps sweeps-full \
        embedded-tools embedded pil static-analysis sanitize fuzz ci docs architecture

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

# the suite runs on every core (pytest-xdist); each test file stays on one worker, so a
# file's module-scoped fixtures (derivations, compiled harnesses) are built once.
# PYTEST_WORKERS=0 runs it in this process.  generated/ against a fresh codegen is a test
# (tests/test_codegen.py, compare-or-update, in two processes), so `make check-generated`
# is not run again here.
PYTEST_WORKERS ?= auto
test: $(STAMP) lint
	$(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile --durations=15

demo: $(STAMP) codegen
	$(PY) -m maglev_sym demo

# ---- benchmarks (not part of make test): writes docs/BENCHMARKS.md
bench: $(STAMP)
	$(PY) -m maglev_sym bench

# ---- sweeps: region of attraction, robustness, sampled-data limits (figures/, docs/SWEEPS.md)
sweeps: $(STAMP)
	$(PY) -m maglev_sym sweeps

sweeps-full: $(STAMP)
	$(PY) -m maglev_sym sweeps --full

# ---- docs/ARCHITECTURE.md + docs/architecture.svg from the import graph (tests/test_layout.py
# fails when they are stale)
architecture: $(STAMP)
	$(PY) docs/site/architecture.py

# ---- documentation site (MkDocs + mkdocstrings), warnings are errors -> build/site
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict

# ---- embedded-grade C and the tools the tests need (Debian packages: see .ci/run)
embedded-tools:
	@command -v arm-none-eabi-gcc >/dev/null && command -v qemu-system-arm >/dev/null && \
	command -v cppcheck >/dev/null && command -v clang-tidy >/dev/null && \
	command -v cmake >/dev/null && command -v g++ >/dev/null && command -v valgrind >/dev/null && \
	command -v pkg-config >/dev/null || \
	(apt-get update -qq && apt-get install -y -qq gcc-arm-none-eabi libnewlib-arm-none-eabi \
	  qemu-system-arm cppcheck clang clang-tidy libclang-rt-14-dev cmake g++ valgrind pkg-config)

embedded: $(STAMP) embedded-tools
	$(PY) -m maglev_sym embedded report

pil: $(STAMP) embedded-tools
	$(PY) -m maglev_sym embedded pil
	$(PY) -m maglev_sym embedded pil-step

static-analysis: $(STAMP) embedded-tools
	$(PY) -m maglev_sym embedded static-analysis --matrix docs/MISRA.md

sanitize: $(STAMP) embedded-tools
	$(PY) -m maglev_sym embedded sanitize

fuzz: $(STAMP) embedded-tools
	$(PY) -m maglev_sym embedded fuzz --seconds 20

# ---- mutation testing (not part of make test): seeded mutants of the derivation, the
# controllers, the code generator and the generated C, each alone on a copy; writes
# docs/MUTATION.md (25 mutants per group, about 30 s each with 1 job on the shared 2-core
# machine, so a time budget or --groups is usually wanted; the sweeps group alone:
# docs/MUTATION_SWEEPS.md).
# Options: make mutation MUTATION_ARGS="--budget 45 --jobs 1" (see run.py --help)
MUTATION_ARGS ?=
.PHONY: mutation
mutation: $(STAMP)
	nice -n 10 $(PY) tests/mutation/run.py $(MUTATION_ARGS)

# what CI runs after the README's test command (see .ci/run): only what `make test` does
# not already run.  tests/test_embedded.py runs the static analysis (as strict as `make
# static-analysis`: pins, skips and generator changes fail), the sanitizer driver and PIL
# on the Cortex-M4F; CI adds PIL on the Cortex-M3, 20 s of fuzzing and the strict docs.
.PHONY: pil-m3
pil-m3: $(STAMP) embedded-tools
	$(PY) -m maglev_sym embedded pil --target cortex-m3

ci: pil-m3 fuzz docs

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .hypothesis
	find . -name __pycache__ -type d -prune -exec rm -rf {} +

# ---- a platform wheel carrying generated/ and the prebuilt libraries -> build/dist (docs/INSTALL.md)
.PHONY: wheel
wheel: $(STAMP)
	$(PY) -m pip wheel . --no-deps -w build/dist
