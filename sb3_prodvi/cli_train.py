"""``prodvi train``: the parser of the training subcommand and its call into
:func:`sb3_prodvi.experiments.run.train.train_from_args` (argument parsing only, as :mod:`sb3_prodvi.cli`)."""

from __future__ import annotations

import argparse

from sb3_prodvi._cli_args import (  # the shared validators and help formatter
    _PRIOR_PATH_HELP,
    _add_env_source,
    _device,
    _HelpFormatter,
    _non_negative,
    _positive,
    _positive_float,
    _Renamed,
    _seed,
    _unit_float,
)


def _add_train(sub: argparse._SubParsersAction) -> None:
    from sb3_prodvi.hyperparams import NETWORK, OPTIM, PRODVI, PROTOCOL, SANDBOX
    from sb3_prodvi.registry import DEFAULT_ALGORITHM, algorithm_names

    p = sub.add_parser(
        "train",
        formatter_class=_HelpFormatter,
        help="train an agent and print its final evaluation return",
        description="Train an agent with the paper's protocol: evaluate every --eval-freq steps (each evaluation "
        "is printed), save the model, replay buffer and evaluations to --out at every evaluation, "
        "then print the final evaluation return. --resume continues a run saved in --out.",
    )
    p.add_argument("env", nargs="?", default=None, help="environment id, e.g. Hopper-v5 or dm_control/dog-run-v0")
    p.add_argument(
        "--env",
        dest="env_option",
        default=None,
        metavar="ENV",
        help="the environment id as an option (as `prodvi zoo train --env`): ENV or --env ENV, one of them",
    )
    p.add_argument("--algo", default=DEFAULT_ALGORITHM, choices=algorithm_names(), help="algorithm")
    p.add_argument(
        "--steps",
        type=_positive,
        default=None,
        help="environment steps in total (with --resume: the total to reach; default: the task's "
        "paper budget, Gym 1M, DMC 500k)",
    )
    p.add_argument("--seed", type=_seed, default=PROTOCOL.seeds[0], help="random seed, an integer in [0, 2**32)")
    p.add_argument(
        "--learning-starts",
        type=_non_negative,
        default=None,
        help=f"uniform random steps before the first update (default: the paper's {OPTIM.learning_starts})",
    )
    p.add_argument(
        "--hidden-dim",
        type=_positive,
        default=None,
        help=f"width of every network (default: the paper's {NETWORK.hidden_dim})",
    )
    p.add_argument("--no-aux", action="store_true", help="the 'w/o Aux' variant")
    p.add_argument("--eval-episodes", type=_positive, default=PROTOCOL.eval_episodes, help="episodes per evaluation")
    p.add_argument("--eval-freq", type=_positive, default=PROTOCOL.eval_freq, help="env steps between evaluations")
    p.add_argument(
        "--out",
        default=None,
        help="folder for the model, replay buffer, logs and evaluations; must be new or empty "
        "unless --resume (default: save nothing). A storage URL (s3://bucket/prefix, gs://..., "
        "needs [cloud]) trains in local scratch and commits each checkpoint there; credentials and "
        "AWS_ENDPOINT_URL come from the environment",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint up to --steps in total"
    )
    p.add_argument(
        "--restart",
        action="store_true",
        help="start the run in --out again from step 0: only for a run that stopped before its "
        "first checkpoint (its logs are removed; a checkpointed run is refused)",
    )
    p.add_argument("--device", type=_device, default="auto", help="torch device: auto, cpu, cuda[:N] or mps")
    p.add_argument(
        "--prior",
        type=_positive,
        default=None,
        metavar="K",
        help="distil prior #K of the env into the encoder first (ProDVI); default: none",
    )
    p.add_argument(
        "--prior-path",
        default=None,
        metavar="DIR",
        help=_PRIOR_PATH_HELP + " (a root needs --prior K, a prior folder does not)",
    )
    p.add_argument(
        "--synthetic",
        type=_positive,
        default=None,
        metavar="N",
        help=f"synthetic transitions for --prior (default: the paper's {PRODVI.n_synthetic})",
    )
    p.add_argument(
        "--shrink-alpha",
        type=_unit_float,
        default=None,
        metavar="A",
        help=f"shrink-and-perturb coefficient for --prior (default: the paper's {PRODVI.shrink_alpha})",
    )
    p.add_argument("--alpha", action=_Renamed, new="--shrink-alpha", help=argparse.SUPPRESS)
    p.add_argument(
        "--sandbox-timeout",
        type=_positive_float,
        default=SANDBOX.sandbox_timeout_s,
        metavar="SECONDS",
        help="wall clock of one sandbox request of the prior's program (changes no weights: a resumed run may change it)",
    )
    p.add_argument(
        "--compile",
        action="store_true",
        help="torch.compile the update steps (prodvi_td3 / prodvi_sac; same math, one-off compile, then a "
        "few %% faster on a CPU; eager with a warning where compile is unavailable)",
    )
    p.add_argument(
        "--threads",
        type=_positive,
        default=None,
        help="torch threads (default: hyperparams.RUNTIME.torch_threads, measured in benchmarks/RESULTS.md)",
    )
    _add_env_source(p)
    p.set_defaults(func=_run_train)


def _run_train(args: argparse.Namespace) -> int:
    import torch

    from sb3_prodvi.experiments.run.train import train_from_args
    from sb3_prodvi.hyperparams import RUNTIME

    torch.set_num_threads(args.threads or RUNTIME.torch_threads)

    return train_from_args(args)


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register this module's subcommands on ``prodvi``'s subparsers."""
    _add_train(sub)
