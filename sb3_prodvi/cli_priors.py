"""``prodvi`` subcommands of the prior stages: ``describe`` (the env as a Python class), ``generate``
(a prior from an LLM), ``check`` (a prior in the sandbox) and ``seal`` (a hand-written prior).

Argument parsing only, as :mod:`sb3_prodvi.cli`; the face hands stage 1 the sandbox's check where it
needs one (:mod:`sb3_prodvi.prior` never imports the sandbox).
"""

from __future__ import annotations

import argparse
import sys

from sb3_prodvi._cli_args import (  # the shared validators and help formatter
    _PRIOR_PATH_HELP,
    _add_env_source,
    _HelpFormatter,
    _non_negative,
    _positive,
    _positive_float,
    _Renamed,
)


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


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register this module's subcommands on ``prodvi``'s subparsers."""
    for add in (_add_describe, _add_generate, _add_check, _add_seal):
        add(sub)
