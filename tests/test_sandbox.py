"""The prior sandbox against real worker processes: good programs and broken ones (the hostile
ones are in ``test_sandbox_hostile.py``).

No mocks. The isolation switches of ``SandboxSettings`` (the documented test seam) turn the outer
layers off so that the inner, OS-level ones are what is tested.
"""

from __future__ import annotations

import argparse
import json
import math
import os

import numpy as np
import pytest
from _sandbox_utils import (
    ACT,
    OBS,
    PER_SAMPLE,
    UNGUARDED,
    VECTORISED,
    per_sample_reference,
    rejected,
    run,
    sandbox_settings,
)

from sb3_prodvi.sandbox import PriorRejected, PriorSandbox, check_from_args, check_prior, static_check


# --- static gate -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "snippet, reason",
    [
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
    ],
)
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
    src = PER_SAMPLE.replace("    x =", "    if float(observation[0]) > 1.5:\n        raise ValueError('too far')\n    x =")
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
@pytest.mark.parametrize(
    "body, message",
    [
        ("return observation[:-1]", "output shape (10,), expected (11,)"),
        ("return observation * np.nan", "non-finite"),
        ("raise RuntimeError('model got confused')", "RuntimeError: model got confused"),
        ("return 'next state'", "not numeric"),
        ("return do_simulation(observation, action)", "RecursionError"),
    ],
)
def test_broken_programs_are_rejected_with_reason(body, message):
    src = f"import numpy as np\ndef do_simulation(observation, action):\n    {body}\n"
    exc = rejected(src)
    assert message in exc.report, exc.report


def test_printing_megabytes_neither_hangs_nor_corrupts():
    src = VECTORISED.replace("    o = np", "    print('x' * 5_000_000)\n    o = np")
    _sb, res = run(src, n=500)
    assert res.ok.all()  # a worker stuck on its output would hit the sandbox's own request clock and fail here
    # below print(): raw writes to fds 1 and 2 go to /dev/null
    raw = (
        "import os\nimport numpy as np\ndef do_simulation(observation, action):\n"
        "    os.write(1, b'y' * 5_000_000)\n    os.write(2, b'z' * 5_000_000)\n    return observation\n"
    )
    _sb, res = run(raw, n=100, **UNGUARDED)
    assert res.ok.all()


def test_garbage_on_the_protocol_fds_kills_only_the_worker():
    src = (
        "import os\ndef do_simulation(observation, action):\n"
        "    for fd in range(3, 64):\n"
        "        try:\n            os.write(fd, b'garbage' * 100)\n"
        "        except OSError:\n            pass\n    return observation\n"
    )
    exc = rejected(src, **UNGUARDED)
    assert "protocol" in exc.report or "died" in exc.report, exc.report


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
        _sb, res = run(VECTORISED, n=100)
        assert res.ok.all()
    finally:
        for fd in fds:
            os.close(fd)
        resource.setrlimit(resource.RLIMIT_NOFILE, (soft, hard))
