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

from sb3_prodvi.experiments.sweep.errors import SweepRunsFailed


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


def build_parser() -> argparse.ArgumentParser:
    """The ``prodvi`` argument parser (one subparser per subcommand)."""
    from sb3_prodvi import __version__

    parser = argparse.ArgumentParser(
        prog="prodvi", formatter_class=argparse.RawDescriptionHelpFormatter, description=__doc__.split("\n", 1)[1].strip()
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    # one module per layer, so that cli.py stays one screenful: train; the prior stages; zoo, study, report, sweep
    from sb3_prodvi import cli_experiments, cli_priors, cli_train

    for layer in (cli_train, cli_priors, cli_experiments):
        layer.add_subcommands(sub)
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
