"""A scripted chat-completions server on 127.0.0.1 and a fast ``generate_prior`` against it, for the
prior-generation tests (tests/test_generate*.py, tests/test_cli.py)."""

from __future__ import annotations

import dataclasses
import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from sb3_prodvi.hyperparams import LLM
from sb3_prodvi.prior.generate import generate_prior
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


def generate_argv(env_id: str, server, *extra: str) -> list[str]:
    """``prodvi generate`` of ``env_id`` against ``server`` with the fake model and the test's key, then ``extra``."""
    fake = ["--model", "fake-model", "--base-url", server.base_url, "--api-key-env", "PRODVI_TEST_KEY"]
    return ["generate", env_id, *fake, *extra]
