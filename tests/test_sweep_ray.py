"""prodvi sweep on a local Ray with tiny runs: finished runs skipped, partial ones resumed, runs started
seed by seed, and the task queue on a cluster (one task more than the slots, joined nodes used)."""

from __future__ import annotations

import json
import os

import pytest
from _sweep_utils import TINY

from sb3_prodvi.experiments.run.train import run_training
from sb3_prodvi.experiments.sweep.driver import plan, run_status, run_sweep, status_table


def test_ray_sweep_runs_skips_done_and_resumes_partial(tmp_path):
    ray = pytest.importorskip("ray")
    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone,backbone+prodvi", seeds="1,2", steps=300, **TINY)
    done, partial = specs[0], specs[1]
    run_training(done.config, progress_bar=False)  # finished before the sweep
    done_mtime = os.path.getmtime(done.out / "result.json")
    from dataclasses import replace

    run_training(replace(partial.config, steps=150), progress_bar=False)
    (partial.out / "result.json").unlink()  # as if killed after its checkpoint at step 150
    assert [run_status(s.out) for s in specs] == ["done", "partial", "pending", "pending"]
    assert "1 done, 0 running, 1 partial (to resume), 2 left of 4 runs" in status_table(specs)
    from sb3_prodvi.experiments.run.log import NUMERIC_PACKAGES, installed_versions, source_revision

    here = {"revision": source_revision(), "versions": installed_versions(NUMERIC_PACKAGES)}  # each worker checks
    try:
        counts = run_sweep(specs, progress=False, expect=here)
    finally:
        ray.shutdown()
    assert counts == {"done": 4, "running": 0, "partial": 0, "pending": 0}
    assert os.path.getmtime(done.out / "result.json") == done_mtime  # skipped
    assert "resuming the run" in partial.out.with_name(partial.out.name + ".log").read_text()
    for s in specs:
        result = json.loads((s.out / "result.json").read_text())
        assert result["steps"] == 300
        lines = (s.out / "evaluations.jsonl").read_text().splitlines()
        assert [json.loads(x)["step"] for x in lines] == [150, 300]
    prodvi_result = json.loads((specs[2].out / "result.json").read_text())
    assert prodvi_result["prior"]["k"] == 1


@pytest.mark.timeout(1200)  # eight Ray tasks one after another: under a loaded machine, more than the default 600 s
def test_runs_start_seed_by_seed_with_their_variants_together(tmp_path):
    """One slot (each run reserves every CPU): the runs start in the sweep's order, seed 1's two
    variants, then seed 2's; given to Ray all at once, the prior runs waited behind every backbone
    run. noaux+prodvi and backbone+prodvi of a seed share one distillation (cache hits after it)."""
    ray = pytest.importorskip("ray")
    specs = plan(
        tmp_path,
        tasks="Hopper-v5",
        algo="td3",
        variants="backbone,noaux+prodvi,backbone+prodvi",
        seeds="2,1",
        steps=150,
        **TINY,
    )
    try:
        counts = run_sweep(specs, progress=False, cpus_per_trial=os.cpu_count())
    finally:
        ray.shutdown()
    assert counts["done"] == 6

    def first_eval(s):
        return json.loads((s.out / "evaluations.jsonl").read_text().splitlines()[0])["wall_time"]

    order = [(s.config.seed, s.variant) for s in sorted(specs, key=first_eval)]
    assert order == [
        (1, "backbone"),
        (1, "noaux+prodvi"),
        (1, "backbone+prodvi"),
        (2, "backbone"),
        (2, "noaux+prodvi"),
        (2, "backbone+prodvi"),
    ]
    for seed in (1, 2):
        hits = [
            json.loads((s.out / "result.json").read_text())["prior"]["cache_hit"]
            for s in specs
            if s.config.seed == seed and s.config.prior_k is not None
        ]
        assert hits == [True, True]  # both runs found the one distillation the sweep made for the seed


class _CountingRay:
    """Real Ray, seen from the driver: records how many tasks are in flight at each wait, and can
    grow the cluster's CPUs by ``joins`` after the first count (as when nodes join) and report a
    first wait that times out (as a cluster's 60 s wait with nothing finished)."""

    def __init__(self, ray, joins: float = 0.0):
        self._ray, self._joins, self.in_flight, self.timeouts, self.counts = ray, joins, [], [], 0

    def __getattr__(self, name):
        return getattr(self._ray, name)

    def cluster_resources(self):
        self.counts += 1
        resources = dict(self._ray.cluster_resources())
        resources["CPU"] = resources.get("CPU", 0) + (self._joins if self.counts > 1 else 0)
        return resources

    def wait(self, refs, num_returns=1, timeout=None):
        self.in_flight.append(len(refs))
        self.timeouts.append(timeout)
        if len(self.timeouts) == 1 and timeout is not None:
            return [], list(refs)  # nothing finished within the timeout
        return self._ray.wait(refs, num_returns=num_returns, timeout=timeout)


@pytest.mark.timeout(1200)  # five Ray tasks one after another: under a loaded machine, near the default 600 s
def test_on_a_cluster_one_task_more_than_the_slots_waits_and_joined_nodes_are_used(tmp_path, monkeypatch):
    """``lookahead`` 1 (``--address``): Ray's queue holds one task more than the slots, so that an
    autoscaler sees the demand; a wait that times out counts the slots again, and more CPUs add a
    slot. Locally (``lookahead`` 0) only a free slot gets a task."""
    ray = pytest.importorskip("ray")
    from sb3_prodvi.experiments.sweep.driver import _run_on_ray

    specs = plan(tmp_path / "local", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2", steps=150, **TINY)
    cluster = plan(tmp_path / "cluster", tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2,3", steps=150, **TINY)
    monkeypatch.setenv("RAY_memory_monitor_refresh_ms", "0")  # its kills are the machine's load, not the sweep's
    ray.init(address="local", num_cpus=1, include_dashboard=False, log_to_driver=False)  # Ray's CPUs: logical
    try:
        local = _CountingRay(ray)
        assert _run_on_ray(local, specs, len(specs), 1.0, 0.0, progress=False) == ([], set())
        grown = _CountingRay(ray, joins=1.0)  # one slot, then a node joins: two
        assert _run_on_ray(grown, cluster, len(cluster), 1.0, 0.0, progress=False, lookahead=1) == ([], set())
    finally:
        ray.shutdown()
    assert max(local.in_flight) == 1 and set(local.timeouts) == {None}
    assert grown.timeouts[0] == 60.0 and grown.in_flight[:2] == [2, 3]  # 1 slot + 1; counted again: 2 slots + 1
    assert all(run_status(s.out) == "done" for s in specs + cluster)
