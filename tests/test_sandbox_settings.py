"""The sandbox's limits are fields of ``SandboxSettings`` (hyperparams.py) that reach the worker:
the per-call wall clock ``sandbox_timeout_s`` (a prior slower than it is stopped, a longer clock
lets the same prior through; ``check_prior`` and ``prodvi check`` default to it), each worker's
``memory_mb`` (a prior holding more than it is refused, a larger limit lets the same prior
through) and the probe's ``probe_size`` (the rows of the first whole-batch call a program gets).
Real worker processes, no mocks."""

from __future__ import annotations

import dataclasses
import inspect
import json

import pytest

from sb3_prodvi.cli import build_parser, main
from sb3_prodvi.hyperparams import SANDBOX
from sb3_prodvi.sandbox import PriorSandbox, check_prior

OBS, ACT = 3, 1
# about a second of pure Python per call, whatever the batch: slower than a 0.2 s clock
SLOW = (
    "import numpy as np\n\ndef do_simulation(observation, action):\n"
    "    x = 0.0\n    for i in range(15_000_000):\n        x += 1e-12\n"
    "    return np.asarray(observation, dtype=np.float64) + 0.0 * x\n"
)
ONE_ROW_PROBE = dataclasses.replace(SANDBOX, probe_size=1)  # two calls decide batched vs per-sample


def test_a_prior_slower_than_the_wall_clock_is_stopped_and_a_longer_clock_lets_it_through():
    short = check_prior(
        SLOW, obs_dim=OBS, act_dim=ACT, n=1, settings=dataclasses.replace(ONE_ROW_PROBE, sandbox_timeout_s=0.2)
    )
    assert not short.ok and "no answer within the 0.2 s wall-clock" in short.rejection, short.format()
    assert "killed" in short.rejection and short.protections["wall_clock_kill_s"] == 0.2
    long = check_prior(
        SLOW, obs_dim=OBS, act_dim=ACT, n=1, settings=dataclasses.replace(ONE_ROW_PROBE, sandbox_timeout_s=120.0)
    )
    assert long.ok and long.n_failed == 0, long.format()
    assert long.protections["wall_clock_kill_s"] == 120.0


def test_check_and_its_cli_default_to_the_sandbox_settings(tmp_path, capsys):
    assert inspect.signature(check_prior).parameters["settings"].default is SANDBOX
    args = build_parser().parse_args(["check", "Hopper-v5"])
    assert (args.sandbox_timeout, args.n) == (SANDBOX.sandbox_timeout_s, SANDBOX.check_n)
    generate = build_parser().parse_args(["generate", "Hopper-v5", "--model", "m"])
    assert generate.sandbox_timeout == SANDBOX.sandbox_timeout_s  # the check of --repair

    program = tmp_path / "slow.py"
    program.write_text(SLOW)
    (tmp_path / "meta.json").write_text(json.dumps({"obs_dim": OBS, "act_dim": ACT}))
    assert main(["check", str(program), "--n", "1", "--sandbox-timeout", "0.2"]) == 1
    out = capsys.readouterr().out
    assert "wall clock 0.2s (parent kills)" in out and "no answer within the 0.2 s wall-clock" in out
    assert "verdict: REJECTED" in out


# holds 640 MB (80M float64) while it computes: more than a 400 MB limit, well inside 1024 MB
HOLDS_640_MB = (
    "import numpy as np\n\ndef do_simulation(observation, action):\n"
    "    held = np.ones(80_000_000)\n"
    "    return np.asarray(observation, dtype=np.float64) + 0.0 * held[-1]\n"
)


def test_a_prior_holding_more_than_memory_mb_is_refused_and_a_larger_limit_lets_it_through():
    small = check_prior(
        HOLDS_640_MB, obs_dim=OBS, act_dim=ACT, n=1, settings=dataclasses.replace(ONE_ROW_PROBE, memory_mb=400)
    )
    assert not small.ok and "MemoryError" in small.format(), small.format()
    # not the default (2048): a limit fixed in the worker, whatever the settings, fails one side
    large = check_prior(
        HOLDS_640_MB, obs_dim=OBS, act_dim=ACT, n=1, settings=dataclasses.replace(ONE_ROW_PROBE, memory_mb=1024)
    )
    assert large.ok and large.n_failed == 0, large.format()


