"""``prodvi check PRIOR``: run a prior in the sandbox on random inputs and report (issue 3.6).

Builds on :mod:`sb3_prodvi.sandbox.pool`; the CLI calls :func:`check_from_args`.
:func:`sandbox_check` is the same check as a :data:`~sb3_prodvi.prior.repair.Check` (a
:class:`~sb3_prodvi.prior.repair.Verdict`), which the faces hand to the repair loop and to
``seal_prior``: stage 1 never reaches for stage 2 itself.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from sb3_prodvi.hyperparams import NORM, SANDBOX, SandboxSettings
from sb3_prodvi.prior.repair import Verdict
from sb3_prodvi.prior.store import Prior, load_prior
from sb3_prodvi.sandbox.gate import GateResult, static_check
from sb3_prodvi.sandbox.pool import PriorRejected, PriorSandbox, summarise_errors


@dataclass
class CheckReport:
    """What ``check_prior`` found; ``format()`` renders it, ``ok`` is the verdict."""

    label: str
    obs_dim: int
    act_dim: int
    gate: GateResult
    n: int = 0
    seed: int = 0
    n_failed: int = 0
    max_failure_rate: float = SANDBOX.max_failure_rate
    batched: bool | None = None
    samples_per_s: float = 0.0
    errors: list[str] = field(default_factory=list)
    out_min: np.ndarray | None = None
    out_max: np.ndarray | None = None
    out_mean: np.ndarray | None = None
    protections: dict = field(default_factory=dict)
    rejection: str | None = None

    @property
    def failure_rate(self) -> float:
        return self.n_failed / self.n if self.n else 1.0

    @property
    def ok(self) -> bool:
        return self.gate.ok and self.rejection is None and self.n > 0 and self.failure_rate <= self.max_failure_rate

    def format(self) -> str:
        """A readable multi-line report."""
        lines = [f"prior: {self.label}  (obs_dim {self.obs_dim}, act_dim {self.act_dim})", self.gate.format()]
        if self.protections:
            lines.append("isolation: " + _format_protections(self.protections))
        if self.n:
            mode = {
                True: "batched (whole-batch calls equal per-sample calls)",
                False: "per-sample (worker pool)",
                None: "unknown",
            }[self.batched]
            lines += [
                f"execution: {mode}",
                f"inputs: {self.n} random (o ~ N(0, I) clipped to +-{NORM.clip_obs:g}, a ~ U(low, high)), seed {self.seed}",
                f"failures: {self.n_failed} / {self.n} ({self.failure_rate:.2%}; limit {self.max_failure_rate:.2%})",
                f"throughput: {self.samples_per_s:,.0f} samples/s",
            ]
        if self.errors:
            lines.append("first errors:")
            lines += [f"  {e}" for e in summarise_errors(self.errors)]
        if self.out_min is not None and self.out_max is not None and self.out_mean is not None:
            lines.append("per-dimension outputs (successful samples):")
            lines.append(f"  {'dim':>4} {'min':>12} {'max':>12} {'mean':>12}")
            for d, (lo, hi, mu) in enumerate(zip(self.out_min, self.out_max, self.out_mean, strict=True)):
                lines.append(f"  {d:>4} {lo:>12.5g} {hi:>12.5g} {mu:>12.5g}")
        if self.rejection:
            lines.append(f"rejected: {self.rejection}")
        lines.append(f"verdict: {'OK' if self.ok else 'REJECTED'}")
        return "\n".join(lines) + "\n"


def _format_protections(p: dict) -> str:
    active = [
        "separate process",
        f"environment only {'/'.join(p.get('environment', []))}",
        "scratch cwd",
        f"wall clock {p.get('wall_clock_kill_s'):g}s (parent kills)",
        f"rlimits CPU {p.get('rlimit_cpu_s')}s DATA {p.get('rlimit_data_mb')}MB FSIZE 0 "
        f"NOFILE {p.get('rlimit_nofile')} CORE 0",
    ]
    flags = [
        ("rlimit_nproc_zero", "NPROC 0"),
        ("uid_dropped", f"uid {p.get('worker_uid')}"),
        ("no_new_privs", "no_new_privs"),
        ("network_namespace", "own net namespace"),
        (
            "landlock_filesystem",
            f"Landlock ABI {p.get('landlock_abi')} (fs"
            + (", tcp" if p.get("landlock_tcp") else "")
            + (", signals" if p.get("landlock_signals") else "")
            + ")",
        ),
        ("sealed_shared_memory", "sealed shm"),
        ("restricted_builtins", "restricted builtins"),
    ]
    active += [text for key, text in flags if p.get(key)]
    missing = [key for key, _ in flags if not p.get(key)]
    return ", ".join(active) + (f"; NOT active: {', '.join(missing)}" if missing else "")


def _as_prior(prior_or_source, obs_dim, act_dim, action_low, action_high):
    """(label, source, obs_dim, act_dim, low, high) from a Prior, a path or source text."""
    if hasattr(prior_or_source, "source"):
        p = prior_or_source
        return (
            str(getattr(p, "path", "prior")),
            p.source,
            obs_dim or p.obs_dim,
            act_dim or p.act_dim,
            p.action_low if action_low is None else action_low,
            p.action_high if action_high is None else action_high,
        )
    if isinstance(prior_or_source, os.PathLike) or (
        isinstance(prior_or_source, str) and "\n" not in prior_or_source and os.path.isfile(prior_or_source)
    ):
        loaded = load_bare_program(Path(prior_or_source))
        return _as_prior(loaded, obs_dim, act_dim, action_low, action_high)
    if obs_dim is None or act_dim is None:
        raise ValueError("obs_dim and act_dim are required when checking source text")
    return "<source>", str(prior_or_source), obs_dim, act_dim, action_low, action_high


def load_bare_program(path: Path) -> SimpleNamespace:
    """A program file plus the ``meta.json`` beside it (obs/act dims, optional bounds)."""
    meta_path = path.parent / "meta.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"{path}: no meta.json next to it giving obs_dim and act_dim")
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    act_dim = int(meta["act_dim"])
    return SimpleNamespace(
        path=path,
        source=path.read_text(encoding="utf-8"),
        obs_dim=int(meta["obs_dim"]),
        act_dim=act_dim,
        action_low=np.asarray(meta.get("action_low", [-1.0] * act_dim), float),
        action_high=np.asarray(meta.get("action_high", [1.0] * act_dim), float),
    )


def check_prior(
    prior_or_source,
    *,
    obs_dim: int | None = None,
    act_dim: int | None = None,
    action_low=None,
    action_high=None,
    n: int | None = None,
    seed: int = 0,
    settings: SandboxSettings = SANDBOX,
) -> CheckReport:
    """Static gate, then ``n`` random inputs through the sandbox; never raises on a bad prior.

    ``prior_or_source`` is a loaded ``Prior``, a path to a program with ``meta.json`` beside
    it, or source text (then ``obs_dim``/``act_dim`` are required). ``settings`` gives the
    sandbox's wall clock, limits and failure tolerance; ``n`` defaults to ``settings.check_n``.
    """
    n = settings.check_n if n is None else int(n)
    max_failure_rate = settings.max_failure_rate
    label, source, od, ad, low, high = _as_prior(prior_or_source, obs_dim, act_dim, action_low, action_high)
    report = CheckReport(
        label, int(od), int(ad), static_check(source, settings.max_source_chars), seed=seed, max_failure_rate=max_failure_rate
    )
    if not report.gate.ok:
        return report
    sandbox = PriorSandbox(source, od, ad, settings=settings, action_low=low, action_high=high)
    try:
        with sandbox:
            report.protections = sandbox.protections
            report.batched = sandbox.batched
            obs, act = sandbox.random_inputs(n, seed)
            res = sandbox.evaluate(obs, act, check=False)
    except PriorRejected as exc:
        report.protections = report.protections or sandbox.protections
        report.rejection = str(exc)
        return report
    report.n, report.n_failed, report.errors = n, res.n_failed, res.errors
    report.samples_per_s = n / max(res.seconds, 1e-9)
    good = res.next_obs[res.ok]
    if len(good):
        report.out_min, report.out_max = good.min(axis=0), good.max(axis=0)
        report.out_mean = good.mean(axis=0)
    if report.failure_rate > max_failure_rate:
        report.rejection = f"failure rate {report.failure_rate:.2%} exceeds {max_failure_rate:.2%}"
    return report


def _compact_report(text: str, max_dims: int) -> str:
    """The check report without the isolation line, the per-dimension table cut to ``max_dims`` rows."""
    out, in_table, rows = [], False, 0
    for line in text.splitlines():
        if line.startswith("isolation:"):
            continue
        if line.startswith("per-dimension outputs"):
            in_table, rows = True, -1  # the header row follows
        elif in_table and not line.startswith("  "):
            in_table = False
        if in_table:
            rows += 1
            if rows > max_dims:
                continue
        elif rows > max_dims:
            out.append(f"  ... ({rows - max_dims} more dimensions)")
            rows = 0
        out.append(line)
    return "\n".join(out)


def sandbox_check(
    source: str,
    obs_dim: int,
    act_dim: int,
    action_low,
    action_high,
    *,
    n: int | None = None,
    seed: int = 0,
    settings: SandboxSettings = SANDBOX,
) -> Verdict:
    """The sandbox's verdict on ``source`` — what ``prodvi check`` runs (:func:`check_prior` on
    ``n`` random inputs, default ``settings.check_n``, under ``settings``' wall clock and limits).

    The report drops the isolation line and shows at most ``settings.max_report_dims`` rows of
    per-dimension outputs (it is shown to the model in a repair round).
    """
    report = check_prior(
        source,
        obs_dim=int(obs_dim),
        act_dim=int(act_dim),
        action_low=action_low,
        action_high=action_high,
        n=n,
        seed=seed,
        settings=settings,
    )
    if report.ok:
        summary = f"passed: {report.n_failed} of {report.n} inputs failed, {'batched' if report.batched else 'per-sample'}"
    elif not report.gate.ok:
        summary = "static gate: " + "; ".join(report.gate.reasons)
    else:
        summary = " ".join(line.strip() for line in (report.rejection or "rejected").splitlines() if line.strip())
    return Verdict(bool(report.ok), _compact_report(report.format(), settings.max_report_dims).rstrip("\n"), summary[:400])


def sandbox_settings_from_args(args) -> SandboxSettings:
    """``SANDBOX`` with the CLI's ``--sandbox-timeout`` (absent or None: the settings' own)."""
    timeout = getattr(args, "sandbox_timeout", None)
    return SANDBOX if timeout is None else dataclasses.replace(SANDBOX, sandbox_timeout_s=float(timeout))


def check_from_args(args) -> int:
    """``prodvi check``: resolve ``args.prior`` (env id, prior folder or program path), print
    the report; exit code 0 if the prior passes, 1 if it is rejected."""
    target = Path(args.prior)
    prior: Prior | SimpleNamespace
    try:
        prior = load_prior(args.prior, k=args.k)
    except FileNotFoundError:
        if not (target.suffix == ".py" and target.is_file()):
            raise
        prior = load_bare_program(target)  # a lone program with a meta.json beside it
    report = check_prior(prior, n=args.n, seed=args.seed, settings=sandbox_settings_from_args(args))
    print(report.format(), end="")
    return 0 if report.ok else 1
