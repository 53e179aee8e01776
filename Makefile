# Fresh machine: `make demo` sets up .venv and runs the main job; `make test` sets up and runs the tests.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test lint train clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	# torch first, pinned: it takes the CPU build on this disk instead of a multi-GB CUDA build.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[dev]'
	# pydot needs Graphviz's `dot` for the diagram pictures.
	command -v dot >/dev/null || (apt-get update -q && apt-get install -y -q graphviz)
	touch $(STAMP)

setup: $(STAMP)

demo: setup
	$(BIN)/python tools/run_diagram.py --char A --touch short

test: setup
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

# Retrain every shipped model from the seeded demonstrator (minutes on 2 cores).
train: setup
	$(BIN)/python tools/train.py --model all --out hcvae/pretrained

clean:
	rm -rf $(VENV) runs
