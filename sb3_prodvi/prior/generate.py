"""Ask an OpenAI-compatible chat endpoint for ProDVI priors (docs/method.rst, 'Prior generation', item 3).

Two stages per prior: the *analysis* request (Part A + Part B) and the *code* request (the
code-generation prompt with the analysis appended); with ``repair=N`` the program is then
checked in the sandbox and, while it is rejected, up to N *repair* rounds continue the code
conversation (stages ``repair-1``, ``repair-2``, ...; see :mod:`~sb3_prodvi.prior.repair`) and
``meta.json`` records ``sampling.repair_rounds``. Every request — prompt messages, raw
response, finish reason, model, usage, timestamp, retry errors — is appended to the prior's
``transcript.jsonl`` as it happens, so a failed attempt keeps its transcript: its folder is
renamed ``failed-<k>-<timestamp>/`` with an ``error.txt`` and the number ``k`` stays free.

The requests go through :class:`~sb3_prodvi.prior.client.ChatClient` (its timeout, retries and
backoff: :mod:`~sb3_prodvi.prior.client`). A response cut off by the token limit
(``finish_reason == "length"``) is a failure.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import shutil
from pathlib import Path
from typing import Any

from sb3_prodvi.hyperparams import LLM, LLMClientSettings
from sb3_prodvi.prior import prompts
from sb3_prodvi.prior.client import AuthError, ChatClient, GenerationError, _refuse_renamed
from sb3_prodvi.prior.describe import EnvDescription, describe
from sb3_prodvi.prior.extract import ExtractionError, extract_program, strip_think
from sb3_prodvi.prior.repair import Check, RepairOutcome, repair_conversation
from sb3_prodvi.prior.store import Prior, append_transcript, default_root, folder_name, next_k, save_prior


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")


def _request(client: ChatClient, folder: Path, stage: str, prompt: str | list[dict]) -> str:
    """Send one stage's prompt (or whole conversation), record it in the transcript, return the raw reply."""
    messages = [{"role": "user", "content": prompt}] if isinstance(prompt, str) else list(prompt)
    record = {
        "stage": stage,
        "messages": messages,
        "requested_model": client.model,
        "temperature": client.llm.temperature,
        "timestamp": _now(),
    }
    errors: list[str] = []
    try:
        reply = client.chat(messages, errors=errors)
    except GenerationError as exc:
        append_transcript(
            folder,
            {
                **record,
                "response": None,
                "finish_reason": None,
                "model": None,
                "usage": None,
                "errors": errors,
                "error": str(exc),
            },
        )
        raise
    done = {
        **record,
        "response": reply.text,
        "finish_reason": reply.finish_reason,
        "model": reply.model,
        "usage": reply.usage,
        "errors": errors,
    }
    if reply.reasoning:
        done["reasoning"] = reply.reasoning
    append_transcript(folder, done)
    if reply.finish_reason == "length":
        raise GenerationError(f"{stage} response was cut off by the token limit (finish_reason='length')")
    if not strip_think(reply.text):
        raise GenerationError(f"{stage} response is empty")
    return reply.text


def _keep_attempts(folder: Path, outcome: RepairOutcome) -> None:
    """Write each rejected attempt (``attempt-<i>.py``, its report ``attempt-<i>.txt``) into ``folder``."""
    for i, (program, verdict) in enumerate(outcome.attempts):
        if program is not None:
            (folder / f"attempt-{i}.py").write_text(program, encoding="utf-8")
        (folder / f"attempt-{i}.txt").write_text(verdict.report + "\n", encoding="utf-8")


