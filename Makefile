# legged_lab: the README's two commands are `make demo` and `make test`; both set up first.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DEMO_DIR := out/demo
# pytest-xdist workers for `make test` (auto: one per core; TEST_WORKERS=0 runs the suite in one process)
TEST_WORKERS ?= auto

.PHONY: setup demo test bench lint clean

# Creates .venv and installs the project editable with its test extras. torch is pinned to the
# CPU build that lies on this machine's disk, installed first so nothing pulls a CUDA build.
setup: $(STAMP)
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[test]'
	$(PY) tools/check_gl.py || (command -v apt-get >/dev/null && (apt-get update -qq && apt-get install -y -qq libegl1 libgl1-mesa-dri libgles2 >/dev/null) && $(PY) tools/check_gl.py) || echo "warning: no headless OpenGL; video= will not work"
	touch $(STAMP)

# Trains velocity-go1 briefly on CPU, then plays it to a video and an MCAP recording.
demo: setup
	rm -rf $(DEMO_DIR) && mkdir -p $(DEMO_DIR)
	$(PY) -m legged_lab.train task=velocity-go1 device=cpu env.num_envs=64 agent.max_iterations=10 \
		agent.save_interval=5 log_root=$(DEMO_DIR)/logs eval_steps=100
	$(PY) -m legged_lab.play task=velocity-go1 device=cpu env.num_envs=4 steps=250 \
		checkpoint=$$(ls -t $(DEMO_DIR)/logs/velocity-go1/*/model_*.pt | head -1) \
		video=$(DEMO_DIR)/velocity-go1.mp4 record=$(DEMO_DIR)/velocity-go1.mcap
	@echo "demo outputs: $(DEMO_DIR)/ (logs, policy.onnx, velocity-go1.mp4, velocity-go1.mcap)"

test: setup
	$(PY) -m pytest -q -n $(TEST_WORKERS) tests

bench: setup
	$(PY) -m legged_lab.bench task=velocity-go1 device=cpu env.num_envs=64 bench_steps=20 repeats=3 agent.num_steps_per_env=8

lint: setup
	$(VENV)/bin/ruff check legged_lab tasks tools assets tests experiments

clean:
	rm -rf out logs .pytest_cache
