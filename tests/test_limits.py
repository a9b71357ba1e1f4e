"""Every limit lives in ``sb3_prodvi/hyperparams.py`` (issue 34): no other module of the package
assigns a number to an UPPER_CASE module-level name, except the few true constants listed
below, each with the reason it is not a setting. Registry and paper-results data are tables, not
limits. The scan reads the source (ast); nothing is imported."""

from __future__ import annotations

import ast
from pathlib import Path

import sb3_prodvi

PACKAGE = Path(sb3_prodvi.__file__).resolve().parent
DATA_MODULES = {"hyperparams.py", "registry.py", "paper_results.py"}  # settings / data tables
NOT_LIMITS = {
    ("experiments/run/validate.py", "MAX_SEED"): "numpy's seed range (2**32 - 1), a fact of numpy",
    ("sandbox/process.py", "SLOTS"): "the worker protocol's double buffering: one slot filled while the other computes",
    ("prior/_mj_format.py", "DECIMALS"): "digits of the MJCF text the prompts show, a format",
    ("deep/policies.py", "ACTOR_HIDDEN_LAYERS"): "the Deep-TD3 architecture (paper), fixes the state dict",
    ("deep/policies.py", "VALUE_HIDDEN_LAYERS"): "the Deep-TD3 architecture (paper), fixes the state dict",
    ("distill/synthetic.py", "STD_FLOOR"): "a numerical floor: a smaller std is a constant dimension",
    ("experiments/studies/probe_data.py", "_STD_FLOOR"): "a numerical floor against division by zero",
    ("experiments/studies/accuracy.py", "_MAPE_FLOOR"): "a numerical floor of the MAPE's denominator",
    ("experiments/studies/accuracy.py", "_FIT_SEED_OFFSET"): "an offset that keeps fit seeds away from eval seeds",
    ("distill/pretrain.py", "_POWER_ITERATIONS"): "the spectral-norm estimate's refresh, part of the method",
    ("distill/cache.py", "CACHE_FORMAT"): "a file-format version number",
    ("distill/cache.py", "_FORMAT2_MAX_BLOCK_ROWS"): "a fact of the format-2 cache entries already written, not a setting",
    ("experiments/report/build.py", "_CURVE_POINTS"): "the report's plot resolution, presentation",
    ("experiments/sweep/cluster.py", "_DEFAULT_GCS_PORT"): "Ray's default GCS port, a fact of Ray",
    ("experiments/sweep/cluster.py", "_DEFAULT_CLIENT_PORT"): "Ray Client's default port, a fact of Ray",
}


def _is_number(node: ast.expr) -> bool:
    """A literal number or arithmetic of literal numbers (``16 << 20``, ``2**32 - 1``, ``-1``)."""
    if isinstance(node, ast.Constant):
        return isinstance(node.value, (int, float)) and not isinstance(node.value, bool)
    if isinstance(node, ast.UnaryOp):
        return _is_number(node.operand)
    if isinstance(node, ast.BinOp):
        return _is_number(node.left) and _is_number(node.right)
    return False


def numeric_constants(source: str) -> list[tuple[str, int]]:
    """(name, line) of each module-level ``UPPER_CASE = <number>`` (plain or annotated) in ``source``."""
    found = []
    for stmt in ast.parse(source).body:
        if isinstance(stmt, ast.Assign):
            targets, value = stmt.targets, stmt.value
        elif isinstance(stmt, ast.AnnAssign) and stmt.value is not None:
            targets, value = [stmt.target], stmt.value
        else:
            continue
        for target in targets:
            if isinstance(target, ast.Name) and target.id.isupper() and _is_number(value):
                found.append((target.id, stmt.lineno))
    return found


def test_the_scan_finds_numeric_constants_and_nothing_else():
    source = (
        "A = 1\nB: int = 16 << 20\n_C = 2**32 - 1\nD = -0.5\nlower = 3\nE = (1, 2)\nF = 'x'\nG = True\ndef f():\n    H = 4\n"
    )
    assert numeric_constants(source) == [("A", 1), ("B", 2), ("_C", 3), ("D", 4)]


