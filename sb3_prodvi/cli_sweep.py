"""``prodvi sweep``: the parser of a sweep (tasks x variants x seeds on Ray) and how its settings are
chosen (command line, else the folder's sweep.json, else the preset, else the defaults) before
:func:`sb3_prodvi.experiments.sweep.driver.run_sweep` runs it.

Argument parsing only, as :mod:`sb3_prodvi.cli`.
"""

from __future__ import annotations

import argparse
from typing import Any

from sb3_prodvi._cli_args import (
    _device_syntax,
    _HelpFormatter,
    _non_negative,
    _non_negative_float,
    _positive,
    _positive_float,
    _Renamed,
    _seed_list,
    _unit_float,
)
from sb3_prodvi.hyperparams import PROTOCOL


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    from sb3_prodvi.experiments.sweep.grid import PRESETS
    from sb3_prodvi.hyperparams import DMC, GYM, NETWORK, OPTIM, PRODVI
    from sb3_prodvi.registry import FAMILIES

    presets = ", ".join(f"{k} ({v['variants']} on {v['tasks']}, {v['algo']})" for k, v in PRESETS.items())
    p = sub.add_parser(
        "sweep",
        formatter_class=_HelpFormatter,
        help="tasks x variants x seeds on Ray (resumable; needs [sweep])",
        description="Run every (task, variant, seed) of a sweep as one `prodvi train --out DIR/runs/...` on Ray: "
        "local by default, an existing cluster with --address. Rerunning the same command resumes: "
        "finished runs are skipped, checkpointed ones resumed. Variants: noaux, backbone, deep, "
        "each of the first two optionally +prodvi, +prodvi#K (prior K), +prodvi[n=N,shrink_alpha=A]. "
        f"Presets: {presets}.",
    )
    p.add_argument(
        "--out",
        required=True,
        help="sweep folder or storage URL, e.g. s3://bucket/prefix (runs in "
        "OUT/runs/, settings in OUT/sweep.json; credentials and "
        "AWS_ENDPOINT_URL from the environment)",
    )
    p.add_argument("--preset", choices=sorted(PRESETS), default=None, help="the paper's tasks/algo/variants")
    p.add_argument("--tasks", default=None, help="gym, dmc, or a comma-separated list of env ids (default: gym)")
    p.add_argument("--algo", choices=FAMILIES, default=None, help="algorithm family (default: td3)")
    p.add_argument("--variants", default=None, help="comma-separated (default: the main table's four)")
    p.add_argument(
        "--seeds",
        type=_seed_list,
        default=None,
        help=f"comma-separated seeds, integers in [0, 2**32) (default: {_SWEEP_DEFAULTS['seeds']})",
    )
    # run settings of every run (None: sweep.json's, else the paper's, formatted from hyperparams / the registry)
    for flag, parse, text in (
        (
            "--steps",
            _positive,
            f"env steps per run (default: each task's budget, Gym {GYM.default_budget}, DMC {DMC.default_budget})",
        ),
        ("--learning-starts", _non_negative, f"uniform random steps (paper: {OPTIM.learning_starts})"),
        ("--hidden-dim", _positive, f"network width (paper: {NETWORK.hidden_dim})"),
        ("--eval-freq", _positive, f"env steps between evaluations (default: {_SWEEP_DEFAULTS['eval_freq']})"),
        ("--eval-episodes", _positive, f"episodes per evaluation (default: {_SWEEP_DEFAULTS['eval_episodes']})"),
        ("--synthetic", _positive, f"synthetic transitions for +prodvi (paper: {PRODVI.n_synthetic})"),
        ("--shrink-alpha", _unit_float, f"shrink-and-perturb for +prodvi, in [0, 1] (paper: {PRODVI.shrink_alpha})"),
    ):
        p.add_argument(flag, type=parse, default=None, help=text)
    p.add_argument("--alpha", action=_Renamed, new="--shrink-alpha", help=argparse.SUPPRESS)
    p.add_argument(
        "--device",
        type=_device_syntax,
        default=None,
        help="torch device of each run: auto, cpu, cuda[:N] or mps; without --address it must exist here (default: auto)",
    )
    p.add_argument("--address", default=None, help="Ray cluster address (default: start Ray locally)")
    p.add_argument("--cpus-per-trial", type=_positive_float, default=1.0, help="CPUs Ray reserves for each run")
    p.add_argument("--gpus-per-trial", type=_non_negative_float, default=0.0, help="GPUs Ray reserves for each run")
    p.add_argument(
        "--status",
        action="store_true",
        help="print the progress view (done / running / partial, to resume / left) and exit; with "
        "--restart-unextendable, which runs it would rerun from zero",
    )
    p.add_argument(
        "--allow-mixed-revisions",
        action="store_true",
        help="run from a source tree with uncommitted changes, at another revision than the one "
        "the sweep (or a partial run of it) started at, or with other versions of the packages "
        "that change the numbers (torch, numpy, SB3, gymnasium, mujoco, ...)",
    )
    p.add_argument(
        "--restart-unextendable",
        action="store_true",
        help="rerun from zero each run that finished at fewer steps than --steps and has no checkpoint "
        "to extend (e.g. lost with a machine); its folder and log are kept beside it as "
        "seed<k>.finished-<the steps it reached>; this command only (not saved in sweep.json)",
    )
    p.set_defaults(func=_run_sweep)


