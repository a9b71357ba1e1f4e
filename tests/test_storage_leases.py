"""Leases of runs at a storage URL (:mod:`sb3_prodvi.experiments.run.lease`) on a real S3 server (moto on
127.0.0.1): exclusive, renewed, watched, taken over only when expired, and refused where a store has no
conditional writes."""

from __future__ import annotations

import json
import threading
import time
import uuid
from dataclasses import replace

import pytest

pytest.importorskip("fsspec")

from sb3_prodvi.experiments.run import storage
from sb3_prodvi.hyperparams import STORAGE
from tests._storage_utils import flaky_filesystem, folder_of

pytestmark = pytest.mark.usefixtures("quick_retries")  # tests/conftest.py


def test_leases_on_s3_are_conditional_exclusive_renewed_and_taken_over_only_when_expired(bucket, monkeypatch):
    store = storage.open_store(f"s3://{bucket}/run")
    held = storage.acquire_lease(store)
    assert held is not None and storage.lease_held(store)
    assert storage.acquire_lease(store) is None  # a second driver: left to the holder
    first = json.loads(store.get(storage.LEASE))
    time.sleep(0.01)
    held.renew()
    renewed = json.loads(store.get(storage.LEASE))
    assert renewed["owner"] == first["owner"] and renewed["expiry"] > first["expiry"]
    # the holder stalls past its expiry: another driver takes the run over, conditionally
    store.put(storage.LEASE, json.dumps({**renewed, "expiry": time.time() - 1}).encode())
    held._etag = store.etag(storage.LEASE)  # the stall happened after its last renewal
    taker = storage.acquire_lease(store)
    assert taker is not None and json.loads(store.get(storage.LEASE))["owner"] == taker.owner
    assert not held.lost  # its renewal thread has not run since
    with pytest.raises(storage.StorageError, match="another driver took the run over"):
        held.check()  # before its next pointer: renews with If-Match its old ETag, which fails
    assert held.lost
    held.release()
    assert json.loads(store.get(storage.LEASE))["owner"] == taker.owner  # the loser deletes nothing
    taker.release()
    assert store.get(storage.LEASE) is None


def test_a_sole_holder_keeps_its_lease_while_its_timer_and_its_commits_renew_it(bucket, monkeypatch):
    """The renewal thread and each commit's check both renew: neither may take the other's write for a
    takeover. Nor may a retried renewal whose first write went through (its answer lost)."""
    monkeypatch.setattr("sb3_prodvi.experiments.run.lease.STORAGE", replace(STORAGE, renew_s=0.02, lease_s=30.0))
    store = storage.open_store(f"s3://{bucket}/run", probe=False)
    held = storage.acquire_lease(store)
    assert held is not None
    for _ in range(100):  # commits, while the timer renews every 20 ms
        held.check()
    assert not held.lost
    _die(held)  # no timer from here: the next write is the check's own
    # the holder's own renewal went through but its answer was lost: the ETag moved, the lease is still its own
    store.put(storage.LEASE, json.dumps({"owner": held.owner, "expiry": time.time() + 30}).encode())
    held.check()
    assert not held.lost and json.loads(store.get(storage.LEASE))["owner"] == held.owner
    held.release()
    assert store.get(storage.LEASE) is None


def test_an_s3_server_that_ignores_conditional_writes_gets_no_shared_lease(bucket, monkeypatch):
    """An S3-compatible server that takes If-None-Match and If-Match as plain writes would let two drivers
    both take a run: it is asked once, and then treated as a store without conditional writes."""
    from sb3_prodvi.experiments.run import store as store_module

    monkeypatch.setattr(store_module, "_HONOURS", {})
    assert storage.open_store(f"s3://{bucket}/run", probe=False).conditional  # moto honours them
    assert store_module._HONOURS and not [k for k in storage.open_store(f"s3://{bucket}/run").keys() if "probe" in k]

    def ignoring_if_none_match(self, key: str, data: bytes) -> bool:
        self.put(key, data)
        return True

    monkeypatch.setattr(store_module, "_HONOURS", {})
    monkeypatch.setattr(store_module.Store, "create", ignoring_if_none_match)
    store = storage.open_store(f"s3://{bucket}/other", probe=False)
    assert not store.conditional
    store.put(storage.LEASE, json.dumps({"owner": "the first driver", "expiry": time.time() + 60}).encode())
    with pytest.raises(storage.StorageError, match="no conditional write to share a run safely"):
        storage.acquire_lease(store)


def test_the_conditional_write_answer_is_per_endpoint_not_per_bucket_name(bucket, monkeypatch):
    """One bucket name on two servers: the answer of the first is not the second's, whether the endpoint
    comes from botocore's variable or from fsspec's config."""
    from _storage_utils import moto_server

    from sb3_prodvi.experiments.run import store as store_module

    monkeypatch.setattr(store_module, "_HONOURS", {})
    asked = []
    real = store_module.Store._honours_conditions
    monkeypatch.setattr(store_module.Store, "_honours_conditions", lambda self: asked.append(self.fs) or real(self))
    assert storage.open_store(f"s3://{bucket}/a", probe=False).conditional
    assert storage.open_store(f"s3://{bucket}/b", probe=False).conditional
    assert len(asked) == 1  # once per endpoint and bucket
    with moto_server() as (_, other):
        monkeypatch.setenv("AWS_ENDPOINT_URL", other)  # moto's servers in one process share their buckets
        assert storage.open_store(f"s3://{bucket}/a", probe=False).conditional
        assert len(asked) == 2
        monkeypatch.delenv("AWS_ENDPOINT_URL")
        import fsspec.config  # its config (FSSPEC_S3_ENDPOINT_URL at import, or ~/.config/fsspec)

        monkeypatch.setitem(fsspec.config.conf, "s3", {**fsspec.config.conf.get("s3", {}), "endpoint_url": other})
        store = storage.open_store(f"s3://{bucket}/a", probe=False)
        assert store.fs.endpoint_url == other and store.conditional
        assert len(asked) == 2  # the same endpoint, named another way: not asked again


