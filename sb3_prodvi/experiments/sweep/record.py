"""The record a sweep keeps of itself: ``sweep.json`` (its settings, the code revision and the package
versions its runs run under) and the checks that hold a resumed sweep's runs to them.

``prodvi sweep`` refuses a dirty source tree, another revision or other package versions than the
sweep was started with unless ``--allow-mixed-revisions``; the record then lists the others.
Re-exported by :mod:`sb3_prodvi.experiments.sweep.driver`.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from sb3_prodvi.experiments.sweep.grid import RunSpec

__all__ = ["check_revision", "check_versions", "read_sweep_file", "sweep_versions", "write_sweep_file"]


def check_revision(specs: list[RunSpec], saved: dict[str, Any], allow_mixed: bool = False, current: str | None = None) -> str:
    """The code revision to run the sweep's runs under (:func:`sb3_prodvi.experiments.run.log.source_revision`).

    Refused unless ``allow_mixed``: a source tree with uncommitted changes, a revision other than
    the one ``sweep.json`` was started at (``saved["revision"]``), or one a partial run has run under.
    ``current``: the revision of this source (default :func:`sb3_prodvi.experiments.run.log.source_revision`).
    """
    from sb3_prodvi.experiments.run.log import run_revisions, source_revision

    current = current or source_revision()
    if allow_mixed:
        return current
    hint = "or pass --allow-mixed-revisions"
    if current.endswith("+dirty"):
        raise ValueError(
            f"the source tree has uncommitted changes ({current}); a sweep runs from one committed "
            f"revision: commit them, run from a clean worktree (git worktree add DIR REV), {hint}"
        )
    if saved.get("revision") and saved["revision"] != current:
        # a tree without git (a wheel, an sdist) is named by a hash of its files: no worktree brings it back
        where = (
            "install the sweep's files again (the same wheel or sdist)"
            if saved["revision"].startswith("sha256:")
            else f"from a worktree at that revision (git worktree add DIR {saved['revision']})"
        )
        raise ValueError(
            f"this sweep was started at revision {saved['revision']}, this source is {current}: resume it {where}, {hint}"
        )
    for s in specs:
        other = [rev for rev in run_revisions(s.out) if rev != current] if s.status() == "partial" else []
        if other:
            raise ValueError(
                f"{s.out} ran under revision {other[0]}, this source is {current}: resume it at that revision, {hint}"
            )
    return current


def _version_changes(have: dict[str, str], want: dict[str, str]) -> list[str]:
    """``"name have (was want)"`` for each package whose version differs, one installed only now
    included: the report counts such a run as another set of versions, so the sweep refuses it too."""
    return [
        f"{name} {have.get(name, 'missing')} (was {want.get(name, 'not installed')})"
        for name in sorted(want.keys() | have.keys())
        if have.get(name) != want.get(name)
    ]


def sweep_versions(specs: list[RunSpec], saved: dict[str, Any]) -> tuple[str, dict[str, str]]:
    """(whose, the versions the sweep holds its runs to): ``sweep.json``'s, or, for a ``sweep.json``
    from before versions were recorded, the last ones of the first finished run that records any."""
    from sb3_prodvi.experiments.run.log import run_versions

    if saved.get("versions"):
        return "this sweep was started with", dict(saved["versions"])
    for s in specs:
        if s.status() == "done" and (recorded := [v for v in run_versions(s.out) if v]):
            return f"{s.out} finished with", recorded[-1]
    return "this sweep was started with", {}


def check_versions(
    specs: list[RunSpec], saved: dict[str, Any], allow_mixed: bool = False, current: dict[str, str] | None = None
) -> dict[str, str]:
    """The :data:`sb3_prodvi.experiments.run.log.NUMERIC_PACKAGES` versions to run the sweep's runs with (this process's).

    Refused unless ``allow_mixed``: versions other than the ones ``sweep.json`` was started with
    (``saved["versions"]``; a ``sweep.json`` that records none: the first finished run's), or than
    the last ones a partial run ran with, a package installed only now included (the report would
    count it as another set). The error names each package and the ``pip install`` (with PyTorch's
    wheel index of that build for a local version like ``+cpu``) or ``pip uninstall`` that puts the
    sweep's versions back.
    """
    from sb3_prodvi.experiments.run.log import NUMERIC_PACKAGES, installed_versions, run_versions

    current = dict(current if current is not None else installed_versions(NUMERIC_PACKAGES))
    if allow_mixed:
        return current
    wanted = [sweep_versions(specs, saved)]
    wanted += [(f"{s.out} last ran with", (run_versions(s.out) or [{}])[-1]) for s in specs if s.status() == "partial"]
    for who, want in wanted:
        if want and (changes := _version_changes(current, want)):  # nothing recorded yet: nothing to hold to
            raise ValueError(
                f"{who} other package versions than these: {', '.join(changes)}; put those back "
                f"({'; '.join(_restore_commands(current, want))}) or pass --allow-mixed-revisions"
            )
    return current


def _restore_commands(current: dict[str, str], want: dict[str, str]) -> list[str]:
    """The ``pip install`` (and ``pip uninstall``) that turn the ``current`` versions into ``want``."""
    differ = {name: v for name, v in sorted(want.items()) if current.get(name) != v}
    commands = [f"pip install {' '.join(f'{name}=={v}' for name, v in differ.items())}"] if differ else []
    # torch 2.13.0+cpu (+cu121, +rocm6.1) is on PyTorch's index of that build, not on PyPI
    if m := re.fullmatch(r"[^+]+\+(cpu|cu\d+|rocm[\d.]+)", differ.get("torch", "")):
        commands[0] += f" --extra-index-url https://download.pytorch.org/whl/{m[1]}"
    if extra := sorted(current.keys() - want.keys()):
        commands.append(f"pip uninstall -y {' '.join(extra)}")
    return commands


def check_node(expect: dict[str, Any] | None) -> None:
    """On a worker, before it touches its run: this node runs the revision and the
    :data:`sb3_prodvi.experiments.run.log.NUMERIC_PACKAGES` versions the driver checked (``expect``: ``{"revision": ...,
    "versions": {...}}``; None with ``--allow-mixed-revisions``). On a cluster each node has its own
    install, and each run's ``run.json`` records its node's, which the report would flag as mixed.

    :raises RuntimeError: naming the node and what differs.
    """
    if not expect:
        return
    import platform

    from sb3_prodvi.experiments.run.log import NUMERIC_PACKAGES, installed_versions, source_revision

    node, hint = platform.node(), "install the sweep's on every node, or pass --allow-mixed-revisions"
    if (rev := source_revision()) != expect["revision"]:
        raise RuntimeError(f"node {node} runs revision {rev}, the sweep {expect['revision']}: {hint}")
    if changes := _version_changes(have := installed_versions(NUMERIC_PACKAGES), expect["versions"]):
        fix = "; ".join(_restore_commands(have, expect["versions"]))
        raise RuntimeError(
            f"node {node} has other package versions than the sweep: {', '.join(changes)}; on that node: {fix}; "
            "or pass --allow-mixed-revisions"
        )


def read_sweep_file(out: Path) -> dict[str, Any]:
    """The settings of an earlier ``prodvi sweep --out DIR`` (empty when there is none)."""
    path = Path(out) / "sweep.json"
    if not path.is_file():
        return {}
    try:
        return dict(json.loads(path.read_text()))
    except (ValueError, TypeError) as err:
        raise ValueError(f"{path} is not a sweep settings file ({err}); move it away or fix it") from err


def write_sweep_file(
    out: Path,
    args: dict[str, Any],
    revision: str | None = None,
    versions: dict[str, str] | None = None,
    first_versions: dict[str, str] | None = None,
) -> None:
    """``DIR/sweep.json``: the command's settings, so the exact sweep can be rerun or resumed,
    ``revision``, the code it runs under (the first one stays; later different ones, allowed by
    ``--allow-mixed-revisions``, are listed under ``"revisions"``), and likewise ``versions``, the
    :data:`sb3_prodvi.experiments.run.log.NUMERIC_PACKAGES` it runs with (the first set stays;
    others under ``"other_versions"``).
    ``first_versions``: the first set when ``sweep.json`` has none yet but its runs do
    (:func:`sweep_versions`), so an older sweep resumed with ``--allow-mixed-revisions`` keeps its own."""
    from sb3_prodvi.experiments.run.atomic import atomic_text

    out.mkdir(parents=True, exist_ok=True)
    saved = read_sweep_file(out)
    record = dict(args)
    if revision is not None:
        record["revision"] = saved.get("revision") or revision
        record["revisions"] = list(dict.fromkeys([*saved.get("revisions", [record["revision"]]), revision]))
    if versions is not None:
        record["versions"] = saved.get("versions") or dict(first_versions or versions)
        others = [v for v in saved.get("other_versions", []) if v != record["versions"]]
        record["other_versions"] = others + ([dict(versions)] if versions not in [record["versions"], *others] else [])
    atomic_text(out / "sweep.json", json.dumps(record, indent=2, default=str))
