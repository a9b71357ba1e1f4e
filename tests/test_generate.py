"""Prior generation against a real loopback HTTP server speaking the chat-completions API."""

from __future__ import annotations

import dataclasses
import json
import re
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from sb3_prodvi.hyperparams import LLM, SANDBOX
from sb3_prodvi.prior.generate import AuthError, GenerationError, generate_prior
from sb3_prodvi.prior.store import load_prior
from sb3_prodvi.sandbox import sandbox_check

ANALYSIS = """Step 1: Torques from actions
Source variables: action[0], action[1], action[2]
Target variables: observation[8], observation[9], observation[10]
Principle: gear times control gives joint torque
Sub-process: each torque accelerates its hinge."""

PROGRAM = """import numpy as np

def do_simulation(observation, action):
    nxt = np.array(observation, dtype=float, copy=True)
    nxt[..., 8:11] += 0.01 * np.asarray(action)
    nxt[..., 2:5] += 0.008 * nxt[..., 8:11]
    return nxt
"""


class FakeChatServer:
    """Scripted chat-completions server on 127.0.0.1; records every request body.

    ``script`` items: ``(status, text, finish_reason[, reasoning])`` or ``("hang", seconds)``; the last item
    repeats forever.
    """

    def __init__(self, script):
        self.script, self.requests = list(script), []
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep test output quiet
                pass

            def do_POST(self):
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])) or b"{}")
                server.requests.append({"path": self.path, "body": body, "auth": self.headers.get("Authorization")})
                item = server.script[min(len(server.requests), len(server.script)) - 1]
                if item[0] == "hang":
                    time.sleep(item[1])
                    return
                status, text, finish = item[:3]
                message = {"role": "assistant", "content": text}
                if len(item) > 3:  # a separate reasoning field, as vLLM / DeepSeek servers send
                    message["reasoning_content"] = item[3]
                if status == 200:
                    payload = {
                        "id": "x",
                        "object": "chat.completion",
                        "created": 0,
                        "model": "fake-model",
                        "choices": [{"index": 0, "finish_reason": finish, "message": message}],
                        "usage": {"prompt_tokens": 10, "completion_tokens": 5, "total_tokens": 15},
                    }
                else:
                    payload = {"error": {"message": text, "type": "error", "code": status}}
                data = json.dumps(payload).encode()
                self.send_response(status)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture(autouse=True)
def _api_key(monkeypatch):
    monkeypatch.setenv("PRODVI_TEST_KEY", "sk-test")


def _generate(server, tmp_path, *, check=sandbox_check, **client):
    """``generate_prior`` against ``server``: a fast client (``client`` changes its settings)
    and, for ``repair``, the sandbox's check, as ``prodvi generate`` passes it."""
    llm = dataclasses.replace(LLM, api_key_env="PRODVI_TEST_KEY", llm_timeout_s=5.0, max_retries=2, backoff_s=0.01)
    opts = dict(root=tmp_path, samples=1, repair=0)
    opts.update((k, client.pop(k)) for k in list(client) if k in ("root", "samples", "repair"))
    return generate_prior(
        "Pendulum-v1",
        model="fake-model",
        base_url=server.base_url,
        progress=False,
        llm=dataclasses.replace(llm, **client),
        check=check,
        **opts,
    )


def test_happy_path_saves_transcript_and_loads(tmp_path):
    reply = f"Here you go:\n```python\n{PROGRAM}```\nDone."
    with FakeChatServer([(200, ANALYSIS, "stop", "let me think"), (200, reply, "stop")]) as server:
        (_prior,) = _generate(server, tmp_path, samples=1)
    assert len(server.requests) == 2
    assert server.requests[0]["auth"] == "Bearer sk-test"
    first, second = (r["body"]["messages"][0]["content"] for r in server.requests)
    assert "do_simulation" in first and "Step x: <title>" in first
    assert ANALYSIS in second and first in second  # code prompt = analysis prompt + analysis
    loaded = load_prior("Pendulum-v1", k=1, root=tmp_path)
    assert loaded.source == PROGRAM and loaded.analysis.strip() == ANALYSIS
    assert (loaded.obs_dim, loaded.act_dim) == (3, 1)
    assert loaded.meta["model"] == "fake-model" and loaded.meta["sampling"]["temperature"] == 1.0
    records = loaded.transcript
    assert [r["stage"] for r in records] == ["analysis", "code"]
    assert records[1]["response"] == reply and records[1]["finish_reason"] == "stop"
    assert records[0]["messages"][0]["content"] == first and records[0]["usage"]["total_tokens"] == 15
    assert records[0]["reasoning"] == "let me think" and "reasoning" not in records[1]


