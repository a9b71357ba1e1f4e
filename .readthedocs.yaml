# Read the Docs: the same build as tests/test_docs.py (sphinx-build -W), hosted as SB3's docs are.
version: 2

build:
  os: ubuntu-24.04
  tools:
    python: "3.11"
  jobs:
    # torch from PyPI is the CUDA build (several GB); the docs need only the CPU wheel,
    # installed first so that `pip install .[docs]` keeps it.
    pre_install:
      - python -m pip install torch --index-url https://download.pytorch.org/whl/cpu

sphinx:
  configuration: docs/conf.py
  fail_on_warning: true

python:
  install:
    - method: pip
      path: .
      extra_requirements:
        - docs
