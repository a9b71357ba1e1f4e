"""The ``prodvi`` command line: argument parsing only; every subcommand calls one layer.

Subcommands:
  train     train ProDVITD3 / ProDVISAC / DeepTD3 / DeepSAC, evaluating periodically
  describe  print the Python-class description of an environment
  generate  ask an OpenAI-compatible LLM for a prior and store it in the user priors root
  check     run a prior in the sandbox and print a report
  seal      check a hand-written or edited prior.py and seal its folder (meta.json, content hash)
  zoo       rl-zoo3 (train / enjoy / record-video / -optimize) with the four algorithms
  study     the paper's prior studies: accuracy against the real env, and the critic probe
  report    tables (mean / IQM with bootstrap CIs) and plots from run folders
  sweep     tasks x variants x seeds on Ray, resumable, one revision and package set

Priors are looked up in the user priors root ($PRODVI_PRIORS, else
$XDG_DATA_HOME/sb3-prodvi/priors, default ~/.local/share/sb3-prodvi/priors), then among the
priors shipped with the package; --prior-path DIR searches DIR only.
"""

from __future__ import annotations

import argparse
import sys

from sb3_prodvi._cli_args import (  # the shared validators and help formatter
    _device,
    _HelpFormatter,
    _non_negative,
    _positive,
    _positive_float,
    _Renamed,
    _seed,
    _unit_float,
)
from sb3_prodvi.experiments.sweep.errors import SweepRunsFailed

_PRIOR_PATH_HELP = (
    "priors root DIR/<env>/<k>/ to search instead of the user priors root and the shipped priors, "
    "or one prior folder (DIR/meta.json)"
)


def _add_env_source(p: argparse.ArgumentParser) -> None:
    """Options making a user's own Gymnasium env known (applied by :func:`main` before the subcommand)."""
    p.add_argument(
        "--gym-packages",
        action="append",
        default=[],
        metavar="MODULE",
        help="import MODULE first, so that it registers its env ids (repeat for several)",
    )
    p.add_argument(
        "--entry-point",
        default=None,
        metavar="MODULE:CLASS",
        help="register the env id for this gymnasium.Env class (unless the id is registered)",
    )


def _one_env(args: argparse.Namespace) -> None:
    """A command taking the env as ``ENV`` or ``--env ENV`` (``prodvi train``) gets it in ``args.env``.

    :raises ValueError: neither given, or both and different.
    """
    if not hasattr(args, "env_option"):
        return
    positional, option = args.env, args.env_option
    if positional is not None and option is not None and positional != option:
        raise ValueError(f"the environment is given twice, {positional!r} and --env {option!r}: give one")
    args.env = positional if positional is not None else option
    if args.env is None:
        raise ValueError(f"an environment id is needed: prodvi {args.command} Hopper-v5 (or --env Hopper-v5)")


def _use_env_source(args: argparse.Namespace) -> None:
    if getattr(args, "gym_packages", None) or getattr(args, "entry_point", None):
        from sb3_prodvi.prior.describe import register_env_source

        register_env_source(getattr(args, "env", None), args.gym_packages, args.entry_point)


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


def _add_describe(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "describe",
        formatter_class=_HelpFormatter,
        help="print the Python-class description of an environment",
        description="Print the Python class shown to the LLM for an environment (what "
        "generate sends as part A of the analysis prompt).",
    )
    p.add_argument("env", help="environment id or DMC domain (Hopper-v5, dog, humanoid, ...)")
    p.add_argument("--text", default=None, help="extra description text for a generic Box env")
    p.add_argument(
        "--notes",
        default=None,
        metavar="FILE",
        help="file with your own text on what the package cannot infer (what each dimension means, "
        "the physics); it becomes the description of a generic Box env, or is added to a built one",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="write DIR/description.py (a prior folder's description) instead of printing it",
    )
    _add_env_source(p)
    p.set_defaults(func=_run_describe)