def test_samples_get_consecutive_numbers(tmp_path):
    with FakeChatServer([(200, ANALYSIS, "stop"), (200, PROGRAM, "stop")]) as server:
        priors = _generate(server, tmp_path, samples=2)
    assert [p.k for p in priors] == [1, 2] and len(server.requests) == 4


def test_length_finish_reason_is_failure_with_transcript(tmp_path):
    with FakeChatServer([(200, ANALYSIS, "stop"), (200, "```python\ndef do_sim", "length")]) as server:
        with pytest.raises(GenerationError, match="finish_reason='length'"):
            _generate(server, tmp_path)
    (failed,) = [p for p in (tmp_path / "Pendulum-v1").iterdir()]
    assert failed.name.startswith("failed-1-") and (failed / "error.txt").is_file()
    lines = (failed / "transcript.jsonl").read_text().splitlines()
    assert [json.loads(x)["finish_reason"] for x in lines] == ["stop", "length"]


def test_429_then_200_is_retried(tmp_path):
    script = [(429, "slow down", None), (200, ANALYSIS, "stop"), (200, PROGRAM, "stop")]
    with FakeChatServer(script) as server:
        _generate(server, tmp_path)
    assert len(server.requests) == 3
    record = load_prior("Pendulum-v1", root=tmp_path).transcript[0]
    assert len(record["errors"]) == 1 and "RateLimitError" in record["errors"][0]


def test_500_forever_fails_after_bounded_retries(tmp_path):
    with FakeChatServer([(500, "boom", None)]) as server:
        with pytest.raises(GenerationError, match="after 4 attempts"):
            _generate(server, tmp_path, max_retries=3)
    assert len(server.requests) == 1 + 3


def test_401_is_not_retried(tmp_path):
    with FakeChatServer([(401, "bad key", None)]) as server:
        with pytest.raises(AuthError, match="refused the API key"):
            _generate(server, tmp_path, max_retries=3)
    assert len(server.requests) == 1


def test_hanging_server_times_out(tmp_path):
    start = time.monotonic()
    with FakeChatServer([("hang", 3.0)]) as server:
        with pytest.raises(GenerationError, match="Timeout"):
            _generate(server, tmp_path, llm_timeout_s=0.5, max_retries=1)
        assert len(server.requests) == 2
    assert time.monotonic() - start < 8.0


def test_missing_api_key_is_clear(tmp_path, monkeypatch):
    monkeypatch.delenv("PRODVI_TEST_KEY")
    with pytest.raises(ValueError, match="PRODVI_TEST_KEY is not set"):
        generate_prior("Pendulum-v1", model="m", llm=dataclasses.replace(LLM, api_key_env="PRODVI_TEST_KEY"), root=tmp_path)


# ----------------------------------------------------------------------------- prompts and CLI


def test_code_prompt_fences_the_analysis_safely():
    from sb3_prodvi.prior import prompts
    from sb3_prodvi.prior.describe import describe

    desc = describe("Pendulum-v1")
    analysis = "Step 1: uses ```python\nx = {1: 2}\n``` inside $dollar"
    text = prompts.code_prompt(desc, analysis)
    assert "\n````\n" + analysis + "\n````\n" in text  # a fence longer than the analysis' own
    assert text.startswith(prompts.analysis_prompt(desc)) and "observation[..., 0]" in text


