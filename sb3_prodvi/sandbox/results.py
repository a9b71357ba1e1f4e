"""What a batch through the sandbox gives back: :class:`EvalResult`, the rejection
:class:`PriorRejected` and the readable error summaries of both."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "EvalResult",
    "PriorRejected",
    "failure_report",
    "format_worker_errors",
    "summarise_errors",
]


class PriorRejected(RuntimeError):
    """The prior cannot be used; ``report`` is a readable account of why."""

    def __init__(self, message: str, report: str = "", result: EvalResult | None = None) -> None:
        super().__init__(message if not report else f"{message}\n{report}")
        self.report = report or message
        self.result = result


@dataclass
class EvalResult:
    """Outputs of a batch: ``next_obs`` (N, obs_dim) float64 with NaN rows where ``ok`` is False."""

    next_obs: np.ndarray
    ok: np.ndarray
    n_failed: int
    errors: list[str] = field(default_factory=list)
    mode: str = "sample"
    seconds: float = 0.0

    @property
    def failure_rate(self) -> float:
        return self.n_failed / max(1, len(self.ok))


def failure_report(res: EvalResult) -> str:
    """How many rows failed and the first errors, grouped by message."""
    lines = [f"failed {res.n_failed} of {len(res.ok)} inputs ({res.failure_rate:.2%}); first errors:"]
    lines += [f"  {e}" for e in summarise_errors(res.errors)] or ["  (none recorded)"]
    return "\n".join(lines)


def summarise_errors(errors: list[str]) -> list[str]:
    """Group "sample i: message" lines by message: "message (samples 0, 1, 5)"."""
    groups: dict[str, list[str]] = {}
    for err in errors:
        where, sep, message = err.partition(": ")
        if sep and where.startswith("sample "):
            groups.setdefault(message, []).append(where[len("sample ") :])
        else:
            groups.setdefault(err, [])
    return [f"{msg} (sample{'s' if len(rows) > 1 else ''} {', '.join(rows)})" if rows else msg for msg, rows in groups.items()]


def format_worker_errors(raw, offset: int, limit: int) -> list[str]:
    """The first ``limit`` worker error pairs ``[row, message]`` -> "sample <global row>: message" (sanitised)."""
    out: list[str] = []
    if not isinstance(raw, list):
        return out
    for item in raw[:limit]:
        if isinstance(item, list) and len(item) == 2 and isinstance(item[0], int):
            message = str(item[1])[:300]
            out.append(message if item[0] < 0 else f"sample {offset + item[0]}: {message}")
    return out