def _run_describe(args: argparse.Namespace) -> int:
    from pathlib import Path

    from sb3_prodvi.experiments.run.validate import check_out_path
    from sb3_prodvi.prior.describe import describe_env

    if args.out is not None:
        check_out_path(args.out)  # before the description is built
    notes = [args.text or "", Path(args.notes).read_text(encoding="utf-8") if args.notes else ""]
    text = describe_env(args.env, extra_text="\n\n".join(n.strip() for n in notes if n.strip()) or None)
    if args.out is None:
        sys.stdout.write(text)
        return 0
    out = Path(args.out) / "description.py"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    print(f"wrote {out}")
    return 0


def _add_generate(sub: argparse._SubParsersAction) -> None:
    from sb3_prodvi.hyperparams import LLM, SANDBOX  # the same client settings as generate_prior's

    backoff = sum(min(LLM.max_backoff_s, LLM.backoff_s * 2**a) for a in range(LLM.max_retries))
    give_up = (LLM.max_retries + 1) * LLM.llm_timeout_s + backoff
    p = sub.add_parser(
        "generate",
        formatter_class=_HelpFormatter,
        help="generate a prior with an OpenAI-compatible LLM",
        description="Ask an OpenAI-compatible LLM for a dynamics analysis, then a do_simulation program, and "
        "store each prior (with its full transcript) as <out>/<env>/<k>/. Each of the two stages "
        "is one request, retried on timeouts, connection errors, 429 and 5xx: with the defaults a "
        f"stage gives up after at most {LLM.max_retries + 1} x {LLM.llm_timeout_s:g} s plus "
        f"{backoff:g} s of backoff (about {round(give_up / 60)} minutes).",
    )
    p.add_argument("env", help="environment id, e.g. Hopper-v5 or dm_control/dog-run-v0")
    p.add_argument("--base-url", default=None, help="endpoint (default: $OPENAI_BASE_URL or api.openai.com)")
    p.add_argument("--model", required=True, help="model name at the endpoint")
    p.add_argument("--temperature", type=float, default=LLM.temperature, help="sampling temperature")
    p.add_argument("--samples", type=_positive, default=1, help="independent priors to generate (K)")
    p.add_argument("--api-key-env", default=LLM.api_key_env, help="environment variable holding the key")
    p.add_argument(
        "--llm-timeout", type=_positive_float, default=LLM.llm_timeout_s, metavar="SECONDS", help="seconds per LLM request"
    )
    p.add_argument("--timeout", action=_Renamed, new="--llm-timeout", help=argparse.SUPPRESS)
    p.add_argument(
        "--max-retries", type=_non_negative, default=LLM.max_retries, help="retries per LLM request after the first try"
    )
    p.add_argument(
        "--sandbox-timeout",
        type=_positive_float,
        default=SANDBOX.sandbox_timeout_s,
        metavar="SECONDS",
        help="with --repair: wall clock of one sandbox request while checking a program",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="priors root to write to (default: the user priors root, $PRODVI_PRIORS, else "
        "$XDG_DATA_HOME/sb3-prodvi/priors, default ~/.local/share/sb3-prodvi/priors, "
        "where train --prior and check look first)",
    )
    p.add_argument("--text", default=None, help="extra description text (e.g. for a generic Box env)")
    p.add_argument(
        "--description-file",
        default=None,
        help="file with your own Python-class description to show the model instead of the built one",
    )
    p.add_argument(
        "--repair",
        type=_non_negative,
        default=0,
        metavar="N",
        help="check each program in the sandbox; send a rejected one back to the model with the "
        "check report for up to N repair rounds (0: save unchecked)",
    )
    _add_env_source(p)
    p.set_defaults(func=_run_generate)


def _run_generate(args: argparse.Namespace) -> int:
    import functools

    from sb3_prodvi.prior.generate import generate_from_args
    from sb3_prodvi.sandbox import sandbox_check, sandbox_settings_from_args

    # the face hands stage 1 the sandbox's check (prior/ never imports the sandbox)
    check = functools.partial(sandbox_check, settings=sandbox_settings_from_args(args))
    return generate_from_args(args, check=check)


