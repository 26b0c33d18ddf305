# Set-up and the two entry points: `make reproduce` (the main job) and `make test`.
# Both create .venv, install the pinned dependencies and build the Rust extension when the
# Rust sources, Cargo files or pyproject.toml changed; both are idempotent.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
DEPS   := $(VENV)/.deps-installed
BUILT  := $(VENV)/.extension-built
RUST_SOURCES := $(shell find crates -name '*.rs' -o -name Cargo.toml) Cargo.toml Cargo.lock

.PHONY: all reproduce test lint rust-test py-test browser validation validation-report bench clean

all: $(BUILT)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(DEPS): $(BIN)/python requirements-dev.txt
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements-dev.txt
	touch $@

$(BUILT): $(DEPS) $(RUST_SOURCES) pyproject.toml
	VIRTUAL_ENV=$(abspath $(VENV)) $(BIN)/maturin develop --release --quiet
	touch $@

reproduce: $(BUILT)
	$(BIN)/granulargas reproduce --out reproduction

lint: $(DEPS)
	cargo fmt --all --check
	cargo clippy --workspace --all-targets --release -- -D warnings
	$(BIN)/ruff check python tests
	$(BIN)/ruff format --check python tests

rust-test:
	cargo test --release -p granulargas-core

# The browser of the report's rendering test (Debian's chromium), installed where this user
# may (root with apt-get); otherwise that one test is skipped with its reason.
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	{ if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing chromium (apt-get) for the report's browser test"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      chromium >/dev/null) || echo "note: chromium could not be installed: test skipped"; \
	  else echo "note: chromium is not installed and apt-get is not usable: test skipped"; fi; }

py-test: $(BUILT) browser
	$(BIN)/python -m pytest

test: lint rust-test py-test

# The validation tier at full size (long).
validation: $(BUILT)
	GG_FULL=1 $(BIN)/python -m pytest -m validation

# The runs behind docs/validation.md (full size: DSMC about 10 minutes on 2 cores, EDMD
# about 20 minutes on one core).
validation-report: $(BUILT)
	$(BIN)/granulargas validate dsmc --scale full --out docs/validation
	$(BIN)/granulargas validate edmd --scale full --out docs/validation

bench: $(BUILT)
	$(BIN)/granulargas bench restitution --json
	$(BIN)/granulargas bench dsmc --n 1000000 --json
	$(BIN)/granulargas bench edmd --json

clean:
	rm -rf $(VENV) target reproduction python/granulargas/_core*.so
