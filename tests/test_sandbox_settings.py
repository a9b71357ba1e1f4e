"""The sandbox's per-call wall clock is one field, ``SandboxSettings.sandbox_timeout_s``
(hyperparams.py): a prior slower than it is stopped, a longer clock lets the same prior through,
and ``check_prior`` and ``prodvi check`` default to it. Real worker processes, no mocks."""

from __future__ import annotations

import dataclasses
import inspect
import json

from sb3_prodvi.cli import build_parser, main
from sb3_prodvi.hyperparams import SANDBOX
from sb3_prodvi.sandbox import check_prior

OBS, ACT = 3, 1
# about a second of pure Python per call, whatever the batch: slower than a 0.2 s clock
SLOW = ("import numpy as np\n\ndef do_simulation(observation, action):\n"
        "    x = 0.0\n    for i in range(15_000_000):\n        x += 1e-12\n"
        "    return np.asarray(observation, dtype=np.float64) + 0.0 * x\n")
ONE_ROW_PROBE = dataclasses.replace(SANDBOX, probe_size=1)  # two calls decide batched vs per-sample


def test_a_prior_slower_than_the_wall_clock_is_stopped_and_a_longer_clock_lets_it_through():
    short = check_prior(SLOW, obs_dim=OBS, act_dim=ACT, n=1,
                        settings=dataclasses.replace(ONE_ROW_PROBE, sandbox_timeout_s=0.2))
    assert not short.ok and "no answer within the 0.2 s wall-clock" in short.rejection, short.format()
    assert "killed" in short.rejection and short.protections["wall_clock_kill_s"] == 0.2
    long = check_prior(SLOW, obs_dim=OBS, act_dim=ACT, n=1,
                       settings=dataclasses.replace(ONE_ROW_PROBE, sandbox_timeout_s=120.0))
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
