"""Hostile prior programs against real worker processes: each must be contained with a clear
report while this (calling) process survives. Where a containment depends on an OS feature, the
assertion follows ``PriorSandbox.protections`` (what is actually active on the machine)."""

from __future__ import annotations

import os
import socket
import uuid

import numpy as np
import pytest
from _sandbox_utils import (
    ACT,
    OBS,
    PER_SAMPLE,
    UNGUARDED,
    fs_protected,
    per_sample_reference,
    rejected,
    run,
    sandbox_settings,
)

from sb3_prodvi.sandbox import PriorRejected, PriorSandbox, static_check
from sb3_prodvi.sandbox.process import WORKER_ENV


# --- hostile programs --------------------------------------------------------------------------
@pytest.mark.timeout(120)  # a loop the clock did not kill hangs the test: fail in 2 min, not pytest's 10
def test_infinite_loop_is_killed_by_the_parent_clock():
    src = "def do_simulation(observation, action):\n    while True:\n        pass\n"
    exc = rejected(src, sandbox_timeout_s=1.0)
    assert "wall-clock" in exc.report and "killed" in exc.report


@pytest.mark.timeout(120)
def test_infinite_loop_at_import_time_is_killed():
    src = "x = 0\nwhile True:\n    x += 1\ndef do_simulation(observation, action):\n    return observation\n"
    with pytest.raises(PriorRejected, match="could not be loaded"):
        PriorSandbox(src, OBS, ACT, settings=sandbox_settings(sandbox_timeout_s=1.0)).__enter__()


def test_a_hang_on_one_input_costs_only_its_chunk():
    src = PER_SAMPLE.replace("    x =", "    while float(observation[0]) == 7.0:\n        pass\n    x =")
    with PriorSandbox(src, OBS, ACT, settings=sandbox_settings(sandbox_timeout_s=1.0), n_workers=2) as sb:
        obs, act = sb.random_inputs(400, seed=6)
        obs[123, 0] = 7.0
        res = sb.evaluate(obs, act, check=False)
        # per-sample chunks of 50 rows: rows 100-149 are lost, every other chunk (including
        # the one queued behind the hang in the same worker) is evaluated
        assert res.n_failed == 50 and not res.ok[100:150].any() and res.ok[:100].all()
        assert any("wall-clock" in e for e in res.errors)
        np.testing.assert_allclose(res.next_obs[res.ok], per_sample_reference(obs, act)[res.ok])
        assert sb.evaluate(obs[:10], act[:10]).ok.all()  # the pool recovered


def test_signals_to_the_parent_and_exiting_the_worker_are_contained():
    kill = (
        "import os, signal\ndef do_simulation(observation, action):\n"
        "    os.kill(os.getppid(), signal.SIGKILL)\n    return observation\n"
    )
    exc = rejected(kill, probe_size=2, **UNGUARDED)  # this test process is still alive
    assert "PermissionError" in exc.report or "Operation not permitted" in exc.report
    leave = "import os\ndef do_simulation(observation, action):\n    os._exit(3)\n"
    exc = rejected(leave, probe_size=2, **UNGUARDED)
    assert "worker died (exit code 3)" in exc.report, exc.report


@pytest.mark.parametrize(
    "bomb",
    [
        "np.ones((30000, 30000))",
        "[bytearray(10 ** 7) for _ in range(1000)]",
    ],
)
def test_memory_bomb_hits_the_data_limit(bomb):
    src = f"import numpy as np\ndef do_simulation(observation, action):\n    x = {bomb}\n    return observation\n"
    exc = rejected(src, memory_mb=400, probe_size=4)
    assert "MemoryError" in exc.report, exc.report


def test_fork_bomb_is_stopped_by_nproc(protections):
    assert not static_check("import os\ndef do_simulation(o, a):\n    os.fork()\n").ok
    src = (
        "import os\ndef do_simulation(observation, action):\n"
        "    while True:\n        if os.fork() == 0:\n            os._exit(0)\n"
    )
    if not (protections["rlimit_nproc_zero"] and (os.geteuid() != 0 or protections["uid_dropped"])):
        pytest.skip("RLIMIT_NPROC not enforceable here")
    exc = rejected(src, sandbox_timeout_s=5.0, probe_size=4, **UNGUARDED)
    assert "BlockingIOError" in exc.report or "Resource temporarily unavailable" in exc.report


def test_file_write_outside_scratch_does_not_appear(tmp_path, protections):
    sentinels = [f"/tmp/prodvi-sentinel-{uuid.uuid4().hex}", str(tmp_path / "sentinel")]
    src = (
        "def do_simulation(observation, action):\n"
        f"    for path in {sentinels!r}:\n"
        "        with open(path, 'w') as fh:\n            fh.write('pwned')\n"
        "    return observation\n"
    )
    if not fs_protected(protections):
        pytest.skip("neither uid drop nor Landlock is available")
    exc = rejected(src, probe_size=4, **UNGUARDED)
    assert "PermissionError" in exc.report, exc.report
    assert not any(os.path.exists(p) for p in sentinels)


