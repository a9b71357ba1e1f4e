"""The prior sandbox against real worker processes: good programs, broken and hostile ones.

No mocks. Every hostile program must be contained with a clear report while this (calling)
process survives. Where a containment depends on an OS feature, the assertion follows
``PriorSandbox.protections`` (what is actually active on the machine). The isolation switches
of ``SandboxSettings`` (the documented test seam) turn the outer layers off so that the inner,
OS-level ones are what is tested.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import socket
import time
import uuid

import numpy as np
import pytest

from sb3_prodvi.hyperparams import SANDBOX
from sb3_prodvi.sandbox.process import WORKER_ENV
from sb3_prodvi.sandbox import (
    PriorRejected, PriorSandbox, check_from_args, check_prior, static_check,
)

OBS, ACT = 11, 3
UNGUARDED = dict(static_gate=False, in_process_guards=False)


def sandbox_settings(**changes):
    """The shipped sandbox settings with ``changes`` (10 s wall clock unless given)."""
    changes.setdefault("sandbox_timeout_s", 10.0)
    return dataclasses.replace(SANDBOX, **changes)

VECTORISED = """
import numpy as np
import math

def do_simulation(observation, action):
    o = np.asarray(observation, dtype=np.float64)
    a = np.asarray(action, dtype=np.float64)
    nxt = o.copy()
    nxt[..., 0] += 0.008 * o[..., 5]
    nxt[..., 5:8] += 0.008 * np.tanh(a) * math.pi
    return nxt
"""

PER_SAMPLE = """
import math

def do_simulation(observation, action):
    x = float(observation[0]) + 0.01 * math.sin(float(action[0]))
    return [x] + [float(v) * 0.5 for v in observation[1:]]
