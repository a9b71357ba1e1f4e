"""A sweep holds the versions of the packages that change the numbers fixed, as it holds the code
revision: ``sweep.json`` records them, a resume with others is refused (naming each package and
the ``pip install`` or ``pip uninstall`` that restores them), and ``prodvi report`` lists them and flags a mixed set.
A fresh machine's ``pip install -e .[all]`` resolved mujoco 4.2.0 for a sweep that ran on 4.1.0."""

from __future__ import annotations

import json

import pytest
from _sweep_utils import TINY

from sb3_prodvi.experiments.run.log import NUMERIC_PACKAGES, RUN_INFO, installed_versions, run_versions
from sb3_prodvi.experiments.run.train import run_training
from sb3_prodvi.experiments.sweep.driver import check_versions, plan, read_sweep_file, sweep_versions, write_sweep_file

OLD = {"mujoco": "4.1.0", "torch": "2.13.0+cpu", "numpy": "2.4.6"}
NEW = {**OLD, "mujoco": "4.2.0"}


def _set_versions(run_dir, start, *resumes):
    info = json.loads((run_dir / RUN_INFO).read_text())
    info["versions"] = {**start, "ray": "2.61.0"}  # ray does not change the numbers: never compared
    info["resumes"] = [{"at_step": 150, "versions": v} for v in resumes]
    (run_dir / RUN_INFO).write_text(json.dumps(info))


def test_the_sweep_refuses_other_versions_than_it_started_with(tmp_path):
    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    assert check_versions(specs, {}, current=NEW) == NEW  # a new sweep: whatever is installed
    write_sweep_file(tmp_path, {"tasks": "Hopper-v5"}, "abc", OLD)
    saved = read_sweep_file(tmp_path)
    assert saved["versions"] == OLD and saved["other_versions"] == []
    assert check_versions(specs, saved, current=dict(OLD)) == OLD
    with pytest.raises(
        ValueError,
        match=r"started with other package versions than these: mujoco 4\.2\.0 \(was "
        r"4\.1\.0\); put those back \(pip install mujoco==4\.1\.0\) or pass "
        r"--allow-mixed-revisions",
    ):
        check_versions(specs, saved, current=NEW)
    with pytest.raises(ValueError, match=r"numpy missing \(was 2\.4\.6\)"):
        check_versions(specs, saved, current={k: v for k, v in OLD.items() if k != "numpy"})
    allowed = check_versions(specs, saved, allow_mixed=True, current=NEW)
    write_sweep_file(tmp_path, {"tasks": "Hopper-v5"}, "abc", allowed)
    saved = read_sweep_file(tmp_path)
    assert saved["versions"] == OLD and saved["other_versions"] == [NEW]  # the first stays, the other listed
    write_sweep_file(tmp_path, {"tasks": "Hopper-v5"}, "abc", NEW)
    assert read_sweep_file(tmp_path)["other_versions"] == [NEW]  # listed once


