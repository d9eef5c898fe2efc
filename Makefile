# Two commands on a fresh machine with only python3:
#   make demo   - runs the main job on a shipped sample
#   make test   - runs the whole test suite
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test lint typecheck bench startup clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/sttlog analyze sample_logs/demo.mcap --out out/demo

test: $(STAMP)
	$(BIN)/ruff check sttlog pipelines tests benchmarks
	$(BIN)/python -m mypy
	$(BIN)/python -m pytest -q -n 2

lint: $(STAMP)
	$(BIN)/ruff check sttlog pipelines tests benchmarks

typecheck: $(STAMP)
	$(BIN)/python -m mypy

bench: $(STAMP)
	$(BIN)/sttlog bench --runs 100000 --seed 1

startup: $(STAMP)
	$(BIN)/python benchmarks/startup.py --runs 5

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache
