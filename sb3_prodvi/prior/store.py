"""A prior on disk (docs/method.rst, 'Prior generation', item 4): ``priors/<env-or-domain>/<k>/``.

Each prior folder holds

* ``description.py`` — the environment class shown to the model;
* ``analysis.md`` — the model's dynamics analysis;
* ``prior.py`` — the program, defining a module-level ``do_simulation(observation, action)``;
* ``transcript.jsonl`` — every request: stage, messages, raw response, finish reason, usage;
* ``meta.json`` — env id, domain, dims, action bounds, model, sampling settings, provenance,
  creation time, package version and ``content_hash`` = sha256 over description, analysis and
  program (in that order, each as UTF-8 bytes followed by a NUL separator).

DMC tasks share their domain's priors (``dm_control/dog-run-v0`` -> ``priors/dog/``).

Where priors live. :func:`load_prior` searches, in order,

1. the **user root** (:func:`user_root`): ``$PRODVI_PRIORS`` if set, else the platform user-data
   dir — ``$XDG_DATA_HOME/sb3-prodvi/priors`` (default ``~/.local/share/sb3-prodvi/priors``) on
   Linux, ``~/Library/Application Support/sb3-prodvi/priors`` on macOS,
   ``%LOCALAPPDATA%\\sb3-prodvi\\priors`` on Windows;
2. the **shipped root** (:func:`shipped_root`): the priors inside the installed package (the
   repository's top-level ``priors/``, packaged as ``sb3_prodvi._data.priors``).

New priors (``save_prior`` / ``prodvi generate`` without ``--out``) go to the user root and are
numbered after every prior on that search path, so a new prior never hides a shipped one. An
explicit ``root=`` (``--prior-path DIR`` / ``--out DIR`` on the command line) is the only root
searched or written; when that root is itself a prior folder (it holds ``meta.json``), it is
the prior. Nothing here executes a prior: running one is the sandbox's job. A hand-written
prior is sealed by :func:`~sb3_prodvi.prior.seal.seal_prior` (``prodvi seal``), which asks the
``check`` callable its caller passes, ``prodvi seal`` the sandbox's, before it seals.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np


def user_root() -> Path:
    """The user priors root: ``$PRODVI_PRIORS`` if set, else ``<user data dir>/sb3-prodvi/priors``.

    It need not exist yet; it is searched before the shipped priors and is where new priors go.
    """
    env = os.environ.get("PRODVI_PRIORS")
    if env:
        return Path(env).expanduser()
    if os.name == "nt":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Application Support"
    else:
        xdg = os.environ.get("XDG_DATA_HOME", "")
        base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".local" / "share"
    return base / "sb3-prodvi" / "priors"


def shipped_root() -> Path:
    """The priors shipped with the package (read-only; found with :mod:`importlib.resources`)."""
    from sb3_prodvi._data import data_dir

    return data_dir("priors")


def default_root() -> Path:
    """Where new priors are written when no root is given: :func:`user_root`."""
    return user_root()


def search_roots(root: str | Path | None = None) -> list[Path]:
    """The roots :func:`load_prior` searches: ``[root]`` if given, else user root then shipped root."""
    if root is not None:
        return [Path(root).expanduser()]
    roots = [user_root()]
    try:
        shipped = shipped_root()
    except FileNotFoundError:  # a broken install: the user root still works
        return roots
    return roots if shipped.resolve() == roots[0].resolve() else [*roots, shipped]


def folder_name(env_id: str) -> str:
    """The folder under the root for an env id: the DMC domain, or the id itself ('/' -> '_')."""
    from sb3_prodvi.prior._dmc_describe import dmc_domain

    return dmc_domain(env_id) or env_id.replace("/", "_")


def content_hash(description: str, analysis: str, source: str) -> str:
    """sha256 hex digest over description, analysis and program text."""
    digest = hashlib.sha256()
    for part in (description, analysis, source):
        digest.update(part.encode("utf-8"))
        digest.update(b"\0")
    return digest.hexdigest()


@dataclass
class Prior:
    """One stored prior: its texts, metadata and folder. ``source`` is the ``prior.py`` text."""

    path: Path
    env_id: str
    k: int
    source: str
    description: str
    analysis: str
    meta: dict

    @property
    def obs_dim(self) -> int:
        return int(self.meta["obs_dim"])

    @property
    def act_dim(self) -> int:
        return int(self.meta["act_dim"])

    @property
    def action_low(self) -> np.ndarray:
        return np.asarray(self.meta["action_low"], dtype=np.float64)

    @property
    def action_high(self) -> np.ndarray:
        return np.asarray(self.meta["action_high"], dtype=np.float64)

    @property
    def content_hash(self) -> str:
        return str(self.meta["content_hash"])

    @property
    def transcript(self) -> list[dict]:
        """The stored requests and raw responses, one dict per request."""
        path = self.path / "transcript.jsonl"
        if not path.is_file():
            return []
        return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def append_transcript(folder: Path, record: dict) -> None:
    """Append one request record to ``folder/transcript.jsonl`` (creates the folder)."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "transcript.jsonl", "a", encoding="utf-8") as fh:
        fh.write(json.dumps(record, ensure_ascii=False, sort_keys=True) + "\n")


