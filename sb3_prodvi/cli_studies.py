"""``prodvi study``: the parser of the paper's prior studies (``accuracy``, ``probe``) and their calls
into :mod:`sb3_prodvi.experiments.studies`, which write the table (.md) and the numbers (.json).

Argument parsing only, as :mod:`sb3_prodvi.cli`.
"""

from __future__ import annotations

import argparse

from sb3_prodvi._cli_args import _HelpFormatter, _positive
from sb3_prodvi.hyperparams import PROTOCOL, STUDY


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


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register this module's subcommand on ``prodvi``'s subparsers."""
    _add_study(sub)
