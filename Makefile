# TOP standing-manipulation stack: the commands a user needs.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
export MUJOCO_GL ?= egl

.PHONY: setup test test-fast lint demo bench soak clean help

help:
	@echo "make setup   - create .venv, install pinned requirements, build ros_ws (idempotent)"
	@echo "make test    - the whole test suite (unit, node, graph, reliability, linters)"
	@echo "make demo    - the main job: run the graph headless and print a summary"
	@echo "make bench   - benchmarks (writes bench.json and docs/bench.md)"
	@echo "make soak    - 10-minute realtime soak of the TOP teleop graph (deadline misses, memory)"
	@echo "make test-fast - the suite without the multi-process graph tests"
	@echo "make lint    - ruff check, ruff format --check, codespell and mypy (what pre-commit runs)"
	@echo "make clean   - remove the colcon build folders and runs/"

setup:
	@bash scripts/setup.sh

test:
	@$(PY) -m pytest -q tests

test-fast:
	@$(PY) -m pytest -q tests -m "not graph"

lint:
	@$(VENV)/bin/ruff check ros_ws/src tests
	@$(VENV)/bin/ruff format --check ros_ws/src tests
	@$(VENV)/bin/codespell
	@$(VENV)/bin/mypy

demo:
	@$(VENV)/bin/top demo

bench:
	@$(VENV)/bin/top bench

soak:
	@$(VENV)/bin/top soak --graph teleop --controller top

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log runs
