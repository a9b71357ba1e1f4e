"""A sweep runs from one committed code revision: ``source_revision`` of a real checkout, the revisions
``sweep.json`` records and refuses, and the report's revision table."""

from __future__ import annotations

import json

import pytest
from _sweep_utils import TINY

from sb3_prodvi.experiments.run.train import run_training
from sb3_prodvi.experiments.sweep.driver import plan


def test_source_revision_of_a_real_checkout(tmp_path):
    import subprocess

    from sb3_prodvi.experiments.run.log import source_revision

    def git(*args):
        return subprocess.run(["git", "-C", str(tmp_path), *args], check=True, capture_output=True, text=True).stdout

    git("init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    git("add", "a.py")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    head = git("rev-parse", "HEAD").strip()
    assert source_revision(tmp_path) == head
    (tmp_path / "new_untracked.txt").write_text("logs")  # untracked files (run logs) do not make it dirty
    assert source_revision(tmp_path) == head
    (tmp_path / "a.py").write_text("x = 2\n")
    assert source_revision(tmp_path) == head + "+dirty"


def test_a_sweep_runs_from_one_committed_revision(tmp_path):
    from sb3_prodvi.experiments.run.log import RUN_INFO
    from sb3_prodvi.experiments.sweep.driver import check_revision, read_sweep_file, write_sweep_file

    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=150, **TINY)
    with pytest.raises(ValueError, match=r"uncommitted changes .*--allow-mixed-revisions"):
        check_revision(specs, {}, current="abc+dirty")
    assert check_revision(specs, {}, allow_mixed=True, current="abc+dirty") == "abc+dirty"
    assert check_revision(specs, {}, current="abc") == "abc"
    write_sweep_file(tmp_path, {"tasks": "Hopper-v5"}, "abc")
    saved = read_sweep_file(tmp_path)
    assert saved["revision"] == "abc" and saved["revisions"] == ["abc"]
    with pytest.raises(ValueError, match=r"started at revision abc, this source is def: .*git worktree add DIR abc"):
        check_revision(specs, saved, current="def")
    write_sweep_file(tmp_path, {"tasks": "Hopper-v5"}, check_revision(specs, saved, allow_mixed=True, current="def"))
    saved = read_sweep_file(tmp_path)
    assert saved["revision"] == "abc" and saved["revisions"] == ["abc", "def"]  # the first stays, both listed

    # a partial run that ran under another revision is refused even where sweep.json says nothing
    run_training(specs[0].config, progress_bar=False)
    info = json.loads((specs[0].out / RUN_INFO).read_text())
    info["git_revision"] = "old"
    (specs[0].out / RUN_INFO).write_text(json.dumps(info))
    longer = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1", steps=300, **TINY)
    assert longer[0].status() == "partial"
    with pytest.raises(ValueError, match="ran under revision old, this source is abc"):
        check_revision(longer, {}, current="abc")


def test_the_report_lists_revisions_and_flags_a_mixed_sweep(tmp_path):
    from sb3_prodvi.experiments.report.build import write_report
    from sb3_prodvi.experiments.run.log import RUN_INFO

    specs = plan(tmp_path, tasks="Hopper-v5", algo="td3", variants="backbone", seeds="1,2", steps=150, **TINY)
    for spec, rev in zip(specs, ("aaa", "bbb"), strict=True):
        run_training(spec.config, progress_bar=False)
        info = json.loads((spec.out / RUN_INFO).read_text())
        (spec.out / RUN_INFO).write_text(json.dumps({**info, "git_revision": "aaa", "resumes": [{"git_revision": rev}]}))
    md = write_report(tmp_path, plots=False, reps=50).read_text()
    assert "**Mixed revisions**" in md and "| `aaa` | 2 |" in md and "| `bbb` | 1 |" in md
    info = json.loads((specs[1].out / RUN_INFO).read_text())
    (specs[1].out / RUN_INFO).write_text(json.dumps({**info, "resumes": [{"git_revision": "aaa"}]}))
    md = write_report(tmp_path, plots=False, reps=50).read_text()
    assert "All runs ran under one committed code revision." in md and "| `aaa` | 2 |" in md
