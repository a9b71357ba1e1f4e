"""Storage URLs (issue 32): units behind a pointer, retries, leases with conditional writes, the probe.

Real parts: moto's S3 server on 127.0.0.1 (conditional writes), fsspec's memory filesystem, and a
filesystem whose writes fail on demand (tests/_storage_utils.py)."""

from __future__ import annotations

import os
import uuid
from dataclasses import replace

import pytest

pytest.importorskip("fsspec")

from sb3_prodvi.experiments.run import storage
from sb3_prodvi.hyperparams import STORAGE
from tests._storage_utils import flaky_filesystem, folder_of, moto_server, new_bucket, s3_env

pytestmark = pytest.mark.usefixtures("quick_retries")  # tests/conftest.py


def test_a_url_is_told_from_a_path_and_joined_without_folding():
    assert storage.is_url("s3://b/p") and storage.is_url("memory://x")
    assert not storage.is_url("/nfs/sweep") and not storage.is_url("runs/a") and not storage.is_url("file:///tmp/x")
    assert storage.join("s3://b/p/", "runs", "x/") == "s3://b/p/runs/x"
    with pytest.raises(storage.StorageError, match="must not carry credentials") as refused:
        storage.Store("s3://AKIAKEY42:Zq9xsecret@bucket/p")
    assert "Zq9xsecret" not in str(refused.value) and "AKIAKEY42" not in str(refused.value)  # it repeats neither
    for bare in ("s3://", "s3:///", "gs://"):  # no bucket: one line, not an IndexError from deep inside
        with pytest.raises(storage.StorageError, match="names a bucket or a path"):
            storage.Store(bare)


def test_a_commit_is_seen_whole_through_its_pointer_and_replaces_the_old_unit(tmp_path):
    store = storage.open_store(f"memory://{uuid.uuid4().hex}/run")
    assert storage.read_commit(store) is None
    a = storage.commit_unit(store, folder_of(tmp_path / "a", **{"x.txt": "one", "sub/y.txt": "two", ".tmp": "no"}), 5)
    pointer = storage.read_commit(store)
    assert pointer["unit"] == a and pointer["step"] == 5 and set(pointer["files"]) == {"x.txt", "sub/y.txt"}
    b = storage.commit_unit(store, folder_of(tmp_path / "b", **{"x.txt": "three"}), 10)
    assert storage.read_commit(store)["unit"] == b
    assert not [k for k in store.keys() if k.startswith(a)]  # the old unit goes once the new pointer is written
    names = storage.download_unit(store, storage.read_commit(store), tmp_path / "got")
    assert names == ["x.txt"] and (tmp_path / "got" / "x.txt").read_text() == "three"


def test_an_upload_cut_short_leaves_the_last_committed_unit_and_is_never_read(tmp_path):
    """The server goes away after the new unit's first file: the pointer still names the old unit,
    whole; the new unit's stray object is deleted by the next commit."""
    flaky = flaky_filesystem()
    store = storage.open_store(f"flaky://{uuid.uuid4().hex}/run")
    old = storage.commit_unit(store, folder_of(tmp_path / "a", **{"a.txt": "old", "b.txt": "old"}), 1)
    uploaded = []
    flaky.FAIL = lambda path: uploaded.append(path) or len(uploaded) > 1  # the first file goes up, then nothing
    try:
        with pytest.raises(storage.StorageError, match=r"after 3 tries .*ConnectionError.*last committed checkpoint"):
            storage.commit_unit(store, folder_of(tmp_path / "b", **{"a.txt": "new", "b.txt": "new"}), 2)
    finally:
        flaky.FAIL = None
    assert storage.read_commit(store)["unit"] == old
    strays = [k for k in store.keys() if k.startswith("units/") and not k.startswith(old)]
    assert strays  # half a unit is there, and no reader follows a pointer to it
    got = tmp_path / "read"
    storage.download_unit(store, storage.read_commit(store), got)
    assert (got / "a.txt").read_text() == (got / "b.txt").read_text() == "old"
    storage.commit_unit(store, folder_of(tmp_path / "c", **{"a.txt": "c"}), 3)
    assert [k.split("/")[1] for k in store.keys() if k.startswith("units/")] == [
        storage.read_commit(store)["unit"].split("/")[1]
    ]


