# Every rclpy process started from here stays on loopback (see README).
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export PYTHONDONTWRITEBYTECODE := 1

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.setup-done

.PHONY: setup test test-fast bench demo lint clean rosdep-check

setup: $(STAMP)

$(STAMP): setup.py constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e '.[ros,test,distributed]'
	touch $@

# mypy --strict over the package (setup.cfg [mypy]), the tests, then the tests that compare
# floats made elsewhere or by another code path again, as on a CPU without FMA, AVX2 or
# AVX-512 (tools/other_cpu.py), so that they fail here first.
test: $(STAMP)
	$(BIN)/python -m mypy
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q -rs
	$(BIN)/python tools/other_cpu.py $(BIN)/python -m pytest -q -rs -m cpu_sensitive -p no:cacheprovider

# The edit loop (about a minute here): the layers and every test not marked slow (no ROS
# process, no colcon, no long tuning). make test stays everything, and it is what CI runs.
test-fast: $(STAMP)
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -q -rs -m 'not slow'

bench: $(STAMP)
	$(BIN)/python -m bench

demo: $(STAMP)
	$(BIN)/python -m sihd_ros.ros.demo

# Every rosdep key of package.xml resolves against a ros/rosdistro checkout (no network):
# make rosdep-check ROSDISTRO=/path/to/rosdistro
rosdep-check: $(STAMP)
	$(if $(ROSDISTRO),,$(error set ROSDISTRO=/path/to/a/ros/rosdistro/checkout))
	$(BIN)/python tools/check_rosdep.py $(ROSDISTRO)

clean:
	rm -rf $(VENV) build install log .pytest_cache
