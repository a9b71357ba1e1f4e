"""Errors of the experiments commands that the CLI reports without a traceback (import-light)."""

from __future__ import annotations


class SweepRunsFailed(RuntimeError):
    """Some runs of a sweep failed; the message names each. The other runs finished."""