# reports, per sample, the most rows any whole-batch call of this worker got (module state lives
# as long as the worker); whole-batch calls answer the identity
REPORTS_BATCH_ROWS = (
    "import numpy as np\n\nSEEN = [0]\n\ndef do_simulation(observation, action):\n"
    "    o = np.array(observation, dtype=np.float64)\n"
    "    if o.ndim == 2:\n"
    "        SEEN[0] = max(SEEN[0], o.shape[0])\n"
    "        return o\n"
    "    o[0] = SEEN[0]\n"
    "    return o\n"
)


@pytest.mark.parametrize("probe_size", [5, 48])  # neither is the default (32)
def test_the_probes_whole_batch_call_gets_probe_size_rows(probe_size):
    settings = dataclasses.replace(SANDBOX, probe_size=probe_size, sandbox_timeout_s=30.0)
    with PriorSandbox(REPORTS_BATCH_ROWS, OBS, ACT, settings=settings, n_workers=1) as sb:
        assert sb.batched is False  # the per-sample answers differ from the batch's
        obs, act = sb.random_inputs(1, seed=3)
        res = sb.evaluate(obs, act, mode="sample", check=False)
    assert res.ok.all() and res.next_obs[0, 0] == probe_size, res.errors


IDENTITY = (
    "import numpy as np\n\ndef do_simulation(observation, action):\n    return np.asarray(observation, dtype=np.float64)\n"
)


def test_the_workers_open_file_limit_and_startup_wait_are_settings_fields():
    """Every limit of the sandbox is a field of SandboxSettings: the open-file limit each worker
    reports (its own getrlimit) is ``max_open_files``, a number other than the default included."""
    default = check_prior(IDENTITY, obs_dim=OBS, act_dim=ACT, n=1, settings=ONE_ROW_PROBE)
    assert default.ok and default.protections["rlimit_nofile"] == SANDBOX.max_open_files == 64
    fewer = check_prior(
        IDENTITY,
        obs_dim=OBS,
        act_dim=ACT,
        n=1,
        settings=dataclasses.replace(ONE_ROW_PROBE, max_open_files=40, startup_timeout_s=120.0),
    )
    assert fewer.ok and fewer.protections["rlimit_nofile"] == 40, fewer.format()
    for bad, message in [
        ({"max_open_files": 3}, "max_open_files must be >= 16"),
        ({"startup_timeout_s": 0}, "startup_timeout_s must be > 0"),
        ({"stop_after_timeouts": 0}, "stop_after_timeouts must be >= 1"),
    ]:
        with pytest.raises(ValueError, match=message):
            dataclasses.replace(SANDBOX, **bad)


def test_the_static_gates_length_limit_is_a_settings_field():
    """``max_source_chars``: a program longer than it is refused before it is parsed, by the check
    and by the sandbox; the same program passes under the default."""
    from sb3_prodvi.sandbox import PriorRejected

    short = dataclasses.replace(ONE_ROW_PROBE, max_source_chars=50)
    assert len(IDENTITY) > 50 and check_prior(IDENTITY, obs_dim=OBS, act_dim=ACT, n=1, settings=ONE_ROW_PROBE).ok
    refused = check_prior(IDENTITY, obs_dim=OBS, act_dim=ACT, n=1, settings=short)
    assert not refused.ok and f"source too long ({len(IDENTITY)} > 50 chars)" in refused.format()
    with pytest.raises(PriorRejected) as info:
        PriorSandbox(IDENTITY, OBS, ACT, settings=short)
    assert f"source too long ({len(IDENTITY)} > 50 chars)" in info.value.report