def test_a_pointer_that_cannot_be_written_leaves_the_old_unit_whole(tmp_path):
    """The server goes away at the pointer itself: the old unit must still be there, whole (older units
    are deleted only after the new pointer is written)."""
    flaky = flaky_filesystem()
    store = storage.open_store(f"flaky://{uuid.uuid4().hex}/run")
    storage.commit_unit(store, folder_of(tmp_path / "a", **{"a.txt": "old"}), 1)
    flaky.FAIL = lambda path: path.endswith(storage.COMMIT)
    try:
        with pytest.raises(storage.StorageError):
            storage.commit_unit(store, folder_of(tmp_path / "b", **{"a.txt": "new"}), 2)
    finally:
        flaky.FAIL = None
    pointer = storage.read_commit(store)
    assert pointer["step"] == 1
    storage.download_unit(store, pointer, tmp_path / "read")
    assert (tmp_path / "read" / "a.txt").read_text() == "old"


def test_a_commit_whose_last_check_refuses_keeps_the_old_pointer(tmp_path):
    """``before_pointer`` (the lease's check) raising: the pointer still names the old unit; and a
    RunMirror whose lease another driver took commits nothing over it."""
    from sb3_prodvi.experiments.run.remote import RunMirror

    store = storage.open_store(f"memory://{uuid.uuid4().hex}/run")
    old = storage.commit_unit(store, folder_of(tmp_path / "a", **{"a.txt": "old"}), 1)

    def lost() -> None:
        raise storage.StorageError("another driver took the run over")

    with pytest.raises(storage.StorageError, match="took the run over"):
        storage.commit_unit(store, folder_of(tmp_path / "b", **{"a.txt": "new"}), 2, before_pointer=lost)
    assert storage.read_commit(store)["unit"] == old

    class LostLease:
        def check(self) -> None:
            lost()

    mirror = RunMirror(store.url, lease=LostLease(), probe=False)  # type: ignore[arg-type]
    folder_of(mirror.folder, **{"a.txt": "stalled worker's"})
    with pytest.raises(storage.StorageError, match="took the run over"):
        mirror.commit(3)
    assert storage.read_commit(store)["unit"] == old


def test_a_failing_write_is_retried_with_backoff_and_then_succeeds(tmp_path):
    flaky = flaky_filesystem()
    store = storage.open_store(f"flaky://{uuid.uuid4().hex}/run")
    failures = iter([True, True])  # two failed tries, then the store is back
    flaky.FAIL = lambda path: next(failures, False)
    try:
        storage.commit_unit(store, folder_of(tmp_path, **{"a.txt": "x"}), 1)
    finally:
        flaky.FAIL = None
    assert storage.read_commit(store)["step"] == 1


def test_the_waits_between_tries_double_from_backoff_s_up_to_max_backoff_s(monkeypatch):
    """STORAGE's backoff: jittered in [half, whole] of backoff_s * 2**i, never above max_backoff_s, none
    after the last try."""
    from sb3_prodvi.experiments.run import store as store_module

    settings = replace(STORAGE, attempts=6, backoff_s=1.0, max_backoff_s=5.0)
    monkeypatch.setattr(store_module, "STORAGE", settings)
    waits: list[float] = []
    monkeypatch.setattr(store_module.time, "sleep", waits.append)

    def down() -> None:
        raise ConnectionError("the server is away")

    with pytest.raises(storage.StorageError, match="after 6 tries"):
        store_module._retry("writing x", "s3://b/p", down)
    caps = [1.0, 2.0, 4.0, 5.0, 5.0]  # 8 and 16 capped at max_backoff_s
    assert len(waits) == len(caps)
    for wait, cap in zip(waits, caps, strict=True):
        assert cap / 2 <= wait <= cap, (waits, caps)


def test_a_unit_changed_under_the_reader_is_refused(tmp_path):
    store = storage.open_store(f"memory://{uuid.uuid4().hex}/run")
    unit = storage.commit_unit(store, folder_of(tmp_path, **{"a.txt": "x"}), 1)
    store.put(f"{unit}/a.txt", b"y")
    with pytest.raises(storage.StorageError, match=r"differs from COMMIT\.json"):
        storage.download_unit(store, storage.read_commit(store), tmp_path / "got")