def test_the_prompts_state_the_clip_and_failure_limit_of_the_settings(monkeypatch):
    """The LLM is told the observation range the check and the distillation use (``NORM.clip_obs``)
    and the failure limit of the check (``SANDBOX.max_failure_rate``): after a change of either the
    prompts say the new number; no template writes one."""
    from sb3_prodvi import hyperparams
    from sb3_prodvi.prior import prompts
    from sb3_prodvi.prior.describe import describe

    desc = describe("Pendulum-v1")
    default = prompts.code_prompt(desc, "Step 1.")
    assert "entries in [-10, 10] and any action" in default
    assert "clipped to [-10, 10]" in prompts.repair_prompt("report", "x = 1", 1, 2)
    monkeypatch.setattr(hyperparams, "NORM", dataclasses.replace(hyperparams.NORM, clip_obs=5.0))
    monkeypatch.setattr(hyperparams, "SANDBOX", dataclasses.replace(hyperparams.SANDBOX, max_failure_rate=0.005))
    code, repair = prompts.code_prompt(desc, "Step 1."), prompts.repair_prompt("report", "x = 1", 1, 2)
    assert "entries in [-5, 5] and any action" in code and "[-10, 10]" not in code
    assert "clipped to [-5, 5]" in repair and "at most 0.5% of the inputs" in repair and "[-10, 10]" not in repair
    assert "[-2.5, 2.5]" in prompts.code_prompt(desc, "Step 1.", obs_clip=2.5)
    for name in prompts.TEMPLATE_NAMES:
        text = (prompts.prompts_dir() / f"{name}.txt").read_text()
        # no range, clip or rate stated as a number: they come from the settings
        stated = re.findall(r"±\s*\d|\d\s*%|\[-?\d+(?:\.\d+)?,\s*-?\d+(?:\.\d+)?\]", text)
        assert stated == [], (name, stated)


def test_cli_generate_end_to_end(tmp_path, capsys):
    from sb3_prodvi.cli import main

    with FakeChatServer([(200, ANALYSIS, "stop"), (200, PROGRAM, "stop")]) as server:
        rc = main(
            [
                "generate",
                "Pendulum-v1",
                "--model",
                "fake-model",
                "--base-url",
                server.base_url,
                "--api-key-env",
                "PRODVI_TEST_KEY",
                "--out",
                str(tmp_path),
                "--llm-timeout",
                "5",
            ]
        )
    assert rc == 0 and "saved" in capsys.readouterr().out
    assert load_prior(tmp_path / "Pendulum-v1" / "1").source == PROGRAM