def available_ks(env_id: str, root: str | Path | None = None) -> list[int]:
    """The prior numbers stored for ``env_id`` (sorted) under ``root``, or on the search path."""
    ks: set[int] = set()
    for base in search_roots(root):
        folder = base / folder_name(env_id)
        if folder.is_dir():
            ks.update(int(p.name) for p in folder.iterdir() if p.is_dir() and p.name.isdigit())
    return sorted(ks)


def next_k(env_id: str, root: str | Path | None = None) -> int:
    """The first unused prior number for ``env_id`` (1 for a new env).

    For the user root (``root=None`` or :func:`user_root`) the shipped priors count as used, so
    a new user prior never shadows a shipped one of the same number.
    """
    if root is not None and Path(root).expanduser().resolve() == user_root().resolve():
        root = None
    ks = available_ks(env_id, root)
    return (max(ks) + 1) if ks else 1


def save_prior(
    env_id: str,
    *,
    k: int,
    source: str,
    description: str,
    analysis: str,
    obs_dim: int,
    act_dim: int,
    action_low,
    action_high,
    model: str,
    sampling: dict | None = None,
    provenance: str = "",
    domain: str | None = None,
    root: str | Path | None = None,
    transcript: list[dict] | None = None,
    overwrite: bool = False,
) -> Prior:
    """Write a prior folder ``<root>/<env-or-domain>/<k>/`` and return it loaded.

    ``transcript`` records are appended to ``transcript.jsonl`` (the generator appends its
    records itself while it runs, so it passes none). Refuses to replace an existing
    ``prior.py`` unless ``overwrite``.
    """
    from sb3_prodvi import __version__

    if int(k) < 1:
        raise ValueError(f"prior number k must be >= 1, got {k!r}")
    low = [float(x) for x in np.asarray(action_low, dtype=np.float64).reshape(-1)]
    high = [float(x) for x in np.asarray(action_high, dtype=np.float64).reshape(-1)]
    if len(low) != act_dim or len(high) != act_dim:
        raise ValueError(f"action bounds must have act_dim={act_dim} entries, got {len(low)} and {len(high)}")
    folder = Path(root or default_root()) / folder_name(env_id) / str(int(k))
    if (folder / "prior.py").exists() and not overwrite:
        raise ValueError(f"{folder} already holds a prior (pass overwrite=True to replace it)")
    folder.mkdir(parents=True, exist_ok=True)
    texts = {"description.py": description, "analysis.md": analysis, "prior.py": source}
    for name, text in texts.items():
        (folder / name).write_text(text, encoding="utf-8")
    for record in transcript or []:
        append_transcript(folder, record)
    meta = {
        "env_id": env_id,
        "domain": domain or folder_name(env_id),
        "k": int(k),
        "obs_dim": int(obs_dim),
        "act_dim": int(act_dim),
        "action_low": low,
        "action_high": high,
        "model": model,
        "sampling": dict(sampling or {}),
        "provenance": provenance,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "content_hash": content_hash(description, analysis, source),
        "package_version": __version__,
    }
    (folder / "meta.json").write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return load_prior(folder)


