"""What a sweep driver does with its tasks' answers, without Ray: the order it writes a run's returned
logs in, a write that fails on the driver's disk, a run counted done only where the driver sees it,
and a rerun from zero that keeps the old run beside it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sb3_prodvi.experiments.run.train import run_training
from sb3_prodvi.experiments.sweep import driver, shipped
from sb3_prodvi.experiments.sweep.driver import plan
from sb3_prodvi.experiments.sweep.schedule import RaySchedule

TINY = dict(learning_starts=100, hidden_dim=16, eval_freq=100, eval_episodes=1)


def _files(name: str = "seed1", steps: int = 300) -> dict[str, bytes]:
    return {
        f"{name}/evaluations.jsonl": b'{"step": 100}\n',
        f"{name}/run.json": b"{}",
        f"{name}/result.json": json.dumps({"steps": steps}).encode(),
        f"{name}.log": b"log\n",
    }


def test_returned_logs_are_written_result_last_so_a_failed_write_leaves_no_result(tmp_path, monkeypatch):
    run_out = tmp_path / "runs" / "seed1"
    written: list[str] = []
    real = shipped._write_bytes

    def failing_on_the_second(path: Path, data: bytes) -> None:
        if len(written) == 1:
            raise OSError(28, "No space left on device")
        written.append(path.name)
        real(path, data)

    monkeypatch.setattr(shipped, "_write_bytes", failing_on_the_second)
    with pytest.raises(OSError, match="No space"):
        shipped.write_shipped(run_out, _files())
    assert not (run_out / "result.json").exists()  # never counted done half-written
    monkeypatch.setattr(shipped, "_write_bytes", lambda p, d: (written.append(p.name), real(p, d)))
    written.clear()
    shipped.write_shipped(run_out, _files())
    assert written[-1] == "result.json" and len(written) == 4
    with pytest.raises(ValueError, match="outside"):
        shipped.write_shipped(run_out, {"../../escape.json": b"{}"})
    assert not (tmp_path.parent / "escape.json").exists()


class _Spec:
    def __init__(self, out: Path) -> None:
        self.out = out


def test_a_write_that_fails_on_the_drivers_disk_fails_that_run_named_and_the_sweep_goes_on(tmp_path):
    """The answer comes back, but the driver cannot write it: one failed run, named; no traceback."""
    specs = [_Spec(tmp_path / "a"), _Spec(tmp_path / "b")]

    def keep(spec: _Spec, result: dict) -> None:
        if spec.out.name == "a":
            raise OSError(28, "No space left on device")

    schedule = RaySchedule([], None, None, keep_finished=keep)
    schedule.pending = {"ref-a": ("train", specs[0]), "ref-b": ("train", specs[1])}
    for ref in ("ref-a", "ref-b"):
        schedule.take(ref, lambda r: {"result": {}, "files": {}})
    assert len(schedule.failed) == 1 and str(specs[0].out) in schedule.failed[0] and "No space" in schedule.failed[0]
    assert schedule.finished == [specs[1]]


def test_a_run_finished_on_a_node_counts_done_only_where_the_driver_sees_its_result(tmp_path):
    (spec,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    (missing,) = driver._missing_here([spec])
    assert str(spec.out) in missing and "is not in this driver's --out" in missing
    run_training(spec.config, progress_bar=False)
    assert driver._missing_here([spec]) == []


def test_a_run_rerun_from_zero_on_a_node_keeps_the_old_run_beside_it_in_out(tmp_path):
    """--restart-unextendable with a node that does not see --out: the node trains the run afresh in its
    scratch; the driver moves the old folder aside before writing the new logs, as run_one does on disk."""
    (short,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=200, **TINY)
    run_training(short.config, progress_bar=False)
    from sb3_prodvi.experiments.run.checkpoint import has_checkpoint

    shipped._drop_checkpoints(short.out)  # lost with a machine: finished at 200, nothing to extend
    assert not has_checkpoint(short.out)
    old = (short.out / "evaluations.jsonl").read_bytes()
    (longer,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    driver._keep_shipped(longer, {"result": {}, "files": _files(steps=300)})
    kept = short.out.with_name("seed1.finished-200")
    assert (kept / "evaluations.jsonl").read_bytes() == old  # the old run, whole, beside the new one
    assert json.loads((longer.out / "result.json").read_text()) == {"steps": 300}
