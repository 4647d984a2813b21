# Quick start: `make demo` (paper scenario, figures and metrics) and `make test`.
# Both create the virtual environment .venv/ and install the package into it with every
# extra (`all`) and the test tools (`dev`), at the versions that were tested (constraints.txt).
# `make test-latest`: the tests against the newest releases, in .venv-latest/.
# `make lock`: re-run those and write the versions that passed to constraints.txt.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
CONSTRAINTS := constraints.txt
LATEST := .venv-latest

.PHONY: demo test test-latest lock lint bench mutation clean

$(STAMP): pyproject.toml $(CONSTRAINTS)
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c $(CONSTRAINTS) -e ".[all,dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/wmr-adrc run paper --out out/paper

test: $(STAMP)
	$(BIN)/python -m pytest

# the newest release of every dependency (no constraints), upgraded at each run
test-latest:
	test -x $(LATEST)/bin/python || $(PY) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install --quiet --upgrade pip
	$(LATEST)/bin/python -m pip install --quiet --upgrade --upgrade-strategy eager -e ".[all,dev]"
	$(LATEST)/bin/python -m pytest

# constraints.txt from the versions that just passed `make test-latest`
lock: test-latest
	{ echo "# The versions make test installs: the ones last resolved and tested on the platform below (make lock; do not edit by hand)."; \
	  echo "# Resolved for: $$($(LATEST)/bin/python -c 'import platform, sys; print(platform.python_implementation(), platform.python_version(), sys.platform, platform.machine())')"; \
	  $(LATEST)/bin/python -m pip freeze --exclude-editable --exclude wmr-adrc; } > $(CONSTRAINTS).new
	mv $(CONSTRAINTS).new $(CONSTRAINTS)

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks examples
	$(BIN)/ruff format --check src tests benchmarks examples
	$(BIN)/mypy

# every benchmark BENCH_REPEATS times into one results file (medians, spread, machine, load,
# date); the README's benchmark table is generated from it (benchmarks/report.py)
BENCH_JSON ?= benchmarks/results/latest.json
BENCH_REPEATS ?= 3
# a baseline checkout's interpreter (its own venv) to compare fresh-process start-up with
BENCH_BASE_PYTHON ?=
bench: $(STAMP)
	rm -f $(BENCH_JSON)
	$(BIN)/python benchmarks/bench_simulator.py --repeats $(BENCH_REPEATS) --json $(BENCH_JSON)
	$(BIN)/python benchmarks/bench_planner.py --repeats $(BENCH_REPEATS) --json $(BENCH_JSON)
	$(BIN)/python benchmarks/bench_batch.py --variants 10000 --loop 100 --repeats $(BENCH_REPEATS) --json $(BENCH_JSON)
	$(BIN)/python benchmarks/bench_realtime.py --repeats $(BENCH_REPEATS) --json $(BENCH_JSON)
	$(BIN)/python benchmarks/bench_physics.py --repeats $(BENCH_REPEATS) --json $(BENCH_JSON)
	$(BIN)/python benchmarks/bench_startup.py --repeats $(BENCH_REPEATS) --json $(BENCH_JSON) $(if $(BENCH_BASE_PYTHON),--against $(BENCH_BASE_PYTHON))
	$(BIN)/python benchmarks/report.py $(BENCH_JSON) README.md

# Mutation check of the equations' modules (mutation/config.toml; not in CI: ~1-2 hours on
# one core). Resumes an interrupted run; MUTATION_ARGS="--module laws" or "--limit 20" for a part.
mutation: $(STAMP)
	$(BIN)/python -c "import cosmic_ray" 2>/dev/null || $(BIN)/python -m pip install --quiet -c $(CONSTRAINTS) -e ".[all,dev,mutation]"
	nice -n 10 $(BIN)/python mutation/run.py $(MUTATION_ARGS)

clean:
	rm -rf out build .pytest_cache
