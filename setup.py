"""Package list for setuptools (everything else is in pyproject.toml).

pyproject.toml cannot combine package discovery with extra packages, and the data packages
``sb3_prodvi._data.priors`` / ``.prompts`` / ``.zoo_configs`` (mapped by ``package-dir`` to the
top-level ``priors/``, ``prompts/`` and ``zoo_configs/``) are not under ``sb3_prodvi/``, so they are added here.
"""

from setuptools import find_namespace_packages, setup

DATA_PACKAGES = ["sb3_prodvi._data.priors", "sb3_prodvi._data.prompts", "sb3_prodvi._data.zoo_configs"]

setup(packages=find_namespace_packages(include=["sb3_prodvi", "sb3_prodvi.*"], exclude=["*.__pycache__"]) + DATA_PACKAGES)
