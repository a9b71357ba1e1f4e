"""Lazy imports of optional dependencies with an error that names the extra to install."""

from __future__ import annotations

import importlib
from types import ModuleType


class MissingExtraError(ImportError):
    """An optional dependency is missing; the message names the pip extra that provides it."""


# its public name, in tracebacks and the API docs: sb3_prodvi.MissingExtraError (this module is private)
MissingExtraError.__module__ = "sb3_prodvi"


def require(module: str, extra: str, purpose: str = "") -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming ``sb3-prodvi[extra]``."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        what = f" for {purpose}" if purpose else ""
        raise MissingExtraError(
            f"'{module}' is needed{what} but is not installed. Install it with: pip install 'sb3-prodvi[{extra}]'"
        ) from exc
