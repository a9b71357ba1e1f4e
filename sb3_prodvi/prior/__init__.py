"""Stage 1 of the prior pipeline: what the LLM sees and writes (SPEC §3.1–3.4). No torch.

* :mod:`~sb3_prodvi.prior.describe` — env → Python-class description (helpers:
  ``_class_text``, ``_mj_format``, ``_dmc_describe``);
* :mod:`~sb3_prodvi.prior.prompts` — the prompt templates, filled;
* :mod:`~sb3_prodvi.prior.generate` — the OpenAI-compatible client and its transcripts;
* :mod:`~sb3_prodvi.prior.extract` — the program out of a raw response;
* :mod:`~sb3_prodvi.prior.store` — a :class:`Prior` on disk, :func:`load_prior`.

Running a program is :mod:`sb3_prodvi.sandbox` (stage 2), distilling it is
:mod:`sb3_prodvi.distill` (stage 3); nothing here imports either. Names are resolved lazily
(module ``__getattr__``), so ``import sb3_prodvi.prior`` costs nothing. For code written before
the split, ``sb3_prodvi.prior`` still answers the sandbox and distillation names it used to
hold (``PriorSandbox``, ``check_prior``, ``pretrain_from_prior``, ...); they are imported from
their stage on first use (the distillation names import torch then).
"""

from __future__ import annotations

import importlib

_STAGE1 = {
    "Prior": "store", "load_prior": "store", "save_prior": "store", "available_ks": "store",
    "next_k": "store", "EnvDescription": "describe", "describe": "describe",
    "describe_env": "describe", "generate_prior": "generate", "GenerationError": "generate",
    "AuthError": "generate", "extract_program": "extract", "ExtractionError": "extract",
}
# names of the later stages that lived here before the split (issue 7, item 10)
_MOVED = {
    **dict.fromkeys(("PriorSandbox", "PriorRejected", "EvalResult", "GateResult", "static_check",
                     "CheckReport", "check_prior", "check_from_args", "summarise_errors"),
                    "sb3_prodvi.sandbox"),
    **dict.fromkeys(("pretrain_from_prior", "apply_prior", "shrink_and_perturb", "PretrainReport",
                     "pretrain_state_action_modules", "SyntheticTransitions", "synthetic_loss"),
                    "sb3_prodvi.distill"),
}

__all__ = sorted(_STAGE1)  # `import *` stays torch-free: the moved names are not in it


def __getattr__(name: str):
    if name in _STAGE1:
        module = importlib.import_module(f"sb3_prodvi.prior.{_STAGE1[name]}")
    elif name in _MOVED:
        module = importlib.import_module(_MOVED[name])
    else:
        raise AttributeError(f"module 'sb3_prodvi.prior' has no attribute {name!r}")
    return getattr(module, name)


def __dir__() -> list[str]:
    return sorted({*globals(), *_STAGE1, *_MOVED})
