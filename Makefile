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

# The main job: SDP + PEBBLE on cartpole-swingup with the scripted oracle teacher, cpu preset,
# the paper's 48-preference budget (schedule compressed: feedback every 4000 steps).
demo: setup
	$(PY) recipes/pebble.py env_id=dmc:cartpole-swingup sdp=true feedback=preference scale=cpu \
		total_steps=80000 fb.schedule.feedback_frequency=4000 eval_every=10000 eval_episodes=5 \
		run_dir=runs/demo/sdp_pebble_cartpole_swingup

test: setup
	$(PY) -m pytest -q

lint: setup
	$(PY) -m ruff check src tests recipes benchmarks examples experiments

clean-runs:
	rm -rf runs outputs multirun
