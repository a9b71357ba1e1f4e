"""``prodvi`` subcommands of the experiments layer: ``zoo`` (rl-zoo3) and ``study``.

Argument parsing only, as in :mod:`sb3_prodvi.cli` (whose validators and help formatter these
share); each subcommand calls one function of :mod:`sb3_prodvi.zoo` or :mod:`sb3_prodvi.experiments`.
"""

from __future__ import annotations

import argparse

from sb3_prodvi.cli import _HelpFormatter, _positive


def _add_zoo(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("zoo", help="rl-zoo3 with the four algorithms: train | enjoy | record-video (needs [zoo])",
                       description="Everything after `zoo` goes to rl-zoo3 (train / enjoy / record-video with all "
                                   "of rl-zoo3's flags); train reads the shipped zoo_configs/<algo>.yml unless "
                                   "--conf-file is given. See the README section 'With rl-zoo3'.")
    p.add_argument("zoo_args", nargs=argparse.REMAINDER, metavar="{train,enjoy,record-video} ...")
    p.set_defaults(func=_run_zoo)


def _run_zoo(args: argparse.Namespace) -> int:
    from sb3_prodvi.zoo import main as zoo_main

    return zoo_main(args.zoo_args)


def _add_study(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("study", formatter_class=_HelpFormatter, help="the paper's prior studies (accuracy)",
                       description="accuracy: each stored prior's one-step prediction against the real env on "
                                   "random-action transitions, next to the copy baseline (next obs = obs).")
    p.add_argument("study", choices=["accuracy"])
    p.add_argument("envs", nargs="+", metavar="ENV", help="env ids (a DMC task uses its domain's priors)")
    p.add_argument("--k", type=int, nargs="+", default=[1, 2, 3], help="which stored priors")
    p.add_argument("--n", type=_positive, default=100_000, help="random-action transitions per env")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--prior-path", default=None, help="priors root (default: user root, then shipped)")
    p.add_argument("--out", default=None, help="also write the table (.md) and the numbers (.json) here")
    p.set_defaults(func=_run_study)


def _run_study(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from sb3_prodvi.experiments.accuracy import format_table, prior_accuracy

    rows = [r for env in args.envs for r in prior_accuracy(env, tuple(args.k), args.n, args.seed, args.prior_path)]
    table = format_table(rows)
    print(table)
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.with_suffix(".md").write_text(f"Prior accuracy on {args.n} random-action transitions per env "
                                          f"(seed {args.seed}); see sb3_prodvi/experiments/accuracy.py.\n\n{table}\n")
        out.with_suffix(".json").write_text(json.dumps([r.summary() for r in rows], indent=2))
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register this module's subcommands on ``prodvi``'s subparsers."""
    for add in (_add_zoo, _add_study):
        add(sub)
