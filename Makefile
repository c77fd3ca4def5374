# bspline_pnp: set-up, tests, demo and benchmarks. Every target creates .venv from the pinned
# requirements when it is missing (Python 3.11), so `make demo` and `make test` work on a
# fresh clone, as root or as a normal user. Anything that may start ROS nodes runs through
# scripts/isolated: a private network namespace with loopback only (a user namespace for a
# normal user), ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a random ROS_DOMAIN_ID.

PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PIP := $(BIN)/pip --disable-pip-version-check
ISOLATED := scripts/isolated
PYTEST := $(BIN)/python -m pytest -q -p no:cacheprovider
#: Modules whose results depend on floating point and compiled code; `make test` runs them
#: once more with numba's generic CPU target, so a tolerance tuned to one CPU fails here.
NUMERIC := test/test_profile.py test/test_planner.py test/test_paper.py test/test_indices.py \
	test/test_lookup.py test/test_shaping.py test/test_thinning.py test/test_baselines.py \
	test/test_robot_kinematics.py test/test_robot_dynamics.py test/test_robot_plan.py \
	test/test_serial_arms.py test/test_serial_kernels.py test/test_properties.py \
	test/test_simulation.py
GENERIC := NUMBA_CPU_NAME=generic NUMBA_CACHE_DIR=$(VENV)/numba-generic

.PHONY: setup test test-fast demo bench peers settling lint clean

setup: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q -r requirements.txt
	$(PIP) install -q --no-deps --no-build-isolation -e .
	ln -sf ../lib/bspline_pnp/bspline-pnp $(BIN)/bspline-pnp  # on PATH in the venv
	$(BIN)/python -m bspline_pnp.tools.cli warm-up
	touch $@

# The whole suite on two workers (each with its own ROS domain), the tests that time
# real-time execution alone (a second worker would starve the simulator's control loop on
# a 2-core machine), then the numeric modules on numba's generic CPU target.
test: $(STAMP)
	$(ISOLATED) $(PYTEST) -n 2 --dist loadfile -m 'not realtime' test
	$(ISOLATED) $(PYTEST) -m realtime test
	$(GENERIC) $(ISOLATED) $(PYTEST) -n 2 $(NUMERIC)

# No ROS processes and no colcon build: what can be checked in a minute or two.
test-fast: $(STAMP)
	$(ISOLATED) $(PYTEST) -n 2 -m 'not ros and not slow' test

demo: $(STAMP)
	$(ISOLATED) $(BIN)/python -m bspline_pnp.tools.cli reproduce
	$(ISOLATED) $(BIN)/python -m bspline_pnp.tools.cli plan --start 0 0 0 --goal 0.7 0 0 --height 0.025 \
		--csv demo_eac.csv
	@echo "demo: samples of the EAC move written to demo_eac.csv"
	$(ISOLATED) $(BIN)/python -m bspline_pnp.tools.demo

peers: $(STAMP)
	$(ISOLATED) $(BIN)/python bench/bench_peers.py

settling: $(STAMP)
	$(ISOLATED) $(BIN)/python bench/bench_settling.py

# Each benchmark prints its ratios against peers timed in the same run; bench/record.py
# also writes what it printed into docs/benchmarks.md (with the commit and the machine).
BENCHES := bench/bench_plan.py bench/bench_lut.py bench/bench_robots.py \
	bench/bench_service.py bench/bench_cycle.py bench/bench_simulator.py \
	bench/bench_recorder.py bench/bench_identify.py bench/bench_first_start.py

bench: $(STAMP)
	$(ISOLATED) $(BIN)/python bench/record.py $(BENCHES)

clean:
	rm -rf $(VENV) build install log *.egg-info demo_eac.csv demo_output
