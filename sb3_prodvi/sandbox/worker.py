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

Protocol (dedicated pipe fds, never stdin/stdout, so a program's prints cannot corrupt it):
every message is ``b"PDVI" + uint32 length + JSON``. The worker says ``hello`` once numpy is
imported; ``init`` is answered by ``ok`` + protections (or an error); each ``eval`` (rows,
slot, mode) by ``ok`` + ``[row, message]`` error pairs (row -1: the batch call as a whole);
``exit`` or EOF ends the worker. Arrays travel through a shared memory
block (fd ``SHM``) of ``slots`` slots, each laid out as obs | act | next_obs | ok-mask with
``capacity`` rows; two slots let the parent fill one while the worker computes the other.
"""

from __future__ import annotations

import ctypes  # imported before the uid drop: afterwards the stdlib may be unreadable
import json
import math
import mmap
import os
import resource
import signal
import struct
import sys
import time

MAGIC = b"PDVI"
HEADER = struct.Struct("<4sI")

# numpy names the in-process importer refuses (the static gate refuses more)
_DENIED_NUMPY_NAMES = frozenset(
    {
        "lib",
        "ctypeslib",
        "f2py",
        "distutils",
        "testing",
        "core",
        "load",
        "save",
        "savez",
        "savez_compressed",
        "savetxt",
        "loadtxt",
        "genfromtxt",
        "fromfile",
        "memmap",
        "DataSource",
    }
)
_SAFE_BUILTINS = (
    "abs all any ascii bin bool bytearray bytes callable chr classmethod complex dict divmod "
    "enumerate filter float format frozenset hasattr hash hex id int isinstance issubclass "
    "iter len list map max min next object oct ord pow property range repr reversed round set "
    "slice sorted staticmethod str sum super tuple type zip True False None Ellipsis "
    "NotImplemented __build_class__"
).split()


# --- framing (also imported by the parent) ------------------------------------------------
def encode_message(obj: dict) -> bytes:
    body = json.dumps(obj, allow_nan=False).encode()
    return HEADER.pack(MAGIC, len(body)) + body


def _read_exact_blocking(fd: int, n: int) -> bytes | None:
    chunks, got = [], 0
    while got < n:
        chunk = os.read(fd, n - got)
        if not chunk:
            return None
        chunks.append(chunk)
        got += len(chunk)
    return b"".join(chunks)


def _recv(fd: int, max_bytes: int) -> dict | None:
    head = _read_exact_blocking(fd, HEADER.size)
    if head is None:
        return None
    magic, length = HEADER.unpack(head)
    if magic != MAGIC or length > max_bytes:
        return None
    body = _read_exact_blocking(fd, length)
    return None if body is None else json.loads(body)


def _send(fd: int, obj: dict) -> None:
    data = encode_message(obj)
    while data:
        data = data[os.write(fd, data) :]


# --- hardening -----------------------------------------------------------------------------
class _DiscardingStream:
    """Stands in for sys.stdout/stderr: counts what the program prints and drops it."""

    def __init__(self) -> None:
        self.bytes_written = 0

    def write(self, text: str) -> int:
        self.bytes_written += len(text)
        return len(text)

    def flush(self) -> None:
        pass


def _unshare_network() -> None:
    """Move into a fresh, empty network namespace (no interfaces but a down loopback).

    Must run while the process is single-threaded (before numpy starts BLAS threads). As
    root a network namespace alone; otherwise inside a new user namespace, which grants no
    rights outside it. Failure is fine: the parent compares namespaces afterwards.
    """
    clone_newuser, clone_newnet = 0x10000000, 0x40000000
    libc = ctypes.CDLL(None, use_errno=True)
    flags = clone_newnet if os.geteuid() == 0 else clone_newuser | clone_newnet
    libc.unshare(flags)


def _drop_privileges(uid: int, gid: int) -> bool:
    if os.getuid() != 0:
        return False
    os.setgroups([])
    os.setgid(gid)
    os.setuid(uid)
    return os.getuid() == uid


def _landlock(scratch_dir: str | None) -> int:
    """Deny all filesystem access except beneath ``scratch_dir``, TCP and outbound signals.

    Returns the Landlock ABI used, 0 where the kernel lacks Landlock. Already-open fds
    (protocol pipes, shared memory) keep working; imported modules are already in memory.
    """
    libc = ctypes.CDLL(None, use_errno=True)
    libc.syscall.restype = ctypes.c_long
    sys_create, sys_add_rule, sys_restrict = 444, 445, 446  # same numbers on all arches
    abi = libc.syscall(sys_create, None, ctypes.c_size_t(0), ctypes.c_uint32(1))
    if abi < 1:
        return 0
    fs_bits = {1: 13, 2: 14, 3: 15, 4: 15, 5: 16}.get(abi, 16)
    handled_fs = (1 << fs_bits) - 1
    handled_net = 0b11 if abi >= 4 else 0  # BIND_TCP | CONNECT_TCP
    scoped = 0b11 if abi >= 6 else 0  # abstract unix sockets | signals

    class RulesetAttr(ctypes.Structure):
        _fields_ = [("fs", ctypes.c_uint64), ("net", ctypes.c_uint64), ("scoped", ctypes.c_uint64)]

    class PathBeneath(ctypes.Structure):
        _pack_ = 1
        _fields_ = [("allowed", ctypes.c_uint64), ("parent_fd", ctypes.c_int32)]

    attr = RulesetAttr(handled_fs, handled_net, scoped)
    size = 8 if abi < 4 else (16 if abi < 6 else 24)
    ruleset = libc.syscall(sys_create, ctypes.byref(attr), ctypes.c_size_t(size), ctypes.c_uint32(0))
    if ruleset < 0:
        return 0
    try:
        if scratch_dir:
            dir_fd = os.open(scratch_dir, os.O_PATH | os.O_DIRECTORY)
            try:
                rule = PathBeneath(handled_fs & ~1, dir_fd)  # everything but EXECUTE
                libc.syscall(sys_add_rule, ruleset, 1, ctypes.byref(rule), ctypes.c_uint32(0))
            finally:
                os.close(dir_fd)
        if libc.syscall(sys_restrict, ruleset, ctypes.c_uint32(0)) != 0:
            return 0
    finally:
        os.close(ruleset)
    return abi


def _no_new_privs() -> bool:
    libc = ctypes.CDLL(None, use_errno=True)
    return libc.prctl(38, 1, 0, 0, 0) == 0  # PR_SET_NO_NEW_PRIVS


def _restricted_builtins(np, sink: _DiscardingStream) -> dict:
    """Whitelisted builtins; ``__import__`` hands out only numpy (some parts) and math."""
    import builtins

    real_import = builtins.__import__

    def guarded_import(name, globals=None, locals=None, fromlist=(), level=0):
        top, _, rest = name.partition(".")
        if level != 0 or top not in ("numpy", "math"):
            raise ImportError(f"import of {name!r} is not allowed in a prior program")
        if rest.split(".")[0] in _DENIED_NUMPY_NAMES or any(
            f in _DENIED_NUMPY_NAMES or f.startswith("_") for f in (fromlist or ())
        ):
            raise ImportError(f"import from {name!r} of a denied name")
        return real_import(name, globals, locals, fromlist, level)

    def guarded_print(*args, sep=" ", end="\n", file=None, flush=False):
        sink.write(sep.join(map(str, args)) + end)

    safe = {name: getattr(builtins, name) for name in _SAFE_BUILTINS}
    for name in dir(builtins):  # every exception class, so programs may raise/catch them
        obj = getattr(builtins, name)
        if isinstance(obj, type) and issubclass(obj, BaseException):
            safe[name] = obj
    safe["__import__"] = guarded_import
    safe["print"] = guarded_print
    return safe


def _redirect_std_fds(devnull: int) -> None:
    for fd in (0, 1, 2):
        os.dup2(devnull, fd)
    os.close(devnull)


def _attempt(step, *args, default=False):
    """Run one hardening step; a step the OS does not offer degrades to ``default``."""
    try:
        return step(*args)
    except (OSError, AttributeError, ValueError):
        return default


def _harden(init: dict) -> dict:
    """Lock the worker down before any untrusted code runs; report what took effect."""
    protections: dict = {}
    devnull = os.open(os.devnull, os.O_RDWR)  # before Landlock, which would refuse it
    if init.get("drop_uid") is not None:
        protections["uid_dropped"] = _attempt(_drop_privileges, init["drop_uid"], init["drop_gid"])
    protections["uid"] = os.getuid()
    protections["no_new_privs"] = _attempt(_no_new_privs)
    linux = sys.platform.startswith("linux")
    protections["landlock_abi"] = (
        _attempt(_landlock, init.get("scratch_dir"), default=0) if init.get("landlock") and linux else 0
    )
    # root ignores RLIMIT_NPROC, hence after the uid drop; 0 = no fork and no new threads
    protections["nproc_zero"] = _attempt(resource.setrlimit, resource.RLIMIT_NPROC, (0, 0)) is None
    protections["rlimits"] = {  # as they are, not as requested (-1 = unlimited)
        name.lower(): resource.getrlimit(getattr(resource, f"RLIMIT_{name}"))[0]
        for name in ("CPU", "DATA", "FSIZE", "NOFILE", "CORE", "NPROC")
        if hasattr(resource, f"RLIMIT_{name}")
    }
    _redirect_std_fds(devnull)
    return protections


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


def finite_rows(np, a):
    """Boolean mask of the rows of ``a`` (n, d) that are all finite.

    The whole-array test first: a reduction along short rows is ~10x slower, and almost
    every batch is entirely finite.
    """
    finite = np.isfinite(a)
    if finite.all():
        return np.ones(len(a), dtype=bool)
    return finite.all(axis=1)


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
    finite = finite_rows(np, out)
    ok[:] = finite
    if not finite.all():
        out[~finite] = math.nan
    for i in np.flatnonzero(~finite)[: max_errors - len(errors)]:
        errors.append([int(i), "non-finite output"])
    return True


def slot_bytes(cap: int, od: int, ad: int) -> int:
    """Bytes of one shared-memory slot: obs | act | next_obs (float64) | ok mask (uint8)."""
    return -(-(cap * (2 * od + ad) * 8 + cap) // 64) * 64  # 64-byte aligned slots


def slot_views(np, buf, slot: int, cap: int, od: int, ad: int):
    """(obs, act, next_obs, ok) arrays of ``slot`` in the shared block ``buf``."""
    base = slot * slot_bytes(cap, od, ad)
    obs = np.frombuffer(buf, np.float64, cap * od, base).reshape(cap, od)
    act = np.frombuffer(buf, np.float64, cap * ad, base + cap * od * 8).reshape(cap, ad)
    out = np.frombuffer(buf, np.float64, cap * od, base + cap * (od + ad) * 8).reshape(cap, od)
    ok = np.frombuffer(buf, np.uint8, cap, base + cap * (2 * od + ad) * 8)
    return obs, act, out, ok


def _serve(np, fn, init: dict, shm: mmap.mmap, req_fd: int, resp_fd: int, sink, max_bytes: int) -> None:
    cap, od, ad = init["capacity"], init["obs_dim"], init["act_dim"]
    max_errors = int(init["max_errors"])  # SANDBOX.max_request_errors, from the parent
    slots = [slot_views(np, shm, k, cap, od, ad) for k in range(init["slots"])]
    while True:
        req = _recv(req_fd, max_bytes)
        if req is None or req.get("cmd") != "eval":
            return
        n, slot = int(req["n"]), int(req.get("slot", 0))
        if not (0 < n <= cap and 0 <= slot < len(slots)):
            _send(resp_fd, {"ok": False, "error": f"bad request: {n} rows in slot {slot}"})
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
        _send(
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
        _attempt(_unshare_network)
    sys.path.insert(0, site_dir)
    import numpy as np

    for sub in ("linalg", "fft", "random", "polynomial"):  # lazy in numpy 2: load them now
        __import__(f"numpy.{sub}")
    np.seterr(all="ignore")
    import warnings

    warnings.simplefilter("ignore")
    _send(resp_fd, {"hello": True})  # started: the parent's clock for the program begins
    init = _recv(req_fd, max_bytes)
    if init is None or init.get("cmd") != "init":
        return 3
    try:
        shm = mmap.mmap(shm_fd, init["shm_size"])
        code = compile(init["source"], "<prior>", "exec")
        netns = os.readlink("/proc/self/ns/net") if os.path.exists("/proc/self/ns/net") else ""
        protections = _harden(init)
        protections["netns_isolated"] = bool(netns) and netns != init.get("parent_netns")
    except BaseException as exc:
        _send(resp_fd, {"ok": False, "error": f"worker setup failed: {_describe(exc)}"})
        return 4
    sink = _DiscardingStream()
    sys.stdout = sys.stderr = sink
    namespace: dict = {
        "__name__": "prior",
        "__builtins__": (_restricted_builtins(np, sink) if init.get("guards", True) else __builtins__),
    }
    try:
        exec(code, namespace)  # untrusted code runs from here on
        fn = namespace.get("do_simulation")
        if not callable(fn):
            raise TypeError("the program defines no callable do_simulation")
    except BaseException as exc:
        _send(resp_fd, {"ok": False, "error": f"program failed to load: {_describe(exc)}"})
        return 5
    _send(resp_fd, {"ok": True, "protections": protections})
    _serve(np, fn, init, shm, req_fd, resp_fd, sink, max_bytes)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
