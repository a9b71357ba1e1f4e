"""Self-repair of rejected programs (``prodvi generate --repair N``) and the program verdict.

After the code stage the extracted program is *checked*: a reply without a usable program
(no code block, a syntax error, a forbidden import) fails extraction; a program that extracts
is run through the ``check`` the caller passes in (``prodvi generate`` passes the sandbox's,
:func:`sb3_prodvi.sandbox.sandbox_check`: static gate, shape ``(obs_dim,)``, finite outputs,
the failure tolerance and wall clock of ``SandboxSettings``). A rejected program is sent back to
the model *in the same conversation* — the code prompt, the model's reply, then the repair
prompt (``prompts/repair.txt``) holding the check report and the program — for up to ``rounds``
rounds. :func:`repair_conversation` runs that loop over any ``send(stage, messages)`` callable,
so the HTTP client, the transcript and the failed-folder convention stay in
:mod:`~sb3_prodvi.prior.generate`.

Stage 1 (``prior/``) imports nothing from stage 2 (``sandbox/``, which imports ``prior/``):
every function here takes its ``check`` from the caller (the :data:`Check` signature).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from sb3_prodvi.prior import prompts
from sb3_prodvi.prior.extract import ExtractionError, extract_program, strip_think


@dataclass(frozen=True)
class Verdict:
    """A check's outcome: ``ok``, the ``report`` (several lines) and a one-line ``summary``."""

    ok: bool
    report: str
    summary: str


Check = Callable[..., Verdict]  # check(source, obs_dim, act_dim, action_low, action_high) -> Verdict


def review(reply: str, obs_dim: int, act_dim: int, action_low, action_high, *, check: Check) -> tuple[str | None, Verdict]:
    """Extract the program from a raw ``reply`` and ``check`` it: ``(program or None, verdict)``."""
    try:
        program = extract_program(reply)
    except ExtractionError as exc:
        return None, Verdict(False, f"extraction: REJECTED\n  - {exc}", f"extraction: {exc}")
    return program, check(program, obs_dim, act_dim, action_low, action_high)


@dataclass
class RepairOutcome:
    """What :func:`repair_conversation` ended with.

    ``attempts`` lists ``(program or None, verdict)`` for the first program and every repair
    round; ``rounds`` is the number of repair rounds sent; ``program`` is the accepted one, or
    ``None`` when every attempt was rejected.
    """

    program: str | None
    rounds: int
    attempts: list[tuple[str | None, Verdict]] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.program is not None

    @property
    def last(self) -> Verdict:
        return self.attempts[-1][1]


def repair_conversation(
    send: Callable[[str, list[dict]], str],
    code_prompt: str,
    code_reply: str,
    *,
    obs_dim: int,
    act_dim: int,
    action_low,
    action_high,
    rounds: int,
    check: Check,
) -> RepairOutcome:
    """Check the code stage's reply and, while it is rejected, ask for a repair (up to ``rounds``).

    ``check(source, obs_dim, act_dim, action_low, action_high) -> Verdict`` judges each program
    (e.g. :func:`sb3_prodvi.sandbox.sandbox_check`). ``send(stage, messages)`` sends the whole
    conversation (stages ``repair-1``, ``repair-2``, ...) and returns the raw reply text; it
    records the request and raises on a failed one. The conversation is the code prompt, the
    reply (without ``<think>`` sections), the repair prompt, the next reply, and so on.
    """
    if int(rounds) < 0:
        raise ValueError(f"repair rounds must be >= 0, got {rounds!r}")
    messages = [{"role": "user", "content": code_prompt}]
    reply, outcome = code_reply, RepairOutcome(None, 0)
    dims = dict(obs_dim=obs_dim, act_dim=act_dim, action_low=action_low, action_high=action_high)
    for round_ in range(int(rounds) + 1):
        program, verdict = review(reply, check=check, **dims)
        outcome.attempts.append((program, verdict))
        if verdict.ok:
            outcome.program = program
            return outcome
        if round_ == int(rounds):
            return outcome
        messages = [
            *messages,
            {"role": "assistant", "content": strip_think(reply)},
            {"role": "user", "content": prompts.repair_prompt(verdict.report, program, round_ + 1, rounds)},
        ]
        outcome.rounds = round_ + 1
        reply = send(f"repair-{round_ + 1}", messages)
    raise AssertionError("unreachable")
