"""``prodvi`` subcommands of the experiments layer: ``zoo`` (rl-zoo3), ``study``, ``report`` and ``sweep``.

Argument parsing only, as in :mod:`sb3_prodvi.cli` (whose validators and help formatter these
share); each subcommand calls one function of :mod:`sb3_prodvi.zoo` or :mod:`sb3_prodvi.experiments`.
``zoo`` and ``report`` are here; ``study`` is :mod:`sb3_prodvi.cli_studies`, ``sweep``
:mod:`sb3_prodvi.cli_sweep`.
"""

from __future__ import annotations

import argparse

from sb3_prodvi import cli_studies, cli_sweep
from sb3_prodvi._cli_args import _HelpFormatter, _positive
from sb3_prodvi.hyperparams import PROTOCOL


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


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register the experiments layer's subcommands on ``prodvi``'s subparsers (zoo, study, report, sweep)."""
    _add_zoo(sub)
    cli_studies.add_subcommands(sub)
    _add_report(sub)
    cli_sweep.add_subcommands(sub)
