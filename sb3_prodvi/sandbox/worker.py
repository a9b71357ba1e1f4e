"""Sandbox worker: runs one untrusted prior program in its own, locked-down process.

Started by :mod:`sb3_prodvi.sandbox.process` as
``python -I -S -B _worker.py SITE REQ RESP SHM NET MAX_MESSAGE_BYTES`` with a clean environment and rlimits.
It imports only numpy, math and the standard library. The order of its life matters:

0. (NET=1) enter a fresh network namespace while still single-threaded;
1. import numpy (and the numpy submodules a program may use) while files can still be read;
2. read the ``init`` request (program source, dims, options) and compile the program;
3. harden itself: drop to an unprivileged uid, ``no_new_privs``, Landlock (no filesystem
   access outside a scratch dir, no TCP, no signals out), ``RLIMIT_NPROC`` 0, fds 0-2 to
   /dev/null, restricted builtins;
4. only then execute the program and serve ``eval`` requests until ``exit`` or EOF.

The protocol (framing, shared-memory slots) is :mod:`sb3_prodvi.sandbox.worker_protocol`, the
hardening of step 3 :mod:`sb3_prodvi.sandbox.worker_hardening`; this module evaluates the
program on the rows of a request. ``-I -S`` leave neither the package nor this directory on
``sys.path`` (and importing the package would load far more than the standard library), so the
two are loaded from their files next to this one, at start-up, while files can still be read.
"""

from __future__ import annotations

import importlib.util
import math
import mmap
import os
import signal
import sys
import time
from types import ModuleType
from typing import TYPE_CHECKING


def _load_sibling(name: str) -> ModuleType:
    """The module ``name`` of this directory, executed from its file (no ``sys.path`` entry)."""
    spec = importlib.util.spec_from_file_location(
        f"_prodvi_sandbox_{name}", os.path.join(os.path.dirname(os.path.abspath(__file__)), f"{name}.py")
    )
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load the sandbox module {name} next to {__file__}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


if TYPE_CHECKING:
    from sb3_prodvi.sandbox import worker_hardening as hardening
    from sb3_prodvi.sandbox import worker_protocol as protocol
else:
    protocol, hardening = _load_sibling("worker_protocol"), _load_sibling("worker_hardening")


# --- evaluation ------------------------------------------------------------------------------
def _check_row(np, out, obs_dim: int):
    arr = np.asarray(out)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"output dtype {arr.dtype} is not numeric")
    if arr.shape != (obs_dim,):
        raise ValueError(f"output shape {arr.shape}, expected ({obs_dim},)")
    arr = arr.astype(np.float64)
    if not np.isfinite(arr).all():
        raise ValueError(f"non-finite output at dims {np.flatnonzero(~np.isfinite(arr))[:8].tolist()}")
    return arr


def _describe(exc: BaseException) -> str:
    try:
        return f"{type(exc).__name__}: {exc}"[:300]
    except BaseException:  # an exception whose __str__ itself fails
        return "an exception that cannot be printed"


def _eval_per_sample(np, fn, obs, act, out, ok, errors: list, max_errors: int) -> None:
    obs_dim = obs.shape[1]
    for i in range(obs.shape[0]):
        try:
            out[i] = _check_row(np, fn(obs[i].copy(), act[i].copy()), obs_dim)
            ok[i] = 1
        except BaseException as exc:  # the program may raise anything, SystemExit included
            out[i] = math.nan
            ok[i] = 0
            if len(errors) < max_errors:
                errors.append([i, _describe(exc)])


def _eval_batch(np, fn, obs, act, out, ok, errors: list, max_errors: int) -> bool:
    """One call on the whole batch; False (and nothing written) if it fails as a whole.

    The inputs are read-only views of shared memory (no copy: batched mode is about
    throughput); a program that writes into its inputs fails here and runs per sample.
    """
    n, obs_dim = obs.shape
    obs_view, act_view = obs.view(), act.view()
    obs_view.flags.writeable = act_view.flags.writeable = False
    try:
        res = np.asarray(fn(obs_view, act_view))
        if res.dtype.kind not in "iuf":
            raise TypeError(f"batch output dtype {res.dtype} is not numeric")
        if res.shape != (n, obs_dim):
            raise ValueError(f"batch output shape {res.shape}, expected ({n}, {obs_dim})")
    except BaseException as exc:
        errors.append([-1, f"batch call: {_describe(exc)}"])
        return False
    out[:] = res
    finite = protocol.finite_rows(np, out)
    ok[:] = finite
    if not finite.all():
        out[~finite] = math.nan
    for i in np.flatnonzero(~finite)[: max_errors - len(errors)]:
        errors.append([int(i), "non-finite output"])
    return True


