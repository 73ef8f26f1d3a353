# erosim: the two commands for a new user are `make demo` and `make test`; both do all set-up first.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
ENV   := . workflows/env.sh &&
NP    ?= 2

.PHONY: setup demo test test-fast bench-channel bench-peridynamics lint clean

setup:                 ## Debian packages, OpenFOAM headers + wmake, fvOptions, Python venv
	./workflows/setup.sh

demo: setup            ## turbulent erosion of a soft plate from the shipped state, then its report
	./workflows/demo.sh

test: setup            ## the whole test suite (real OpenFOAM, real solvers)
	$(ENV) $(VENV)/bin/pytest -ra tests

test-fast: setup       ## tests that do not run OpenFOAM
	$(ENV) $(VENV)/bin/pytest -ra -m "not openfoam" tests

bench-channel: setup   ## turbulent channel benchmark at Re_b 4500 (about 1 h on 2 cores)
	$(ENV) $(PY) benchmarks/bench_channel.py --np $(NP)

bench-peridynamics: setup ## peridynamics speed and accuracy benchmark
	$(PY) benchmarks/bench_peridynamics.py

lint:                  ## ruff on the Python sources
	$(VENV)/bin/ruff check coupler peridynamics tests benchmarks

clean:                 ## remove build/ and runs/
	rm -rf build runs
