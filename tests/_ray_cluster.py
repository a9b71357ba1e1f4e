"""A real multi-node Ray cluster on this machine, for tests/test_cluster.py.

The head has no CPUs (``--num-cpus 0``), so every task goes to a worker node. A worker node may be
started in a private mount namespace with an empty tmpfs over some folders (``hide``): it then
shares no disk there with the driver, as a node of a real cluster would not. Every node gets its
own free ports, its own ``--temp-dir`` and the cluster's own token (``RAY_AUTH_TOKEN``), so the
cluster never meets another Ray on this machine; each runs ``ray start --block`` in a process
group of its own, stopped by killing that group (never ``ray stop``).
"""

from __future__ import annotations

import os
import re
import secrets
import shlex
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

RAY = str(Path(sys.executable).with_name("ray"))
DOCS = Path(__file__).resolve().parents[1] / "docs" / "experiments.rst"
HEAD = "HEAD:6379"  # the walk's placeholder for the head's address


def docs_walk() -> list[str]:
    """The command lines of the ``cluster-walk`` block of docs/experiments.rst (comments dropped)."""
    lines = DOCS.read_text().splitlines()
    start = lines.index("   :name: cluster-walk") + 1
    commands = []
    for line in lines[start:]:
        if line.strip() and not line.startswith("   "):
            break
        if (command := line.strip()) and not command.startswith("#"):
            commands.append(command)
    return commands


def walk_command(prefix: str) -> tuple[dict[str, str], list[str]]:
    """The walk's one line whose command (after its ``VAR=value`` prefixes) starts with ``prefix``:
    (those variables, its argv)."""
    found = []
    for line in docs_walk():
        words = shlex.split(line)
        n = next(i for i, w in enumerate(words) if not re.fullmatch(r"[A-Z_][A-Z0-9_]*=.*", w))
        env, argv = dict(w.split("=", 1) for w in words[:n]), words[n:]
        if shlex.join(argv).startswith(prefix):
            found.append((env, argv))
    if len(found) != 1:
        raise LookupError(f"docs/experiments.rst's cluster walk has {len(found)} lines starting {prefix!r}")
    return found[0]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _free_range(n: int, avoid: int | None = None) -> int:
    """The first port of ``n`` consecutive free ones (not holding ``avoid``, a port chosen but not bound yet)."""
    low, high = 20000, 32768  # below the kernel's ephemeral ports: a port another process is given can't fall in
    try:
        high = min(high, int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0]))
    except (OSError, ValueError, IndexError):
        pass
    if high - low < 1000:  # ephemeral ports start low here: any range may meet them
        low, high = 30000, 50000
    for _ in range(200):
        base = secrets.randbelow(high - low - n) + low
        if avoid is not None and base <= avoid < base + n:
            continue
        try:
            socks = []
            for p in range(base, base + n):
                s = socket.socket()
                socks.append(s)
                s.bind(("127.0.0.1", p))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError("no free port range")


def unshare_refusal() -> str | None:
    """Why a private mount namespace with a tmpfs cannot be made here (None when it can)."""
    try:
        probe = subprocess.run(
            ["unshare", "-m", "--propagation", "private", "sh", "-c", "mount -t tmpfs tmpfs /mnt && echo ok"],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.SubprocessError) as err:
        return f"unshare is not available: {err}"
    if probe.stdout.strip() != "ok":
        return f"unshare -m with a tmpfs is refused here: {(probe.stderr.strip() or 'no output').splitlines()[-1]}"
    return None


