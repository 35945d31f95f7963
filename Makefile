# granscalp: set-up, campaign, tests.  `make campaign` and `make test` each do all the set-up they need.
SHELL := /bin/bash
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin
CONFIG ?= configs/demo.yaml
OUT ?= runs/demo

.PHONY: help engine slurm install campaign test lint format bench clean

help:  ## List the targets
	@grep -E '^[a-z]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/'

engine:  ## Install YADE from Debian's packages where it is missing
	@if command -v yade >/dev/null 2>&1; then echo "engine: $$(command -v yade) present"; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		echo "engine: installing YADE (apt-get install -y yade)"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq yade >/dev/null; \
	else echo "error: YADE is missing and this user cannot install it (needs root and apt-get): run 'sudo apt-get install -y yade', then retry" >&2; exit 1; fi

slurm:  ## Install Slurm and munge from Debian's packages where missing (the tests start their own cluster)
	@if command -v slurmctld >/dev/null 2>&1 && command -v munged >/dev/null 2>&1; then echo "slurm: present"; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
		echo "slurm: installing slurm-wlm and munge (apt-get)"; \
		(apt-get update -qq || true) && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null; \
	else echo "error: Slurm is missing and this user cannot install it (needs root and apt-get): run 'sudo apt-get install -y slurm-wlm munge', then retry" >&2; exit 1; fi

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q -e '.[test]'
	touch $@

install: engine $(BIN)/.installed  ## YADE + virtual environment with the package and its test tools

campaign: install  ## Run the demo campaign end to end (summary table, figures and report.html in runs/demo)
	$(BIN)/granscalp sweep $(CONFIG) --out $(OUT)
	$(BIN)/granscalp summary $(OUT)
	$(BIN)/granscalp plot $(OUT)
	$(BIN)/granscalp report $(OUT)

# Three pytest-xdist workers on two cores: while one waits on an engine, a requeued Slurm job or a process start, the others compute.
PYTEST_ARGS ?= -n 3 --dist loadgroup

test: install slurm  ## Run the test suite (real YADE on tiny scenes, a real local Slurm), on three workers
	$(BIN)/pytest $(PYTEST_ARGS)

lint: install  ## ruff on the package, the tests and the engine scripts
	$(BIN)/ruff check granscalp yade_scripts tests benchmarks
	$(BIN)/ruff format --check granscalp yade_scripts tests benchmarks

format: install
	$(BIN)/ruff format granscalp yade_scripts tests benchmarks

bench: install  ## Benchmarks: ratios measured side by side in one run
	$(BIN)/python -m benchmarks.run

clean:  ## Remove campaign outputs and caches (keeps the virtual environment)
	rm -rf runs .pytest_cache .ruff_cache build *.egg-info
