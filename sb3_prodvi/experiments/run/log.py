"""What a run records about itself, for ``prodvi report`` and for whoever reruns it.

* ``evaluations.jsonl``: one line per evaluation, ``{"step", "returns" (each episode), "lengths",
  "mean", "std", "normalized", "reference", "wall_time"}``; ``normalized`` is the Deep-TD3
  (TD3 runs) or Deep-SAC (SAC runs) normalised score of ``mean`` for the paper's Gym tasks, else
  ``null``. The last line is the evaluation at the run's last step (an extra one when that step
  is not a multiple of the evaluation frequency), the one ``result.json`` reports. Rewritten
  whole at each evaluation (temporary file + rename), so a kill never leaves half a line; a
  resumed run drops lines after its checkpoint's step.
* ``run.json``: Python, package and dependency versions, the revision of the source (its git
  revision, or a content hash outside git: :func:`source_revision`), the machine, the start time.
"""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from sb3_prodvi.experiments.run.atomic import atomic_text

EVALUATIONS_LOG = "evaluations.jsonl"
RUN_INFO = "run.json"
RESULT = "result.json"
_PACKAGES = (
    "sb3-prodvi",
    "torch",
    "stable-baselines3",
    "sb3-contrib",
    "gymnasium",
    "mujoco",
    "numpy",
    "shimmy",
    "dm-control",
    "ray",
    "rl-zoo3",
)
#: the packages whose versions change a run's numbers (the simulator, the learner, the arrays); a sweep
#: holds them fixed like the code revision (MuJoCo 4.0.1 and 4.1.0 part HalfCheetah trajectories at step 35)
#: (a name added here reads as "not installed" in every older run.json, so each older sweep's resume is
#: refused until it is dropped again or the refusal learns which names a record covered)
NUMERIC_PACKAGES = ("torch", "numpy", "stable-baselines3", "sb3-contrib", "gymnasium", "mujoco", "shimmy", "dm-control")

__all__ = [
    "EVALUATIONS_LOG",
    "NUMERIC_PACKAGES",
    "RESULT",
    "RUN_INFO",
    "append_evaluation",
    "evaluation_record",
    "finished_steps",
    "installed_versions",
    "normalized_return",
    "package_hash",
    "read_evaluations",
    "read_result",
    "result_steps",
    "run_metadata",
    "run_revisions",
    "run_versions",
    "source_revision",
    "trim_evaluations",
    "write_run_info",
]


