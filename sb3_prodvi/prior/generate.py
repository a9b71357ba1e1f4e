"""Ask an OpenAI-compatible chat endpoint for ProDVI priors (docs/method.rst, 'Prior generation', item 3).

Two stages per prior: the *analysis* request (Part A + Part B) and the *code* request (the
code-generation prompt with the analysis appended); with ``repair=N`` the program is then
checked in the sandbox and, while it is rejected, up to N *repair* rounds continue the code
conversation (stages ``repair-1``, ``repair-2``, ...; see :mod:`~sb3_prodvi.prior.repair`) and
``meta.json`` records ``sampling.repair_rounds``. Every request — prompt messages, raw
response, finish reason, model, usage, timestamp, retry errors — is appended to the prior's
``transcript.jsonl`` as it happens, so a failed attempt keeps its transcript: its folder is
renamed ``failed-<k>-<timestamp>/`` with an ``error.txt`` and the number ``k`` stays free.

The client's settings are one :class:`~sb3_prodvi.hyperparams.LLMClientSettings` (``LLM`` by
default; ``prodvi generate`` builds the same object from its flags, so Python and CLI users get
one retry policy). Retries are ours (the SDK client is built with ``max_retries=0``): timeouts,
connection errors, 429 and 5xx are retried up to ``max_retries`` times with exponential backoff
(``backoff_s * 2**attempt``, capped at ``max_backoff_s``); 401/403 and other 4xx fail at once.
A response cut off by the token limit (``finish_reason == "length"``) is a failure.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import os
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sb3_prodvi._extras import require
from sb3_prodvi.hyperparams import LLM, LLMClientSettings, refuse_renamed_keywords
from sb3_prodvi.prior import prompts
from sb3_prodvi.prior.describe import EnvDescription, describe
from sb3_prodvi.prior.extract import ExtractionError, extract_program, strip_think
from sb3_prodvi.prior.repair import Check, RepairOutcome, repair_conversation
from sb3_prodvi.prior.store import Prior, append_transcript, default_root, folder_name, next_k, save_prior


class GenerationError(RuntimeError):
    """A prior could not be generated; ``priors`` holds the ones that were (for ``samples > 1``)."""

    def __init__(self, message: str, priors: list[Prior] | None = None):
        super().__init__(message)
        self.priors = list(priors or [])


class AuthError(GenerationError):
    """The endpoint refused the credentials (401/403); never retried."""


@dataclass(frozen=True)
class ChatReply:
    text: str
    finish_reason: str | None
    model: str | None
    usage: dict | None
    reasoning: str | None = None  # separate reasoning text some servers return (vLLM, DeepSeek)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")


# keywords that became fields of LLMClientSettings; a bare TypeError would not say where they went
_LLM_FIELDS = {
    "timeout": "llm_timeout_s",
    "max_retries": "max_retries",
    "backoff": "backoff_s",
    "max_backoff": "max_backoff_s",
    "temperature": "temperature",
    "api_key_env": "api_key_env",
}


def _refuse_renamed(owner: str, renamed: dict[str, Any]) -> None:
    refuse_renamed_keywords(
        owner, renamed, {old: f"is now llm=dataclasses.replace(LLM, {new}=...)" for old, new in _LLM_FIELDS.items()}
    )


class ChatClient:
    """A chat-completions client with explicit timeout and a visible, bounded retry loop.

    ``llm`` gives the per-request timeout, the retries and their backoff, and the environment
    variable that holds the API key.
    """

    def __init__(self, *, model: str, base_url: str | None = None, llm: LLMClientSettings = LLM, **renamed: Any):
        _refuse_renamed("ChatClient", renamed)
        openai = require("openai", "llm", "generating priors with an LLM")
        if not model:
            raise ValueError("a model name is required (--model)")
        if not isinstance(llm, LLMClientSettings):
            raise TypeError(f"llm must be an LLMClientSettings, got {type(llm).__name__}")
        api_key = os.environ.get(llm.api_key_env)
        if not api_key:
            raise ValueError(
                f"environment variable {llm.api_key_env} is not set: put the API key there "
                "(any non-empty value for endpoints that need none) or pass --api-key-env"
            )
        self._openai = openai
        self.model, self.base_url, self.llm = model, base_url, llm
        self._client = openai.OpenAI(api_key=api_key, base_url=base_url, timeout=llm.llm_timeout_s, max_retries=0)

    def _retryable(self, exc: Exception) -> bool:
        o = self._openai
        if isinstance(exc, (o.AuthenticationError, o.PermissionDeniedError)):
            raise AuthError(f"the endpoint refused the API key ({exc.status_code}): {exc.message}") from exc
        if isinstance(exc, o.APIConnectionError):  # includes APITimeoutError
            return True
        if isinstance(exc, o.APIStatusError):
            return exc.status_code == 429 or exc.status_code >= 500
        return False

    def _delay(self, exc: Exception, attempt: int) -> float:
        """Exponential backoff, stretched to a server's Retry-After (both capped at max_backoff)."""
        delay = self.llm.backoff_s * 2**attempt
        response = getattr(exc, "response", None)
        try:
            delay = max(delay, float(response.headers.get("retry-after"))) if response is not None else delay
        except (TypeError, ValueError):  # header absent or an HTTP date: keep the exponential delay
            pass
        return min(self.llm.max_backoff_s, delay)

    def chat(self, messages: list[dict], *, errors: list[str]) -> ChatReply:
        """One chat completion; failed attempts are described in ``errors`` (appended to)."""
        max_retries = self.llm.max_retries
        for attempt in range(max_retries + 1):
            try:
                resp = self._client.chat.completions.create(
                    model=self.model, messages=messages, temperature=self.llm.temperature, timeout=self.llm.llm_timeout_s
                )
            except Exception as exc:
                if not isinstance(exc, self._openai.OpenAIError):
                    raise
                errors.append(f"attempt {attempt + 1}: {type(exc).__name__}: {exc}")
                retry = self._retryable(exc)
                if not retry:
                    raise GenerationError(f"request failed and is not retried: {type(exc).__name__}: {exc}") from exc
                if attempt == max_retries:
                    raise GenerationError(
                        f"request failed after {attempt + 1} attempts (1 + max_retries={max_retries}); "
                        f"last error: {type(exc).__name__}: {exc}"
                    ) from exc
                time.sleep(self._delay(exc, attempt))
                continue
            if not resp.choices:
                raise GenerationError("the endpoint returned no choices")
            choice = resp.choices[0]
            usage = resp.usage.model_dump() if getattr(resp, "usage", None) is not None else None
            extra = getattr(choice.message, "model_extra", None) or {}
            reasoning = extra.get("reasoning_content") or extra.get("reasoning")
            return ChatReply(
                choice.message.content or "",
                choice.finish_reason,
                resp.model,
                usage,
                reasoning if isinstance(reasoning, str) else None,
            )
        raise AssertionError("unreachable")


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