def _checked_program(
    client: ChatClient,
    folder: Path,
    desc: EnvDescription,
    code_prompt: str,
    code_raw: str,
    *,
    repair: int,
    check: Check,
    on_stage=None,
) -> tuple[str, int, str]:
    """The program of ``code_raw`` once the check accepts it, repaired in up to ``repair`` rounds:
    ``(program, rounds used, check summary)``; raises :class:`GenerationError` if never accepted."""

    def send(stage: str, messages: list[dict]) -> str:
        if on_stage:
            on_stage(stage)
        return _request(client, folder, stage, messages)

    outcome = repair_conversation(
        send,
        code_prompt,
        code_raw,
        obs_dim=desc.obs_dim,
        act_dim=desc.act_dim,
        action_low=desc.action_low,
        action_high=desc.action_high,
        rounds=repair,
        check=check,
    )
    if outcome.program is None:
        _keep_attempts(folder, outcome)
        raise GenerationError(
            f"program still rejected after {outcome.rounds} repair round(s) "
            f"({len(outcome.attempts)} programs checked, --repair {repair}); "
            f"last check: {outcome.last.summary}"
        )
    return outcome.program, outcome.rounds, outcome.last.summary


def _one_prior(
    client: ChatClient,
    desc: EnvDescription,
    class_source: str,
    *,
    k: int,
    root: Path,
    sampling: dict,
    on_stage=None,
    repair: int = 0,
    check: Check | None = None,
) -> Prior:
    folder = root / folder_name(desc.env_id) / str(k)
    if folder.exists():
        raise GenerationError(f"{folder} already exists")
    folder.mkdir(parents=True)
    try:
        if on_stage:
            on_stage("analysis")
        analysis_raw = _request(client, folder, "analysis", prompts.analysis_prompt(desc, class_source))
        analysis = strip_think(analysis_raw)
        if on_stage:
            on_stage("code")
        code_prompt = prompts.code_prompt(desc, analysis, class_source)
        code_raw = _request(client, folder, "code", code_prompt)
        if repair > 0:
            if check is None:  # generate_prior refuses this before any request
                raise ValueError("repair > 0 needs a check: pass check=sb3_prodvi.sandbox.sandbox_check")
            program, rounds, summary = _checked_program(
                client, folder, desc, code_prompt, code_raw, repair=repair, check=check, on_stage=on_stage
            )
            sampling = {**sampling, "repair_rounds": rounds, "check": summary}
        else:
            try:
                program = extract_program(code_raw)
            except ExtractionError as exc:
                raise GenerationError(str(exc)) from exc
            sampling = {**sampling, "repair_rounds": 0, "check": "not run (repair=0)"}
        return save_prior(
            desc.env_id,
            k=k,
            source=program,
            description=class_source,
            analysis=analysis + "\n",
            obs_dim=desc.obs_dim,
            act_dim=desc.act_dim,
            action_low=desc.action_low,
            action_high=desc.action_high,
            model=client.model,
            sampling=sampling,
            domain=desc.domain,
            provenance=f"generated by sb3-prodvi from the prompts in prompts/ with model {client.model!r}"
            f" at {client.base_url or 'the default OpenAI endpoint'}",
            root=root,
            overwrite=True,
        )
    except BaseException as exc:
        failed = folder.with_name(f"failed-{k}-{_dt.datetime.now(_dt.timezone.utc):%Y%m%dT%H%M%S%fZ}")
        (folder / "error.txt").write_text(f"{type(exc).__name__}: {exc}\n", encoding="utf-8")
        shutil.move(str(folder), str(failed))
        if isinstance(exc, GenerationError):
            raise type(exc)(f"{exc} (transcript kept in {failed})") from exc
        raise