def _add_check(sub: argparse._SubParsersAction) -> None:
    from sb3_prodvi.hyperparams import SANDBOX

    p = sub.add_parser(
        "check",
        formatter_class=_HelpFormatter,
        help="run a prior in the sandbox and print a report",
        description="Run a stored prior on random inputs in the sandbox and print what it does: "
        "failures, throughput, per-dimension outputs and the verdict (exit code 0 if "
        "it passes, 1 if it is rejected).",
    )
    p.add_argument("prior", help="env id (a stored prior) or a prior folder / prior.py path")
    p.add_argument("--k", type=_positive, default=1, help="which prior of that env")
    p.add_argument("--prior-path", default=None, metavar="DIR", help=_PRIOR_PATH_HELP)
    p.add_argument("--n", type=_positive, default=SANDBOX.check_n, help="random inputs")
    p.add_argument("--seed", type=int, default=0, help="seed of the random inputs")
    p.add_argument(
        "--sandbox-timeout",
        type=_positive_float,
        default=SANDBOX.sandbox_timeout_s,
        metavar="SECONDS",
        help="wall clock of one sandbox request (a chunk of inputs); the worker is killed after it",
    )
    p.set_defaults(func=_run_check)


def _run_check(args: argparse.Namespace) -> int:
    from pathlib import Path

    from sb3_prodvi.prior.store import load_prior
    from sb3_prodvi.sandbox import check_from_args

    if args.prior_path is not None and not Path(args.prior).exists():
        args.prior = str(load_prior(args.prior, k=args.k, root=args.prior_path).path)  # an id, looked up there
    return check_from_args(args)


def _add_seal(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "seal",
        formatter_class=_HelpFormatter,
        help="check a hand-written or edited prior.py and seal it",
        description="Seal DIR/prior.py into a prior folder: compute obs/act dims and action bounds "
        "from the env, run the sandbox check (the program must pass), write description.py "
        "(the built one) and analysis.md if missing, then write or update meta.json with "
        "the content hash. Re-run after editing any of the files.",
    )
    p.add_argument("folder", metavar="DIR", help="folder holding prior.py (e.g. the --out of prodvi describe)")
    p.add_argument("--env", default=None, help="environment id (default: the one in DIR/meta.json)")
    p.add_argument("--model", default=None, help="who wrote the program (default: kept, or 'none (hand-written)')")
    p.add_argument("--provenance", default=None, help="how the program was made (default: kept, or 'hand-written')")
    _add_env_source(p)
    p.set_defaults(func=_run_seal)


def _run_seal(args: argparse.Namespace) -> int:
    from sb3_prodvi.prior.seal import seal_from_args
    from sb3_prodvi.sandbox import sandbox_check

    return seal_from_args(args, check=sandbox_check)  # the face passes the sandbox's check


def build_parser() -> argparse.ArgumentParser:
    """The ``prodvi`` argument parser (one subparser per subcommand)."""
    from sb3_prodvi import __version__

    parser = argparse.ArgumentParser(
        prog="prodvi", formatter_class=argparse.RawDescriptionHelpFormatter, description=__doc__.split("\n", 1)[1].strip()
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_train, _add_describe, _add_generate, _add_check, _add_seal):
        add(sub)
    from sb3_prodvi import cli_experiments  # zoo, study, ... (kept apart: cli.py stays one screenful per layer)

    cli_experiments.add_subcommands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``prodvi``; returns the exit code (2 and one line on stderr for a user error)."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help, --version, or argparse's one-line usage error
        return exc.code if isinstance(exc.code, int) else 2
    try:
        _one_env(args)
        _use_env_source(args)
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, ImportError) as exc:
        # user errors get one clear line, not a traceback
        print(f"prodvi {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SweepRunsFailed as exc:  # each failed run named; the others finished
        print(f"prodvi {args.command}: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
