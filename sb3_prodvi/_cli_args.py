"""What every ``prodvi`` subcommand parser shares: the help formatter, the argument validators and
the options several subcommands take (``--prior-path``'s help, the env-source options).

Kept apart from :mod:`sb3_prodvi.cli` so that the subcommand modules (``cli_train``, ``cli_priors``,
``cli_experiments``, ``cli_studies``, ``cli_sweep``) can use them without an import circle.
"""

from __future__ import annotations

import argparse


class _HelpFormatter(argparse.HelpFormatter):
    """Appends ``(default: ...)`` to options that have one."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "%(default)" not in text and action.option_strings and action.default not in (None, False, argparse.SUPPRESS):
            text += " (default: %(default)s)"
        return text


class _Renamed(argparse.Action):
    """A flag that was renamed: one line naming its new name (``--alpha`` is now ``--shrink-alpha``)."""

    def __init__(self, option_strings, dest, new: str, **kwargs):
        super().__init__(option_strings, dest, nargs="?", **kwargs)
        self.new = new

    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(f"{option_string} is now {self.new} (one name, one meaning)")


def _int_at_least(low: int):
    def parse(value: str) -> int:
        try:
            number = int(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {value!r}") from None
        if number < low:
            raise argparse.ArgumentTypeError(f"must be {'positive' if low == 1 else f'>= {low}'}, got {number}")
        return number

    parse.__name__ = "positive integer" if low == 1 else "integer"
    return parse


_positive, _non_negative = _int_at_least(1), _int_at_least(0)


def _float_where(ok, rule: str):
    """A float parser that refuses what ``ok`` rejects (NaN included) with "<rule>, got <value>"."""

    def parse(value: str) -> float:
        try:
            number = float(value)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {value!r}") from None
        if not ok(number):
            raise argparse.ArgumentTypeError(f"{rule}, got {value}")
        return number

    parse.__name__ = "number"
    return parse


_positive_float = _float_where(lambda x: x > 0, "must be positive")
_non_negative_float = _float_where(lambda x: x >= 0, "must be >= 0")
_unit_float = _float_where(lambda x: 0.0 <= x <= 1.0, "must be in [0, 1]")


def _device(value: str) -> str:
    """``auto``, ``cpu``, ``cuda``, ``cuda:N`` or ``mps``, and available on this machine."""
    from sb3_prodvi.experiments.run.validate import device_problem  # the one device check (train, sweep)

    problem = device_problem(value)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return value


def _device_syntax(value: str) -> str:
    """A device name only (a cluster's workers may have devices this machine lacks)."""
    from sb3_prodvi.experiments.run.validate import device_problem

    problem = device_problem(value, here=False)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return value


def _seed(value: str) -> int:
    """An integer seed in [0, 2**32)."""
    from sb3_prodvi.experiments.run.validate import MAX_SEED

    number = _non_negative(value)
    if number > MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be at most {MAX_SEED}, got {number}")
    return number


def _seed_list(value: str) -> str:
    """Comma-separated seeds, each as :func:`_seed` (kept as the text: sweep.json records it)."""
    from sb3_prodvi.experiments.run.validate import parse_seeds

    try:
        parse_seeds(value, flag="")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).lstrip()) from None
    return value


_PRIOR_PATH_HELP = (
    "priors root DIR/<env>/<k>/ to search instead of the user priors root and the shipped priors, "
    "or one prior folder (DIR/meta.json)"
)


def _add_env_source(p: argparse.ArgumentParser) -> None:
    """Options making a user's own Gymnasium env known (applied by :func:`sb3_prodvi.cli.main` before the subcommand)."""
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