def _serve(np, fn, init: dict, shm: mmap.mmap, req_fd: int, resp_fd: int, sink, max_bytes: int) -> None:
    cap, od, ad = init["capacity"], init["obs_dim"], init["act_dim"]
    max_errors = int(init["max_errors"])  # SANDBOX.max_request_errors, from the parent
    slots = [protocol.slot_views(np, shm, k, cap, od, ad) for k in range(init["slots"])]
    while True:
        req = protocol.read_message(req_fd, max_bytes)
        if req is None or req.get("cmd") != "eval":
            return
        n, slot = int(req["n"]), int(req.get("slot", 0))
        if not (0 < n <= cap and 0 <= slot < len(slots)):
            protocol.write_message(resp_fd, {"ok": False, "error": f"bad request: {n} rows in slot {slot}"})
            continue
        obs, act, out, ok = (a[:n] for a in slots[slot])
        errors: list = []
        start = time.perf_counter()
        mode = req.get("mode", "sample")
        if mode == "batch" and not _eval_batch(np, fn, obs, act, out, ok, errors, max_errors):
            mode = "sample-fallback"  # one bad row must not fail the whole chunk
            _eval_per_sample(np, fn, obs, act, out, ok, errors, max_errors)
        elif mode != "batch":
            _eval_per_sample(np, fn, obs, act, out, ok, errors, max_errors)
        protocol.write_message(
            resp_fd,
            {
                "ok": True,
                "slot": slot,
                "mode": mode,
                "errors": errors[: max_errors + 1],
                "seconds": time.perf_counter() - start,
                "printed": sink.bytes_written,
            },
        )


def main(argv: list[str]) -> int:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # file writes fail with EFBIG, not a kill
    site_dir, req_fd, resp_fd, shm_fd = argv[1], int(argv[2]), int(argv[3]), int(argv[4])
    max_bytes = int(argv[6])  # SANDBOX.max_message_bytes, from the parent: it bounds the init message too
    if argv[5] == "1" and sys.platform.startswith("linux"):
        hardening.attempt(hardening.unshare_network)
    sys.path.insert(0, site_dir)
    import numpy as np

    for sub in ("linalg", "fft", "random", "polynomial"):  # lazy in numpy 2: load them now
        __import__(f"numpy.{sub}")
    np.seterr(all="ignore")
    import warnings

    warnings.simplefilter("ignore")
    protocol.write_message(resp_fd, {"hello": True})  # started: the parent's clock for the program begins
    init = protocol.read_message(req_fd, max_bytes)
    if init is None or init.get("cmd") != "init":
        return 3
    try:
        shm = mmap.mmap(shm_fd, init["shm_size"])
        code = compile(init["source"], "<prior>", "exec")
        netns = os.readlink("/proc/self/ns/net") if os.path.exists("/proc/self/ns/net") else ""
        protections = hardening.harden(init)
        protections["netns_isolated"] = bool(netns) and netns != init.get("parent_netns")
    except BaseException as exc:
        protocol.write_message(resp_fd, {"ok": False, "error": f"worker setup failed: {_describe(exc)}"})
        return 4
    sink = hardening.DiscardingStream()
    sys.stdout = sys.stderr = sink
    namespace: dict = {
        "__name__": "prior",
        "__builtins__": (hardening.restricted_builtins(np, sink) if init.get("guards", True) else __builtins__),
    }
    try:
        exec(code, namespace)  # untrusted code runs from here on
        fn = namespace.get("do_simulation")
        if not callable(fn):
            raise TypeError("the program defines no callable do_simulation")
    except BaseException as exc:
        protocol.write_message(resp_fd, {"ok": False, "error": f"program failed to load: {_describe(exc)}"})
        return 5
    protocol.write_message(resp_fd, {"ok": True, "protections": protections})
    _serve(np, fn, init, shm, req_fd, resp_fd, sink, max_bytes)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
