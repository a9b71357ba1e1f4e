"""The torch mechanics of ProDVI's updates: the hard copy of online networks into their targets,
freezing the critic's parameters for the actor objective, and whether ``torch.compile`` can run."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import torch as th
from torch import nn

__all__ = ["compile_available", "copy_into_target", "frozen_parameters"]


def copy_into_target(online: nn.Module, target: nn.Module) -> None:
    """Hard target update: parameters and buffers (the spectral-norm u/v vectors too)."""
    target.load_state_dict(online.state_dict())


@contextlib.contextmanager
def frozen_parameters(module: nn.Module) -> Iterator[None]:
    """Forwards inside record no graph for ``module``'s parameters (restored on exit).

    For the actor objective: its backward goes into the actor only, so the critic's weights need
    no gradient bookkeeping (and a compiled graph then computes no critic weight gradients).
    """
    params = [p for p in module.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


def compile_available() -> str | None:
    """None when ``torch.compile`` can run here, else the reason it cannot."""
    if not hasattr(th, "compile"):
        return f"torch {th.__version__} has no torch.compile"
    try:
        import torch._dynamo

        if not torch._dynamo.is_dynamo_supported():
            return "torch.compile (dynamo) is not supported on this Python / platform"
    except Exception as err:  # any import problem means: not available
        return f"torch.compile is unavailable ({err})"
    return None
