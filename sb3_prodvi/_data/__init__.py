"""Package data: the shipped priors, the prompt templates and the rl-zoo3 configs.

In the repository they are the top-level ``priors/`` and ``prompts/`` folders. The build
(``pyproject.toml`` + ``setup.py``) maps them to the packages ``sb3_prodvi._data.priors`` and
``sb3_prodvi._data.prompts``, so a wheel or ``pip install .`` holds them at
``sb3_prodvi/_data/priors`` and ``sb3_prodvi/_data/prompts``. An editable install or a bare
source checkout reads the top-level folders directly.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

NAMES = ("priors", "prompts", "zoo_configs")


def data_dir(name: str) -> Path:
    """The folder of shipped package data ``name`` (``"priors"``, ``"prompts"`` or ``"zoo_configs"``).

    Looked up with :mod:`importlib.resources` inside the installed package first (wheel or
    ``pip install .``), then as the top-level folder of the source checkout (editable install).
    Raises ``FileNotFoundError`` naming both places when neither exists.
    """
    if name not in NAMES:
        raise ValueError(f"unknown package data {name!r}; known: {', '.join(NAMES)}")
    installed = importlib.resources.files(__name__) / name
    if isinstance(installed, Path) and installed.is_dir():
        return installed
    checkout = Path(__file__).resolve().parents[2] / name
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(
        f"shipped {name} not found in {installed} (installed package) "
        f"nor in {checkout} (source checkout); reinstall sb3-prodvi"
    )
