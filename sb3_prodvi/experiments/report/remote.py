"""``prodvi report URL``: the report of run folders kept in storage (:mod:`sb3_prodvi.experiments.run.storage`).

Every run under ``URL`` (a ``COMMIT.json`` at any depth, :mod:`sb3_prodvi.experiments.run.remote`) has
the logs of its committed unit downloaded, at the same relative path, into a temporary folder
(the checkpoints never: they are not read), which :func:`sb3_prodvi.experiments.report.build.write_report`
reads like any local folder; ``report.json`` and ``report.md`` then name ``URL`` as their source.
So the report of a sweep in storage equals the report of the same sweep run locally, but for
that line. The report goes to ``--out`` when given (a local folder or a URL), else to
``URL/report/`` in the storage (report.md, report.json and the PNGs, one object each).
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

from sb3_prodvi.experiments.run import storage
from sb3_prodvi.experiments.run.remote import committed_logs

__all__ = ["download_runs", "write_report_anywhere"]


def download_runs(url: str, dest: Path) -> list[str]:
    """The committed logs of each run under ``url`` into ``dest`` (same relative paths); their paths."""
    store = storage.open_store(url)
    runs = [
        key[: -len(storage.COMMIT)].rstrip("/")
        for key in store.keys()
        if key == storage.COMMIT or key.endswith("/" + storage.COMMIT)
    ]
    for rel in runs:
        committed_logs(store.child(rel) if rel else store, dest / rel if rel else dest)
    return runs


def write_report_anywhere(root: str, out: str | None = None, *args: Any, **kwargs: Any) -> str:
    """:func:`~sb3_prodvi.experiments.report.build.write_report` where ``root`` or ``out`` may be a storage
    URL (see the module docstring); returns where ``report.md`` is."""
    from sb3_prodvi.experiments.report.build import write_report
    from sb3_prodvi.experiments.report.markdown import format_markdown

    if not storage.is_url(root) and not storage.is_url(out):
        return str(write_report(root, out, *args, **kwargs))
    with tempfile.TemporaryDirectory(prefix="prodvi-report-") as tmp:
        local_root = Path(tmp) / "runs"
        local_root.mkdir()
        if storage.is_url(root):
            download_runs(root, local_root)
        else:
            local_root = Path(root)
        target = out if out is not None else storage.join(root, "report") if storage.is_url(root) else None
        local_out = Path(tmp) / "report" if target is None or storage.is_url(target) else Path(target)
        try:
            md = write_report(local_root, local_out, *args, **kwargs)
        except FileNotFoundError:
            raise FileNotFoundError(
                f"no run (a committed {storage.COMMIT} with config.json and evaluations.jsonl) under {root}"
            ) from None
        report = json.loads((local_out / "report.json").read_text())
        report["source"] = str(root)
        (local_out / "report.json").write_text(json.dumps(report, indent=2))
        md.write_text(format_markdown(report))
        if target is None or not storage.is_url(target):
            return str(md)
        store = storage.open_store(target)
        for path in sorted(p for p in local_out.rglob("*") if p.is_file()):
            store.put_file(path, str(path.relative_to(local_out)))
        return storage.join(target, "report.md")
