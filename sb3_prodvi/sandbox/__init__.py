"""Stage 2 of the prior pipeline: running an untrusted prior program (docs/method.rst, 'Executing a prior'). No torch.

* :mod:`~sb3_prodvi.sandbox.gate` — the static check before anything runs;
* :mod:`~sb3_prodvi.sandbox.worker` / :mod:`~sb3_prodvi.sandbox.process` — the isolated
  worker process and its parent side (limits, clock, protocol); the worker's
  :mod:`~sb3_prodvi.sandbox.worker_protocol` (frames, shared-memory slots, shared by both sides)
  and :mod:`~sb3_prodvi.sandbox.worker_hardening` (its lock-down), and
  :mod:`~sb3_prodvi.sandbox.isolation` (what the parent starts it with);
* :mod:`~sb3_prodvi.sandbox.pool` — :class:`PriorSandbox`, the facade that evaluates
  ``do_simulation`` on batches, over :mod:`~sb3_prodvi.sandbox.worker_pool` (:class:`WorkerPool`)
  and :mod:`~sb3_prodvi.sandbox.chunks` (:func:`run_chunks`: a batch cut into chunks, one worker
  request each);
* :mod:`~sb3_prodvi.sandbox.results` — :class:`EvalResult`, :class:`PriorRejected`, error summaries;
* :mod:`~sb3_prodvi.sandbox.inputs` — the prior's input distribution;
* :mod:`~sb3_prodvi.sandbox.check` — ``prodvi check``: the report on a prior, and
  :func:`sandbox_check`, the check the faces pass to the repair loop and to ``seal_prior``.

Every limit and isolation switch comes from one :class:`~sb3_prodvi.hyperparams.SandboxSettings`
(``SANDBOX`` by default). Imports only :mod:`sb3_prodvi.prior` (stage 1),
:mod:`sb3_prodvi.hyperparams`, numpy and the standard library.
"""

from sb3_prodvi.sandbox.check import (
    CheckReport,
    check_from_args,
    check_prior,
    load_bare_program,
    sandbox_check,
    sandbox_settings_from_args,
)
from sb3_prodvi.sandbox.gate import GateResult, static_check
from sb3_prodvi.sandbox.inputs import sample_inputs
from sb3_prodvi.sandbox.pool import EvalResult, PriorRejected, PriorSandbox, summarise_errors

__all__ = [
    "CheckReport",
    "EvalResult",
    "GateResult",
    "PriorRejected",
    "PriorSandbox",
    "check_from_args",
    "check_prior",
    "load_bare_program",
    "sample_inputs",
    "sandbox_check",
    "sandbox_settings_from_args",
    "static_check",
    "summarise_errors",
]
