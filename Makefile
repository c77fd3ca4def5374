# bspline_pnp: set-up, tests, demo and benchmarks. Every target creates .venv from the pinned
# requirements when it is missing (Python 3.11), so `make demo` and `make test` work on a
# fresh clone. Anything that may start ROS nodes runs in a private network namespace with
# loopback only and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, on a random ROS_DOMAIN_ID.

PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PIP := $(BIN)/pip --disable-pip-version-check
ISOLATED := unshare -n sh -c 'ip link set lo up && exec "$$@"' sh \
	env ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=$$(shuf -i 0-101 -n 1)

.PHONY: setup test demo bench peers settling lint clean

setup: $(STAMP)

$(STAMP): requirements.txt setup.py setup.cfg package.xml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q -r requirements.txt
	$(PIP) install -q --no-deps --no-build-isolation -e .
	ln -sf ../lib/bspline_pnp/bspline-pnp $(BIN)/bspline-pnp  # on PATH in the venv
	$(BIN)/python -c 'from bspline_pnp.motion import planner; planner.warm_up()'
	$(BIN)/python -c 'from bspline_pnp.robots import delta_kernels; delta_kernels.warm_up()'
	$(BIN)/python -c 'from bspline_pnp.robots.config import load_robot; load_robot().warm_up()'
	$(BIN)/python -c 'from bspline_pnp.robots import joint_timing, thinning; joint_timing.warm_up(); thinning.warm_up()'
	touch $@

test: $(STAMP)
	$(ISOLATED) $(BIN)/python -m pytest -q -p no:cacheprovider test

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

bench: $(STAMP)
	$(ISOLATED) $(BIN)/python bench/bench_plan.py
	$(ISOLATED) $(BIN)/python bench/bench_lut.py
	$(ISOLATED) $(BIN)/python bench/bench_robots.py
	$(ISOLATED) $(BIN)/python bench/bench_service.py
	$(ISOLATED) $(BIN)/python bench/bench_simulator.py
	$(ISOLATED) $(BIN)/python bench/bench_recorder.py
	$(ISOLATED) $(BIN)/python bench/bench_identify.py

clean:
	rm -rf $(VENV) build install log *.egg-info demo_eac.csv demo_output
