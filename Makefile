# Set-up and the two entry points: `make reproduce` (the main job) and `make test`.
# Both create .venv, install the pinned dependencies and build the Rust extension when the
# Rust sources, Cargo files or pyproject.toml changed; both are idempotent.

PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
DEPS   := $(VENV)/.deps-installed
BUILT  := $(VENV)/.extension-built
RUST_SOURCES := $(shell find crates -name '*.rs' -o -name Cargo.toml) Cargo.toml Cargo.lock

# maturin, clippy and cargo test share one target dir and the release profile, and run under
# one PyO3 environment: maturin runs cargo with its own (PYO3_PYTHON, PYO3_CONFIG_FILE, ...), and
# a cargo call under another one reruns PyO3's build scripts, so that clippy and the next maturin
# call each rebuilt PyO3, numpy and the extension. So the extension is built first, with CARGO
# pointing maturin to a recorder that writes the environment of its cargo call to PYO3_ENV and
# runs cargo, and clippy and cargo test run under that environment.
PYO3_ENV := $(VENV)/.pyo3-env
RECORDER := $(VENV)/bin/cargo-record-env
CARGO_ENV := . $(abspath $(PYO3_ENV)) &&
define RECORD_CARGO_ENV
import os, shlex, sys
keep = ("PYO3_", "PYTHON_SYS_EXECUTABLE", "VIRTUAL_ENV")
env = sorted((k, v) for k, v in os.environ.items() if k.startswith(keep))
with open(os.environ["GG_PYO3_ENV"], "w") as f:
    f.writelines(f"export {k}={shlex.quote(v)}\n" for k, v in env)
os.execvp("cargo", ["cargo", *sys.argv[1:]])
endef
export RECORD_CARGO_ENV

.PHONY: all reproduce test check lint rust-test py-test manual browser udunits validation validation-report bench clean

all: $(BUILT)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(DEPS): $(BIN)/python requirements-dev.txt
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements-dev.txt
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $@

$(BUILT): $(DEPS) $(RUST_SOURCES) pyproject.toml
	@printf '#!%s\n%s\n' "$(abspath $(BIN))/python" "$$RECORD_CARGO_ENV" > $(RECORDER)
	@chmod +x $(RECORDER) && rm -f $(PYO3_ENV)
	VIRTUAL_ENV=$(abspath $(VENV)) CARGO=$(abspath $(RECORDER)) GG_PYO3_ENV=$(abspath $(PYO3_ENV)) \
	  $(BIN)/maturin develop --release --quiet
	touch $(PYO3_ENV) $@

reproduce: $(BUILT)
	$(BIN)/granulargas reproduce --out reproduction

lint: $(BUILT)
	cargo fmt --all --check
	$(CARGO_ENV) cargo clippy --workspace --all-targets --release -- -D warnings
	$(BIN)/ruff check python tests
	$(BIN)/ruff format --check python tests

# The examples are only checked (clippy --all-targets), not built again with LTO; the
# extension crate has no Rust tests. (Testing both packages at once would share the core with
# maturin's build, whose numpy needs more num-traits features, but build the extension a second
# time as a test harness: slower.)
rust-test: $(BUILT)
	$(CARGO_ENV) cargo test --release -p granulargas-core --lib --tests
	$(CARGO_ENV) cargo test --release -p granulargas-core --doc

# The browser of the report's rendering test (Debian's chromium), installed where this user
# may (root with apt-get); otherwise that one test is skipped with its reason.
browser:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	{ if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing chromium (apt-get) for the report's browser test"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      chromium >/dev/null) || echo "note: chromium could not be installed: test skipped"; \
	  else echo "note: chromium is not installed and apt-get is not usable: test skipped"; fi; }

# The UDUNITS-2 C library (Debian's libudunits2-0, with its units database udunits-data) that
# the CF checker of tests/test_cf.py loads through cfunits, installed where this user may (root
# with apt-get); otherwise that test is skipped with its reason.
udunits:
	@$(PYTHON) -c 'import ctypes.util, sys; sys.exit(not ctypes.util.find_library("udunits2"))' || \
	{ if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "installing libudunits2-0 (apt-get) for the CF checker's test"; \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
	      libudunits2-0 >/dev/null) || echo "note: UDUNITS-2 could not be installed: test skipped"; \
	  else echo "note: UDUNITS-2 is not installed and apt-get is not usable: test skipped"; fi; }

# pytest in PYTEST_WORKERS processes (pytest-xdist; CI has 2 cores): much of the suite is
# single-threaded Python (quadratures, the manual's build, EDMD, subprocesses), so two workers
# nearly halve its wall time. Each file runs whole in one worker (--dist loadfile), so that a
# module's fixtures are computed once and its tests keep their order; PYTEST_WORKERS=0 runs
# them in this process.
PYTEST_WORKERS ?= 2
PYTEST := $(BIN)/python -m pytest -n $(PYTEST_WORKERS) --dist loadfile

py-test: $(BUILT) browser udunits
	$(PYTEST)

# The manual (docs/manual: the pages of docs/, the tutorials of notebooks/ as pages, the API
# reference from the docstrings) into build/manual/index.html, nitpicky with warnings as
# errors: a docstring's cross-reference to a name that is not documented fails the build.
manual: $(BUILT)
	$(BIN)/sphinx-build -E -n -W --keep-going -q -b html docs/manual build/manual

# make test builds the manual too: tests/test_manual.py builds it the same way (nitpicky,
# warnings as errors) into a temporary folder.
test: lint rust-test py-test

# The fast inner loop (a few minutes): ruff and the tests that are neither validation runs nor
# slow (-m slow: runs, subprocesses, long quadratures); `make test` is the whole suite.
check: $(BUILT)
	$(BIN)/ruff check python tests
	$(BIN)/ruff format --check python tests
	$(PYTEST) -q -m "not validation and not slow"

# The validation tier at full size (long).
validation: $(BUILT)
	GG_FULL=1 $(PYTEST) -m validation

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
