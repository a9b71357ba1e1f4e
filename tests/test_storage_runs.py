"""Runs and sweeps whose --out is a storage URL (issue 32): trained in scratch, committed as units, resumed
exactly through storage, leased against a second driver, reported from storage as from a local folder.

Real parts: moto's S3 server on 127.0.0.1 (given the standard way: AWS_ENDPOINT_URL and AWS_* credentials
in the environment), Ray local, real Hopper runs, and a filesystem whose writes fail on demand."""

from __future__ import annotations

import json
import uuid
from dataclasses import replace

import numpy as np
import pytest
import torch as th

pytest.importorskip("fsspec")

from sb3_prodvi.experiments.run import storage
from sb3_prodvi.experiments.run.train import TrainConfig, run_training
from sb3_prodvi.hyperparams import STORAGE
from tests._storage_utils import ACCESS_KEY, SECRET_KEY, flaky_filesystem, moto_server, new_bucket, s3_env

TINY = {
    "learning_starts": 100,
    "hidden_dim": 16,
    "eval_freq": 100,
    "eval_episodes": 1,
    "algo_kwargs": {"buffer_size": 1000, "batch_size": 32},
}


@pytest.fixture(autouse=True)
def scratch(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_SCRATCH", str(tmp_path / "scratch"))
    quick = replace(STORAGE, attempts=2, backoff_s=0.01, max_backoff_s=0.02)
    monkeypatch.setattr("sb3_prodvi.experiments.run.store.STORAGE", quick)  # the retries are the store's
    return tmp_path / "scratch"


@pytest.fixture(scope="module")
def s3():
    pytest.importorskip("s3fs")
    with moto_server() as (_server, endpoint):
        yield endpoint


def _cfg(out, steps):
    return TrainConfig(env_id="Hopper-v5", algo="prodvi_td3", steps=steps, seed=7, out=str(out), **TINY)


def _params(path):
    from sb3_prodvi import ProDVITD3

    return ProDVITD3.load(path, device="cpu").policy.state_dict()


def _committed(url, tmp_path, name):
    store = storage.open_store(url, probe=False)
    got = tmp_path / name
    storage.download_unit(store, storage.read_commit(store), got)
    return storage.read_commit(store), got


def test_a_run_in_storage_keeps_its_last_unit_when_an_upload_fails_and_resumes_exactly(tmp_path, scratch):
    """The store goes away during the commit of step 200: the run stops with one line, the pointer
    names the whole unit of step 100, and a resume from it (fresh scratch, as on another node) ends
    as the uninterrupted local run."""
    flaky = flaky_filesystem()
    full = tmp_path / "full"
    run_training(_cfg(full, 300), progress_bar=False)
    url = f"flaky://{uuid.uuid4().hex}/run"
    flaky.FAIL = lambda path: "/units/000000200-" in path
    try:
        with pytest.raises(storage.StorageError, match="after 2 tries"):
            run_training(_cfg(url, 300), progress_bar=False)
    finally:
        flaky.FAIL = None
    pointer, unit = _committed(url, tmp_path, "at100")
    assert pointer["step"] == 100 and pointer["checkpoint"].startswith("checkpoints/step-000000100-")
    assert [json.loads(x)["step"] for x in (unit / "evaluations.jsonl").read_text().splitlines()] == [100]
    assert not (unit / "result.json").exists()
    with pytest.raises(ValueError, match="holds a committed run"):
        run_training(_cfg(url, 300), progress_bar=False)  # without --resume: refused, nothing changed

    result = run_training(_cfg(url, 300), progress_bar=False, resume=True)
    pointer, unit = _committed(url, tmp_path, "at300")
    assert pointer["step"] == 300 and result["resumed_from"] == 100
    evals = [[json.loads(x) for x in (d / "evaluations.jsonl").read_text().splitlines()] for d in (full, unit)]
    assert [e["step"] for e in evals[1]] == [100, 200, 300]
    for a, b in zip(*evals, strict=True):
        np.testing.assert_allclose(a["returns"], b["returns"], rtol=1e-6)
    pa, pb = _params(full / "model.zip"), _params(unit / pointer["checkpoint"] / "model.zip")
    for k in pa:
        th.testing.assert_close(pa[k], pb[k], rtol=1e-5, atol=1e-6, msg=k)
    assert json.loads((unit / "result.json").read_text())["final_return"] == pytest.approx(
        json.loads((full / "result.json").read_text())["final_return"], rel=1e-6
    )
    assert not any(scratch.iterdir())  # committed: the scratch folder is gone


def test_train_and_resume_on_s3_write_no_credential_anywhere(s3, tmp_path, monkeypatch, scratch, capsys):
    s3_env(monkeypatch, s3)
    url = f"s3://{new_bucket()}/runs/hopper"
    run_training(_cfg(url, 200), progress_bar=False)
    run_training(_cfg(url, 300), progress_bar=False, resume=True)
    store = storage.open_store(url.rsplit("/runs/", 1)[0], probe=False)
    keys = store.keys()
    assert "runs/hopper/COMMIT.json" in keys and not [k for k in keys if ".prodvi-probe" in k]
    pointer = json.loads(store.get("runs/hopper/COMMIT.json"))
    assert pointer["step"] == 300 and all(
        k.startswith(f"runs/hopper/{pointer['unit']}/") or k.endswith("COMMIT.json") for k in keys
    )  # the older units are gone
    assert json.loads(store.get(f"runs/hopper/{pointer['unit']}/config.json"))["out"] == url
    for key in keys:  # every object written, the binary ones included
        data = store.get(key) or b""
        assert ACCESS_KEY.encode() not in data and SECRET_KEY.encode() not in data, key

    from sb3_prodvi.cli import main

    capsys.readouterr()
    assert main(["train", "Hopper-v5", "--steps", "300", "--out", url]) == 2  # prodvi train: one line each
    assert f"--out {url} holds a committed run (step 300); pass --resume" in capsys.readouterr().err
    assert main(["train", "Hopper-v5", "--steps", "300", "--resume", "--out", url + "-none"]) == 2
    assert f"--resume: {url}-none holds no resumable run (no COMMIT.json)" in capsys.readouterr().err


def test_a_run_whose_lease_another_driver_holds_is_left_to_it(s3, tmp_path, monkeypatch):
    from sb3_prodvi.experiments.sweep.driver import HELD_ELSEWHERE, plan, run_one, status_table

    s3_env(monkeypatch, s3)
    url = f"s3://{new_bucket()}/sweep"
    specs = plan(
        url,
        tasks="Hopper-v5",
        algo="td3",
        variants="backbone",
        seeds="1",
        steps=200,
        **{k: v for k, v in TINY.items() if k != "algo_kwargs"},
    )
    run_url = specs[0].url
    assert run_url == f"{url}/runs/prodvi_td3/Hopper-v5/backbone/seed1"
    # leases of seconds: the worker watches the held lease for 1.5 renewals and sees the holder renew it
    quick = replace(STORAGE, lease_s=6.0, renew_s=0.3, takeover_margin_s=0.2)  # 6 s: a loaded machine delays renewals
    monkeypatch.setattr("sb3_prodvi.experiments.run.lease.STORAGE", quick)
    lease = storage.acquire_lease(storage.open_store(run_url))  # the other driver's worker
    try:
        from dataclasses import asdict

        assert run_one(asdict(specs[0].config), 1) == {HELD_ELSEWHERE: True, "out": run_url}
        assert "0 done, 1 running, 0 partial (to resume), 0 left of 1 runs" in status_table(specs)
    finally:
        lease.release()
    assert "0 done, 0 running, 0 partial (to resume), 1 left of 1 runs" in status_table(specs)
    assert storage.open_store(run_url, probe=False).keys() == []  # nothing trained, nothing written


def test_a_sweep_on_s3_reports_as_the_same_sweep_run_locally(s3, tmp_path, monkeypatch, capsys):
    ray = pytest.importorskip("ray")
    from sb3_prodvi.cli import main
    from sb3_prodvi.experiments.sweep.driver import plan, run_sweep

    s3_env(monkeypatch, s3)  # before Ray starts: its workers inherit the environment
    url = f"s3://{new_bucket()}/sweep"
    settings = {"tasks": "Hopper-v5", "algo": "td3", "variants": "backbone", "seeds": "1", "steps": 200}
    local, remote = (plan(out, **settings, **TINY) for out in (tmp_path / "local", url))
    for spec in local:
        run_training(spec.config, progress_bar=False)
    try:
        assert run_sweep(remote, progress=False) == {"done": 1, "running": 0, "partial": 0, "pending": 0}
    finally:
        ray.shutdown()
    run_store = storage.open_store(remote[0].url, probe=False)
    pointer = storage.read_commit(run_store)
    log = run_store.get(f"{pointer['unit']}/train.log").decode()
    assert "eval at step 200" in log and "committing the finished run" in log
    assert storage.read_lease(run_store) is None  # released

    capsys.readouterr()
    flags = [
        *[f"--{k}={v}" for k, v in settings.items()],
        "--learning-starts",
        "100",
        "--hidden-dim",
        "16",
        "--eval-freq",
        "100",
        "--eval-episodes",
        "1",
    ]
    assert main(["sweep", "--out", url, *flags, "--allow-mixed-revisions"]) == 0  # all done: no Ray, sweep.json
    assert "1 done, 0 running, 0 partial (to resume), 0 left of 1 runs" in capsys.readouterr().out
    record = storage.open_store(url, probe=False).get("sweep.json")
    assert json.loads(record)["tasks"] == "Hopper-v5" and ACCESS_KEY.encode() not in record
    assert main(["sweep", "--out", url, "--status"]) == 0  # the settings read back from storage
    assert "1 done, 0 running, 0 partial (to resume), 0 left of 1 runs" in capsys.readouterr().out
    assert main(["report", url, "--no-plots", "--reps", "50"]) == 0
    assert main(["report", str(tmp_path / "local"), "--no-plots", "--reps", "50"]) == 0
    reports = [
        json.loads(storage.open_store(url, probe=False).get("report/report.json")),
        json.loads((tmp_path / "local" / "report" / "report.json").read_text()),
    ]
    assert reports[0].pop("source") == url
    reports[1].pop("source")
    for report in reports:  # the git revision: other commits may land between the two runs of a shared checkout
        report.pop("revisions")
        for run in report["runs"]:
            assert run.pop("revisions")
    assert reports[0] == reports[1]
    assert f"under `{url}`" in (storage.open_store(url, probe=False).get("report/report.md") or b"").decode()