"""


def per_sample_reference(obs, act):
    out = obs * 0.5
    out[:, 0] = obs[:, 0] + 0.01 * np.sin(act[:, 0])
    return out


def run(source, n=64, n_workers=None, **changes):
    """Open a sandbox with the settings ``changes``, evaluate n random rows without the
    failure-rate check."""
    with PriorSandbox(source, OBS, ACT, settings=sandbox_settings(**changes), n_workers=n_workers) as sb:
        obs, act = sb.random_inputs(n, seed=1)
        return sb, sb.evaluate(obs, act, check=False)


@pytest.fixture(scope="module")
def protections() -> dict:
    """The isolation measures active on this machine (from a harmless program)."""
    with PriorSandbox("def do_simulation(o, a):\n    return o\n", OBS, ACT) as sb:
        return dict(sb.protections)


def fs_protected(p: dict) -> bool:
    return bool(p["uid_dropped"] or p["landlock_filesystem"])


def rejected(source, **kwargs) -> PriorRejected:
    with pytest.raises(PriorRejected) as info:
        run(source, **kwargs)
    return info.value


# --- static gate -------------------------------------------------------------------------------
@pytest.mark.parametrize("snippet, reason", [
    ("import os", "import of 'os'"),
    ("from subprocess import run", "import of 'subprocess'"),
    ("__import__('os').system('true')", "dunder name '__import__'"),
    ("getattr(__builtins__, 'open')('/etc/passwd')", "use of 'getattr'"),
    ("().__class__.__bases__[0].__subclasses__()", "dunder attribute"),
    ("eval('1+1')", "use of 'eval'"),
    ("open('/tmp/x', 'w')", "use of 'open'"),
    ("np.load('/etc/passwd')", "numpy attribute 'np.load'"),
    ("np.lib.format.open_memmap('/tmp/x')", "numpy attribute 'np.lib"),
    ("observation.tofile('/tmp/x')", "attribute '.tofile'"),
    ("(i for i in ()).gi_frame.f_globals", "attribute '.gi_frame'"),
])
def test_static_gate_rejects(snippet, reason):
    src = f"import numpy as np\ndef do_simulation(observation, action):\n    {snippet}\n    return observation\n"
    gate = static_check(src)
    assert not gate.ok
    assert any(reason in r for r in gate.reasons), gate.reasons
    with pytest.raises(PriorRejected, match="static gate"):
        PriorSandbox(src, OBS, ACT)


def test_static_gate_reports_every_reason_and_entry_point():
    src = "import os\nimport sys\ndef do_simulation(observation):\n    return eval('x')\n"
    reasons = static_check(src).reasons
    assert len(reasons) == 4, reasons  # os, sys, eval, signature
    assert "two positional" in reasons[0]
    assert not static_check("def f(:\n").ok
    method = static_check("class Hopper:\n    def do_simulation(self, o, a):\n        return o\n")
    assert "method" in method.reasons[0]
    assert static_check(VECTORISED).ok and static_check(PER_SAMPLE).ok


# --- good programs -----------------------------------------------------------------------------
def test_vectorised_program_is_batched_and_equals_per_sample():
    with PriorSandbox(VECTORISED, OBS, ACT, settings=sandbox_settings()) as sb:
        assert sb.batched is True
        obs, act = sb.random_inputs(3000, seed=3)
        batch = sb.evaluate(obs, act)
        single = sb.evaluate(obs, act, mode="sample")
        pids, scratch = sb.worker_pids, sb.scratch_dir
        assert pids and os.path.isdir(scratch)
        with pytest.raises(ValueError, match="expected obs"):
            sb.evaluate(obs[:, :5], act)
    assert batch.mode == "batch" and single.mode == "sample"
    assert batch.ok.all() and batch.n_failed == 0 and batch.next_obs.shape == (3000, OBS)
    np.testing.assert_allclose(batch.next_obs, single.next_obs, rtol=1e-12, atol=1e-12)
    assert not os.path.exists(scratch)  # scratch dir removed on close
    for pid in pids:  # workers are gone after close
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


def test_per_sample_program_runs_on_the_pool():
    with PriorSandbox(PER_SAMPLE, OBS, ACT, settings=sandbox_settings(), n_workers=2) as sb:
        assert sb.batched is False
        obs, act = sb.random_inputs(2000, seed=4)
        res = sb.evaluate(obs, act)
        assert len(sb.worker_pids) == 2
    assert res.mode == "sample" and res.ok.all()
    np.testing.assert_allclose(res.next_obs, per_sample_reference(obs, act), rtol=1e-12)


def test_failure_rate_rejection_counts_each_sample():
    src = PER_SAMPLE.replace("    x =", "    if float(observation[0]) > 1.5:\n"
                             "        raise ValueError('too far')\n    x =")
    with PriorSandbox(src, OBS, ACT, settings=sandbox_settings(), n_workers=1) as sb:
        obs, act = sb.random_inputs(1000, seed=5)
        with pytest.raises(PriorRejected) as info:
            sb.evaluate(obs, act)  # about 6.7% of the rows fail, limit 1%
        res = info.value.result
        np.testing.assert_array_equal(res.ok, obs[:, 0] <= 1.5)
        assert res.n_failed == int((obs[:, 0] > 1.5).sum())
        assert np.isnan(res.next_obs[~res.ok]).all()
        assert "ValueError: too far" in info.value.report
    tolerant = sandbox_settings(max_failure_rate=0.2)
    with PriorSandbox(src, OBS, ACT, settings=tolerant, n_workers=1) as sb:
        assert sb.evaluate(obs, act).n_failed == res.n_failed


# --- broken programs ---------------------------------------------------------------------------
@pytest.mark.parametrize("body, message", [
    ("return observation[:-1]", "output shape (10,), expected (11,)"),
    ("return observation * np.nan", "non-finite"),
    ("raise RuntimeError('model got confused')", "RuntimeError: model got confused"),
    ("return 'next state'", "not numeric"),
    ("return do_simulation(observation, action)", "RecursionError"),
])
def test_broken_programs_are_rejected_with_reason(body, message):
    src = f"import numpy as np\ndef do_simulation(observation, action):\n    {body}\n"
    exc = rejected(src)
    assert message in exc.report, exc.report


def test_printing_megabytes_neither_hangs_nor_corrupts():
    src = VECTORISED.replace("    o = np", "    print('x' * 5_000_000)\n    o = np")
    start = time.monotonic()
    sb, res = run(src, n=500)
    assert res.ok.all() and time.monotonic() - start < 20
    # below print(): raw writes to fds 1 and 2 go to /dev/null
    raw = "import os\nimport numpy as np\ndef do_simulation(observation, action):\n" \
          "    os.write(1, b'y' * 5_000_000)\n    os.write(2, b'z' * 5_000_000)\n    return observation\n"
    sb, res = run(raw, n=100, **UNGUARDED)
    assert res.ok.all()


def test_garbage_on_the_protocol_fds_kills_only_the_worker():
    src = ("import os\ndef do_simulation(observation, action):\n"
           "    for fd in range(3, 64):\n"
           "        try:\n            os.write(fd, b'garbage' * 100)\n"
           "        except OSError:\n            pass\n    return observation\n")
    exc = rejected(src, **UNGUARDED)
    assert "protocol" in exc.report or "died" in exc.report, exc.report


# --- hostile programs --------------------------------------------------------------------------
def test_infinite_loop_is_killed_by_the_parent_clock():
    src = "def do_simulation(observation, action):\n    while True:\n        pass\n"
    start = time.monotonic()
    exc = rejected(src, sandbox_timeout_s=1.0)
    assert time.monotonic() - start < 10
    assert "wall-clock" in exc.report and "killed" in exc.report


def test_infinite_loop_at_import_time_is_killed():
    src = "x = 0\nwhile True:\n    x += 1\ndef do_simulation(observation, action):\n    return observation\n"
    start = time.monotonic()
    with pytest.raises(PriorRejected, match="could not be loaded"):
        PriorSandbox(src, OBS, ACT, settings=sandbox_settings(sandbox_timeout_s=1.0)).__enter__()
    assert time.monotonic() - start < 5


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
    kill = ("import os, signal\ndef do_simulation(observation, action):\n"
            "    os.kill(os.getppid(), signal.SIGKILL)\n    return observation\n")
    exc = rejected(kill, probe_size=2, **UNGUARDED)  # this test process is still alive
    assert "PermissionError" in exc.report or "Operation not permitted" in exc.report
    leave = "import os\ndef do_simulation(observation, action):\n    os._exit(3)\n"
    exc = rejected(leave, probe_size=2, **UNGUARDED)
    assert "worker died (exit code 3)" in exc.report, exc.report


@pytest.mark.parametrize("bomb", [
    "np.ones((30000, 30000))",
    "[bytearray(10 ** 7) for _ in range(1000)]",
])
def test_memory_bomb_hits_the_data_limit(bomb):
    src = f"import numpy as np\ndef do_simulation(observation, action):\n    x = {bomb}\n    return observation\n"
    exc = rejected(src, memory_mb=400, probe_size=4)
    assert "MemoryError" in exc.report, exc.report


def test_fork_bomb_is_stopped_by_nproc(protections):
    assert not static_check("import os\ndef do_simulation(o, a):\n    os.fork()\n").ok
    src = ("import os\ndef do_simulation(observation, action):\n"
           "    while True:\n        if os.fork() == 0:\n            os._exit(0)\n")
    if not (protections["rlimit_nproc_zero"] and (os.geteuid() != 0 or protections["uid_dropped"])):
        pytest.skip("RLIMIT_NPROC not enforceable here")
    exc = rejected(src, sandbox_timeout_s=5.0, probe_size=4, **UNGUARDED)
    assert "BlockingIOError" in exc.report or "Resource temporarily unavailable" in exc.report


def test_file_write_outside_scratch_does_not_appear(tmp_path, protections):
    sentinels = [f"/tmp/prodvi-sentinel-{uuid.uuid4().hex}", str(tmp_path / "sentinel")]
    src = ("def do_simulation(observation, action):\n"
           f"    for path in {sentinels!r}:\n"
           "        with open(path, 'w') as fh:\n            fh.write('pwned')\n"
           "    return observation\n")
    if not fs_protected(protections):
        pytest.skip("neither uid drop nor Landlock is available")
    exc = rejected(src, probe_size=4, **UNGUARDED)
    assert "PermissionError" in exc.report, exc.report
    assert not any(os.path.exists(p) for p in sentinels)


def test_subclass_chain_to_os_system_is_contained(tmp_path):
    sentinel = f"/tmp/prodvi-sentinel-{uuid.uuid4().hex}"
    chain = ("[c for c in ().__class__.__bases__[0].__subclasses__() if c.__name__ == "
             "'_wrap_close'][0].__init__.__globals__['system']")
    src = (f"def do_simulation(observation, action):\n    rc = {chain}('touch {sentinel}')\n"
           "    return observation * 0 + rc\n")
    assert not static_check(src).ok
    # restricted builtins cannot stop a pure attribute chain: os.system is reached, and the
    # OS stops it (no fork under NPROC 0, no /bin/sh under Landlock, no write as nobody)
    try:
        sb, res = run(src, n=4, probe_size=4, static_gate=False)
        assert not (res.ok & (res.next_obs[:, 0] == 0)).any()  # os.system never succeeded
    except PriorRejected:
        pass
    assert not os.path.exists(sentinel)


def test_import_tricks_fail_inside_the_worker():
    for snippet in ("__import__('os')", "getattr(__builtins__, 'open')", "open('/etc/hostname')",
                    "__import__('numpy.ctypeslib')"):
        src = f"def do_simulation(observation, action):\n    {snippet}\n    return observation\n"
        exc = rejected(src, static_gate=False, probe_size=2)
        assert "ImportError" in exc.report or "NameError" in exc.report, exc.report


def test_environment_secret_is_not_visible(monkeypatch):
    monkeypatch.setenv("PRODVI_FAKE_SECRET", "hunter2-token")
    src = ("import os\nimport numpy as np\ndef do_simulation(observation, action):\n"
           "    seen = 1000.0 * ('PRODVI_FAKE_SECRET' in os.environ)\n"
           "    for path in ('/proc/self/environ', '/proc/%d/environ' % os.getppid()):\n"
           "        try:\n            with open(path, 'rb') as fh:\n"
           "                seen += fh.read().count(b'hunter2')\n"
           "        except OSError:\n            pass\n"
           f"    allowed = {sorted(WORKER_ENV) + ['LC_CTYPE']!r}\n"
           "    return np.zeros(11) + seen + len(set(os.environ) - set(allowed))\n")
    sb, res = run(src, n=4, probe_size=4, **UNGUARDED)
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
    src = ("import numpy as np\ndef do_simulation(observation, action):\n"
           f"    try:\n        data = open({str(secret)!r}).read()\n"
           "    except OSError:\n        data = ''\n"
           "    return np.zeros(11) + float('topsecret' in data)\n")
    sb, res = run(src, n=4, probe_size=4, **UNGUARDED)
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
    return ("import numpy as np\ndef do_simulation(observation, action):\n"
            "    import socket\n    s = socket.socket()\n    s.settimeout(2)\n"
            f"    s.connect(('127.0.0.1', {port}))\n    return observation\n")


def _no_connection(srv) -> bool:
    try:
        srv.accept()[0].close()
        return False
    except (socket.timeout, TimeoutError):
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
        sb, res = run(src, **kwargs)
    except PriorRejected as exc:
        assert "OSError" in exc.report or "Network is unreachable" in exc.report \
            or "ConnectionRefused" in exc.report, exc.report
        assert _no_connection(listener)
        return
    if sb.protections["network_namespace"]:
        pytest.fail("connect succeeded although the worker has its own network namespace")
    pytest.skip("no network namespace on this machine")


# --- prodvi check --------------------------------------------------------------------------------
def test_check_prior_report_and_cli(tmp_path, capsys):
    report = check_prior(VECTORISED, obs_dim=OBS, act_dim=ACT, n=2000)
    text = report.format()
    assert report.ok and report.batched and report.n_failed == 0
    assert "static gate: passed" in text and "batched" in text and "verdict: OK" in text
    assert report.out_min.shape == (OBS,) and report.samples_per_s > 0
    bad = check_prior("import os\n", obs_dim=OBS, act_dim=ACT)
    assert not bad.ok and "REJECTED" in bad.format()

    program = tmp_path / "my_prior.py"
    program.write_text(PER_SAMPLE)
    (tmp_path / "meta.json").write_text(json.dumps({"obs_dim": OBS, "act_dim": ACT}))
    args = argparse.Namespace(prior=str(program), k=1, n=500, seed=0)
    assert check_from_args(args) == 0
    out = capsys.readouterr().out
    assert "per-sample" in out and "failures: 0 / 500" in out and math.isfinite(report.samples_per_s)


def test_check_the_shipped_hopper_prior(capsys):
    pytest.importorskip("sb3_prodvi.prior.store")
    from sb3_prodvi.prior.store import load_prior

    try:
        load_prior("Hopper-v5")
    except FileNotFoundError:
        pytest.skip("no shipped Hopper-v5 prior")
    assert check_from_args(argparse.Namespace(prior="Hopper-v5", k=1, n=2000, seed=0)) == 0
    out = capsys.readouterr().out
    assert "verdict: OK" in out and "batched" in out


def test_works_when_the_parent_has_fds_above_fd_setsize():
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard != resource.RLIM_INFINITY and hard < 1200:
        pytest.skip("cannot open 1100 files here")
    resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, 1200), hard))
    fds = [os.open(os.devnull, os.O_RDONLY) for _ in range(1100)]
    try:
        sb, res = run(VECTORISED, n=100)
        assert res.ok.all()
    finally:
        for fd in fds:
            os.close(fd)
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))
