"""Seal a hand-written or edited prior (``prodvi seal``): compute its dims and action bounds from the
env, have the caller's ``check`` judge the program, and write ``meta.json`` with the content hash.

A hand-written prior. Put a ``prior.py`` (and optionally the ``description.py`` of
``prodvi describe ENV --out DIR`` and an ``analysis.md``) in a folder, then
:func:`seal_prior` (``prodvi seal DIR --env ENV``) computes the dims and action bounds from the
env, checks the program and writes ``meta.json`` with the content hash. Sealing again after an
edit re-checks and re-hashes; the metadata keeps its history (``sealed``, ``reseals``).
The layout of a prior folder and where priors live: :mod:`~sb3_prodvi.prior.store`.
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sb3_prodvi.prior.store import Prior, content_hash, is_prior_folder, load_prior

# check(source, obs_dim, act_dim, action_low, action_high) -> Verdict (``prior.repair.Check``)
Check = Callable[..., Any]


class SealRefused(ValueError):
    """:func:`seal_prior` refused: the program fails the check (``verdict`` has the report)."""

    def __init__(self, message: str, verdict):
        super().__init__(message)
        self.verdict = verdict


HAND_WRITTEN_MODEL = "none (hand-written)"


def seal_prior(
    folder: str | Path, env_id: str | None = None, *, check: Check, model: str | None = None, provenance: str | None = None
) -> Prior:
    """Seal the hand-written or edited prior in ``folder`` and return it loaded.

    ``folder`` holds a ``prior.py``; ``env_id`` (default: the one in an existing ``meta.json``)
    gives obs/act dims and action bounds, computed from the env (:func:`~sb3_prodvi.prior.describe.describe`;
    import a package that registers the id first). A missing ``description.py`` is written from
    the built description, a missing ``analysis.md`` says there was none. The program must pass
    ``check(source, obs_dim, act_dim, action_low, action_high) -> Verdict`` (``prodvi seal``
    passes :func:`sb3_prodvi.sandbox.sandbox_check`, what ``prodvi check`` runs), else
    :class:`SealRefused` and nothing is written. ``meta.json`` is written or updated: ``model``
    (default: kept, or ``"none (hand-written)"``), ``provenance`` (default: kept, or "hand-written"),
    the content hash, ``sealed`` and the check's summary; re-sealing changed files appends the
    previous hash to ``reseals``, so the metadata says the files were edited after they were made.
    """
    from sb3_prodvi import __version__
    from sb3_prodvi.prior.describe import describe

    folder = Path(folder).expanduser()
    if not (folder / "prior.py").is_file():
        raise FileNotFoundError(f"{folder} has no prior.py to seal")
    old = json.loads((folder / "meta.json").read_text(encoding="utf-8")) if is_prior_folder(folder) else {}
    env_id = env_id or old.get("env_id")
    if not env_id:
        raise ValueError(f"{folder} has no meta.json yet: say which environment the prior is for (--env ENV)")
    desc = describe(env_id)
    source = (folder / "prior.py").read_text(encoding="utf-8")
    verdict = check(source, desc.obs_dim, desc.act_dim, desc.action_low, desc.action_high)
    if not verdict.ok:
        raise SealRefused(f"{folder / 'prior.py'} fails the sandbox check, not sealed: {verdict.summary}", verdict)
    if not (folder / "description.py").is_file():
        (folder / "description.py").write_text(desc.source, encoding="utf-8")
    if not (folder / "analysis.md").is_file():
        (folder / "analysis.md").write_text("No analysis: a hand-written prior, sealed with prodvi seal.\n", encoding="utf-8")
    texts = [(folder / name).read_text(encoding="utf-8") for name in ("description.py", "analysis.md", "prior.py")]
    digest, now = content_hash(*texts), _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    meta = dict(old)
    if old.get("content_hash") and old["content_hash"] != digest:
        meta["reseals"] = [*old.get("reseals", []), {"previous_content_hash": old["content_hash"], "sealed": now}]
    k = int(folder.name) if folder.name.isdigit() else int(old.get("k", 1))
    meta.update(
        {
            "env_id": env_id,
            "domain": desc.domain,
            "k": k,
            "obs_dim": desc.obs_dim,
            "act_dim": desc.act_dim,
            "action_low": [float(x) for x in desc.action_low],
            "action_high": [float(x) for x in desc.action_high],
            "model": model or old.get("model") or HAND_WRITTEN_MODEL,
            "sampling": old.get("sampling", {}),
            "provenance": provenance or old.get("provenance") or "hand-written prior.py, sealed with prodvi seal",
            "created": old.get("created", now),
            "sealed": now,
            "check": verdict.summary,
            "content_hash": digest,
            "package_version": __version__,
        }
    )
    (folder / "meta.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return load_prior(folder)


def seal_from_args(args, check: Check) -> int:
    """``prodvi seal DIR [--env ENV]``: ``check`` and seal; 0 when sealed (the check report is
    printed before a refusal, which is a one-line ``ValueError``)."""
    try:
        prior = seal_prior(args.folder, args.env, check=check, model=args.model, provenance=args.provenance)
    except SealRefused as exc:
        print(exc.verdict.report)
        raise
    reseals = len(prior.meta.get("reseals", []))
    print(
        f"sealed {prior.path} for {prior.env_id} (obs_dim {prior.obs_dim}, act_dim {prior.act_dim}, "
        f"content hash {prior.content_hash[:12]}{f', re-sealed {reseals}x' if reseals else ''}); "
        f"check {prior.meta['check']}"
    )
    return 0
