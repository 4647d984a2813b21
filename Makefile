# Quick start: `make demo` (paper scenario, figures and metrics) and `make test`.
# Both create the virtual environment .venv/ and install the package into it.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench mutation clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/wmr-adrc run paper --out out/paper

test: $(STAMP)
	$(BIN)/python -m pytest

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
	$(BIN)/python -c "import cosmic_ray" 2>/dev/null || $(BIN)/python -m pip install --quiet -e ".[dev,mutation]"
	nice -n 10 $(BIN)/python mutation/run.py $(MUTATION_ARGS)

clean:
	rm -rf out build .pytest_cache
