"""``prodvi`` subcommands of the experiments layer: ``zoo`` (rl-zoo3), ``study`` and ``report``.

Argument parsing only, as in :mod:`sb3_prodvi.cli` (whose validators and help formatter these
share); each subcommand calls one function of :mod:`sb3_prodvi.zoo` or :mod:`sb3_prodvi.experiments`.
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
from sb3_prodvi.hyperparams import PROTOCOL, STUDY


def _add_zoo(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "zoo",
        help="rl-zoo3 with the four algorithms: train | enjoy | record-video (needs [zoo])",
        description="Everything after `zoo` goes to rl-zoo3 (train / enjoy / record-video with all "
        "of rl-zoo3's flags); train reads the shipped zoo_configs/<algo>.yml unless "
        "--conf-file is given. See the README section 'With rl-zoo3'.",
    )
    p.add_argument("zoo_args", nargs=argparse.REMAINDER, metavar="{train,enjoy,record-video} ...")
    p.set_defaults(func=_run_zoo)


def _run_zoo(args: argparse.Namespace) -> int:
    from sb3_prodvi.zoo import main as zoo_main

    return zoo_main(args.zoo_args)


def _add_study(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "study",
        formatter_class=_HelpFormatter,
        help="the paper's prior studies (accuracy, probe)",
        description="accuracy: each stored prior's one-step prediction against the real env on "
        "random-action transitions, next to the copy baseline (next obs = obs) and a "
        "least-squares linear model fitted on other real transitions. "
        "probe: the distilled encoder+decoder (last decoder layer reset) vs the same "
        "net from scratch, trained to predict the next observation on a Deep-TD3 "
        "agent's replay data (see sb3_prodvi/experiments/studies/probe.py).",
    )
    p.add_argument("study", choices=["accuracy", "probe"])
    p.add_argument("envs", nargs="+", metavar="ENV", help="env ids (a DMC task uses its domain's priors)")
    p.add_argument("--k", type=int, nargs="+", default=None, help="which stored priors (accuracy: 1 2 3, probe: 1)")
    p.add_argument("--n", type=_positive, default=STUDY.accuracy_n, help="accuracy: random-action transitions per env")
    p.add_argument("--seed", type=int, default=0, help="accuracy: the transitions' seed")
    p.add_argument("--prior-path", default=None, help="priors root (default: user root, then shipped)")
    p.add_argument("--out", default=None, help="also write the table (.md) and the numbers (.json) here")
    _add_probe_options(p.add_argument_group("probe"))
    p.set_defaults(func=_run_study)


def _add_probe_options(g: argparse._ArgumentGroup) -> None:
    from sb3_prodvi.hyperparams import NETWORK

    g.add_argument(
        "--seeds", type=int, nargs="+", default=list(PROTOCOL.seeds), help="probe seeds (distillation, inits, minibatches)"
    )
    g.add_argument(
        "--n-synthetic", type=_positive, default=STUDY.probe_n_synthetic, help="synthetic transitions of the distillation"
    )
    g.add_argument("--updates", type=_positive, default=STUDY.probe_updates, help="gradient updates per predictor")
    g.add_argument("--checkpoints", type=int, nargs="*", default=[], help="also record the losses at these updates")
    g.add_argument("--replay-steps", type=_positive, default=STUDY.probe_replay_steps, help="env steps of the Deep-TD3 agent")
    g.add_argument("--learning-starts", type=int, default=None, help="its uniform random steps (default: steps/4)")
    g.add_argument("--agent-train-freq", type=_positive, default=1, help="env steps per Deep-TD3 update")
    g.add_argument("--agent-seed", type=int, default=None, help="the Deep-TD3 seed (default: first of --seeds)")
    g.add_argument("--replay", default=None, help="load this SB3 replay buffer pickle instead of training an agent")
    g.add_argument("--save-replay", default=None, help="save the Deep-TD3 replay buffer here")
    g.add_argument("--hidden-dim", type=_positive, default=NETWORK.hidden_dim, help="encoder/decoder width (and z dim)")
    g.add_argument("--cache-dir", default=None, help="pretraining cache (default: $PRODVI_CACHE or ~/.cache)")
    g.add_argument("--no-cache", action="store_true", help="distil afresh, write nothing to the cache")


def _run_probe(args: argparse.Namespace) -> int:
    import json
    import shlex
    from pathlib import Path

    from sb3_prodvi.experiments.studies.probe import ProbeConfig, format_table, probe_study

    config = ProbeConfig(
        updates=args.updates,
        checkpoints=tuple(args.checkpoints),
        n_synthetic=args.n_synthetic,
        hidden_dim=args.hidden_dim,
        z_dim=args.hidden_dim,
    )
    results = [
        probe_study(
            env,
            k,
            tuple(args.seeds),
            config,
            args.replay_steps,
            args.learning_starts,
            args.replay,
            args.save_replay,
            args.agent_seed,
            args.agent_train_freq,
            args.prior_path,
            args.cache_dir,
            not args.no_cache,
        )
        for env in args.envs
        for k in (args.k or [1])
    ]
    table = "\n\n".join(format_table(r) for r in results)
    print(table)
    if args.out:
        opts = {
            "--k": args.k or [1],
            "--seeds": args.seeds,
            "--n-synthetic": args.n_synthetic,
            "--updates": args.updates,
            "--checkpoints": args.checkpoints,
            "--hidden-dim": args.hidden_dim,
            **(
                {"--replay": args.replay}
                if args.replay
                else {
                    "--replay-steps": args.replay_steps,
                    "--learning-starts": args.learning_starts,
                    "--agent-train-freq": args.agent_train_freq,
                    "--agent-seed": args.agent_seed,
                }
            ),
        }
        words = ["prodvi", "study", "probe", *args.envs]
        for flag, value in opts.items():
            if value is not None and value != []:
                words += [flag, *map(str, value if isinstance(value, list) else [value])]
        command = shlex.join(words)
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.with_suffix(".md").write_text(
            f"Command: `{command}`\n\nProbe study (sb3_prodvi/experiments/studies/probe.py): MSE of next-observation "
            f"predictors on Deep-TD3 replay data, mean [95% bootstrap CI] over seeds. 'train' is the paper's metric "
            f"(10 fixed minibatches of the training split), 'held-out' the MSE on the held-out split.\n\n{table}\n"
        )
        out.with_suffix(".json").write_text(
            json.dumps({"command": command, "results": [r.summary() for r in results]}, indent=2)
        )
    return 0


def _run_study(args: argparse.Namespace) -> int:
    import json
    import shlex
    from pathlib import Path

    from sb3_prodvi.experiments.studies.accuracy import format_table, prior_accuracy, study_outputs

    if args.study == "probe":
        return _run_probe(args)
    ks = tuple(args.k or [1, 2, 3])
    rows = [r for env in args.envs for r in prior_accuracy(env, ks, args.n, args.seed, args.prior_path)]
    print(format_table(rows))
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        words = [
            "prodvi",
            "study",
            "accuracy",
            *args.envs,
            "--k",
            *map(str, ks),
            "--n",
            str(args.n),
            "--seed",
            str(args.seed),
            *(["--prior-path", args.prior_path] if args.prior_path else []),
            "--out",
            args.out,
        ]
        md, data = study_outputs(rows, args.n, args.seed, shlex.join(words))
        out.with_suffix(".md").write_text(md)
        out.with_suffix(".json").write_text(json.dumps(data, indent=2))
    return 0


def _budgets(value: str) -> tuple[float, ...]:
    """``250k,500k,1M`` -> env steps; ``0.25,0.5,1`` -> fractions of each run's planned steps."""
    from sb3_prodvi.experiments.report.budgets import parse_budgets

    try:
        return parse_budgets(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_report(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "report",
        formatter_class=_HelpFormatter,
        help="tables (mean/IQM, bootstrap CIs) and plots from run folders (needs [plots])",
        description="Recompute the paper's tables from the raw logs of every run folder under DIR "
        "(config.json, evaluations.jsonl, result.json when finished): report.md, "
        "report.json and PNG plots. See sb3_prodvi/experiments/report/build.py.",
    )
    p.add_argument("dir", metavar="DIR", help="folder (or storage URL: s3://bucket/prefix) holding run folders at any depth")
    p.add_argument(
        "--out", default=None, help="output folder or storage URL (default: DIR/report, in the storage for a URL DIR)"
    )
    p.add_argument(
        "--budgets",
        type=_budgets,
        default=None,
        help="where to score: env steps (250k,500k,1M or 20000) and/or fractions <= 1 of each run's "
        "planned steps (default: the paper's 250k,500k,1M where a section's runs are planned to "
        "reach them, else 0.25,0.5,1.0 of the planned steps)",
    )
    p.add_argument(
        "--include-short",
        action="store_true",
        help="score a run at a budget it never got to with its last evaluation (marked †) instead of leaving it out",
    )
    p.add_argument("--reps", type=_positive, default=PROTOCOL.bootstrap_reps, help="bootstrap replications")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    p.add_argument(
        "--window",
        type=_positive,
        default=PROTOCOL.final_window,
        help="evaluations in the final-window mean of the paired statistics: a run's last WINDOW "
        "evaluations at or before each budget",
    )
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.set_defaults(func=_run_report)


def _run_report(args: argparse.Namespace) -> int:
    from sb3_prodvi.experiments.report.remote import write_report_anywhere
    from sb3_prodvi.experiments.run.validate import check_out_path

    if args.out is not None:
        check_out_path(args.out)  # before the runs are read
    md = write_report_anywhere(
        args.dir,
        args.out,
        args.budgets,
        args.reps,
        args.seed,
        plots=not args.no_plots,
        include_short=args.include_short,
        window=args.window,
    )
    print(f"report in {md}")
    return 0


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
    """Register this module's subcommands on ``prodvi``'s subparsers."""
    for add in (_add_zoo, _add_study, _add_report, _add_sweep):
        add(sub)
