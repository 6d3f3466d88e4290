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
# the scripted oracle teacher, cpu preset and the paper's 48 preferences; 40k learning steps.
demo: setup
	$(PY) recipes/demo.py

# One pytest-xdist worker per core; a test file stays on one worker (its module fixtures are
# built once): median 5.7 min on 2 idle cores (5.2-6.8, four runs) (per-test distribution rebuilds them: 9.7 min when tried).
test: setup
	$(PY) -m pytest -q -n auto --dist loadfile

lint: setup
	$(PY) -m ruff check src tests recipes benchmarks examples experiments

clean-runs:
	rm -rf runs outputs multirun