def is_prior_folder(path: str | Path) -> bool:
    """Whether ``path`` is one prior's folder (it holds ``meta.json``), not a priors root."""
    return (Path(path).expanduser() / "meta.json").is_file()


def _resolve(name_or_path: str | Path, k: int, root: str | Path | None) -> Path:
    """The prior folder named by an env id (+ k) or by a path to a folder / its prior.py."""
    path = Path(name_or_path)
    if root is not None and is_prior_folder(root):  # the root is one prior's folder: that prior
        return Path(root).expanduser()
    if path.name == "prior.py" and path.is_file():
        return path.parent
    if (path / "meta.json").is_file():
        return path
    name = str(name_or_path)
    roots = search_roots(root)
    for base in roots:
        folder = base / folder_name(name) / str(int(k))
        if (folder / "meta.json").is_file():
            return folder
    searched = " or ".join(str(base) for base in roots)
    ks = available_ks(name, root)
    if ks:
        raise FileNotFoundError(f"no prior #{k} for {name!r} under {searched}; available: {', '.join(map(str, ks))}")
    looks_like_path = os.sep in name or name.startswith(".") or re.search(r"\.py$", name)
    where = (
        f"{path} is not a prior folder (no meta.json)"
        if looks_like_path
        else f"no priors for {name!r} under {' or '.join(str(base / folder_name(name)) for base in roots)}"
    )
    raise FileNotFoundError(where)


def load_prior(name_or_path: str | Path, k: int = 1, root: str | Path | None = None) -> Prior:
    """Load a stored prior by env id (``"Hopper-v5"``, ``"dm_control/dog-run-v0"``) or path.

    By id, prior ``#k`` comes from the first root of :func:`search_roots` that holds it (the user
    root, then the shipped priors; only ``root`` when given). A ``root`` that is itself a prior
    folder (:func:`is_prior_folder`) is that prior, whatever ``k``; it must be a prior for
    ``name_or_path``'s env or domain.
    Verifies ``meta.json``'s content hash against the stored texts; raises ``ValueError`` on a
    mismatch and ``FileNotFoundError`` (listing the available ``k``) when nothing matches.
    """
    folder = _resolve(name_or_path, k, root)
    meta = json.loads((folder / "meta.json").read_text(encoding="utf-8"))
    texts = {}
    for name in ("description.py", "analysis.md", "prior.py"):
        file = folder / name
        if not file.is_file():
            raise FileNotFoundError(f"prior folder {folder} is missing {name}")
        texts[name] = file.read_text(encoding="utf-8")
    actual = content_hash(texts["description.py"], texts["analysis.md"], texts["prior.py"])
    if actual != meta.get("content_hash"):
        raise ValueError(
            f"content hash mismatch for prior {folder}: meta.json says {meta.get('content_hash')}, "
            f"files hash to {actual} (the description, analysis or program was edited after saving)"
        )
    for key in ("env_id", "obs_dim", "act_dim", "action_low", "action_high"):
        if key not in meta:
            raise ValueError(f"{folder / 'meta.json'} lacks {key!r}")
    if root is not None and folder == Path(root).expanduser() and not _same_env(meta, str(name_or_path)):
        raise ValueError(f"{folder} holds a prior for {meta['env_id']!r}, not for {str(name_or_path)!r}")
    return Prior(
        path=folder,
        env_id=meta["env_id"],
        k=int(meta.get("k", folder.name if folder.name.isdigit() else 0)),
        source=texts["prior.py"],
        description=texts["description.py"],
        analysis=texts["analysis.md"],
        meta=meta,
    )


def _same_env(meta: dict, env_id: str) -> bool:
    """Whether a prior with ``meta`` serves ``env_id`` (same id, or same DMC domain / folder)."""
    return env_id == meta["env_id"] or folder_name(env_id) in (meta.get("domain"), folder_name(meta["env_id"]))
