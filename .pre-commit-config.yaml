# The same checks .ci/run runs before pytest, on your commits: `pre-commit install` once.
# Every hook is local and uses the tools the test extra installs (pip install -e ".[all,test]"),
# so nothing is downloaded and the versions match CI's.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check (lint)
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy (strict planning and robots, check_untyped_defs elsewhere)
        entry: mypy
        language: system
        types_or: [python, pyi]
        pass_filenames: false
      - id: import-linter
        name: import-linter (the layers, docs/architecture.md)
        entry: lint-imports
        language: system
        types_or: [python, toml]
        pass_filenames: false
