"""The sandbox worker protocol, shared by the worker (:mod:`sb3_prodvi.sandbox.worker`) and its
parent (:mod:`sb3_prodvi.sandbox.process`): message framing, the shared-memory slot layout and
the finite-rows test both sides apply to results.

Protocol (dedicated pipe fds, never stdin/stdout, so a program's prints cannot corrupt it):
every message is ``b"PDVI" + uint32 length + JSON``. The worker says ``hello`` once numpy is
imported; ``init`` is answered by ``ok`` + protections (or an error); each ``eval`` (rows,
slot, mode) by ``ok`` + ``[row, message]`` error pairs (row -1: the batch call as a whole);
``exit`` or EOF ends the worker. Arrays travel through a shared memory
block (fd ``SHM``) of ``slots`` slots, each laid out as obs | act | next_obs | ok-mask with
``capacity`` rows; two slots let the parent fill one while the worker computes the other.

Loaded by the worker from its file, before it hardens itself: the standard library only (numpy
is passed in as ``np``, imported by the worker once its ``site`` dir is on the path).
"""

from __future__ import annotations

import json
import os
import struct

MAGIC = b"PDVI"
HEADER = struct.Struct("<4sI")


# --- framing (encode_message also serves the parent, which reads with deadlines) ----------
def encode_message(obj: dict) -> bytes:
    """One frame: magic, uint32 length, the JSON of ``obj``."""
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


def read_message(fd: int, max_bytes: int) -> dict | None:
    """The next message on ``fd`` (blocking); None at EOF, on a bad magic or above ``max_bytes``."""
    head = _read_exact_blocking(fd, HEADER.size)
    if head is None:
        return None
    magic, length = HEADER.unpack(head)
    if magic != MAGIC or length > max_bytes:
        return None
    body = _read_exact_blocking(fd, length)
    return None if body is None else json.loads(body)


def write_message(fd: int, obj: dict) -> None:
    """Write one frame of ``obj`` to ``fd`` (blocking)."""
    data = encode_message(obj)
    while data:
        data = data[os.write(fd, data) :]


# --- shared memory and results ----------------------------------------------------------------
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


def finite_rows(np, a):
    """Boolean mask of the rows of ``a`` (n, d) that are all finite.

    The whole-array test first: a reduction along short rows is ~10x slower, and almost
    every batch is entirely finite.
    """
    finite = np.isfinite(a)
    if finite.all():
        return np.ones(len(a), dtype=bool)
    return finite.all(axis=1)
