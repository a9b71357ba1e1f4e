"""The OpenAI-compatible chat client of :mod:`~sb3_prodvi.prior.generate`: one chat completion with an
explicit timeout and a visible, bounded retry loop, and the errors generation raises.

The client's settings are one :class:`~sb3_prodvi.hyperparams.LLMClientSettings` (``LLM`` by
default; ``prodvi generate`` builds the same object from its flags, so Python and CLI users get
one retry policy). Retries are ours (the SDK client is built with ``max_retries=0``): timeouts,
connection errors, 429 and 5xx are retried up to ``max_retries`` times with exponential backoff
(``backoff_s * 2**attempt``, capped at ``max_backoff_s``); 401/403 and other 4xx fail at once.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

from sb3_prodvi._extras import require
from sb3_prodvi.hyperparams import LLM, LLMClientSettings, refuse_renamed_keywords
from sb3_prodvi.prior.store import Prior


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
