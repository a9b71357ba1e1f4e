"""The ``prodvi`` command line: argument parsing only; every subcommand calls one layer.

Subcommands:
  train     short or full training run of ProDVITD3 / ProDVISAC / DeepTD3 / DeepSAC
  describe  print the Python-class description of an environment
  generate  ask an OpenAI-compatible LLM for a prior and store it under priors/
  check     run a prior in the sandbox and print a report
"""

from __future__ import annotations

import argparse
import sys


def _add_train(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train", help="train an agent and print its final evaluation return")
    p.add_argument("env", help="environment id, e.g. Hopper-v5 or dm_control/dog-run-v0")
    p.add_argument("--algo", default="prodvi_td3", help="prodvi_td3 | prodvi_sac | deep_td3 | deep_sac")
    p.add_argument("--steps", type=int, default=1_000_000, help="environment steps")
    p.add_argument("--seed", type=int, default=42)
    p.add_argument("--learning-starts", type=int, default=None, help="uniform random steps (paper: 25k)")
    p.add_argument("--hidden-dim", type=int, default=None, help="width of every network (paper: 450)")
    p.add_argument("--no-aux", action="store_true", help="the 'w/o Aux' variant")
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--eval-freq", type=int, default=None, help="env steps between evaluations (paper: 5000)")
    p.add_argument("--out", default=None, help="folder for the model, logs and evaluations")
    p.add_argument("--device", default="auto")
    p.add_argument("--prior", type=int, default=None, metavar="K",
                   help="distil the shipped prior #K of the env into the encoder first (ProDVI); default: none")
    p.add_argument("--synthetic", type=int, default=None, metavar="N",
                   help="synthetic transitions for --prior (paper: 7000000)")
    p.add_argument("--alpha", type=float, default=None,
                   help="shrink-and-perturb coefficient for --prior (paper: 0.5)")
    p.set_defaults(func=_run_train)


def _run_train(args: argparse.Namespace) -> int:
    from sb3_prodvi.experiments.train import train_from_args

    return train_from_args(args)


def _add_describe(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("describe", help="print the Python-class description of an environment")
    p.add_argument("env", help="environment id or DMC domain (Hopper-v5, dog, humanoid, ...)")
    p.add_argument("--text", default=None, help="extra description text for a generic Box env")
    p.set_defaults(func=_run_describe)


def _run_describe(args: argparse.Namespace) -> int:
    from sb3_prodvi.prior.describe import describe_env

    sys.stdout.write(describe_env(args.env, extra_text=args.text))
    return 0


def _add_generate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("generate", help="generate a prior with an OpenAI-compatible LLM")
    p.add_argument("env")
    p.add_argument("--base-url", default=None, help="endpoint (default: $OPENAI_BASE_URL or api.openai.com)")
    p.add_argument("--model", required=True)
    p.add_argument("--temperature", type=float, default=1.0)
    p.add_argument("--samples", type=int, default=1, help="independent priors to generate (K)")
    p.add_argument("--api-key-env", default="OPENAI_API_KEY", help="environment variable holding the key")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per request")
    p.add_argument("--max-retries", type=int, default=4)
    p.add_argument("--out", default="priors", help="priors root folder")
    p.add_argument("--text", default=None, help="extra description text (e.g. for a generic Box env)")
    p.add_argument("--description-file", default=None,
                   help="file with your own Python-class description to show the model instead of the built one")
    p.set_defaults(func=_run_generate)


def _run_generate(args: argparse.Namespace) -> int:
    from sb3_prodvi.prior.generate import generate_from_args

    return generate_from_args(args)


def _add_check(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check", help="run a prior in the sandbox and print a report")
    p.add_argument("prior", help="env id (shipped prior) or a prior folder / prior.py path")
    p.add_argument("--k", type=int, default=1, help="which shipped prior of that env")
    p.add_argument("--n", type=int, default=10_000, help="random inputs")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_run_check)


def _run_check(args: argparse.Namespace) -> int:
    from sb3_prodvi.sandbox import check_from_args

    return check_from_args(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="prodvi", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_train, _add_describe, _add_generate, _add_check):
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, ImportError) as exc:
        # user errors get one clear line, not a traceback
        print(f"prodvi {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