def test_two_drivers_racing_for_one_lease_get_it_once(bucket):
    store = storage.open_store(f"s3://{bucket}/run", probe=False)
    got, start = [], threading.Barrier(4)

    def race() -> None:
        start.wait()
        got.append(storage.acquire_lease(store))

    threads = [threading.Thread(target=race) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [lease for lease in got if lease is not None]
    assert len(winners) == 1
    winners[0].release()


def test_a_store_without_conditional_writes_refuses_a_second_driver_with_one_line():
    flaky_filesystem()
    store = storage.open_store(f"flaky://{uuid.uuid4().hex}/run")
    assert not store.conditional
    first = storage.acquire_lease(store)
    with pytest.raises(storage.StorageError, match=r"no conditional write .*a second driver is refused") as err:
        storage.acquire_lease(store)
    assert "\n" not in str(err.value)
    first.release()
    storage.acquire_lease(store).release()  # free again


@pytest.fixture
def quick_leases(monkeypatch):
    """Leases of seconds: renewed every 0.2 s, expired 5 s after the last renewal (a loaded machine may
    delay a renewal thread by a second or more: a shorter lease would expire under a live holder)."""
    quick = replace(STORAGE, lease_s=5.0, renew_s=0.2, renew_grace=1.5, takeover_margin_s=0.2)
    monkeypatch.setattr("sb3_prodvi.experiments.run.lease.STORAGE", quick)
    return quick


def _die(lease: storage.Lease) -> None:
    """The holder's node dies: its renewal thread stops and nothing releases its lease."""
    lease._stop.set()
    lease._thread.join()


def test_a_dead_holders_lease_is_taken_over_at_its_expiry_and_its_run_resumed(bucket, quick_leases, tmp_path):
    """Ray's retry of a run whose node died finds the dead worker's lease unexpired: it watches it, sees
    no renewal, waits out its expiry and takes the run over (here a finished one: it returns its result)."""
    from sb3_prodvi.experiments.run.train import TrainConfig
    from sb3_prodvi.experiments.sweep.storage_runs import run_one_in_storage

    url = f"s3://{bucket}/runs/seed1"
    store = storage.open_store(url)
    storage.commit_unit(store, folder_of(tmp_path, **{"result.json": json.dumps({"steps": 200, "final": 1.0})}), 200)
    dead = storage.acquire_lease(store)
    _die(dead)
    expiry = json.loads(store.get(storage.LEASE))["expiry"]
    cfg = TrainConfig(env_id="Hopper-v5", algo="prodvi_td3", steps=200, seed=1, out=url)
    assert run_one_in_storage(cfg, False, "held") == {"steps": 200, "final": 1.0}  # not {"held": True, ...}
    assert time.time() >= expiry  # taken only once expired
    assert store.get(storage.LEASE) is None  # the taker released it at the end
    with pytest.raises(storage.StorageError, match="another driver took the run over"):
        dead.check()  # a holder that only stalled never commits over its successor


def test_a_watched_lease_of_a_dead_holder_goes_to_exactly_one_taker(bucket, quick_leases):
    store = storage.open_store(f"s3://{bucket}/run", probe=False)
    dead = storage.acquire_lease(store)
    _die(dead)
    got, start = [], threading.Barrier(3)

    def take() -> None:
        start.wait()
        got.append(storage.acquire_lease(store, watch=True))

    threads = [threading.Thread(target=take) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [lease for lease in got if lease is not None]
    assert len(winners) == 1 and json.loads(store.get(storage.LEASE))["owner"] == winners[0].owner != dead.owner
    winners[0].release()


def test_a_watched_lease_whose_holder_keeps_renewing_is_left_to_it(bucket, quick_leases):
    """The holder renews on its timer (between checkpoints too): a watcher sees the renewal and leaves
    the run to it, however long the holder keeps it."""
    store = storage.open_store(f"s3://{bucket}/run", probe=False)
    live = storage.acquire_lease(store)
    try:
        seen = store.etag(storage.LEASE)
        assert storage.acquire_lease(store, watch=True) is None
        assert store.etag(storage.LEASE) != seen  # it was renewed meanwhile, by its timer alone
        assert json.loads(store.get(storage.LEASE))["owner"] == live.owner and not live.lost
        time.sleep(quick_leases.lease_s + quick_leases.takeover_margin_s)  # past the first expiry: still live
        assert storage.acquire_lease(store, watch=True) is None and not live.lost
    finally:
        live.release()
    assert store.get(storage.LEASE) is None


def test_lease_periods_that_would_misjudge_a_live_holder_are_refused():
    with pytest.raises(ValueError, match="renew_grace must be >= 1"):
        replace(STORAGE, renew_grace=0.9)
    with pytest.raises(ValueError, match=r"renew_s \* renew_grace \(45.0\) must be below lease_s \(40.0\)"):
        replace(STORAGE, lease_s=40.0)
    replace(STORAGE, lease_s=46.0)  # a watch that ends inside the lease is fine
