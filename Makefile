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

# The main job (until the SDP demo lands): a short SAC oracle run on cartpole-swingup.
demo: setup
	$(PY) recipes/sac.py env_id=dmc:cartpole-swingup scale=cpu total_steps=20000 \
		eval_every=5000 eval_episodes=5 run_dir=runs/demo/sac_cartpole_swingup

test: setup
	$(PY) -m pytest -q

lint: setup
	$(PY) -m ruff check src tests recipes benchmarks examples

clean-runs:
	rm -rf runs outputs multirun
