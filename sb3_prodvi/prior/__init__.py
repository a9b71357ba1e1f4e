"""Stage 1 of the prior pipeline: what the LLM sees and writes (docs/method.rst, 'Prior generation'). No torch.

* :mod:`~sb3_prodvi.prior.describe` — env → Python-class description (helpers:
  ``_class_text``, ``_mj_format``, ``_dmc_describe``);
* :mod:`~sb3_prodvi.prior.prompts` — the prompt templates, filled;
* :mod:`~sb3_prodvi.prior.generate` — the two requests per prior and their transcripts;
* :mod:`~sb3_prodvi.prior.client` — the OpenAI-compatible client (timeout, retries, backoff);
* :mod:`~sb3_prodvi.prior.extract` — the program out of a raw response;
* :mod:`~sb3_prodvi.prior.store` — a :class:`Prior` on disk, :func:`load_prior`;
* :mod:`~sb3_prodvi.prior.seal` — sealing a hand-written prior (``prodvi seal``).

Running a program is :mod:`sb3_prodvi.sandbox` (stage 2), distilling it is
:mod:`sb3_prodvi.distill` (stage 3); nothing here imports or names either (where stage 1 needs
a check, the repair loop and ``seal_prior``, the caller passes it in). Names are resolved lazily
(module ``__getattr__``, from this package's own modules only), so ``import sb3_prodvi.prior``
costs nothing.
"""

from __future__ import annotations

import importlib

_STAGE1 = {
    "Prior": "store",
    "load_prior": "store",
    "save_prior": "store",
    "available_ks": "store",
    "next_k": "store",
    "EnvDescription": "describe",
    "describe": "describe",
    "describe_env": "describe",
    "generate_prior": "generate",
    "GenerationError": "generate",
    "AuthError": "generate",
    "extract_program": "extract",
    "ExtractionError": "extract",
}
__all__ = sorted(_STAGE1)


def __getattr__(name: str):
    if name not in _STAGE1:
        raise AttributeError(f"module 'sb3_prodvi.prior' has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_STAGE1[name]}"), name)


def __dir__() -> list[str]:
    return sorted({*globals(), *_STAGE1})
