# The checks CI runs in `make lint`, before each commit: `pre-commit install` once, after
# `make install` (the hooks use the project's .venv, so they need no download).
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: import-contract
        name: import contract (lint-imports)
        entry: .venv/bin/lint-imports --no-cache
        language: system
        pass_filenames: false
        types: [python]
      - id: architecture
        name: no import circles or upward imports
        entry: .venv/bin/python .ci/archmetrics.py --check
        language: system
        pass_filenames: false
        types: [python]
      - id: mypy
        name: mypy (the public API)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
