"""How the sandbox worker locks itself down before untrusted code runs (step 3 of
:mod:`sb3_prodvi.sandbox.worker`), and the restricted builtins the program gets.

:func:`harden` drops to an unprivileged uid, sets ``no_new_privs``, applies Landlock (no
filesystem access outside a scratch dir, no TCP, no signals out), ``RLIMIT_NPROC`` 0 and points
fds 0-2 at /dev/null; it reports what took effect (a step the OS does not offer degrades, it
does not fail). :func:`unshare_network` is step 0 (a fresh network namespace, while still
single-threaded); :func:`restricted_builtins` the program's ``__builtins__``.

Loaded by the worker from its file, before it hardens itself: the standard library only.
"""

from __future__ import annotations

import ctypes  # imported before the uid drop: afterwards the stdlib may be unreadable
import os
import resource
import sys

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


class DiscardingStream:
    """Stands in for sys.stdout/stderr: counts what the program prints and drops it."""

    def __init__(self) -> None:
        self.bytes_written = 0

    def write(self, text: str) -> int:
        self.bytes_written += len(text)
        return len(text)

    def flush(self) -> None:
        pass


def unshare_network() -> None:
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


def restricted_builtins(np, sink: DiscardingStream) -> dict:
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


def attempt(step, *args, default=False):
    """Run one hardening step; a step the OS does not offer degrades to ``default``."""
    try:
        return step(*args)
    except (OSError, AttributeError, ValueError):
        return default


def harden(init: dict) -> dict:
    """Lock the worker down before any untrusted code runs; report what took effect."""
    protections: dict = {}
    devnull = os.open(os.devnull, os.O_RDWR)  # before Landlock, which would refuse it
    if init.get("drop_uid") is not None:
        protections["uid_dropped"] = attempt(_drop_privileges, init["drop_uid"], init["drop_gid"])
    protections["uid"] = os.getuid()
    protections["no_new_privs"] = attempt(_no_new_privs)
    linux = sys.platform.startswith("linux")
    protections["landlock_abi"] = (
        attempt(_landlock, init.get("scratch_dir"), default=0) if init.get("landlock") and linux else 0
    )
    # root ignores RLIMIT_NPROC, hence after the uid drop; 0 = no fork and no new threads
    protections["nproc_zero"] = attempt(resource.setrlimit, resource.RLIMIT_NPROC, (0, 0)) is None
    protections["rlimits"] = {  # as they are, not as requested (-1 = unlimited)
        name.lower(): resource.getrlimit(getattr(resource, f"RLIMIT_{name}"))[0]
        for name in ("CPU", "DATA", "FSIZE", "NOFILE", "CORE", "NPROC")
        if hasattr(resource, f"RLIMIT_{name}")
    }
    _redirect_std_fds(devnull)
    return protections