def generate_prior(
    env_id: str,
    *,
    model: str,
    base_url: str | None = None,
    samples: int = 1,
    llm: LLMClientSettings = LLM,
    root: str | Path | None = None,
    description: str | None = None,
    extra_text: str | None = None,
    progress: bool = True,
    repair: int = 0,
    check: Check | None = None,
    **renamed: Any,
) -> list[Prior]:
    """Generate ``samples`` independent priors for ``env_id`` and store them under ``root``.

    ``llm`` is the client's settings (timeout, retries, backoff, temperature, API-key variable);
    ``meta.json``'s ``sampling`` records them.
    ``description`` replaces the built class text shown to the model (dims and action bounds
    still come from the environment); ``extra_text`` is added to the built description.
    ``root=None`` means the user priors root (:func:`~sb3_prodvi.prior.store.default_root`:
    ``$PRODVI_PRIORS``, else the platform user-data dir), where ``load_prior`` looks first.
    ``repair=N`` checks each program with ``check`` (required then; ``prodvi generate`` passes
    :func:`sb3_prodvi.sandbox.sandbox_check`) and sends a rejected one back to the model for up
    to N repair rounds; ``meta.json``'s ``sampling.repair_rounds`` says how many it took.
    With ``repair=0`` the program is saved unchecked (run ``prodvi check`` on it).
    Raises :class:`GenerationError` if any sample fails (``.priors`` lists those that succeeded;
    their folders stay on disk) and :class:`AuthError` at once on 401/403.
    """
    _refuse_renamed("generate_prior", renamed)
    if int(samples) < 1:
        raise ValueError(f"samples must be >= 1, got {samples!r}")
    if int(repair) < 0:
        raise ValueError(f"repair must be >= 0, got {repair!r}")
    if int(repair) > 0 and check is None:
        raise ValueError("repair > 0 needs a check: pass check=sb3_prodvi.sandbox.sandbox_check")
    desc = describe(env_id, extra_text)
    class_source = description if description and description.strip() else desc.source
    client = ChatClient(model=model, base_url=base_url, llm=llm)
    root = Path(root) if root is not None else default_root()
    from tqdm import tqdm

    done: list[Prior] = []
    failures: list[str] = []
    bar = tqdm(range(int(samples)), desc=f"priors for {env_id}", unit="prior", disable=not progress)
    for i in bar:
        k = next_k(env_id, root)
        sampling = {
            **dataclasses.asdict(llm),
            "samples": int(samples),
            "sample_index": i + 1,
            "base_url": base_url,
            "repair": int(repair),
            "description": "user-supplied" if class_source is not desc.source else "built",
        }
        try:
            done.append(
                _one_prior(
                    client,
                    desc,
                    class_source,
                    k=k,
                    root=root,
                    sampling=sampling,
                    on_stage=lambda s, k=k: bar.set_postfix(k=k, stage=s),
                    repair=int(repair),
                    check=check,
                )
            )
        except AuthError as exc:
            raise AuthError(str(exc), done) from exc
        except GenerationError as exc:
            failures.append(f"sample {i + 1} (k={k}): {exc}")
    bar.close()
    if failures:
        raise GenerationError(f"{len(failures)} of {samples} priors failed: " + " | ".join(failures), done)
    return done


def llm_settings_from_args(args) -> LLMClientSettings:
    """``LLM`` with the CLI's ``--llm-timeout``, ``--max-retries``, ``--temperature`` and
    ``--api-key-env`` (each absent or None: the settings' own value)."""
    flags = {
        "llm_timeout_s": "llm_timeout",
        "max_retries": "max_retries",
        "temperature": "temperature",
        "api_key_env": "api_key_env",
    }
    changes = {field: getattr(args, flag) for field, flag in flags.items() if getattr(args, flag, None) is not None}
    return dataclasses.replace(LLM, **changes)


def generate_from_args(args, check: Check | None = None) -> int:
    """``prodvi generate``: generate priors from parsed CLI arguments; 0 on success, 1 on failure.
    ``check`` judges programs when ``args.repair`` > 0 (the CLI passes the sandbox's)."""
    description = None
    if getattr(args, "description_file", None):
        description = Path(args.description_file).read_text(encoding="utf-8")
    try:
        priors = generate_prior(
            args.env,
            model=args.model,
            base_url=args.base_url,
            samples=args.samples,
            llm=llm_settings_from_args(args),
            root=args.out,
            description=description,
            extra_text=getattr(args, "text", None),
            repair=getattr(args, "repair", 0),
            check=check,
        )
    except GenerationError as exc:
        for prior in exc.priors:
            print(f"saved {prior.path}")
        print(f"prodvi generate: error: {exc}", flush=True)
        return 1
    for prior in priors:
        rounds = prior.meta.get("sampling", {}).get("repair_rounds", 0)
        print(
            f"saved {prior.path}  (content hash {prior.content_hash[:12]}"
            + (f", {rounds} repair round(s)" if rounds else "")
            + ")"
        )
    return 0