def test_no_module_outside_hyperparams_holds_a_numeric_limit():
    offenders, allowed_seen = [], set()
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel in DATA_MODULES:
            continue
        for name, line in numeric_constants(path.read_text(encoding="utf-8")):
            if (rel, name) in NOT_LIMITS:
                allowed_seen.add((rel, name))
            else:
                offenders.append(f"{rel}:{line} {name}")
    assert not offenders, (
        "module-level numeric constants outside hyperparams.py (make each a field of a "
        "settings dataclass there, or add it to NOT_LIMITS with a reason): " + ", ".join(offenders)
    )
    stale = set(NOT_LIMITS) - allowed_seen
    assert not stale, f"NOT_LIMITS names constants that are gone: {sorted(stale)}"


# --- the moved sandbox limits reach the worker (real worker processes) --------------------------
# fails on every row with a positive first entry: the probe's random rows half pass, ours all fail
RAISES = (
    "import numpy as np\n\ndef do_simulation(observation, action):\n"
    "    if np.any(np.asarray(observation)[..., 0] > 0):\n        raise ValueError('no')\n"
    "    return np.asarray(observation, dtype=np.float64)\n"
)
IDENTITY = (
    "import numpy as np\n\ndef do_simulation(observation, action):\n    return np.asarray(observation, dtype=np.float64)\n"
)


def _errors_of(source: str, settings) -> list[str]:
    import numpy as np

    from sb3_prodvi.sandbox import PriorSandbox

    with PriorSandbox(source, obs_dim=2, act_dim=1, settings=settings, n_workers=1) as sandbox:
        obs, act = np.ones((12, 2)), np.zeros((12, 1))
        return sandbox.evaluate(obs, act, mode="sample", check=False).errors


def test_the_worker_reports_at_most_max_request_errors_and_a_batch_keeps_max_kept_errors():
    import dataclasses

    from sb3_prodvi.hyperparams import SANDBOX

    assert len(_errors_of(RAISES, SANDBOX)) == SANDBOX.max_request_errors == 5  # 12 rows fail, one chunk
    assert len(_errors_of(RAISES, dataclasses.replace(SANDBOX, max_request_errors=2))) == 2
    assert len(_errors_of(RAISES, dataclasses.replace(SANDBOX, max_request_errors=9, max_kept_errors=3))) == 3


def test_a_message_above_max_message_bytes_is_refused_by_the_worker():
    import dataclasses

    import pytest

    from sb3_prodvi.hyperparams import SANDBOX
    from sb3_prodvi.sandbox import PriorRejected

    padded = IDENTITY + "#" + "x" * 100_000 + "\n"  # the init message carries the source
    assert _errors_of(padded, SANDBOX) == []
    with pytest.raises(PriorRejected, match="could not be loaded"):
        _errors_of(padded, dataclasses.replace(SANDBOX, max_message_bytes=1 << 16))


def test_every_confidence_interval_takes_its_coverage_from_the_protocol():
    """A CI's coverage is one setting (``PROTOCOL.confidence``): no function defaults ``confidence`` to a
    literal, and the report records the setting it used."""
    literal = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                args = [*node.args.posonlyargs, *node.args.args]
                pairs = [*zip(args[len(args) - len(node.args.defaults) :], node.args.defaults, strict=True)]
                pairs += [(a, d) for a, d in zip(node.args.kwonlyargs, node.args.kw_defaults, strict=True) if d is not None]
                literal += [
                    f"{path.relative_to(PACKAGE)}:{node.lineno} {node.name}"
                    for a, d in pairs
                    if a.arg == "confidence" and _is_number(d)
                ]
    assert not literal, literal
    import inspect

    from sb3_prodvi.experiments.report import aggregate, paired
    from sb3_prodvi.hyperparams import PROTOCOL

    for func in (aggregate.interval_estimates, paired.mean_estimate, paired.improvement_probability):
        assert inspect.signature(func).parameters["confidence"].default == PROTOCOL.confidence, func
