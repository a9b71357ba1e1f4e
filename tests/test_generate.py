"""Prior generation against a real loopback HTTP server speaking the chat-completions API: the two
stages, retries, timeouts and failures, ``prodvi generate``, and one client policy for the CLI and the API."""

from __future__ import annotations

import dataclasses
import json

import pytest
from _chat_server import (
    ANALYSIS,
    PROGRAM,
    FakeChatServer,
    _api_key,  # noqa: F401 (autouse: PRODVI_TEST_KEY is set for every test here)
    _generate,
    generate_argv,
)

from sb3_prodvi.hyperparams import LLM
from sb3_prodvi.prior.generate import AuthError, GenerationError, generate_prior
from sb3_prodvi.prior.store import load_prior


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
    # a client without the timeout would get the answer after the 3 s hang: no GenerationError
    with FakeChatServer([("hang", 3.0)]) as server:
        with pytest.raises(GenerationError, match="Timeout"):
            _generate(server, tmp_path, llm_timeout_s=0.5, max_retries=1)
        assert len(server.requests) == 2


def test_missing_api_key_is_clear(tmp_path, monkeypatch):
    monkeypatch.delenv("PRODVI_TEST_KEY")
    with pytest.raises(ValueError, match="PRODVI_TEST_KEY is not set"):
        generate_prior("Pendulum-v1", model="m", llm=dataclasses.replace(LLM, api_key_env="PRODVI_TEST_KEY"), root=tmp_path)


def test_cli_generate_end_to_end(tmp_path, capsys):
    from sb3_prodvi.cli import main

    with FakeChatServer([(200, ANALYSIS, "stop"), (200, PROGRAM, "stop")]) as server:
        rc = main(generate_argv("Pendulum-v1", server, "--out", str(tmp_path), "--llm-timeout", "5"))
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
