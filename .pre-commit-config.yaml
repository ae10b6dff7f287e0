# Local hooks only: they call the ruff and mypy of the active environment
# (pip install -e '.[test]'), so nothing is fetched from the network.
# Install once: pip install pre-commit && pre-commit install
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: python -m ruff check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (the files of pyproject's [tool.mypy])
        entry: python -m mypy
        language: system
        pass_filenames: false
        files: ^(learning|analysis|vision|ecosim)/|^pyproject\.toml$
