# Fresh machine: `make demo` sets up .venv and runs the main job; `make test` sets up and
# runs the tests. Neither needs root or a system package: everything installs into .venv.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test test-slow lint train clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# torch first, pinned: it takes the CPU build on this disk instead of a multi-GB CUDA build.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[dev]'
	# numba's kernels compiled into their cache once (hcvae_app/warm_up.py says why)
	$(BIN)/python -m hcvae_app.warm_up
	touch $(STAMP)

setup: $(STAMP)

demo: setup
	$(BIN)/hcvae-run --char A --touch short

# the suite (under 3 minutes on 2 cores); the end-to-end runs are `make test-slow`.
# Two test processes (pytest-xdist), one torch/OpenMP thread each: on 2 cores the
# fastest layout, where one process leaves a core idle and two at torch's default two
# threads each oversubscribe the cores. A test that asks for threads still gets them.
test: setup
	OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q -n 2

test-slow: setup
	$(BIN)/python -m pytest -q -rs -m slow

lint: setup
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

# Retrain every shipped model from the seeded demonstrator (minutes on 2 cores), and fit
# the touches' movement-primitive baselines (seconds).
train: setup
	$(BIN)/hcvae-train --model all --out hcvae/pretrained
	$(BIN)/hcvae-train --model touches --method promp --out hcvae/pretrained/baselines
	$(BIN)/hcvae-train --model touches --method dmp --out hcvae/pretrained/baselines

clean:
	rm -rf $(VENV) runs