def _git_revision(src: Path) -> str | None:
    """``<sha>`` of the checkout at ``src``, ``<sha>+dirty`` with uncommitted changes, None outside git
    (a copy of the package inside another repository's tree, e.g. a venv's, is outside git too)."""
    try:
        rev = subprocess.run(
            ["git", "-C", str(src), "rev-parse", "--show-toplevel", "HEAD"], capture_output=True, text=True, timeout=10
        )
        dirty = subprocess.run(
            ["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    lines = rev.stdout.split()
    if rev.returncode != 0 or len(lines) != 2 or not Path(lines[0]).samefile(src):
        return None
    return lines[1] + ("+dirty" if dirty.stdout.strip() else "")


#: the shipped data of :mod:`sb3_prodvi._data` and the files of each that a wheel holds (pyproject's package-data)
_DATA_FILES = {"priors": ("*.py", "*.md", "*.json", "*.jsonl"), "prompts": ("*.txt",), "zoo_configs": ("*.yml",)}


def package_hash(package: str | Path | None = None) -> str:
    """``sha256:<hex>`` of the code and data a process runs, the same for a git checkout, a wheel, an
    sdist or a copy of the package: over the sorted relative paths and contents of ``sb3_prodvi/**/*.py``
    and the shipped data (:data:`_DATA_FILES`, at ``_data/<name>/...`` wherever they live: the checkout's
    top-level folders, or inside the package). ``package``: another ``sb3_prodvi`` folder (default: this one)."""
    import hashlib

    root = Path(package) if package is not None else Path(__file__).resolve().parents[2]
    data = {name: root / "_data" / name for name in _DATA_FILES}
    for name, folder in data.items():
        if not folder.is_dir():  # a source checkout: the top-level folder beside the package
            data[name] = root.parent / name
    files = {
        p.relative_to(root).as_posix(): p
        for p in root.rglob("*.py")
        if "__pycache__" not in p.parts and not any(p.is_relative_to(f) for f in data.values())
    }
    for name, folder in data.items():
        for pattern in _DATA_FILES[name]:
            files.update(
                {
                    f"_data/{name}/{p.relative_to(folder).as_posix()}": p
                    for p in folder.rglob(pattern)
                    if "__pycache__" not in p.parts
                }
            )
    digest = hashlib.sha256()
    for rel in sorted(files):
        content = files[rel].read_bytes()
        digest.update(f"{rel}\0{len(content)}\0".encode())
        digest.update(content)
    return f"sha256:{digest.hexdigest()}"


def source_revision(src: str | Path | None = None) -> str:
    """The code this process runs: the git revision of the source (``+dirty`` with uncommitted
    changes to tracked files), or, for a tree that is not a git checkout (a wheel, an sdist, a
    copy a Ray cluster ships to its nodes), :func:`package_hash` of it. A copy whose hash is the one
    in ``$PRODVI_SOURCE_HASH`` is the revision in ``$PRODVI_SOURCE_REVISION`` (how a sweep's driver
    names the code it ships). ``src``: another source folder holding ``sb3_prodvi`` (default: this package's)."""
    source = Path(src) if src is not None else Path(__file__).resolve().parents[3]
    rev = _git_revision(source)
    if rev is not None:
        return rev
    package = source / "sb3_prodvi"
    if not package.is_dir():
        return "unknown"
    content = package_hash(package)
    shipped = os.environ.get("PRODVI_SOURCE_REVISION")
    if shipped and os.environ.get("PRODVI_SOURCE_HASH") == content:
        return shipped
    return content


def read_result(out: Path) -> dict[str, Any] | None:
    """``out/result.json`` (None without one), with the steps it records readable (:func:`result_steps`).

    :raises ValueError: naming the file, when it is not a run result.
    """
    path = Path(out) / RESULT
    if not path.is_file():
        return None
    try:
        result = json.loads(path.read_text())
        result_steps(result)
    except (ValueError, TypeError, AttributeError) as err:
        raise ValueError(f"{path}: not a run result ({type(err).__name__}: {err})") from None
    return result


def result_steps(result: dict[str, Any]) -> int:
    """The steps a run result says the run finished at; one that records none counts as 0."""
    return int(result.get("steps", 0))


def finished_steps(out: Path) -> int | None:
    """The steps ``out/result.json`` says the run finished at; None without one. A run has finished
    a planned length only when this is at least that length: a finished run extended by a larger
    ``--steps`` is partial until its new end (a copy of its logs may still hold the shorter run's
    ``result.json``), and a ``result.json`` that records no steps counts as 0.

    :raises ValueError: naming the file, when it is not a run result.
    """
    result = read_result(out)
    return None if result is None else result_steps(result)


def run_revisions(out: Path) -> list[str]:
    """The revisions a run folder's ``run.json`` records: its start's, then each resume's."""
    path = out / RUN_INFO
    if not path.is_file():
        return []
    try:
        info = json.loads(path.read_text())
        revs = [info.get("git_revision")] + [r.get("git_revision") for r in info.get("resumes", [])]
    except (ValueError, AttributeError, TypeError) as err:
        raise ValueError(f"{path}: not a run info file ({err})") from None
    return [r or "unknown" for r in revs]


def run_versions(out: Path) -> list[dict[str, str]]:
    """The :data:`NUMERIC_PACKAGES` versions a run folder's ``run.json`` records: its start's, then
    each resume's (empty when the folder has no ``run.json``)."""
    path = out / RUN_INFO
    if not path.is_file():
        return []
    try:
        info = json.loads(path.read_text())
        entries = [info.get("versions") or {}] + [r.get("versions") or {} for r in info.get("resumes", [])]
        return [{k: str(v) for k, v in e.items() if k in NUMERIC_PACKAGES} for e in entries]
    except (ValueError, AttributeError, TypeError) as err:
        raise ValueError(f"{path}: not a run info file ({err})") from None


def installed_versions(names: tuple[str, ...] = _PACKAGES) -> dict[str, str]:
    """``{distribution: version}`` of those of ``names`` this process has installed."""
    versions = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            pass
    return versions


def run_metadata() -> dict[str, Any]:
    """Versions, git revision and machine of this process (json-able)."""
    return {
        "python": platform.python_version(),
        "versions": installed_versions(),
        "git_revision": source_revision(),
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(),
        },
        "started": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
    }


def write_run_info(out: Path, resumed_from: int | None = None) -> None:
    """``run.json``; a resumed run appends its own entry under ``"resumes"``."""
    path = out / RUN_INFO
    info = run_metadata()
    if resumed_from is not None and path.is_file():
        saved = json.loads(path.read_text())
        saved.setdefault("resumes", []).append({"at_step": resumed_from, **info})
        info = saved
    atomic_text(path, json.dumps(info, indent=2))


def normalized_return(env_id: str, algo: str, mean: float) -> tuple[float | None, str | None]:
    """(Deep-TD3- or, for SAC runs, Deep-SAC-normalised ``mean``, that reference), or (None, None)
    for an env without reference scores (DMC, or an env outside the paper)."""
    from sb3_prodvi import registry
    from sb3_prodvi.scores import normalized_score, reference_scores

    try:
        reference_scores(env_id)
    except ValueError:
        return None, None
    reference = f"deep_{registry.algorithm(algo).family}"
    return float(normalized_score(env_id, mean, reference=reference)), reference


def evaluation_record(
    step: int, returns: list[float], lengths: list[int], env_id: str, algo: str, wall_time: float
) -> dict[str, Any]:
    """One line of ``evaluations.jsonl`` (see the module docstring)."""
    mean = float(np.mean(returns))
    normalized, reference = normalized_return(env_id, algo, mean)
    return {
        "step": int(step),
        "returns": [float(r) for r in returns],
        "lengths": [int(n) for n in lengths],
        "mean": mean,
        "std": float(np.std(returns)),
        "normalized": normalized,
        "reference": reference,
        "wall_time": float(wall_time),
    }


def read_evaluations(out: Path) -> list[dict[str, Any]]:
    """The records of ``out/evaluations.jsonl`` (none when it is missing).

    :raises ValueError: naming the file and line that is not an evaluation record.
    """
    path = Path(out) / EVALUATIONS_LOG
    if not path.is_file():
        return []
    records = []
    for number, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except ValueError as err:
            raise ValueError(f"{path}: line {number} is not JSON ({err})") from None
        step = record.get("step") if isinstance(record, dict) else None
        if isinstance(step, bool) or not isinstance(step, int):
            raise ValueError(f"{path}: line {number} is not an evaluation record (a JSON object with an integer 'step')")
        records.append(record)
    return records


def append_evaluation(out: Path, record: dict[str, Any]) -> None:
    _write_evaluations(out, [*read_evaluations(out), record])


def trim_evaluations(out: Path, upto: int) -> None:
    """Keep the evaluations at steps <= ``upto`` (the resumed checkpoint's step)."""
    _write_evaluations(out, [r for r in read_evaluations(out) if r["step"] <= upto])


def _write_evaluations(out: Path, records: list[dict[str, Any]]) -> None:
    atomic_text(out / EVALUATIONS_LOG, "".join(json.dumps(r) + "\n" for r in records))
