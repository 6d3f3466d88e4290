# Two commands for a fresh machine:  `make demo`  and  `make test`.
VENV ?= .venv
PY := $(VENV)/bin/python
# The CPU build of torch that lies on these machines' disk; GPU users: make TORCH_SPEC="torch==<yours>"
TORCH_SPEC ?= torch==2.13.0

.PHONY: setup demo test lint clean-runs

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	# torch first, pinned, so the package's torch range is already met and pip pulls no CUDA build.
	$(PY) -m pip install -q "$(TORCH_SPEC)"
	$(PY) -m pip install -q -e ".[dev]"
	touch $@

# The main job: SDP + PEBBLE and PEBBLE on cartpole-swingup, same seed, side by side, with
# the scripted oracle teacher and the paper's 48 preferences, in cell A of the gain study
# (raw reward inputs, tanh SAC, Huber TD loss), seed 2 (one of its three seeds of five where
# SDP + PEBBLE leaves the plateau), for the 45k learning steps that fit 15 minutes.
demo: setup
	$(PY) recipes/demo.py --cell a --seed 2 --learning-steps 45000

# One pytest-xdist worker per core; a test file stays on one worker (its module fixtures are
# built once): median 5.5 min on 2 idle cores (4.3-6.8, five runs); per-test
# distribution rebuilds them: 9.7 min when tried.
test: setup
	$(PY) -m pytest -q -n auto --dist loadfile

lint: setup
	$(PY) -m ruff check src tests recipes benchmarks examples experiments

clean-runs:
	rm -rf runs outputs multirun
