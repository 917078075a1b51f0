# vel_gripper: every target installs what it needs into .venv (idempotent).
SHELL := /bin/bash
# Child processes write the tree's bytecode: with PYTHONDONTWRITEBYTECODE set (this
# sandbox sets it) each of the tests' and benchmarks' Python processes compiled every
# module of src/ again (0.14 s CPU a process, measured; __pycache__ is git-ignored).
unexport PYTHONDONTWRITEBYTECODE
PYTHON_BOOT ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
IFACE_STAMP := $(VENV)/.interfaces
BROWSER_STAMP := $(VENV)/.browser
NUMBA_STAMP := $(VENV)/.numba
PACKAGES := src/vel_gripper_common src/vel_gripper_model src/vel_gripper_driver src/vel_gripper_sim \
	src/vel_gripper_controller src/vel_gripper_description src/vel_gripper_bringup \
	src/vel_gripper_fe src/vel_gripper_live
# rosidl (ament_cmake) packages compiled into the venv by tools/build_interfaces.sh; the
# control_msgs and tf2_msgs subsets are venv-only (colcon and Docker use the distribution's).
IFACE_PACKAGES := src/vel_gripper_interfaces interfaces/venv_only/control_msgs \
	interfaces/venv_only/tf2_msgs
# The VELG firmware and its simulated board (firmware/): the serial tests run on them.
FIRMWARE_STAMP := firmware/build/.built
FIRMWARE_INPUTS := tools/avr_toolchain.sh firmware/Makefile firmware/gen_protocol_h.py \
	src/vel_gripper_driver/vel_gripper_driver/protocol.py \
	$(wildcard firmware/src/*.[ch] firmware/sim/*.[ch])
IFACE_INPUTS := tools/build_interfaces.sh tools/cmake/wheel_include_fix.cmake \
	$(foreach p,$(IFACE_PACKAGES),$(p)/CMakeLists.txt $(p)/package.xml \
	  $(wildcard $(p)/msg/*.msg $(p)/srv/*.srv $(p)/action/*.action))

.PHONY: install constraints static check test lint typecheck colcon pytest demo bench bench-quick clean

install: $(STAMP) $(IFACE_STAMP) $(FIRMWARE_STAMP) $(BROWSER_STAMP) $(NUMBA_STAMP)

# Reinstall only when a requirement or package manifest changes.
$(STAMP): requirements.txt constraints.txt $(foreach p,$(PACKAGES),$(p)/setup.py $(p)/package.xml)
	@echo "install [1/2]: pinned wheels into $(VENV) (first run about 1-2 min; prints when done)"
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e $(p))
	@touch $(STAMP)

# Compile the interfaces (2-3.5 min on 2 cores) only when a type, its CMakeLists.txt or
# package.xml, the build script or the pinned wheels change.
$(IFACE_STAMP): $(IFACE_INPUTS) requirements.txt constraints.txt | $(STAMP)
	@echo "install [2/2]: compiling the interface types into $(VENV), one package at a time (2-3.5 min on 2 cores)"
	bash tools/build_interfaces.sh $(VENV)
	@touch $(IFACE_STAMP)

# Headless Chromium for the live view's browser test (apt, when missing and root; else a
# clear error: tools/browser.sh; about 30 s measured here). After the firmware's step, whose
# apt would otherwise hold the dpkg lock beside it under `make -j`.
$(BROWSER_STAMP): tools/browser.sh | $(STAMP) $(FIRMWARE_STAMP)
	bash tools/browser.sh
	@touch $(BROWSER_STAMP)

# The quasi-static fidelity's numba kernels, compiled once into their on-disk cache (62 s of
# CPU cold, 74 s wall at load 3, measured 2026-12-25: 45 s before the polygon kernel's own
# Newton and LU) so that tests and benchmarks load them instead of each compiling. One core,
# no interface types needed: under `make -j2` (static) beside the interface build.
$(NUMBA_STAMP): tools/warm_numba.py $(wildcard src/vel_gripper_sim/vel_gripper_sim/quasi_static/*.py) | $(STAMP)
	$(PY) tools/warm_numba.py
	@touch $(NUMBA_STAMP)

# The AVR toolchain (apt, when missing and root; else a clear error: tools/avr_toolchain.sh),
# then the firmware ELF/hex and the simulated board (about 3 s), serially: only one of its
# rules makes build/.
$(FIRMWARE_STAMP): $(FIRMWARE_INPUTS)
	bash tools/avr_toolchain.sh
	$(MAKE) --no-print-directory -j1 -C firmware PYTHON=$(PYTHON_BOOT)
	@touch $(FIRMWARE_STAMP)

# Rewrite constraints.txt from this (known-good) venv: every installed version, pinned.
constraints: install
	$(PY) tools/freeze_constraints.py >constraints.txt

lint: install
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/hadolint docker/Dockerfile
	bash -n docker/entrypoint.sh

typecheck: install
	$(VENV)/bin/mypy --strict src/vel_gripper_model/vel_gripper_model
	$(VENV)/bin/mypy --strict src/vel_gripper_controller/vel_gripper_controller
	$(VENV)/bin/mypy --strict src/vel_gripper_description/vel_gripper_description
	$(VENV)/bin/mypy --strict src/vel_gripper_fe/vel_gripper_fe
	$(VENV)/bin/mypy --strict src/vel_gripper_live/vel_gripper_live
	# Non-strict (relaxations in pyproject.toml).
	$(VENV)/bin/mypy src/vel_gripper_common/vel_gripper_common src/vel_gripper_driver/vel_gripper_driver
	$(VENV)/bin/mypy src/vel_gripper_sim/vel_gripper_sim
	$(VENV)/bin/mypy src/vel_gripper_bringup/vel_gripper_bringup

# Prove the ROS-native build works (the ament_python packages and vel_gripper_interfaces,
# with the wheel fixes of tools/build_interfaces.sh); the output is thrown away.
colcon: install
	@d=$$(mktemp -d) && trap 'rm -rf "$$d"' EXIT && \
	  bash tools/build_interfaces.sh --colcon $(VENV) --log-base "$$d/log" build --base-paths src \
	    --build-base "$$d/build" --install-base "$$d/install" >"$$d/colcon.out" 2>&1 \
	  || { cat "$$d/colcon.out"; exit 1; }; \
	  for p in $(notdir $(PACKAGES)) vel_gripper_interfaces; do \
	    test -f "$$d/install/$$p/share/$$p/package.xml" || { echo "colcon: $$p not installed"; exit 1; }; \
	  done; grep "^Finished <<<" "$$d/colcon.out"

# Two workers, each a whole test file at a time (its module fixtures built once) in a ROS
# domain of its own: most tests wait on processes, so two overlap well on 2 cores. Files go
# out in collection order (chaos, integration, node, physics, unit: the long ones first);
# xdist's default, most tests first, left the few-test integration files (the colcon build,
# the signal storm) for last, one worker idle while they ran. The 25 slowest are listed.
PYTEST_WORKERS ?= 2
PYTEST_XDIST := -n $(PYTEST_WORKERS) --dist loadfile --no-loadscope-reorder
pytest: install
	$(PY) -m pytest $(PYTEST_XDIST) --durations=25

# The fast tier, for the inner loop: lint, types and the unit tests (no ROS processes).
# Lint and the type checks run side by side (neither writes what the other reads), after
# the install steps, which the same -j2 runs side by side too (the numba warm-up beside
# the interface build).
static:
	$(MAKE) --no-print-directory -j2 lint typecheck

check: static
	$(PY) -m pytest $(PYTEST_XDIST) tests/unit

# No `colcon` here: tests/integration/test_ros_native.py builds the same tree and checks
# a superset of what `make colcon` checks, so `make test` builds it once.
test: static
	$(MAKE) --no-print-directory pytest
	$(MAKE) --no-print-directory bench-quick

demo: install
	$(PY) -m vel_gripper_bringup.demo --out out

# The FE benchmark's optional linear solver, MKL PARDISO (pypardiso, the 'pardiso' extra of
# src/vel_gripper_fe; about 900 MB of Intel wheels): make bench only, never make install or
# make test (benchmarks/results/fe.json times it against SuperLU in the same run).
PARDISO_STAMP := $(VENV)/.pardiso
$(PARDISO_STAMP): src/vel_gripper_fe/setup.py | $(STAMP)
	$(PY) -m pip install --quiet --disable-pip-version-check 'pypardiso==0.4.7'
	@touch $(PARDISO_STAMP)

# The full benchmarks: rewrite benchmarks/results/*.json and *.png (minutes).
bench: install $(PARDISO_STAMP)
	$(PY) benchmarks/model.py
	$(PY) benchmarks/model_failures.py
	$(PY) benchmarks/effective_length.py
	$(PY) benchmarks/driver.py
	$(PY) benchmarks/sim.py
	$(PY) benchmarks/quasi_static.py
	$(PY) benchmarks/qs_stability.py
	$(PY) benchmarks/load.py
	$(PY) benchmarks/flood.py
	$(PY) benchmarks/actions.py
	$(PY) benchmarks/serial_latency.py
	$(PY) benchmarks/fe.py
	$(PY) benchmarks/live.py
	$(PY) benchmarks/ladder.py
	$(PY) benchmarks/ladder.py --update-doc >/dev/null

# Every benchmark's code paths at tiny sizes (seconds), so a refactor cannot break one
# silently; writes to out/bench-quick/, never to benchmarks/results/. Two at a time: each
# ROS one reserves a domain of its own (benchmarks/_common.ros_isolation), and at tiny
# sizes nothing here is a measurement. The ladder reads the others' results, so it is last.
# Longest first (fe about 55 s, effective_length 48, sim 35, load 30, live 22, measured at
# load 3-4), so that neither of the two ends alone on a long one.
BENCH_QUICK := fe effective_length sim load live actions quasi_static flood qs_stability \
	driver model model_failures serial_latency
QUICK_ARGS_fe := --quiet
QUICK_ARGS_driver := --out out/bench-quick
QUICK_ARGS_live := >/dev/null
.PHONY: $(addprefix bench-quick-,$(BENCH_QUICK))
bench-quick: install
	rm -rf out/bench-quick
	$(MAKE) --no-print-directory -j2 $(addprefix bench-quick-,$(BENCH_QUICK))
	$(PY) benchmarks/ladder.py --quick

$(addprefix bench-quick-,$(BENCH_QUICK)): bench-quick-%:
	$(PY) benchmarks/$*.py --quick $(QUICK_ARGS_$*)

clean:
	rm -rf $(VENV) out build install log .pytest_cache .mypy_cache .ruff_cache
