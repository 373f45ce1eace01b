# `pre-commit install` once; then every commit runs what `make test` checks in
# tests/test_lint_and_layering.py (same tools, same versions as requirements/dev.txt).
repos:
  - repo: https://github.com/astral-sh/ruff-pre-commit
    rev: v0.17.7
    hooks:
      - id: ruff-check
        args: [--fix]
      - id: ruff-format
  - repo: https://github.com/codespell-project/codespell
    rev: v2.4.3
    hooks:
      - id: codespell
  - repo: local
    hooks:
      - id: mypy
        name: mypy (top_core, top_ros)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        files: ^ros_ws/src/top_(core|ros)/