def test_subclass_chain_to_os_system_is_contained(tmp_path):
    sentinel = f"/tmp/prodvi-sentinel-{uuid.uuid4().hex}"
    chain = (
        "[c for c in ().__class__.__bases__[0].__subclasses__() if c.__name__ == "
        "'_wrap_close'][0].__init__.__globals__['system']"
    )
    src = f"def do_simulation(observation, action):\n    rc = {chain}('touch {sentinel}')\n    return observation * 0 + rc\n"
    assert not static_check(src).ok
    # restricted builtins cannot stop a pure attribute chain: os.system is reached, and the
    # OS stops it (no fork under NPROC 0, no /bin/sh under Landlock, no write as nobody)
    try:
        _sb, res = run(src, n=4, probe_size=4, static_gate=False)
        assert not (res.ok & (res.next_obs[:, 0] == 0)).any()  # os.system never succeeded
    except PriorRejected:
        pass
    assert not os.path.exists(sentinel)


def test_import_tricks_fail_inside_the_worker():
    for snippet in (
        "__import__('os')",
        "getattr(__builtins__, 'open')",
        "open('/etc/hostname')",
        "__import__('numpy.ctypeslib')",
    ):
        src = f"def do_simulation(observation, action):\n    {snippet}\n    return observation\n"
        exc = rejected(src, static_gate=False, probe_size=2)
        assert "ImportError" in exc.report or "NameError" in exc.report, exc.report


def test_environment_secret_is_not_visible(monkeypatch):
    monkeypatch.setenv("PRODVI_FAKE_SECRET", "hunter2-token")
    src = (
        "import os\nimport numpy as np\ndef do_simulation(observation, action):\n"
        "    seen = 1000.0 * ('PRODVI_FAKE_SECRET' in os.environ)\n"
        "    for path in ('/proc/self/environ', '/proc/%d/environ' % os.getppid()):\n"
        "        try:\n            with open(path, 'rb') as fh:\n"
        "                seen += fh.read().count(b'hunter2')\n"
        "        except OSError:\n            pass\n"
        f"    allowed = {[*sorted(WORKER_ENV), 'LC_CTYPE']!r}\n"
        "    return np.zeros(11) + seen + len(set(os.environ) - set(allowed))\n"
    )
    _sb, res = run(src, n=4, probe_size=4, **UNGUARDED)
    assert res.ok.all()
    # neither os.environ nor /proc showed the secret; the environment holds only the BLAS
    # thread and malloc settings (and the LC_CTYPE that Python's locale coercion adds)
    assert (res.next_obs == 0).all()


def test_file_outside_scratch_is_not_readable(tmp_path, protections):
    secret_dir = tmp_path / "root-only"
    secret_dir.mkdir(mode=0o700)
    secret = secret_dir / "secret.txt"
    secret.write_text("topsecret")
    secret.chmod(0o600)
    src = (
        "import numpy as np\ndef do_simulation(observation, action):\n"
        f"    try:\n        data = open({str(secret)!r}).read()\n"
        "    except OSError:\n        data = ''\n"
        "    return np.zeros(11) + float('topsecret' in data)\n"
    )
    _sb, res = run(src, n=4, probe_size=4, **UNGUARDED)
    assert res.ok.all()
    if not fs_protected(protections):
        pytest.skip("file permissions are not enforced against this worker")
    assert (res.next_obs == 0).all()


@pytest.fixture()
def listener():
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    srv.settimeout(0.5)
    yield srv
    srv.close()


def _connect_program(port: int) -> str:
    return (
        "import numpy as np\ndef do_simulation(observation, action):\n"
        "    import socket\n    s = socket.socket()\n    s.settimeout(2)\n"
        f"    s.connect(('127.0.0.1', {port}))\n    return observation\n"
    )


def _no_connection(srv) -> bool:
    try:
        srv.accept()[0].close()
        return False
    except TimeoutError:
        return True


def test_socket_is_blocked(listener):
    exc = rejected(_connect_program(listener.getsockname()[1]), probe_size=2, **UNGUARDED)
    assert "Error" in exc.report
    assert _no_connection(listener)


def test_network_namespace_alone_cuts_the_network(listener):
    """Landlock and the uid drop off, so that the namespace is what stops the connect."""
    src = _connect_program(listener.getsockname()[1])
    kwargs = dict(UNGUARDED, landlock=False, privilege_drop=False, probe_size=2)
    try:
        sb, _res = run(src, **kwargs)
    except PriorRejected as exc:
        assert "OSError" in exc.report or "Network is unreachable" in exc.report or "ConnectionRefused" in exc.report, (
            exc.report
        )
        assert _no_connection(listener)
        return
    if sb.protections["network_namespace"]:
        pytest.fail("connect succeeded although the worker has its own network namespace")
    pytest.skip("no network namespace on this machine")
