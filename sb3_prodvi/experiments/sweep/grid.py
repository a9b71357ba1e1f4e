"""What a ``prodvi sweep`` runs: task sets, the paper's presets, variant names, the plan of runs
and each run folder's state. Nothing here starts Ray or writes a file
(:mod:`sb3_prodvi.experiments.sweep.driver` runs the plan).

Variants (``--variants``, comma-separated):

* ``noaux`` / ``backbone``: the backbone without / with the auxiliary decoder loss;
* ``+prodvi``: with prior #1; ``+prodvi#K``: prior #K (robustness); ``+prodvi[n=N,shrink_alpha=A]``
  (or ``#K[...]``): distillation settings (sensitivity; ``alpha=A``, older revisions' spelling, is read too);
* ``deep``: the Deep-TD3 / Deep-SAC reference agent.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_prodvi import registry
from sb3_prodvi.experiments.run.train import TrainConfig

__all__ = ["PRESETS", "TASK_SETS", "RunSpec", "parse_variant", "plan", "run_status", "unextendable_steps"]

#: ``--tasks gym`` / ``dmc``: the registry's tasks of that suite that the paper has (``in_paper``)
TASK_SETS: dict[str, tuple[str, ...]] = {suite: registry.task_ids(suite, in_paper=True) for suite in registry.SUITES}
_MAIN = "noaux,noaux+prodvi,backbone,backbone+prodvi"
_SENSITIVITY = ",".join(
    [f"backbone+prodvi[n={n}000000,shrink_alpha=1]" for n in (1, 3, 5, 7, 10)]
    + [f"backbone+prodvi[n=7000000,shrink_alpha={a}]" for a in ("0.8", "0.5", "0.2")]
)
#: the paper's experiments: tasks, algorithm family, variants (seeds: PROTOCOL.seeds; budgets: the registry's)
PRESETS: dict[str, dict[str, str]] = {
    "main": {"tasks": "gym,dmc", "algo": "td3", "variants": _MAIN},
    "sac": {"tasks": "gym,dmc", "algo": "sac", "variants": _MAIN},
    "robustness": {"tasks": "gym,dmc", "algo": "td3", "variants": "backbone+prodvi#2,backbone+prodvi#3"},
    "sensitivity": {"tasks": "gym", "algo": "td3", "variants": _SENSITIVITY},
}
_VARIANT = re.compile(r"^(?P<base>noaux|backbone|deep)(?P<prodvi>\+prodvi(?:#(?P<k>\d+))?(?:\[(?P<opts>[^\]]*)\])?)?$")
# variant options: name -> TrainConfig field ("alpha" is how older revisions spelt shrink_alpha)
_OPTIONS = {"n": "n_synthetic", "shrink_alpha": "shrink_alpha", "alpha": "shrink_alpha"}


def parse_variant(name: str, family: str) -> dict[str, Any]:
    """TrainConfig fields of a variant name (see the module docstring) for ``family`` td3 | sac."""
    if family not in registry.FAMILIES:
        raise ValueError(f"--algo must be one of {', '.join(registry.FAMILIES)}, got {family!r}")
    m = _VARIANT.match(name.strip())
    if m is None:
        raise ValueError(
            f"unknown variant {name!r}: use noaux, backbone or deep, optionally +prodvi, "
            "+prodvi#K, +prodvi[n=N,shrink_alpha=A]"
        )
    if m["base"] == "deep":
        if m["prodvi"]:
            raise ValueError(f"variant {name!r}: the Deep reference agents take no prior")
        return {"algo": f"deep_{family}", "aux": True, "prior_k": None}
    fields: dict[str, Any] = {"algo": f"prodvi_{family}", "aux": m["base"] == "backbone", "prior_k": None}
    if m["prodvi"]:
        fields["prior_k"] = int(m["k"] or 1)
        for opt in filter(None, (o.strip() for o in (m["opts"] or "").split(","))):
            key, _, value = opt.partition("=")
            if key not in _OPTIONS:
                raise ValueError(f"variant {name!r}: unknown option {key!r} (n, shrink_alpha)")
            try:
                number = float(value)
            except ValueError:
                raise ValueError(f"variant {name!r}: {key}={value!r} is not a number") from None
            if key == "n":
                if number != int(number) or number < 1:
                    raise ValueError(f"variant {name!r}: n={value} must be a positive whole number")
                fields["n_synthetic"] = int(number)
            else:
                if not 0.0 <= number <= 1.0:
                    raise ValueError(f"variant {name!r}: {key}={value} must be in [0, 1] (shrink-and-perturb)")
                fields[_OPTIONS[key]] = number
    return fields


def _tasks(spec: str) -> list[str]:
    tasks: list[str] = []
    for part in filter(None, (p.strip() for p in spec.split(","))):
        tasks.extend(TASK_SETS.get(part, (part,)))
    return list(dict.fromkeys(tasks))


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+#=-]+", "_", text)


@dataclass
class RunSpec:
    """One run of a sweep: its variant name and the full :class:`TrainConfig` (``out`` is its folder)."""

    variant: str
    config: TrainConfig

    @property
    def url(self) -> str | None:
        """The run's storage URL (:mod:`sb3_prodvi.experiments.run.storage`), None for a local folder."""
        from sb3_prodvi.experiments.run.storage import is_url

        return str(self.config.out) if is_url(self.config.out) else None

    @property
    def out(self) -> Path:
        """The run folder; for a run at a storage URL a local, read-only view of its committed logs
        (:func:`sb3_prodvi.experiments.run.remote.log_view`), for the readers of run folders."""
        if self.url is not None:
            from sb3_prodvi.experiments.run.remote import log_view

            return log_view(self.url)
        return Path(self.config.out)  # type: ignore[arg-type]

    def status(self) -> str:
        """:func:`run_status` of this run against its planned steps."""
        return run_status(self.out, self.config.steps)

    def running(self) -> bool:
        """A sweep worker trains this run now: its heartbeat (a local folder) or its unexpired lease (a URL)."""
        if self.url is not None:
            from sb3_prodvi.experiments.run import storage

            return storage.lease_held(storage.open_store(self.url, probe=False))
        from sb3_prodvi.experiments.run.lock import is_running

        return is_running(self.out)


