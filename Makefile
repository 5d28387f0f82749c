# Two commands on a fresh machine: `make walk` (the paper's flat-ground impedance walk) and
# `make test`. Both bootstrap the pinned .venv when it is missing or out of date.
# The venv's interpreter: the distribution's python3.11 where there is one that can make a venv
# (Debian and Ubuntu build it with PGO and LTO: the loop runs ~10 % faster and the unit tests
# ~25 % than under a plain source build such as pyenv's, BENCHMARKS.md), else python3.11 on
# PATH. `make PYTHON=/path/to/python3.11 venv` chooses another (rm -r .venv first).
PYTHON ?= $(shell /usr/bin/python3.11 -c 'import ensurepip, sys; print(sys.executable)' \
	2>/dev/null || echo python3.11)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.bootstrapped
PKGS := src/biped_model src/biped_common src/biped_sim src/biped_gait_phase src/biped_impedance_controller \
        src/biped_bag src/biped_analysis src/biped_bringup
DURATION ?= 12
# The tests start hundreds of Python processes (nodes, tools, xdist workers, import checks): let
# them cache compiled bytecode (__pycache__/, ignored by git) rather than compile the project and
# pytest's rewritten test modules again in each, even where the environment says not to.
export PYTHONDONTWRITEBYTECODE :=

.PHONY: venv walk walk-all test test-fast bench clean

$(STAMP): requirements.txt constraints.txt $(wildcard src/*/setup.py) $(wildcard config/*.yaml)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/pip install -q -r requirements.txt -c constraints.txt
	$(BIN)/pip install -q --no-deps $(addprefix -e ,$(PKGS))
	touch $@

venv: $(STAMP)

walk: $(STAMP)
	$(BIN)/biped-walk --scenario flat --controller impedance --duration $(DURATION)

# everything: tests/unit (pure, in process; on both cores) and tests/system (processes over
# DDS, one at a time, since they measure what the nodes do under their own load)
test: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup tests/unit
	$(BIN)/python -m pytest -q tests/system

# the pure tests only, while working (no processes over DDS). --dist loadgroup: the tests of one
# xdist_group (those sharing a decoded bag or a core-loop run) go to one worker, which does the
# shared work once
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup tests/unit

# every benchmark of BENCHMARKS.md with the options quoted there (~30 min on 2 cores)
bench: $(STAMP)
	$(BIN)/python benchmarks/bench_physics.py --repeats 5
	$(BIN)/python benchmarks/bench_gait_phase.py
	$(BIN)/python benchmarks/bench_controller.py --duration 4 --repeats 5
	$(BIN)/python benchmarks/bench_messages.py
	$(BIN)/python benchmarks/bench_recorder.py
	$(BIN)/python benchmarks/bench_executor.py --rounds 3
	$(BIN)/python benchmarks/bench_core_loop.py --duration 8
	$(BIN)/python benchmarks/bench_pipeline.py --duration 8 --composed-dds --repeats 3
	$(BIN)/python benchmarks/bench_pipeline.py --only processes --duration 8 --repeats 3 \
		--cpu-latency off,on --placement auto,none
	$(BIN)/python benchmarks/bench_pipeline.py --only processes --recorder on --duration 8 \
		--repeats 3 --loop-qos best_effort,reliable --breakdown-duration 0
	$(BIN)/python benchmarks/bench_pipeline.py --only processes --recorder on --duration 8 \
		--repeats 3 --record-qos best_effort,reliable --breakdown-duration 0
	$(BIN)/python benchmarks/bench_pipeline.py --only processes --recorder on --duration 8 \
		--repeats 4 --nack-suppression on,off --breakdown-duration 0
	$(BIN)/python benchmarks/bench_sweep.py --core-cells 32 --ros-cells 4

clean:
	rm -rf $(VENV) build install log
