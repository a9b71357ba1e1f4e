"""The env-step budgets at which ``prodvi report`` scores runs, and the rule that picks them.

A budget is a number: ``<= 1`` a *fraction* of each run's planned steps (``config.json``'s
``steps``), ``> 1`` an *absolute* env-step count. The paper reports Gym (1M-step runs) at
0.25M / 0.5M / 1M and DMC (500k-step runs) at 0.25M / 0.5M, so the default is the absolute
:data:`PAPER_BUDGETS`, each kept in a section only where one of its runs is planned to reach it;
a section of runs too short for any of them (CPU-scale runs of, say, 20k steps) falls back to
:data:`FALLBACK_FRACTIONS` of each run's planned steps. Budgets given explicitly
(``--budgets``) are used as given, except absolute ones beyond every run of the section.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence

from sb3_prodvi import paper_results

__all__ = [
    "FALLBACK_FRACTIONS",
    "PAPER_BUDGETS",
    "budget_label",
    "budget_step",
    "format_steps",
    "parse_budgets",
    "section_budgets",
]

#: The paper's budgets in env steps (those of its tables, :data:`sb3_prodvi.paper_results.PAPER_BUDGETS`).
PAPER_BUDGETS: tuple[float, ...] = tuple(float(b) for b in paper_results.PAPER_BUDGETS)
#: Fractions of each run's planned steps, when none of :data:`PAPER_BUDGETS` applies.
FALLBACK_FRACTIONS: tuple[float, ...] = (0.25, 0.5, 1.0)
_NUMBER = re.compile(r"^\s*(?P<x>[0-9]*\.?[0-9]+(?:e[+-]?[0-9]+)?)\s*(?P<unit>[kKmM]?)\s*$")


def _check(b: float) -> float:
    if not b > 0 or (b > 1 and b != int(b)):
        raise ValueError(
            f"a budget is a fraction in (0, 1] of each run's planned steps or a whole number of env steps (> 1), got {b:g}"
        )
    return float(b)


def parse_budgets(text: str | Sequence[float]) -> tuple[float, ...]:
    """``"250k,500k,1M"`` -> ``(250000.0, 500000.0, 1000000.0)``; ``"0.25,0.5,1"`` stay fractions;
    ``"20000"`` is 20k steps. A sequence of numbers is checked and returned as a tuple.

    :raises ValueError: not a comma-separated list of such numbers.
    """
    if not isinstance(text, str):
        values = [float(b) for b in text]
    else:
        values = []
        for word in filter(None, (w.strip() for w in text.split(","))):
            m = _NUMBER.match(word)
            if m is None:
                raise ValueError(f"budgets: {word!r} is not a number (e.g. 0.25, 20000, 250k, 1M)")
            values.append(float(m["x"]) * {"": 1, "k": 1e3, "m": 1e6}[m["unit"].lower()])
    if not values:
        raise ValueError(f"budgets: none given in {text!r}")
    return tuple(_check(b) for b in values)


def format_steps(n: float) -> str:
    """``250000`` -> ``0.25M`` (the paper's spelling from 100k on), ``5000`` -> ``5k``, ``300`` -> ``300``."""
    if n >= 100_000:
        return f"{n / 1e6:g}M"
    if n >= 1_000:
        return f"{n / 1e3:g}k"
    return f"{n:g}"


def budget_step(budget: float, planned_steps: int) -> float:
    """The env step of ``budget`` for a run planned for ``planned_steps``."""
    return budget if budget > 1 else budget * planned_steps


def budget_label(budget: float, planned: Sequence[int]) -> str:
    """The budget as an env step (``0.25M``, ``5k``); a fraction of runs planned for different
    numbers of steps has no one step: ``25% of planned steps``."""
    if budget > 1 or len(set(planned)) == 1:
        return format_steps(budget_step(budget, next(iter(planned))))
    pct = f"{budget:.0%}" if math.isclose(budget * 100, round(budget * 100)) else f"{budget:g}"
    return f"{pct} of planned steps"


def _listed(budgets: Sequence[float]) -> str:
    return ", ".join(format_steps(b) if b > 1 else f"{b:g}" for b in budgets)


def section_budgets(requested: Sequence[float] | None, planned: Sequence[int]) -> tuple[tuple[float, ...], str]:
    """The budgets of a section whose runs are planned for ``planned`` steps, and a sentence
    saying which rule applied (see the module docstring).

    :param requested: ``--budgets`` (see :func:`parse_budgets`); None: the paper's rule.
    """
    longest = max(planned)
    if requested is None:
        kept = tuple(b for b in PAPER_BUDGETS if b <= longest)
        if kept:
            dropped = [b for b in PAPER_BUDGETS if b not in kept]
            return kept, (
                f"the paper's budgets {_listed(PAPER_BUDGETS)} env steps"
                + (
                    f", without {_listed(dropped)} (beyond the longest planned run, {format_steps(longest)})"
                    if dropped
                    else ""
                )
            )
        return FALLBACK_FRACTIONS, (
            f"no run is planned to reach the paper's budgets ({_listed(PAPER_BUDGETS)} env "
            f"steps; the longest is {format_steps(longest)}): fractions "
            f"{_listed(FALLBACK_FRACTIONS)} of each run's planned steps"
        )
    kept = tuple(b for b in requested if b <= 1 or b <= longest)
    dropped = [b for b in requested if b not in kept]
    return kept, (
        f"as given by --budgets ({_listed(requested)}; <= 1: a fraction of each run's planned steps)"
        + (f", without {_listed(dropped)} (beyond the longest planned run, {format_steps(longest)})" if dropped else "")
    )
