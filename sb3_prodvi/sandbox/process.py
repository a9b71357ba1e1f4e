"""Parent side of one sandbox worker: spawn with limits, talk the protocol, enforce the clock.

Nothing the worker sends is trusted: message sizes are bounded, every read and write has a
deadline, result arrays are re-checked by the caller, and a worker that overstays its
deadline is killed together with its process group (SIGALRM cannot interrupt C code, so the
wall clock is the parent's job).

How a worker is started (script, environment, rlimits, uid, shared memory) is
:mod:`sb3_prodvi.sandbox.isolation`; the frames and slots it speaks are
:mod:`sb3_prodvi.sandbox.worker_protocol`.
"""

from __future__ import annotations

import json
import mmap
import os
import select
import signal
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass

import numpy as np

from sb3_prodvi.hyperparams import SANDBOX
from sb3_prodvi.sandbox import worker_protocol as protocol
from sb3_prodvi.sandbox.isolation import WORKER_ENV, WORKER_SCRIPT, nobody_ids, preexec_limits, shared_block

SLOTS = 2  # requests in flight per worker: the parent copies one slot while the worker computes


class WorkerError(RuntimeError):
    """A worker request failed as a whole: ``kind`` is timeout, crash, protocol or load."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass
class WorkerConfig:
    """Everything needed to start one worker for one program."""

    source: str
    obs_dim: int
    act_dim: int
    capacity: int  # rows per request (size of the shared memory block)
    timeout: float  # wall-clock seconds per request
    memory_mb: int
    scratch_dir: str
    guards: bool = True  # restricted builtins in the worker (test-only switch)
    drop_privileges: bool = True  # run as `nobody` when started as root (test-only switch)
    landlock: bool = True
    isolate_network: bool = True
    startup_timeout: float = SANDBOX.startup_timeout_s  # interpreter start and numpy import
    max_open_files: int = SANDBOX.max_open_files  # RLIMIT_NOFILE
    max_message_bytes: int = SANDBOX.max_message_bytes  # one protocol frame, either way (the worker gets it in argv)
    max_request_errors: int = SANDBOX.max_request_errors  # error pairs per answer (the worker gets it in init)

    @property
    def cpu_seconds(self) -> int:
        """RLIMIT_CPU: a backstop well above the requests in flight (each bounded by the
        wall clock); workers are drained and replaced before they reach it."""
        return int(2 * (SLOTS + 1) * self.timeout) + 30


def wait_ready_fds(fds: list[int], timeout: float, *, write: bool = False) -> list[int]:
    """The fds among ``fds`` ready to read (or write) within ``timeout`` seconds.

    poll, not select: a process with many open files (torch) has fds above FD_SETSIZE.
    """
    poller = select.poll()
    mask = select.POLLOUT if write else select.POLLIN | select.POLLHUP | select.POLLERR
    for fd in fds:
        poller.register(fd, mask)
    return [fd for fd, _ in poller.poll(max(0.0, timeout) * 1000.0)]


def _own_netns() -> str:
    try:
        return os.readlink("/proc/self/ns/net")
    except OSError:
        return ""


def _signal_name(returncode: int | None) -> str:
    if returncode is None:
        return "still running"
    if returncode < 0:
        try:
            return f"killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"killed by signal {-returncode}"
    return f"exit code {returncode}"


class WorkerProcess:
    """One long-lived worker evaluating batches of one program."""

    def __init__(self, cfg: WorkerConfig) -> None:
        self.cfg = cfg
        od, ad, cap = cfg.obs_dim, cfg.act_dim, cfg.capacity
        self.shm_size = SLOTS * protocol.slot_bytes(cap, od, ad)
        self._shm_fd, self.shm_sealed = shared_block(self.shm_size)
        self._shm = mmap.mmap(self._shm_fd, self.shm_size)
        self._slots = [protocol.slot_views(np, self._shm, k, cap, od, ad) for k in range(SLOTS)]
        self.in_flight: deque[tuple[int, int, object]] = deque()  # (slot, rows, caller tag)
        self.deadline = 0.0  # for the oldest request in flight
        self.proc: subprocess.Popen | None = None
        self._req_w = self._resp_r = -1
        try:
            self._spawn()
        except BaseException:
            self.close()
            raise

    # --- lifecycle ---------------------------------------------------------------------------
    def _spawn(self) -> None:
        cfg = self.cfg
        req_r, self._req_w = os.pipe()
        self._resp_r, resp_w = os.pipe()
        site_dir = os.path.dirname(os.path.dirname(np.__file__))
        argv = [
            sys.executable,
            "-I",
            "-S",
            "-B",
            WORKER_SCRIPT,
            site_dir,
            str(req_r),
            str(resp_w),
            str(self._shm_fd),
            str(int(cfg.isolate_network)),
            str(cfg.max_message_bytes),
        ]
        try:
            self.proc = proc = subprocess.Popen(
                argv,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                env=dict(WORKER_ENV),
                cwd=cfg.scratch_dir,
                pass_fds=(req_r, resp_w, self._shm_fd),
                start_new_session=True,
                close_fds=True,
                preexec_fn=preexec_limits(cfg.memory_mb << 20, cfg.cpu_seconds, cfg.max_open_files),
            )
        finally:
            os.close(req_r)
            os.close(resp_w)
        os.set_blocking(self._req_w, False)
        assert proc.stderr is not None  # stderr=PIPE
        os.set_blocking(proc.stderr.fileno(), False)
        # interpreter start and numpy import (trusted code, slow on a loaded machine) get a
        # generous allowance; the program's own loading gets the normal timeout
        self._recv(time.monotonic() + max(cfg.startup_timeout, cfg.timeout))
        drop = os.geteuid() == 0 and cfg.drop_privileges
        uid, gid = nobody_ids()
        self._send(
            {
                "cmd": "init",
                "source": cfg.source,
                "obs_dim": cfg.obs_dim,
                "act_dim": cfg.act_dim,
                "capacity": cfg.capacity,
                "slots": SLOTS,
                "shm_size": self.shm_size,
                "guards": cfg.guards,
                "max_errors": cfg.max_request_errors,
                "drop_uid": uid if drop else None,
                "drop_gid": gid,
                "landlock": cfg.landlock,
                "scratch_dir": cfg.scratch_dir,
                "parent_netns": _own_netns(),
            },
            time.monotonic() + cfg.timeout,
        )
        self.deadline = time.monotonic() + cfg.timeout

    def wait_ready(self) -> dict:
        """Wait for the program to load; returns the worker's protections report."""
        reply = self._recv(self.deadline)
        if not reply.get("ok"):
            self.kill()
            raise WorkerError("load", str(reply.get("error", "worker setup failed"))[:2000])
        return dict(reply.get("protections", {}))

    def kill(self) -> None:
        """Kill the worker and anything it started (its own process group)."""
        if self.proc is None:
            return
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                self.proc.kill()
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass

    def close(self) -> None:
        """Ask the worker to exit, kill it if it does not, release fds and memory."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                os.write(self._req_w, protocol.encode_message({"cmd": "exit"}))
                self.proc.wait(timeout=0.5)
            except (OSError, subprocess.TimeoutExpired):
                pass
        self.kill()
        for fd in (self._req_w, self._resp_r, self._shm_fd):
            if fd >= 0:
                os.close(fd)
        self._req_w = self._resp_r = self._shm_fd = -1  # closing twice must not hit reused fds
        if self.proc is not None and self.proc.stderr:
            self.proc.stderr.close()
        self._slots = []  # drop the numpy views, or the mmap cannot close
        self._shm.close()
        self.in_flight.clear()

    def cpu_seconds_used(self) -> float:
        """User+system CPU time of the worker so far (from /proc; 0 if unavailable)."""
        if self.proc is None:
            return 0.0
        try:
            with open(f"/proc/{self.proc.pid}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
            return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, IndexError, ValueError):
            return 0.0

    # --- requests -----------------------------------------------------------------------------
    def fileno(self) -> int:
        return self._resp_r

    @property
    def has_free_slot(self) -> bool:
        return len(self.in_flight) < SLOTS

    def submit(self, obs: np.ndarray, act: np.ndarray, mode: str, tag: object = None) -> None:
        """Queue ``len(obs)`` rows (≤ capacity) in a free slot; ``collect_into`` fetches the
        oldest request's result. ``tag`` comes back with it."""
        used = {slot for slot, _, _ in self.in_flight}
        slot = next(k for k in range(SLOTS) if k not in used)
        n = len(obs)
        obs_buf, act_buf, _, ok_buf = self._slots[slot]
        obs_buf[:n] = obs
        act_buf[:n] = act
        ok_buf[:n] = 0
        if not self.in_flight:
            self.deadline = time.monotonic() + self.cfg.timeout
        self.in_flight.append((slot, n, tag))
        self._send({"cmd": "eval", "n": n, "mode": mode, "slot": slot}, time.monotonic() + self.cfg.timeout)

    def collect_into(self, dest: np.ndarray) -> tuple[np.ndarray, dict]:
        """Copy the oldest request's next observations into ``dest`` (n, obs_dim).

        Returns (ok mask, reply); raises WorkerError. Rows the worker did not mark ok, or
        that are not finite (the worker is not trusted), are set to NaN.
        """
        reply = self._recv(self.deadline)
        slot, n, _ = self.in_flight.popleft()
        # the next request has been waiting in the pipe; its clock starts now
        self.deadline = time.monotonic() + self.cfg.timeout
        if not reply.get("ok") or reply.get("slot") != slot:
            self._fail(
                "protocol", f"worker refused or misrouted a request: {str(reply.get('error', reply.get('slot')))[:300]}"
            )
        _, _, out_buf, ok_buf = self._slots[slot]
        np.copyto(dest, out_buf[:n])
        ok = (ok_buf[:n] == 1) & protocol.finite_rows(np, dest)
        if not ok.all():
            dest[~ok] = np.nan
        return ok, reply

    # --- framing with deadlines ---------------------------------------------------------------
    def _send(self, msg: dict, deadline: float) -> None:
        data = memoryview(protocol.encode_message(msg))
        while data:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self._fail("timeout", f"worker did not accept a request within {self.cfg.timeout:g} s")
            if wait_ready_fds([self._req_w], remaining, write=True):
                try:
                    data = data[os.write(self._req_w, data) :]
                except BlockingIOError:
                    continue
                except BrokenPipeError:
                    self._fail("crash", self._death_message())

    def _read_exact(self, n: int, deadline: float) -> bytes:
        chunks, got = [], 0
        while got < n:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self._fail("timeout", f"no answer within the {self.cfg.timeout:g} s wall-clock limit; worker killed")
            if not wait_ready_fds([self._resp_r], remaining):
                continue
            chunk = os.read(self._resp_r, n - got)
            if not chunk:
                self._fail("crash", self._death_message())
            chunks.append(chunk)
            got += len(chunk)
        return b"".join(chunks)

    def _recv(self, deadline: float) -> dict:
        magic, length = protocol.HEADER.unpack(self._read_exact(protocol.HEADER.size, deadline))
        if magic != protocol.MAGIC or length > self.cfg.max_message_bytes:
            self._fail("protocol", "worker broke the protocol (bad frame)")
        try:
            msg = json.loads(self._read_exact(length, deadline))
        except (ValueError, UnicodeDecodeError):
            self._fail("protocol", "worker broke the protocol (bad JSON)")
        if not isinstance(msg, dict):
            self._fail("protocol", "worker broke the protocol (not an object)")
        return msg

    def _fail(self, kind: str, message: str):
        self.kill()
        raise WorkerError(kind, message)

    def _death_message(self) -> str:
        proc = self.proc
        if proc is None:
            return "worker never started"
        try:
            proc.wait(timeout=2)
        except subprocess.TimeoutExpired:
            pass
        tail = b""
        try:
            tail = (proc.stderr.read() if proc.stderr else b"") or b""
        except (OSError, ValueError):
            pass
        msg = f"worker died ({_signal_name(proc.returncode)})"
        if proc.returncode in (-signal.SIGKILL, -signal.SIGXCPU, -signal.SIGSEGV):
            msg += " - likely a memory, CPU or stack limit"
        text = tail.decode(errors="replace").strip()[-600:]
        return f"{msg}: {text}" if text else msg
