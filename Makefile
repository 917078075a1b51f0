# vel_gripper: every target installs what it needs into .venv (idempotent).
SHELL := /bin/bash
PYTHON_BOOT ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PACKAGES := src/vel_gripper_common src/vel_gripper_model src/vel_gripper_driver src/vel_gripper_sim \
	src/vel_gripper_controller src/vel_gripper_bringup

.PHONY: install test lint typecheck colcon pytest demo bench bench-quick clean

install: $(STAMP)

# Reinstall only when a requirement or package manifest changes.
$(STAMP): requirements.txt $(foreach p,$(PACKAGES),$(p)/setup.py $(p)/package.xml)
	@test -x $(PY) || $(PYTHON_BOOT) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e $(p))
	@touch $(STAMP)

lint: install
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/hadolint docker/Dockerfile
	bash -n docker/entrypoint.sh

typecheck: install
	$(VENV)/bin/mypy --strict src/vel_gripper_model/vel_gripper_model
	$(VENV)/bin/mypy --strict src/vel_gripper_controller/vel_gripper_controller
	# Non-strict (relaxations in pyproject.toml).
	$(VENV)/bin/mypy src/vel_gripper_common/vel_gripper_common src/vel_gripper_driver/vel_gripper_driver
	$(VENV)/bin/mypy src/vel_gripper_sim/vel_gripper_sim
	$(VENV)/bin/mypy src/vel_gripper_bringup/vel_gripper_bringup

# Prove the ROS-native ament_python build works; the output is thrown away.
colcon: install
	@d=$$(mktemp -d) && trap 'rm -rf "$$d"' EXIT && \
	  $(VENV)/bin/colcon --log-base "$$d/log" build --base-paths src \
	    --build-base "$$d/build" --install-base "$$d/install" >"$$d/colcon.out" 2>&1 \
	  || { cat "$$d/colcon.out"; exit 1; }; \
	  for p in $(notdir $(PACKAGES)); do \
	    test -f "$$d/install/$$p/share/$$p/package.xml" || { echo "colcon: $$p not installed"; exit 1; }; \
	  done; grep "^Finished <<<" "$$d/colcon.out"

pytest: install
	$(PY) -m pytest

test: lint typecheck colcon pytest bench-quick

demo: install
	$(PY) -m vel_gripper_bringup.demo --out out

# The full benchmarks: rewrite benchmarks/results/*.json and *.png (minutes).
bench: install
	$(PY) benchmarks/model.py
	$(PY) benchmarks/model_failures.py
	$(PY) benchmarks/driver.py
	$(PY) benchmarks/sim.py
	$(PY) benchmarks/load.py

# Every benchmark's code paths at tiny sizes (seconds), so a refactor cannot break one
# silently; writes to out/bench-quick/, never to benchmarks/results/.
bench-quick: install
	rm -rf out/bench-quick
	$(PY) benchmarks/model.py --quick
	$(PY) benchmarks/model_failures.py --quick
	$(PY) benchmarks/driver.py --quick --out out/bench-quick
	$(PY) benchmarks/sim.py --quick --out out/bench-quick
	$(PY) benchmarks/load.py --quick

clean:
	rm -rf $(VENV) out build install log .pytest_cache .mypy_cache .ruff_cache