def _descendants(pid: int) -> list[int]:
    """Every process under ``pid`` (children, their children, ...), from /proc."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def _kill_tree(proc: subprocess.Popen) -> None:
    """SIGKILL a ``ray start`` process group and every process under it (Ray's workers run in groups
    of their own), then reap it."""
    tree = _descendants(proc.pid)
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    for pid in tree:
        try:
            os.kill(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    proc.wait(timeout=60)


class Cluster:
    """A head (no CPUs) and worker nodes, each ``ray start --block`` in its own process group."""

    def __init__(self, root: Path, token: str | None = None):
        self.root = Path(root)
        self.token = token or secrets.token_hex(32)
        self.port = free_port()
        self.address = f"127.0.0.1:{self.port}"
        self.client_address = ""  # ray://127.0.0.1:PORT once the head is started
        self.nodes: dict[str, subprocess.Popen] = {}
        self.env = {
            **os.environ,
            "RAY_AUTH_TOKEN": self.token,
            "RAY_AUTH_MODE": "token",
            "RAY_ADDRESS": "",
            "RAY_USAGE_STATS_ENABLED": "0",
            # a dead node is noticed within seconds (Ray's defaults wait longer)
            "RAY_health_check_period_ms": "1000",
            "RAY_health_check_timeout_ms": "1000",
            "RAY_health_check_failure_threshold": "3",
        }
        self.env.pop("RAY_AUTH_TOKEN_PATH", None)

    def _ports(self, name: str) -> list[str]:
        """A node's ports, all from one free range of its own (an OS-picked free port could fall inside another
        component's range: Ray then refuses to start)."""
        base = _free_range(30, avoid=self.port)
        ports = {
            "--node-manager-port": base,
            "--object-manager-port": base + 1,
            "--metrics-export-port": base + 2,
            "--runtime-env-agent-port": base + 3,
            "--dashboard-agent-grpc-port": base + 4,
            "--dashboard-agent-listen-port": base + 5,
            "--min-worker-port": base + 10,
            "--max-worker-port": base + 29,
        }
        if name == "head":
            ports.update({"--dashboard-port": base + 6, "--ray-client-server-port": base + 7})
            self.client_address = f"ray://127.0.0.1:{base + 7}"  # Ray Client's server on the head
        temp = self.root / f"ray-{name}"
        temp.mkdir(parents=True, exist_ok=True)
        return [f"{k}={v}" for k, v in ports.items()] + [
            f"--temp-dir={temp}",
            "--disable-usage-stats",
            "--node-ip-address=127.0.0.1",
        ]

    def _start(self, name: str, argv: list[str], env: dict[str, str] | None = None) -> subprocess.Popen:
        log = open(self.root / f"{name}.out", "ab")
        proc = subprocess.Popen(
            argv, env={**self.env, **(env or {})}, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
        self.nodes[name] = proc
        return proc

    def start_head(self) -> None:
        env, argv = walk_command("ray start --head")
        assert argv == ["ray", "start", "--head", f"--port={HEAD.split(':')[1]}"], argv  # what is replaced below
        self._start(
            "head",
            [
                RAY,
                *argv[1:-1],
                f"--port={self.port}",
                "--num-cpus=0",
                "--include-dashboard=false",
                *self._ports("head"),
                "--block",
            ],
            env,
        )
        self._wait("head", alive=True)

    def start_worker(
        self, name: str, cpus: int = 1, hide: tuple[Path, ...] = (), env: dict[str, str] | None = None
    ) -> subprocess.Popen:
        """A worker node; ``hide``: folders it sees as an empty tmpfs of its own (a private mount namespace);
        ``env``: variables this node's ``ray start`` has on top of the cluster's (its workers inherit them)."""
        walk_env, walk = walk_command("ray start --address")
        argv = [RAY, *(a.replace(HEAD, self.address) for a in walk[1:]), f"--num-cpus={cpus}", *self._ports(name), "--block"]
        env = {**walk_env, **(env or {})}
        if hide:
            mounts = " && ".join(f"mkdir -p {shlex.quote(str(h))} && mount -t tmpfs tmpfs {shlex.quote(str(h))}" for h in hide)
            argv = ["unshare", "-m", "--propagation", "private", "sh", "-c", f"{mounts} && exec {shlex.join(argv)}"]
        proc = self._start(name, argv, env)
        self._wait(name, alive=True)
        return proc

    def alive_nodes(self) -> set[str] | None:
        """The names of the nodes the head counts alive (None while its GCS does not answer), through a
        short-lived driver; a node is known by its ``--temp-dir`` in its raylet's socket path."""
        try:
            with socket.create_connection(("127.0.0.1", self.port), timeout=5):
                pass
        except OSError:
            return None
        code = (
            "import ray, sys; ray.init(address=sys.argv[1], log_to_driver=False); "
            "print(' '.join(n['RayletSocketName'] for n in ray.nodes() if n['Alive']))"
        )
        try:
            out = subprocess.run(
                [sys.executable, "-c", code, self.address], env=self.env, capture_output=True, text=True, timeout=120
            )
        except subprocess.TimeoutExpired:
            return None
        if out.returncode != 0 or not out.stdout.strip():
            return None
        prefix = str(self.root / "ray-")
        return {path[len(prefix) :].split("/")[0] for path in out.stdout.split() if path.startswith(prefix)}

    def _wait(self, name: str, alive: bool, timeout: float = 300.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if alive and (exited := [n for n, proc in self.nodes.items() if proc.poll() is not None]):
                raise RuntimeError(f"ray start of {exited} exited: {self._logs()}")
            if (nodes := self.alive_nodes()) is not None and (name in nodes) == alive:
                return
            time.sleep(1.0)
        raise RuntimeError(f"node {name} did not become {'alive' if alive else 'dead'}: {self._logs()}")

    def _logs(self) -> dict[str, str]:
        return {p.name: p.read_text(errors="replace")[-2000:] for p in self.root.glob("*.out")}

    def kill(self, name: str) -> None:
        """Kill a node's process group and every process it started (Ray's workers run in groups of
        their own), then wait for it: the node dies as a machine would."""
        _kill_tree(self.nodes.pop(name))
        if name != "head":
            self._wait(name, alive=False)  # the head has seen it die: a new driver does not wait for it

    def pids(self, name: str) -> list[int]:
        """A node's processes (its ``ray start`` and everything under it)."""
        return [self.nodes[name].pid, *_descendants(self.nodes[name].pid)]

    def stop(self) -> None:
        """Kill every node, the workers first (the head last: they need it to be seen dead)."""
        for name in sorted(self.nodes, key=lambda n: n == "head"):
            _kill_tree(self.nodes.pop(name))
