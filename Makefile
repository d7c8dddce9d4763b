# mixadv_ros: the two commands of the README are `make run` and `make test`.
# Each creates (once) a virtual environment with the pinned dependencies, then reuses it.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
OUT ?= out

# DDS never leaves loopback, and every invocation gets its own ROS domain.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
export ROS_DOMAIN_ID ?= $(shell echo $$(( $$$$ % 90 + 5 )))
export MUJOCO_GL ?= egl
export PYTHONUNBUFFERED := 1

.PHONY: venv run cell-demo test lint bench bench-protocol map experiment pretrain study clean

venv: $(STAMP)

$(STAMP): requirements/base.txt requirements/standalone.txt requirements/test.txt setup.py
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements/standalone.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $@

run: $(STAMP)  ## the main job on its built-in default: the node graph trains, then tests
	$(PY) -m mixadv_ros.tools.bringup --out $(OUT)/run

cell-demo: $(STAMP)  ## the five objects from the top camera and one ground-truth map
	$(PY) -m mixadv_ros.cell.demo --out $(OUT)/cell

test: $(STAMP)  ## the whole suite (CI): unit, physics, node, process and lint tests
	$(PY) -m pytest -q -n 2 --dist loadfile test

.PHONY: test-fast
test-fast: $(STAMP)  ## the unit tests only: no DDS, no processes (markers: test/conftest.py)
	$(PY) -m pytest -q -m "not ros and not slow" test

lint: $(STAMP)
	$(PY) -m ruff check mixadv_ros test

bench: $(STAMP)  ## speed benchmarks (numbers go into the README); each figure follows its command
	@echo "== reproduce: $(PY) -m mixadv_ros.cell.benchmark --out $(OUT)/bench"
	@$(PY) -m mixadv_ros.cell.benchmark --out $(OUT)/bench
	@echo "== reproduce: $(PY) -m mixadv_ros.learning.benchmark --out $(OUT)/bench"
	@$(PY) -m mixadv_ros.learning.benchmark --out $(OUT)/bench
	@echo "== reproduce: $(PY) -m mixadv_ros.tools.graph_benchmark --out $(OUT)/bench"
	@$(PY) -m mixadv_ros.tools.graph_benchmark --out $(OUT)/bench
	@echo "== the protocol's wall time is its own target (about 17 minutes): make bench-protocol"

PROTOCOL_BENCH := $(PY) -m mixadv_ros.experiment.protocol --profile paper --seeds 0 --agent person --calibration config/experiment.yaml --workers 2 --out $(OUT)/bench/paper_seed0
bench-protocol: $(STAMP)  ## the paper protocol, one seed, timed (the README's protocol row; report.md ends with time by phase)
	@echo "== reproduce: $(PROTOCOL_BENCH)"
	@start=$$(date +%s); $(PROTOCOL_BENCH) && echo "protocol, paper profile, one seed: $$(( $$(date +%s) - start )) s wall, time by phase in $(OUT)/bench/paper_seed0/report.md"

experiment: $(STAMP)  ## the paper's tables: make experiment PROFILE=paper (or quick) [SEEDS="0 1 2"]
	$(PY) -m mixadv_ros.experiment.protocol --profile $(or $(PROFILE),quick) --out $(OUT)/experiment_$(or $(PROFILE),quick) $(if $(SEEDS),--seeds $(SEEDS)) $(if $(CALIBRATED),--calibration config/experiment.yaml)

study: $(STAMP)  ## the seeded study of issue 7 (calibrated tests, oracle ablations, p_help figure): make study [STUDY=calibrate|measure|run|report]
	$(PY) -m mixadv_ros.experiment.study $(or $(STUDY),run) --out $(OUT)/study

pretrain: $(STAMP)  ## the R^R prior of one object: make pretrain OBJECT=t_shape REWARD_MODEL=factored
	$(PY) -m mixadv_ros.experiment.pretrain --object $(or $(OBJECT),bar) $(if $(REWARD_MODEL),--reward-model $(REWARD_MODEL)) --out $(OUT)/prior_$(or $(OBJECT),bar).safetensors

map: $(STAMP)  ## one ground-truth map: make map OBJECT=bottle|path.xml [GRID_STEP=20 TRIALS=10]
	$(PY) -m mixadv_ros.cell.robustness --object $(or $(OBJECT),bottle) --out $(OUT)/maps \
		$(if $(GRID_STEP),--grid-step $(GRID_STEP)) $(if $(TRIALS),--trials $(TRIALS))

clean:
	rm -rf $(VENV) $(OUT) build *.egg-info
