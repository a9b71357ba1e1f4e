"""The registry is the one list of tasks and algorithms: everything reads it, and a new Gym task
is one row (newcomer test d), shown on a copy of the package with Swimmer-v5 added."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import sb3_prodvi
from sb3_prodvi import registry
from sb3_prodvi.hyperparams import DMC, GYM

ROOT = Path(sb3_prodvi.__file__).resolve().parents[1]
SWIMMER_ROW = '    gym_task("Swimmer-v5", random=-5.0, deep_td3=100.0, deep_sac=60.0),\n'


def test_every_list_of_tasks_and_algorithms_is_the_registry():
    from sb3_prodvi.dmc import PAPER_DMC_TASKS
    from sb3_prodvi.envs import PAPER_GYM_TASKS
    from sb3_prodvi.experiments.report.runs import FAMILIES
    from sb3_prodvi.experiments.run.train import algorithm_class
    from sb3_prodvi.experiments.run.validate import ALGOS
    from sb3_prodvi.experiments.sweep.driver import TASK_SETS
    from sb3_prodvi.prior.describe import GYM_MUJOCO_ENVS
    from sb3_prodvi.scores import REFERENCE_SCORES

    assert PAPER_GYM_TASKS == TASK_SETS["gym"] == registry.task_ids("gym", in_paper=True) == registry.task_ids("gym")
    assert PAPER_DMC_TASKS == TASK_SETS["dmc"] == registry.task_ids("dmc", in_paper=True) == registry.task_ids("dmc")
    assert GYM_MUJOCO_ENVS == tuple(t.removesuffix("-v5") for t in registry.task_ids("gym"))
    assert REFERENCE_SCORES == {t.env_id: t.scores for t in registry.TASKS if t.suite == "gym"}
    assert ALGOS == registry.algorithm_names() == tuple(FAMILIES)
    for spec in registry.ALGORITHMS:
        assert FAMILIES[spec.name] == spec.family
        assert algorithm_class(spec.name).__name__ == spec.public_name == getattr(sb3_prodvi, spec.public_name).__name__
    assert {t.default_budget for t in registry.TASKS if t.suite == "gym"} == {GYM.default_budget}
    assert {t.default_budget for t in registry.TASKS if t.suite == "dmc"} == {DMC.default_budget}


def test_unknown_names_are_refused_in_one_line():
    with pytest.raises(ValueError, match=r"unknown algorithm 'prodvi_td4' \(did you mean 'prodvi_td3'\?\)"):
        registry.algorithm("prodvi_td4")
    with pytest.raises(ValueError, match="suite must be one of gym, dmc"):
        registry.task_ids("atari")
    with pytest.raises(ValueError, match="suite must be one of"):
        registry.TaskSpec("X-v0", "atari", None, "gym_mujoco", 1)
    assert registry.task("Pendulum-v1") is None and registry.default_budget("Pendulum-v1") == GYM.default_budget
    assert registry.default_budget("dm_control/cheetah-run-v0") == DMC.default_budget


def test_the_registry_imports_nothing_but_hyperparams_and_the_standard_library():
    code = "import sys, sb3_prodvi.registry; print([m for m in sys.modules if m.startswith('sb3_prodvi')])"
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert sorted(eval(loaded)) == ["sb3_prodvi", "sb3_prodvi.hyperparams", "sb3_prodvi.registry"]
    assert (
        "numpy"
        not in subprocess.run(
            [sys.executable, "-c", code.replace("m.startswith('sb3_prodvi')", "True")],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )


def _copy_of_the_package(tmp_path: Path) -> Path:
    copy = tmp_path / "checkout"
    shutil.copytree(ROOT / "sb3_prodvi", copy / "sb3_prodvi", ignore=shutil.ignore_patterns("__pycache__"))
    return copy


def _clean_env(copy: Path) -> dict[str, str]:
    return {"PYTHONPATH": str(copy), "PATH": "/usr/bin:/bin", "MUJOCO_GL": "disable", "OMP_NUM_THREADS": "1"}


@pytest.mark.parametrize(
    "table, row",
    [
        ("TASKS", '    gym_task("Hopper-v5", random=25.1, deep_td3=3009.0, deep_sac=2926.0, in_paper=True),\n'),
        ("ALGORITHMS", '    AlgorithmSpec("prodvi_td3", "td3", "ProDVITD3"),\n'),
    ],
)
def test_a_row_listed_twice_is_refused_at_import(tmp_path, table, row):
    """A task (or algorithm) pasted twice would count twice in every aggregate and task set."""
    copy = _copy_of_the_package(tmp_path)
    path = copy / "sb3_prodvi" / "registry.py"
    text = path.read_text()
    assert row in text
    path.write_text(text.replace(row, row + row, 1))
    run = subprocess.run(
        [sys.executable, "-c", "import sb3_prodvi.registry"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=_clean_env(copy),
        timeout=120,
    )
    name = "Hopper-v5" if table == "TASKS" else "prodvi_td3"
    assert run.returncode != 0
    assert f"ValueError: registry: {table.lower()} listed more than once: {name} (one row each)" in run.stderr
    with pytest.raises(ValueError, match="listed more than once: a, b"):
        registry.refuse_duplicates("tasks", ["b", "a", "c", "a", "b"])
    registry.refuse_duplicates("tasks", ["a", "b"])


def test_a_new_gym_task_is_one_registry_row(tmp_path):
    """Newcomer (d): on a copy of the package, add the Swimmer-v5 row to registry.py and its entry to
    each zoo YAML; make_env, the scores, a sweep naming it, the describer and the zoo all see it. It
    has no priors and no paper cells: without ``in_paper=True`` it stays out of ``--tasks gym``, the
    presets (and their ``+prodvi`` variants) and the report's Gym aggregate (suite ``other``).
    (Its prior folder, priors/Swimmer-v5/1/, would be the third part: not shipped.)"""
    copy = _copy_of_the_package(tmp_path)
    shutil.copytree(ROOT / "zoo_configs", copy / "zoo_configs")
    (copy / "priors").symlink_to(ROOT / "priors")
    (copy / "prompts").symlink_to(ROOT / "prompts")
    table = copy / "sb3_prodvi" / "registry.py"
    text = table.read_text()
    walker = next(line for line in text.splitlines(keepends=True) if '"Walker2d-v5"' in line)
    table.write_text(text.replace(walker, walker + SWIMMER_ROW, 1))
    for yml in (copy / "zoo_configs").glob("*.yml"):
        anchor = "prodvi" if yml.name.startswith("prodvi") else "deep"
        yml.write_text(yml.read_text() + f"Swimmer-v5:\n  <<: *{anchor}\n")
    probe = textwrap.dedent("""
        import json, sb3_prodvi, yaml
        from sb3_prodvi import zoo
        from sb3_prodvi._data import data_dir
        from sb3_prodvi.envs import PAPER_GYM_TASKS, make_env
        from sb3_prodvi.experiments.report.runs import suite_of
        from sb3_prodvi.experiments.sweep.driver import PRESETS, plan
        from sb3_prodvi.prior.describe import gym_mujoco_base
        from sb3_prodvi.scores import normalized_score
        env = make_env("Swimmer-v5")
        env.close()
        out = __import__("sys").argv[1]
        (spec,) = plan(out, tasks="Swimmer-v5", algo="td3", variants="backbone", seeds="1")
        presets = {name: sorted({s.config.env_id for s in plan(out, seeds="1", **p)}) for name, p in PRESETS.items()}
        print(json.dumps({
            "package": sb3_prodvi.__file__,
            "envs": "Swimmer-v5" in PAPER_GYM_TASKS,
            "score": normalized_score("Swimmer-v5", 100.0),
            "sweep": [spec.config.env_id, spec.config.steps],
            "gym": [s.config.env_id for s in plan(out, tasks="gym", algo="td3", variants="backbone", seeds="1")],
            "presets": presets,
            "suite": suite_of("Swimmer-v5"),
            "describe": gym_mujoco_base("Swimmer-v5"),
            "zoo": [yaml.safe_load((data_dir("zoo_configs") / f"{a}.yml").read_text())["Swimmer-v5"]["policy"]
                    for a in zoo.ALGORITHMS],
        }))
    """)
    run = subprocess.run(
        [sys.executable, "-c", probe, str(tmp_path / "sweep")],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=_clean_env(copy),
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    seen = json.loads(run.stdout.strip().splitlines()[-1])
    assert seen["package"].startswith(str(copy))  # the copy, not this checkout
    assert seen["score"] == pytest.approx(1.0)  # (100 - -5) / (100 - -5)
    assert seen["sweep"] == ["Swimmer-v5", GYM.default_budget]
    # no paper cells: outside the paper's task sets, presets and aggregate until in_paper=True
    assert not seen["envs"] and seen["gym"] == list(registry.task_ids("gym")) and seen["suite"] == "other"
    assert all("Swimmer-v5" not in tasks for tasks in seen["presets"].values()) and seen["presets"]["main"]
    assert seen["describe"] == "Swimmer"
    assert seen["zoo"] == ["MlpPolicy"] * len(registry.ALGORITHMS)
