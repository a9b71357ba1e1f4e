"""What a sandbox worker is started with, and the account of which isolation took effect.

The worker's script and its clean environment (:data:`WORKER_ENV`: nothing inherited), the
rlimits applied between fork and exec (:func:`preexec_limits`), the unprivileged uid it drops
to (:func:`nobody_ids`), the sealed shared-memory block (:func:`shared_block`), and
:func:`describe_protections`, which turns a worker's own report into ``PriorSandbox.protections``.
Used by :mod:`sb3_prodvi.sandbox.process` (which re-exports ``WORKER_SCRIPT`` and ``WORKER_ENV``).
"""

from __future__ import annotations

import os
import pwd
import resource
import tempfile

WORKER_SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "worker.py")
# One BLAS thread: workers are the parallelism, and RLIMIT_NPROC 0 forbids threads anyway.
# The malloc tunables keep numpy's large temporaries on the heap instead of a fresh mmap
# (and page faults) per array: a batched prior runs ~1.5x faster with them.
WORKER_ENV = {
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "GLIBC_TUNABLES": "glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=134217728",
}


def nobody_ids() -> tuple[int, int]:
    """(uid, gid) of the unprivileged user the worker drops to when started as root."""
    try:
        entry = pwd.getpwnam("nobody")
        return entry.pw_uid, entry.pw_gid
    except KeyError:
        return 65534, 65534


def preexec_limits(memory_bytes: int, cpu_seconds: int, max_open_files: int):
    """Runs in the child between fork and exec: limits that must hold from the first byte.

    Only setrlimit calls: code between fork and exec must stay trivial when the parent has
    threads (torch). The network namespace is the worker's own first act (worker.py).
    """

    limits = [
        (resource.RLIMIT_CORE, 0),
        (resource.RLIMIT_CPU, cpu_seconds),
        # RLIMIT_DATA, not RLIMIT_AS: numpy/OpenBLAS reserve large virtual ranges
        (resource.RLIMIT_DATA, memory_bytes),
        (resource.RLIMIT_FSIZE, 0),
        (resource.RLIMIT_NOFILE, max_open_files),
    ]

    def apply() -> None:
        for which, value in limits:
            hard = value + 5 if which == resource.RLIMIT_CPU else value  # SIGXCPU, then SIGKILL
            try:
                resource.setrlimit(which, (value, hard))
            except (ValueError, OSError):
                pass  # an OS without this limit; the worker still runs

    return apply


def shared_block(size: int) -> tuple[int, bool]:
    """An fd of ``size`` bytes to mmap in both processes; True if sealed against resizing.

    Sealing matters: a worker that could shrink the block would make the parent's next read
    of the mapping raise SIGBUS.
    """
    if hasattr(os, "memfd_create"):
        import fcntl

        fd = os.memfd_create("prodvi-sandbox", os.MFD_CLOEXEC | os.MFD_ALLOW_SEALING)
        os.ftruncate(fd, size)
        fcntl.fcntl(fd, fcntl.F_ADD_SEALS, fcntl.F_SEAL_SHRINK | fcntl.F_SEAL_GROW | fcntl.F_SEAL_SEAL)
        return fd, True
    handle = tempfile.TemporaryFile()
    fd = os.dup(handle.fileno())
    handle.close()
    os.ftruncate(fd, size)
    return fd, False


def describe_protections(rep: dict, *, timeout: float, shm_sealed: bool, restricted_builtins: bool, static_gate: bool) -> dict:
    """Which isolation measures took effect, from a worker's own (ready) report."""
    abi = int(rep.get("landlock_abi", 0))
    netns = bool(rep.get("netns_isolated"))
    rlimits = rep.get("rlimits")
    lim = rlimits if isinstance(rlimits, dict) else {}

    def limit(name: str) -> int | None:  # None = unlimited or unknown
        value = lim.get(name, -1)
        return value if isinstance(value, int) and value >= 0 else None

    data = limit("data")
    return {
        "separate_process": True,
        "scratch_cwd": True,
        "environment": sorted(WORKER_ENV),  # nothing inherited: no keys, no tokens
        "wall_clock_kill_s": timeout,
        "rlimit_cpu_s": limit("cpu"),
        "rlimit_data_mb": None if data is None else data >> 20,
        "rlimit_fsize_zero": limit("fsize") == 0,
        "rlimit_core_zero": limit("core") == 0,
        "rlimit_nofile": limit("nofile"),
        "rlimit_nproc_zero": bool(rep.get("nproc_zero")),
        "uid_dropped": bool(rep.get("uid_dropped")),
        "worker_uid": rep.get("uid"),
        "no_new_privs": bool(rep.get("no_new_privs")),
        "network_namespace": netns,
        "landlock_abi": abi,
        "landlock_filesystem": abi >= 1,
        "landlock_tcp": abi >= 4,
        "landlock_signals": abi >= 6,
        "network_cut": netns or abi >= 4,
        "sealed_shared_memory": shm_sealed,
        "restricted_builtins": restricted_builtins,
        "static_gate": static_gate,
    }