def test_prior_modules_do_not_import_torch():
    import subprocess
    import sys

    code = (
        "import sys, sb3_prodvi.prior.describe, sb3_prodvi.prior.prompts, sb3_prodvi.prior.generate, "
        "sb3_prodvi.prior.store, sb3_prodvi.prior.extract; sb3_prodvi.prior.describe.describe('Hopper-v5'); "
        "assert 'torch' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, timeout=120)


# ----------------------------------------------------------------------------- self-repair (--repair N)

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
        rc = main(
            [
                "generate",
                "Pendulum-v1",
                "--model",
                "fake-model",
                "--base-url",
                server.base_url,
                "--api-key-env",
                "PRODVI_TEST_KEY",
                "--out",
                str(tmp_path),
                "--llm-timeout",
                "5",
                "--repair",
                "1",
            ]
        )
    out = capsys.readouterr().out
    assert rc == 1 and "still rejected after 1 repair round(s)" in out and len(server.requests) == 3
    assert len(out.strip().splitlines()) == 1


def test_a_program_that_hangs_is_timed_out_and_repaired(tmp_path):
    import functools

    hangs = "def do_simulation(observation, action):\n    while True:\n        pass\n"
    script = [(200, ANALYSIS, "stop"), (200, _fenced(hangs), "stop"), (200, _fenced(PENDULUM), "stop")]
    start = time.monotonic()
    with FakeChatServer(script) as server:
        (prior,) = _generate(
            server,
            tmp_path,
            repair=1,
            check=functools.partial(sandbox_check, settings=dataclasses.replace(SANDBOX, sandbox_timeout_s=1.0)),
        )
    assert time.monotonic() - start < 30.0
    repair_text = server.requests[2]["body"]["messages"][2]["content"]
    assert "no answer within the 1 s wall-clock limit" in repair_text and "while True" in repair_text
    assert prior.meta["sampling"]["repair_rounds"] == 1


# ----------------------------------------------------------------------------- one client policy (newcomer e)


def test_the_cli_and_the_python_api_build_the_same_client_settings(tmp_path, monkeypatch, capsys):
    """``prodvi generate`` and ``generate_prior`` with their defaults use ``LLM``: same timeout,
    retries, backoff, temperature and key variable, as recorded in meta.json and sent."""
    from sb3_prodvi.cli import build_parser, main
    from sb3_prodvi.prior.generate import llm_settings_from_args

    monkeypatch.setenv(LLM.api_key_env, "sk-test")
    assert llm_settings_from_args(build_parser().parse_args(["generate", "Pendulum-v1", "--model", "m"])) == LLM
    script = [(200, ANALYSIS, "stop"), (200, PROGRAM, "stop")]
    with FakeChatServer(script) as server:
        (from_python,) = generate_prior(
            "Pendulum-v1", model="fake-model", base_url=server.base_url, root=tmp_path / "python", progress=False
        )
        assert (
            main(
                [
                    "generate",
                    "Pendulum-v1",
                    "--model",
                    "fake-model",
                    "--base-url",
                    server.base_url,
                    "--out",
                    str(tmp_path / "cli"),
                ]
            )
            == 0
        )
    from_cli = load_prior("Pendulum-v1", root=tmp_path / "cli")
    assert from_cli.meta["sampling"] == from_python.meta["sampling"]
    assert {k: from_cli.meta["sampling"][k] for k in dataclasses.asdict(LLM)} == dataclasses.asdict(LLM)
    assert {r["body"]["temperature"] for r in server.requests} == {LLM.temperature}
    assert {r["auth"] for r in server.requests} == {"Bearer sk-test"}  # both read LLM.api_key_env


def test_the_cli_and_the_python_api_retry_alike(tmp_path, monkeypatch):
    """One retry policy: ``--max-retries 1`` and ``LLM`` with ``max_retries=1`` both send 2 requests."""
    from sb3_prodvi.cli import main

    monkeypatch.setenv("PRODVI_TEST_KEY", "sk-test")
    llm = dataclasses.replace(LLM, max_retries=1, api_key_env="PRODVI_TEST_KEY", backoff_s=0.01)
    with FakeChatServer([(500, "boom", None)]) as server:
        with pytest.raises(GenerationError, match=r"after 2 attempts \(1 \+ max_retries=1\)"):
            generate_prior("Pendulum-v1", model="m", base_url=server.base_url, llm=llm, root=tmp_path / "py", progress=False)
        python_requests = len(server.requests)
        assert (
            main(
                [
                    "generate",
                    "Pendulum-v1",
                    "--model",
                    "m",
                    "--base-url",
                    server.base_url,
                    "--max-retries",
                    "1",
                    "--api-key-env",
                    "PRODVI_TEST_KEY",
                    "--out",
                    str(tmp_path / "cli"),
                ]
            )
            == 1
        )
    assert python_requests == 2 and len(server.requests) - python_requests == 2
    assert main(["generate", "Pendulum-v1", "--model", "m", "--timeout", "5"]) == 2  # renamed: --llm-timeout


@pytest.mark.parametrize(
    "old, new",
    [("timeout", "llm_timeout_s"), ("max_retries", "max_retries"), ("backoff", "backoff_s"), ("temperature", "temperature")],
)
def test_the_keywords_that_became_llm_settings_are_named_in_the_error(old, new):
    with pytest.raises(TypeError, match=rf"generate_prior: '{old}' is now llm=dataclasses.replace\(LLM, {new}=\.\.\.\)"):
        generate_prior("Hopper-v5", model="m", **{old: 1})
