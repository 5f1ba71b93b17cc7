# Quick start: `make demo` and `make test` each create .venv, install the pinned
# dependencies and compile the kernels on first use; nothing else needs setting up.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: demo test lint install clean mutation

install: $(STAMP)

$(STAMP): requirements.lock pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --disable-pip-version-check -q -r requirements.lock
	$(BIN)/python -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation -e .
	# the trigger in C (docs/flight_software.md): -std=c99 -Wall -Wextra -Werror, the
	# library the hosts load, its test driver and the sanitizer build
	$(BIN)/python -m sim.ccore build release driver sanitize
	# compile ahead of time (docs/campaigns.md): a first campaign, run or design loads its
	# kernel from the cache instead of compiling it for minutes
	$(BIN)/chute compile
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/chute paper table1
	$(BIN)/chute paper fig1 --out $(OUT)/figures
	$(BIN)/chute paper fig2 --out $(OUT)/figures
	$(BIN)/chute run --plot $(OUT)/figures/run_nominal.png --history $(OUT)/figures/run_nominal_history.csv
	$(BIN)/chute campaign kaplan-demo --out $(OUT)/campaigns/kaplan-demo --resume --plots $(OUT)/figures/campaign
	mkdir -p $(OUT)/hil
	$(BIN)/chute sil --tlog $(OUT)/hil/sil_nominal.tlog --overwrite-tlog --plot $(OUT)/figures/sil_nominal.png --history $(OUT)/hil/sil_nominal_history.csv
	$(BIN)/chute replay $(OUT)/hil/sil_nominal.tlog
	$(BIN)/chute tlog export $(OUT)/hil/sil_nominal.tlog --out $(OUT)/hil/sil_nominal_messages.csv
	mkdir -p $(OUT)/design
	$(BIN)/chute fsw design --mission pathfinder-class --runs 100 --preliminary --out $(OUT)/design/pathfinder_class.toml --plot $(OUT)/figures/design_pathfinder_sensitivity.png

lint: $(STAMP)
	$(BIN)/ruff check .

test: $(STAMP) lint
	$(BIN)/python -m pytest

# Mutation testing (docs/testing.md): run before every change to flightsw/. Not part of
# `make test`; writes out/mutation/summary.json (and c_summary.json for flightsw/c) and
# fails if a scope misses its target or a C mutant survives.
mutation: $(STAMP) $(VENV)/.mutation
	$(BIN)/python tools/mutation.py
	# the trigger in C: operator mutants, each against the differential stream
	$(BIN)/python tools/c_mutation.py

$(VENV)/.mutation: requirements-mutation.lock
	$(BIN)/python -m pip install --disable-pip-version-check -q -r requirements-mutation.lock
	touch $(VENV)/.mutation

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