def test_a_partial_run_must_resume_with_the_versions_it_last_ran_with(tmp_path):
    (spec,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    run_training(spec.config, progress_bar=False)
    recorded = run_versions(spec.out)
    assert recorded == [installed_versions(NUMERIC_PACKAGES)] and set(recorded[0]) <= set(NUMERIC_PACKAGES)
    _set_versions(spec.out, NEW, OLD)  # started on NEW, last resumed on OLD: OLD is what it must go on with
    assert run_versions(spec.out) == [NEW, OLD]
    (longer,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    assert longer.status() == "partial"
    assert check_versions([longer], {}, current=dict(OLD)) == OLD  # sweep.json says nothing: the run decides
    with pytest.raises(ValueError, match=r"seed1 last ran with other package versions than these: mujoco 4\.2\.0"):
        check_versions([longer], {}, current=NEW)


def test_the_cli_records_the_versions_in_sweep_json(tmp_path, monkeypatch):
    from sb3_prodvi.cli import main
    from sb3_prodvi.experiments.sweep import driver as sweep

    monkeypatch.setattr(sweep, "run_sweep", lambda specs, **_: {"done": 0, "running": 0, "partial": 0, "pending": 1})
    assert (
        main(
            [
                "sweep",
                "--out",
                str(tmp_path),
                "--tasks",
                "Hopper-v5",
                "--seeds",
                "1",
                "--steps",
                "10",
                "--allow-mixed-revisions",
            ]
        )
        == 0
    )  # whatever state this checkout is in
    assert read_sweep_file(tmp_path)["versions"] == installed_versions(NUMERIC_PACKAGES)


def test_the_report_lists_the_versions_and_flags_a_mixed_set(tmp_path):
    from sb3_prodvi.experiments.report.build import write_report

    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2", steps=150, **TINY)
    for spec in specs:
        run_training(spec.config, progress_bar=False)
    _set_versions(specs[0].out, OLD)
    _set_versions(specs[1].out, OLD, NEW)  # resumed on another mujoco
    md = write_report(tmp_path, plots=False, reps=50).read_text()
    assert "**Mixed package versions**: these runs ran with 2 sets" in md
    assert "| package | set 1 (2 runs) | set 2 (1 run) |" in md and "| `mujoco` | 4.1.0 | 4.2.0 |" in md
    assert "ray" not in md.split("## Package versions")[1].split("##")[0]
    _set_versions(specs[1].out, OLD, OLD)
    md = write_report(tmp_path, plots=False, reps=50).read_text()
    assert "All runs ran with one set of versions" in md and "| `mujoco` | 4.1.0 |" in md
    assert "| package | set 1 (2 runs) |" in md  # a run resumed on its own set counts once
    _set_versions(specs[1].out, {}, OLD)  # a start that recorded none (a hand-made run.json) is no set
    md = write_report(tmp_path, plots=False, reps=50).read_text()
    assert "All runs ran with one set of versions" in md and "| package | set 1 (2 runs) |" in md


def test_a_sweep_json_without_versions_is_held_to_its_finished_runs(tmp_path):
    """A sweep started before versions were recorded: its finished runs' versions stand in for it."""
    (spec,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    run_training(spec.config, progress_bar=False)
    _set_versions(spec.out, NEW, OLD)  # finished on OLD
    with pytest.raises(
        ValueError,
        match=r"seed1 finished with other package versions than these: mujoco 4\.2\.0 "
        r"\(was 4\.1\.0\)",
    ):
        check_versions([spec], {"tasks": "Hopper-v5"}, current=NEW)
    assert check_versions([spec], {"tasks": "Hopper-v5"}, current=dict(OLD)) == OLD
    # resumed anyway on NEW: the sweep records its runs' set as its own, NEW as another one
    write_sweep_file(
        tmp_path,
        {"tasks": "Hopper-v5"},
        "abc",
        check_versions([spec], {}, allow_mixed=True, current=NEW),
        sweep_versions([spec], {})[1],
    )
    assert (read_sweep_file(tmp_path)["versions"], read_sweep_file(tmp_path)["other_versions"]) == (OLD, [NEW])


def test_a_package_installed_only_now_is_another_set_to_the_sweep_and_the_report(tmp_path):
    """One rule for both: a run recorded without dm-control and one with it are two sets in the
    report, so a resume that would add dm-control to a sweep that ran without it is refused."""
    from sb3_prodvi.experiments.report.build import write_report

    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2", steps=150, **TINY)
    with_dmc = {**OLD, "dm-control": "1.0.53"}
    with pytest.raises(
        ValueError,
        match=r"started with other package versions than these: dm-control 1\.0\.53 "
        r"\(was not installed\); put those back \(pip uninstall -y dm-control\) or",
    ):
        check_versions(specs, {"versions": OLD}, current=with_dmc)
    with pytest.raises(
        ValueError,
        match=r"dm-control 1\.0\.53 \(was not installed\), mujoco 4\.1\.0 \(was 4\.2\.0\); "
        r"put those back \(pip install mujoco==4\.2\.0; pip uninstall -y dm-control\)",
    ):
        check_versions(specs, {"versions": NEW}, current=with_dmc)
    assert check_versions(specs, {"versions": with_dmc}, current=dict(with_dmc)) == with_dmc
    for spec in specs:
        run_training(spec.config, progress_bar=False)
    _set_versions(specs[0].out, OLD)
    _set_versions(specs[1].out, OLD, with_dmc)  # resumed after dm-control was installed
    md = write_report(tmp_path, plots=False, reps=50).read_text()
    assert "**Mixed package versions**: these runs ran with 2 sets" in md
    (longer,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    with pytest.raises(ValueError, match=r"seed1 last ran with other package versions than these: dm-control"):
        check_versions([longer], {}, current=with_dmc)  # the partial run ran without it


def test_the_pip_command_names_pytorchs_index_for_a_local_version(tmp_path):
    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    with pytest.raises(
        ValueError,
        match=r"\(pip install torch==2\.13\.0\+cpu --extra-index-url "
        r"https://download\.pytorch\.org/whl/cpu\)",
    ):
        check_versions(specs, {"versions": OLD}, current={**OLD, "torch": "2.14.0"})
    with pytest.raises(ValueError, match=r"\(pip install numpy==2\.4\.6\+git1\) or pass"):  # not a PyTorch build
        check_versions(specs, {"versions": {**OLD, "numpy": "2.4.6+git1"}}, current=OLD)


def test_the_cli_refuses_other_versions_without_the_flag(tmp_path, monkeypatch, capsys):
    from sb3_prodvi.cli import main
    from sb3_prodvi.experiments.sweep import driver as sweep

    ran = []
    monkeypatch.setattr(sweep, "check_revision", lambda *_, **__: "abc")  # whatever state this checkout is in
    monkeypatch.setattr(sweep, "run_sweep", lambda specs, **_: ran.append(specs))
    args = ["sweep", "--out", str(tmp_path), "--tasks", "Hopper-v5", "--seeds", "1", "--steps", "10"]
    write_sweep_file(tmp_path, {"tasks": "Hopper-v5"}, "abc", {**installed_versions(NUMERIC_PACKAGES), "numpy": "0.1"})
    assert main(args) == 2 and not ran
    assert "started with other package versions than these: numpy" in capsys.readouterr().err
    assert read_sweep_file(tmp_path)["other_versions"] == []  # nothing recorded for a refused resume


def test_a_worker_refuses_a_node_with_another_revision_or_versions_before_it_touches_the_run(tmp_path):
    """On a cluster each node has its own install: the worker holds it to what the driver checked."""
    from sb3_prodvi.experiments.run.log import source_revision
    from sb3_prodvi.experiments.sweep.driver import run_one

    (spec,) = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    here = {"revision": source_revision(), "versions": installed_versions(NUMERIC_PACKAGES)}
    with pytest.raises(
        RuntimeError,
        match=r"node .* runs revision .*, the sweep abc: install the sweep's on every "
        r"node, or pass --allow-mixed-revisions",
    ):
        run_one(spec.config.__dict__, threads=1, expect={**here, "revision": "abc"})
    with pytest.raises(RuntimeError, match=r"has other package versions than the sweep: numpy \S+ \(was 0\.1\)"):
        run_one(spec.config.__dict__, threads=1, expect={**here, "versions": {**here["versions"], "numpy": "0.1"}})
    with pytest.raises(RuntimeError, match=r"torch \S+ \(was not installed\)"):
        run_one(
            spec.config.__dict__,
            threads=1,
            expect={**here, "versions": {k: v for k, v in here["versions"].items() if k != "torch"}},
        )
    assert not spec.out.exists() and not spec.out.with_name("seed1.log").exists()  # refused before touching it
    result = run_one(spec.config.__dict__, threads=1, expect=here)  # the same node: it trains
    assert result["steps"] == 150


def test_the_cli_hands_the_checked_revision_and_versions_to_the_workers(tmp_path, monkeypatch):
    from sb3_prodvi.cli import main
    from sb3_prodvi.experiments.sweep import driver as sweep

    handed = []
    monkeypatch.setattr(sweep, "check_revision", lambda *_, **__: "abc")  # whatever state this checkout is in
    monkeypatch.setattr(
        sweep,
        "run_sweep",
        lambda specs, **kw: handed.append(kw["expect"]) or {"done": 0, "running": 0, "partial": 0, "pending": 1},
    )
    args = ["sweep", "--out", str(tmp_path), "--tasks", "Hopper-v5", "--seeds", "1", "--steps", "10"]
    assert main(args) == 0 and main([*args, "--allow-mixed-revisions"]) == 0
    assert handed == [{"revision": "abc", "versions": installed_versions(NUMERIC_PACKAGES)}, None]


def test_a_node_with_other_versions_or_code_is_refused_saying_how_to_fix_it():
    """check_node, on each worker before it touches its run: the driver's revision and package versions."""
    from sb3_prodvi.experiments.run.log import source_revision
    from sb3_prodvi.experiments.sweep.record import check_node

    have = installed_versions(NUMERIC_PACKAGES)
    check_node({"revision": source_revision(), "versions": have})  # the driver's: nothing to say
    check_node(None)  # --allow-mixed-revisions
    with pytest.raises(RuntimeError, match=r"other package versions .*numpy.*on that node: pip install numpy==1\.0\.0;"):
        check_node({"revision": source_revision(), "versions": {**have, "numpy": "1.0.0"}})
    with pytest.raises(RuntimeError, match=r"runs revision .*, the sweep f{40}: install the sweep's"):
        check_node({"revision": "f" * 40, "versions": have})