_SWEEP_DEFAULTS = {
    "seeds": ",".join(map(str, PROTOCOL.seeds)),
    "eval_freq": PROTOCOL.eval_freq,
    "eval_episodes": PROTOCOL.eval_episodes,
    "device": "auto",
}


def _run_sweep(args: argparse.Namespace) -> int:
    """Settings: the command line, else the folder's sweep.json (so ``--out DIR`` alone resumes or
    shows the status of that sweep), else the preset, else the defaults."""
    from sb3_prodvi.experiments.run.train import upgrade_config
    from sb3_prodvi.experiments.run.validate import check_out_path
    from sb3_prodvi.experiments.sweep.driver import (
        PRESETS,
        check_revision,
        check_trial_resources,
        check_versions,
        plan,
        read_sweep_file,
        run_sweep,
        status_table,
        sweep_versions,
        unextendable_runs,
        write_sweep_file,
    )
    from sb3_prodvi.experiments.sweep.storage_runs import publish_record, record_folder

    check_out_path(args.out, "--out", "sweep folder")  # before sweep.json is read or written
    record = record_folder(args.out)  # a storage URL: probed, and its sweep.json read through a local copy
    saved = upgrade_config(read_sweep_file(record))  # an older revision's sweep.json says alpha
    if saved and args.preset is not None and args.preset != saved.get("preset"):
        was = f"preset {saved['preset']!r}" if saved.get("preset") else "a sweep without a preset"
        raise ValueError(f"{args.out}/sweep.json holds {was}; --preset {args.preset} needs another --out")
    given = {
        "preset": args.preset,
        "tasks": args.tasks,
        "algo": args.algo,
        "variants": args.variants,
        "seeds": args.seeds,
        "steps": args.steps,
        "learning_starts": args.learning_starts,
        "hidden_dim": args.hidden_dim,
        "eval_freq": args.eval_freq,
        "eval_episodes": args.eval_episodes,
        "n_synthetic": args.synthetic,
        "shrink_alpha": args.shrink_alpha,
        "device": args.device,
    }
    chosen: dict[str, Any] = {k: v if v is not None else saved.get(k) for k, v in given.items()}
    preset = PRESETS.get(chosen["preset"] or "", {})
    fallback = {"tasks": "gym", "algo": "td3", "variants": PRESETS["main"]["variants"], **_SWEEP_DEFAULTS, **preset}
    chosen = {k: v if v is not None else fallback.get(k) for k, v in chosen.items()}
    # every run checked as `prodvi train` checks it, before Ray starts or sweep.json is written
    specs = plan(args.out, check_device=args.address is None, **{k: v for k, v in chosen.items() if k != "preset"})
    if not args.status:
        check_trial_resources(args.address, args.cpus_per_trial, args.gpus_per_trial, specs)
        revision = check_revision(specs, saved, allow_mixed=args.allow_mixed_revisions)
        versions = check_versions(specs, saved, allow_mixed=args.allow_mixed_revisions)
        if not args.restart_unextendable and (stuck := unextendable_runs(specs)):
            raise ValueError(
                f"{len(stuck)} run(s) finished at fewer steps and have no checkpoint to extend: "
                f"{'; '.join(stuck)}. Pass --restart-unextendable to rerun them from zero (each folder "
                "is kept beside it), or use another --out"
            )
        write_sweep_file(record, chosen, revision, versions, sweep_versions(specs, saved)[1] or None)
        publish_record(args.out, record)
        expect = None if args.allow_mixed_revisions else {"revision": revision, "versions": versions}
        counts = run_sweep(
            specs,
            address=args.address,
            cpus_per_trial=args.cpus_per_trial,
            gpus_per_trial=args.gpus_per_trial,
            restart_unextendable=args.restart_unextendable,
            expect=expect,
        )  # each worker checks its own node against them
        if counts["running"]:  # not a failure: the other driver finishes them
            print(
                f"{counts['running']} run(s) are being trained by another driver on {args.out}; rerun this "
                "command (or --status) once it is done"
            )
    print(status_table(specs, restart_unextendable=args.status and args.restart_unextendable))
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register this module's subcommand on ``prodvi``'s subparsers."""
    _add_sweep(sub)
