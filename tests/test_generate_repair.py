"""Self-repair of a generated prior (``--repair N``): a rejected program goes back to the LLM in the same
conversation with the check's report, until it passes or the rounds run out (real server, real sandbox)."""

from __future__ import annotations

import dataclasses
import json

import pytest
from _chat_server import (
    ANALYSIS,
    FakeChatServer,
    _api_key,  # noqa: F401 (autouse: PRODVI_TEST_KEY is set for every test here)
    _generate,
    generate_argv,
)

from sb3_prodvi.hyperparams import SANDBOX
from sb3_prodvi.prior.generate import GenerationError
from sb3_prodvi.prior.store import load_prior
from sb3_prodvi.sandbox import sandbox_check

PENDULUM = """import numpy as np

def do_simulation(observation, action):
    cos, sin, omega = observation[..., 0], observation[..., 1], observation[..., 2]
    omega = np.clip(omega + 0.05 * (15.0 * sin + 3.0 * action[..., 0]), -8.0, 8.0)
    theta = np.arctan2(sin, cos) + 0.05 * omega
    return np.stack([np.cos(theta), np.sin(theta), omega], axis=-1)
"""
WRONG_SHAPE = "import numpy as np\n\ndef do_simulation(observation, action):\n    return np.zeros(2)\n"
GATED = "def do_simulation(observation, action):\n    open('/etc/passwd')\n    return observation\n"
NAN = "import numpy as np\n\ndef do_simulation(observation, action):\n    return observation * np.nan\n"


def _fenced(program):
    return f"Here is the program:\n```python\n{program}```\n"


def test_a_rejected_program_is_repaired_in_the_same_conversation(tmp_path):
    broken = _fenced(WRONG_SHAPE)
    script = [(200, ANALYSIS, "stop"), (200, broken, "stop"), (200, _fenced(PENDULUM), "stop")]
    with FakeChatServer(script) as server:
        (prior,) = _generate(server, tmp_path, repair=2)
    assert len(server.requests) == 3
    code_prompt = server.requests[1]["body"]["messages"][0]["content"]
    messages = server.requests[2]["body"]["messages"]
    assert [m["role"] for m in messages] == ["user", "assistant", "user"]
    assert messages[0]["content"] == code_prompt and messages[1]["content"] == broken.strip()
    repair_text = messages[2]["content"]
    assert "repair round 1 of 2" in repair_text and "output shape (2,), expected (3,)" in repair_text
    assert WRONG_SHAPE.strip() in repair_text and "isolation:" not in repair_text
    assert prior.source == PENDULUM and prior.meta["sampling"]["repair_rounds"] == 1
    assert prior.meta["sampling"]["repair"] == 2 and prior.meta["sampling"]["check"].startswith("passed")
    records = load_prior("Pendulum-v1", root=tmp_path).transcript
    assert [r["stage"] for r in records] == ["analysis", "code", "repair-1"]
    assert records[2]["messages"] == messages and records[2]["response"] == _fenced(PENDULUM)


def test_a_program_never_fixed_fails_after_n_rounds_and_keeps_the_attempts(tmp_path):
    script = [
        (200, ANALYSIS, "stop"),
        (200, "I would rather not write code.", "stop"),
        (200, _fenced(GATED), "stop"),
        (200, _fenced(NAN), "stop"),
    ]
    with FakeChatServer(script) as server:
        with pytest.raises(GenerationError, match=r"still rejected after 2 repair round\(s\).*non-finite") as info:
            _generate(server, tmp_path, repair=2)
    assert len(server.requests) == 4 and "transcript kept in" in str(info.value)
    (failed,) = (tmp_path / "Pendulum-v1").iterdir()
    assert failed.name.startswith("failed-1-") and not (failed / "meta.json").exists()
    stages = [json.loads(x)["stage"] for x in (failed / "transcript.jsonl").read_text().splitlines()]
    assert stages == ["analysis", "code", "repair-1", "repair-2"]
    assert "no usable do_simulation" in (failed / "attempt-0.txt").read_text()
    assert not (failed / "attempt-0.py").exists()  # nothing could be extracted from that reply
    assert "open" in (failed / "attempt-1.txt").read_text() and (failed / "attempt-1.py").read_text() == GATED
    assert "non-finite" in (failed / "attempt-2.txt").read_text()
    second_repair = server.requests[3]["body"]["messages"]
    assert len(second_repair) == 5 and "repair round 2 of 2" in second_repair[4]["content"]
    assert "open" in second_repair[4]["content"] and "(no program could be extracted" in second_repair[2]["content"]


def test_a_program_that_passes_first_time_needs_no_repair_round(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_PRIORS", str(tmp_path / "user"))  # no root given: the user priors root
    with FakeChatServer([(200, ANALYSIS, "stop"), (200, _fenced(PENDULUM), "stop")]) as server:
        (prior,) = _generate(server, tmp_path, repair=3, root=None)
    assert len(server.requests) == 2 and prior.path == tmp_path / "user" / "Pendulum-v1" / "1"
    assert prior.meta["sampling"]["repair_rounds"] == 0 and prior.meta["sampling"]["check"].startswith("passed")
    assert [r["stage"] for r in prior.transcript] == ["analysis", "code"]


def test_cli_generate_repair(tmp_path, capsys):
    from sb3_prodvi.cli import main

    script = [(200, ANALYSIS, "stop"), (200, _fenced(NAN), "stop")]
    with FakeChatServer(script) as server:
        rc = main(generate_argv("Pendulum-v1", server, "--out", str(tmp_path), "--llm-timeout", "5", "--repair", "1"))
    out = capsys.readouterr().out
    assert rc == 1 and "still rejected after 1 repair round(s)" in out and len(server.requests) == 3
    assert len(out.strip().splitlines()) == 1


@pytest.mark.timeout(120)  # a hang the clock did not kill: fail in 2 min
def test_a_program_that_hangs_is_timed_out_and_repaired(tmp_path):
    import functools

    hangs = "def do_simulation(observation, action):\n    while True:\n        pass\n"
    script = [(200, ANALYSIS, "stop"), (200, _fenced(hangs), "stop"), (200, _fenced(PENDULUM), "stop")]
    with FakeChatServer(script) as server:
        (prior,) = _generate(
            server,
            tmp_path,
            repair=1,
            check=functools.partial(sandbox_check, settings=dataclasses.replace(SANDBOX, sandbox_timeout_s=1.0)),
        )
    repair_text = server.requests[2]["body"]["messages"][2]["content"]
    assert "no answer within the 1 s wall-clock limit" in repair_text and "while True" in repair_text
    assert prior.meta["sampling"]["repair_rounds"] == 1