def plan(
    out: str | Path,
    tasks: str,
    algo: str,
    variants: str,
    seeds: str,
    steps: int | None = None,
    check_device: bool = True,
    **overrides: Any,
) -> list[RunSpec]:
    """Every (task, variant, seed) run of a sweep; ``steps`` None uses each task's default budget
    (:func:`sb3_prodvi.registry.default_budget`: Gym 1M, DMC 500k).

    ``overrides`` are further :class:`TrainConfig` fields for every run (``learning_starts``,
    ``hidden_dim``, ``eval_freq``, ``eval_episodes``, ``device``, ``n_synthetic``, ``shrink_alpha``, ...).
    Each run is checked as ``prodvi train`` checks it (:func:`sb3_prodvi.experiments.run.validate.validate_config`; the
    device is available here unless ``check_device`` is False, for a cluster), nothing written.
    """
    from sb3_prodvi.experiments.run.storage import is_url, join
    from sb3_prodvi.experiments.run.validate import check_out_path, parse_seeds, validate_config

    check_out_path(out, "--out", "sweep folder")
    seed_list = parse_seeds(seeds)
    names = [v.strip() for v in re.split(r",(?![^\[]*\])", variants) if v.strip()]  # commas inside [...] stay
    if not seed_list or not names or not _tasks(tasks):
        raise ValueError("a sweep needs at least one task, one variant and one seed")
    unknown = set(overrides) - set(TrainConfig.__dataclass_fields__)
    if unknown:
        raise ValueError(f"unknown run settings {sorted(unknown)}")
    specs = []
    for task in _tasks(tasks):
        for name in names:
            fields = {**overrides, **parse_variant(name, algo)}
            if fields["prior_k"] is None:
                fields.update(n_synthetic=None, shrink_alpha=None)  # distillation settings only apply with a prior
            for seed in seed_list:
                parts = ("runs", fields["algo"], _slug(task), _slug(name), f"seed{seed}")
                run_dir = join(str(out), *parts) if is_url(out) else Path(out).joinpath(*parts)
                specs.append(RunSpec(name, TrainConfig(env_id=task, steps=steps, seed=seed, out=str(run_dir), **fields)))
                validate_config(specs[-1].config, check_device=check_device, check_env=seed == seed_list[0])
    return specs


def run_status(run_dir: Path, steps: int | None = None) -> str:
    """``done`` (result.json, for at least ``steps`` when given: :func:`sb3_prodvi.experiments.run.log.finished_steps`),
    ``partial`` (a checkpoint to resume, or a finished run that a larger ``--steps`` extends) or ``pending``."""
    from sb3_prodvi.experiments.run.log import finished_steps

    finished = finished_steps(run_dir)
    if finished is not None and (steps is None or finished >= steps):
        return "done"
    from sb3_prodvi.experiments.run.checkpoint import has_checkpoint

    if has_checkpoint(run_dir):
        return "partial"
    return "pending"


def unextendable_steps(run_dir: Path, steps: int) -> int | None:
    """The steps a run finished at when it finished at fewer than ``steps`` and has no checkpoint
    to extend (e.g. its checkpoints were lost with a machine), else None."""
    from sb3_prodvi.experiments.run.checkpoint import has_checkpoint
    from sb3_prodvi.experiments.run.log import finished_steps

    finished = finished_steps(run_dir)
    if finished is None or finished >= steps or has_checkpoint(run_dir):  # done, or extendable
        return None
    return finished