def test_an_unusable_url_gets_one_line_before_any_work(s3, monkeypatch, capsys, tmp_path):
    from sb3_prodvi.cli import main

    s3_env(monkeypatch, s3[1])
    args = ["train", "Pendulum-v1", "--steps", "200", "--hidden-dim", "16"]
    assert main([*args, "--out", "s3://no-such-bucket-prodvi/run"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "s3://no-such-bucket-prodvi/run" in err and "check that the bucket exists" in err
    s3_env(monkeypatch, "http://127.0.0.1:9")  # nothing listens there
    assert main(["sweep", "--out", "s3://bucket/sweep", "--status", "--tasks", "Hopper-v5"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "test write failed" in err and "AWS_ENDPOINT_URL" in err


def test_the_s3_server_stopping_mid_upload_leaves_the_last_unit_whole(tmp_path, monkeypatch):
    """moto's server is stopped after the new unit's first object and started again on the same port
    (its buckets are this process's): the pointer names the old unit, whole, and the next commit goes on."""
    pytest.importorskip("s3fs")
    from tests._storage_utils import free_port

    port = free_port()
    with moto_server(port) as (server, endpoint):
        s3_env(monkeypatch, endpoint)
        store = storage.open_store(f"s3://{new_bucket()}/run")
        old = storage.commit_unit(store, folder_of(tmp_path / "a", **{"a.txt": "old", "b.txt": "old"}), 1)
        put_file, sent = storage.Store.put_file, []

        def stop_after_one(self, local, key):
            if sent:
                server.stop()
            sent.append(key)
            put_file(self, local, key)

        monkeypatch.setattr(storage.Store, "put_file", stop_after_one)
        with pytest.raises(storage.StorageError, match="after 3 tries"):
            storage.commit_unit(store, folder_of(tmp_path / "b", **{"a.txt": "new", "b.txt": "new"}), 2)
        monkeypatch.setattr(storage.Store, "put_file", put_file)
    with moto_server(port):
        assert storage.read_commit(store)["unit"] == old
        storage.download_unit(store, storage.read_commit(store), tmp_path / "read")
        assert (tmp_path / "read" / "b.txt").read_text() == "old"
        storage.commit_unit(store, folder_of(tmp_path / "c", **{"a.txt": "c"}), 3)
        assert storage.read_commit(store)["step"] == 3


def test_a_sweep_shares_its_pretraining_cache_through_storage(tmp_path, monkeypatch):
    from sb3_prodvi.experiments.sweep.storage_runs import shared_pretraining_cache, sweep_root

    monkeypatch.setenv("PRODVI_SCRATCH", str(tmp_path / "scratch"))
    monkeypatch.setenv("PRODVI_CACHE", "/elsewhere")
    url = f"memory://{uuid.uuid4().hex}/sweep"
    assert sweep_root(f"{url}/runs/prodvi_td3/Hopper-v5/backbone+prodvi/seed1") == url
    cache = storage.open_store(f"{url}/pretraining_cache", probe=False)
    cache.put("made-on-another-node.pt", b"entry one")
    with shared_pretraining_cache(url) as local:
        assert os.environ["PRODVI_CACHE"] == str(local)
        assert (local / "made-on-another-node.pt").read_bytes() == b"entry one"  # found before distilling
        (local / "made-here.pt").write_bytes(b"entry two")  # what this worker distils
    assert os.environ["PRODVI_CACHE"] == "/elsewhere"
    assert cache.get("made-here.pt") == b"entry two"


def test_a_run_rerun_from_zero_keeps_its_objects_beside_it_pointer_last(tmp_path):
    from sb3_prodvi.experiments.sweep.storage_runs import _keep_aside

    url = f"memory://{uuid.uuid4().hex}/runs/seed1"
    store = storage.open_store(url)
    unit = storage.commit_unit(store, folder_of(tmp_path, **{"result.json": "{}"}), 200)
    store.put(storage.LEASE, b"{}")  # the worker's own: it stays
    kept = _keep_aside(store, url, 200)
    assert kept == f"{url}.finished-200"
    assert store.keys() == [storage.LEASE]
    aside = storage.open_store(kept, probe=False)
    assert storage.read_commit(aside)["unit"] == unit and f"{unit}/result.json" in aside.keys()
    storage.commit_unit(store, folder_of(tmp_path / "b", **{"result.json": "{}"}), 200)
    assert _keep_aside(store, url, 200) == f"{url}.finished-200-2"  # a free name


def test_a_report_of_an_empty_url_names_it(capsys):
    from sb3_prodvi.cli import main

    url = f"memory://{uuid.uuid4().hex}/sweep"
    assert main(["report", url, "--no-plots"]) == 2
    assert f"no run (a committed COMMIT.json with config.json and evaluations.jsonl) under {url}" in capsys.readouterr().err
