"""``prodvi sweep --address`` on a real two-node Ray cluster on this machine (issue 32).

The head has no CPUs, so every run goes to a worker node (:mod:`_ray_cluster`). The "blind" worker
runs in a private mount namespace with an empty tmpfs over the sweep folders, the pretraining cache
and the scratch folder: it shares no disk with the driver, and every run's logs must still end up
in the driver's ``--out``, equal to the same sweep run locally. The shared-disk worker is killed
after its run's first checkpoint; the run resumes on the node that replaces it and ends as an
uninterrupted run. The cluster has a token of its own (never ~/.ray/auth_token's, never the
machine's other Ray).
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from _ray_cluster import HEAD, RAY, Cluster, docs_walk, free_port, unshare_refusal, walk_command

from sb3_prodvi.experiments.run.log import read_evaluations

ray = pytest.importorskip("ray")

PRODVI = str(Path(sys.executable).with_name("prodvi"))
# the walk's tiny sweep (docs/experiments.rst): one +prodvi run, its flags after --out URL --address HEAD
_, _TRY = walk_command("prodvi sweep --out s3://BUCKET/try --address")
assert _TRY[2:6] == ["--out", "s3://BUCKET/try", "--address", HEAD], _TRY
RUN = [*_TRY[6:], "--allow-mixed-revisions"]  # revisions: other commits may land between the runs of a shared checkout
RUN_DIR = Path("runs/prodvi_td3/Hopper-v5/backbone+prodvi/seed1")
# node start-ups and whole sweeps (the first test also starts the head and runs the local reference):
# minutes each on a loaded 2-core machine, beyond the suite's default 600 s
CLUSTER_TIMEOUT = pytest.mark.timeout(2400)


@pytest.fixture(scope="module")
def cluster():
    """A head of our own (no CPUs); each test starts and kills its worker nodes."""
    if (why := unshare_refusal()) is not None:
        pytest.skip(f"no worker node without the driver's disk: {why}")
    # a folder of its own: pytest prunes old base temp folders, which another pytest on this machine may do now
    root = Path(tempfile.mkdtemp(prefix="prodvi-cluster-"))
    for name in ("sweeps", "cache", "scratch"):
        (root / name).mkdir()
    c = Cluster(root)
    # the nodes and the drivers: one cache and scratch path, which the blind node sees as its own empty tmpfs
    c.env.update(
        PRODVI_CACHE=str(root / "cache"), PRODVI_SCRATCH=str(root / "scratch"), MUJOCO_GL="disable", OMP_NUM_THREADS="1"
    )
    try:
        c.start_head()
        yield c
    finally:
        c.stop()
        subprocess.run(["umount", "-l", str(root)], capture_output=True)  # nothing is mounted there; harmless
        shutil.rmtree(root, ignore_errors=True)


def _sweep(cluster: Cluster, out: Path, *extra: str, env: dict | None = None, **popen) -> subprocess.Popen:
    return subprocess.Popen(
        [PRODVI, "sweep", "--out", str(out), *RUN, *extra],
        env=env or cluster.env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **popen,
    )


def _finish(proc: subprocess.Popen, timeout: float = 1800) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def local_run(cluster) -> Path:
    """The same sweep on a local Ray of its own (this machine's disk): the reference."""
    out = cluster.root / "local"
    env = {**cluster.env, "PRODVI_CACHE": str(cluster.root / "local_cache")}
    code, _, stderr = _finish(_sweep(cluster, out, env=env))
    assert code == 0, stderr[-3000:]
    return local_run_dir(cluster)


def local_run_dir(cluster: Cluster) -> Path:
    """The reference run's folder (the local_run fixture's)."""
    return cluster.root / "local" / RUN_DIR


def _assert_same_run(run: Path, reference: Path) -> None:
    got, want = read_evaluations(run), read_evaluations(reference)
    assert [e["step"] for e in got] == [e["step"] for e in want] == [100, 200, 300]
    for a, b in zip(got, want, strict=True):
        np.testing.assert_allclose(a["returns"], b["returns"], rtol=1e-6)
    results = [json.loads((d / "result.json").read_text()) for d in (run, reference)]
    assert results[0]["final_return"] == pytest.approx(results[1]["final_return"], rel=1e-6)


@CLUSTER_TIMEOUT
def test_a_sweep_on_a_node_without_the_drivers_disk_brings_every_run_back(cluster, local_run):
    root = cluster.root
    cluster.start_worker("blind", hide=(root / "sweeps", root / "cache", root / "scratch"))
    try:
        out = root / "sweeps" / "blind"
        returncode, stdout, stderr = _finish(_sweep(cluster, out, "--address", cluster.address))
        assert returncode == 0, stderr[-3000:]
        assert "do not see" in stdout and "checkpoints stay on the nodes" in stdout, stdout
        run = out / RUN_DIR
        assert {"evaluations.jsonl", "result.json", "run.json", "config.json"} <= {p.name for p in run.iterdir()}
        assert list((run / "monitor").rglob("*.csv")) and run.with_name("seed1.log").is_file()
        assert not (run / "checkpoints").exists()  # they stay on the node
        assert "0 left of 1 runs" in stdout and "1 done" in stdout
        _assert_same_run(run, local_run)
        # the distillation came back into the driver's cache (the node distilled into its own tmpfs)
        assert list((root / "cache").glob("*.pt")), "the pretraining cache entry did not come back"
        # the node ran the code the driver shipped, named by the driver's revision (its hash matched)
        info = json.loads((run / "run.json").read_text())
        assert info["git_revision"] == json.loads((out / "sweep.json").read_text())["revision"]

        # the guard behind it: a driver that took the node for one that sees --out (the check skipped)
        # does not exit 0 with the run it counts as trained missing from --out
        forced = root / "sweeps" / "forced"
        code = (
            "import contextlib, sys; from sb3_prodvi.experiments.sweep import driver; "
            "driver._node_check = lambda *a: contextlib.nullcontext(None); "
            "from sb3_prodvi.cli import main; sys.exit(main(sys.argv[1:]))"
        )
        proc = subprocess.run(
            [sys.executable, "-c", code, "sweep", "--out", str(forced), *RUN, "--steps", "200", "--address", cluster.address],
            env=cluster.env,
            capture_output=True,
            text=True,
            timeout=1800,
        )
        assert proc.returncode == 1, proc.stderr[-3000:]
        assert "is not in this driver's --out" in proc.stderr and str(forced / RUN_DIR) in proc.stderr, proc.stderr
        assert not (forced / RUN_DIR / "result.json").exists()
    finally:
        cluster.kill("blind")


@CLUSTER_TIMEOUT
def test_the_docs_cluster_walk_to_s3_survives_a_dead_node(cluster, local_run, monkeypatch, tmp_path):
    """docs/experiments.rst's ``cluster-walk`` block, line by line, ``HEAD`` and ``BUCKET`` filled in.

    The worker node shares no disk with the driver and has the S3 credentials of its own ``ray start``
    (the driver ships none). It is killed after the run's first commit to the bucket and a new node joins:
    Ray's retry waits out the dead worker's lease, takes the run over and resumes it from its last committed
    unit, so it ends as the uninterrupted local run; the report from storage equals the local sweep's."""
    pytest.importorskip("s3fs")
    from _storage_utils import moto_server, new_bucket, s3_env

    from sb3_prodvi.cli import build_parser
    from sb3_prodvi.experiments.run import storage

    root = cluster.root
    hide = (root / "sweeps", root / "cache", root / "scratch")
    home = tmp_path / "home"
    home.mkdir()
    with moto_server() as (_server, endpoint):  # on 127.0.0.1: the nodes share this network namespace
        s3_env(monkeypatch, endpoint)
        aws = {k: v for k, v in os.environ.items() if k.startswith("AWS_")}
        bucket = new_bucket()
        # the driver: its token only from where the walk puts it
        driver = {k: v for k, v in cluster.env.items() if k not in ("RAY_AUTH_TOKEN", "RAY_AUTH_TOKEN_PATH")}
        driver.update(aws, HOME=str(home))
        token = ""
        ran: list[str] = []

        def prodvi(argv: list[str]) -> str:
            proc = subprocess.run(argv, env=driver, capture_output=True, text=True, timeout=1800)
            assert proc.returncode == 0, proc.stderr[-3000:]
            return proc.stdout

        for line in docs_walk():
            argv = shlex.split(line.replace(HEAD, cluster.address).replace("BUCKET", bucket))
            argv = [a for a in argv if not a.startswith("RAY_AUTH_MODE=")]  # the harness's nodes run in token mode
            if argv[:3] == ["ray", "start", "--head"]:
                ran.append("head")  # the fixture's head was started from this line (_ray_cluster.walk_command)
            elif argv == ["ray", "get-auth-token"]:
                token = subprocess.run([RAY, *argv[1:]], env=cluster.env, capture_output=True, text=True).stdout.strip()
                assert token == cluster.token
                ran.append("token")
            elif argv[:2] == ["ray", "start"]:
                cluster.start_worker("walk", hide=hide, env=aws)  # from this line too
                ran.append("worker")
            elif argv[0] == "export":
                name, _, value = argv[1].partition("=")
                driver[name] = value.replace("~", str(home), 1)
                Path(driver[name]).write_text(token)
                ran.append("export")
            elif argv[:2] == ["prodvi", "sweep"] and f"s3://{bucket}/try" in argv and "--address" in argv:
                assert [*argv[6:], "--allow-mixed-revisions"] == RUN  # the reference run's flags
                argv.append("--allow-mixed-revisions")  # as the reference: a checkout under work may be dirty
                ran.append(_sweep_killing_the_node_mid_run(cluster, driver, argv, f"s3://{bucket}/try", hide, aws))
            elif argv[:2] == ["prodvi", "sweep"] and f"s3://{bucket}/try" in argv:
                assert "1 done, 0 running, 0 partial (to resume), 0 left of 1 runs" in prodvi([PRODVI, *argv[1:]])
                ran.append("status")
            elif argv[:2] == ["prodvi", "report"]:
                prodvi([PRODVI, *argv[1:]])
                ran.append("report")
            else:  # the paper's sweep: too long to run here; it parses
                build_parser().parse_args(argv[1:])
                ran.append("parsed")
        assert ran == ["head", "token", "worker", "export", "sweep", "status", "report", "parsed"], ran

        url = f"s3://{bucket}/try"
        local = root / "local"  # the local_run fixture's sweep
        prodvi([PRODVI, "report", str(local)])
        reports = [
            json.loads(storage.open_store(url, probe=False).get("report/report.json")),
            json.loads((local / "report" / "report.json").read_text()),
        ]
    assert reports[0].pop("source") == url
    reports[1].pop("source")
    for report in reports:  # the git revision: other commits may land between the two runs of a shared checkout
        report.pop("revisions")
        for entry in report["runs"]:
            assert entry.pop("revisions")
    assert reports[0] == reports[1]


def _sweep_killing_the_node_mid_run(
    cluster: Cluster, driver: dict, argv: list[str], url: str, hide: tuple[Path, ...], aws: dict
) -> str:
    """The walk's tiny sweep, its node killed once the run has committed a checkpoint; the run then
    resumes on a new node from that commit and ends as the uninterrupted reference."""
    from sb3_prodvi.experiments.run import storage

    run_store = storage.open_store(f"{url}/{RUN_DIR.as_posix()}", probe=False)
    sweep = subprocess.Popen([PRODVI, *argv[1:]], env=driver, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline, pointer = time.monotonic() + 1200, None
        while sweep.poll() is None and time.monotonic() < deadline:
            pointer = storage.read_commit(run_store)
            if pointer is not None and pointer.get("checkpoint"):
                break
            time.sleep(0.2)
        assert sweep.poll() is None and pointer is not None, f"the run never committed a checkpoint: {_finish(sweep)}"
        cluster.kill("walk")
        assert 100 <= pointer["step"] < 300, pointer
        cluster.start_worker("walk2", hide=hide, env=aws)
        returncode, stdout, stderr = _finish(sweep)
    finally:
        if sweep.poll() is None:
            sweep.kill()
        for name in ("walk", "walk2"):
            cluster.kill(name) if name in cluster.nodes else None
    assert returncode == 0, stderr[-3000:]
    assert "0 left of 1 runs" in stdout and "1 done" in stdout, stdout
    final = storage.read_commit(run_store)
    assert final is not None and final["step"] == 300 and f"{final['unit']}/result.json" in run_store.keys()
    unit = cluster.root / "s3_unit"
    storage.download_unit(run_store, final, unit)
    info = json.loads((unit / "run.json").read_text())
    assert [r["at_step"] for r in info.get("resumes", [])] == [pointer["step"]], info.get("resumes")
    _assert_same_run(unit, local_run_dir(cluster))
    return "sweep"


@CLUSTER_TIMEOUT
def test_a_node_that_joins_after_the_start_without_the_drivers_disk_sends_its_run_back(cluster, local_run):
    """At the start the only node is the head, which sees --out (and has no CPUs: the run waits); a node
    without the driver's disk joins after that check. Its run reads the sweep's token file, finds it
    missing, trains in scratch and sends its logs back: the run is in --out as the uninterrupted one."""
    root = cluster.root
    out = root / "sweeps" / "late"
    sweep = _sweep(cluster, out, "--address", cluster.address)
    try:
        deadline = time.monotonic() + 900
        while not list(out.glob(".node-check-*")) and sweep.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert sweep.poll() is None, f"the sweep ended before the node joined: {_finish(sweep)}"
        time.sleep(2.0)  # the check has listed the nodes alive now (the head alone)
        cluster.start_worker("late", hide=(root / "sweeps", root / "cache", root / "scratch"))
        code, stdout, stderr = _finish(sweep)
    finally:
        if sweep.poll() is None:
            sweep.kill()
        cluster.kill("late") if "late" in cluster.nodes else None
    assert code == 0, stderr[-3000:]
    assert "do not see" not in stdout, stdout  # the start's check saw every node of that moment
    assert "0 left of 1 runs" in stdout and "1 done" in stdout, stdout
    run = out / RUN_DIR
    assert {"evaluations.jsonl", "result.json", "run.json", "config.json"} <= {p.name for p in run.iterdir()}
    assert not (run / "checkpoints").exists()  # trained in the node's scratch
    _assert_same_run(run, local_run)
    assert not list(out.glob(".node-check-*"))  # the token file lives as long as the sweep


@CLUSTER_TIMEOUT
def test_the_nodes_run_the_code_the_driver_ships(cluster):
    """A node imports sb3_prodvi from the copy the driver uploads, and names it by the driver's revision.

    The driver is a subprocess: Ray keeps the token of its first connection for the life of a process, so an
    in-process connection with the cluster's token would break every later local Ray of this pytest run."""
    cluster.start_worker("code", hide=(cluster.root / "sweeps",))
    env = {k: v for k, v in cluster.env.items() if k != "RAY_AUTH_TOKEN_PATH"}
    script = (
        "import json, ray\n"
        "from sb3_prodvi.experiments.sweep.cluster import connect\n"
        "def where():\n"
        "    import sb3_prodvi\n"
        "    from sb3_prodvi.experiments.run.log import source_revision\n"
        "    return sb3_prodvi.__file__, source_revision()\n"
        f"connect(ray, {cluster.address!r}, 'f' * 40)\n"
        "try:\n"
        "    print(json.dumps(ray.get(ray.remote(where).options(num_cpus=1).remote(), timeout=600)))\n"
        "finally:\n"
        "    ray.shutdown()\n"
    )
    try:
        done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=900)
    finally:
        cluster.kill("code")
    assert done.returncode == 0, done.stderr[-3000:]
    module, revision = json.loads(done.stdout.strip().splitlines()[-1])
    assert "runtime_resources" in module and str(cluster.root / "ray-code") in module, module
    assert revision == "f" * 40


@CLUSTER_TIMEOUT
def test_a_dead_node_is_survived_and_its_run_resumes_exactly(cluster, local_run):
    """Shared disk: the node is killed after the run's first checkpoint, another joins, Ray retries the
    task there, the run resumes at that checkpoint and ends as the uninterrupted run."""
    cluster.start_worker("doomed")
    out = cluster.root / "shared"
    run = out / RUN_DIR
    sweep = _sweep(cluster, out, "--address", cluster.address)
    try:
        deadline = time.monotonic() + 1200
        while not (run / "checkpoint").exists() and sweep.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert sweep.poll() is None and (run / "checkpoint").exists(), "the run never reached a checkpoint"
        cluster.kill("doomed")
        killed_at = read_evaluations(run)[-1]["step"]
        assert killed_at < 300
        cluster.start_worker("replacement")
        code, _, stderr = _finish(sweep)
    finally:
        if sweep.poll() is None:
            sweep.kill()
        cluster.kill("replacement") if "replacement" in cluster.nodes else None
    assert code == 0, stderr[-3000:]
    info = json.loads((run / "run.json").read_text())
    assert [r["at_step"] for r in info.get("resumes", [])], "the run restarted from zero instead of resuming"
    assert info["resumes"][-1]["at_step"] >= 100
    _assert_same_run(run, local_run)


def _one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    return lines[0]


def _sweep_error(cluster: Cluster, out: Path, address: str, env: dict) -> str:
    proc = subprocess.run(
        [PRODVI, "sweep", "--out", str(out), *RUN, "--address", address], env=env, capture_output=True, text=True, timeout=600
    )
    return _one_line_error(proc)


def _from_no_node(argv: list[str], cluster: Cluster, timeout: float) -> subprocess.CompletedProcess:
    """``argv`` in a PID namespace of its own, where no Ray process of this machine shows: a machine that is
    no node of the cluster."""
    return subprocess.run(
        ["unshare", "-p", "-f", "--mount-proc", *argv], env=cluster.env, capture_output=True, text=True, timeout=timeout
    )


@CLUSTER_TIMEOUT
def test_an_address_where_nothing_listens_is_one_line(cluster, tmp_path):
    line = _sweep_error(cluster, tmp_path / "s", f"127.0.0.1:{free_port()}", cluster.env)
    assert "nothing answers" in line and "ray start --head" in line, line


@CLUSTER_TIMEOUT
def test_a_driver_on_a_machine_that_is_no_node_is_one_line_naming_ray_client(cluster, tmp_path):
    """HOST:PORT from a machine without a raylet of the cluster (here: a PID namespace where no Ray process
    shows): Ray would wait over a minute and say only that it could not connect."""
    proc = _from_no_node([PRODVI, "sweep", "--out", str(tmp_path / "s"), *RUN, "--address", cluster.address], cluster, 600)
    line = _one_line_error(proc)
    assert "not a node of that cluster" in line and "ray attach" in line, line
    assert f"--address ray://{cluster.address.rsplit(':', 1)[0]}:10001" in line, line


@CLUSTER_TIMEOUT
def test_from_a_machine_that_is_no_node_ray_client_runs_the_sweep(cluster, local_run):
    """The way the error above names: ``--address ray://HOST:PORT`` from a driver that is no node (a PID
    namespace where no Ray process shows). The run goes to a node without the driver's disk, and its logs
    come back into the driver's ``--out``, equal to the local run's."""
    root = cluster.root
    cluster.start_worker("client", hide=(root / "sweeps", root / "cache", root / "scratch"))
    out = root / "sweeps" / "client"
    try:
        proc = _from_no_node([PRODVI, "sweep", "--out", str(out), *RUN, "--address", cluster.client_address], cluster, 1800)
    finally:
        cluster.kill("client")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "1 done" in proc.stdout and "0 left of 1 runs" in proc.stdout, proc.stdout
    assert "do not see" in proc.stdout, proc.stdout  # the node was found blind, through the client
    assert not (out / RUN_DIR / "checkpoints").exists()  # they stay on the node
    _assert_same_run(out / RUN_DIR, local_run)


@CLUSTER_TIMEOUT
def test_a_wrong_or_missing_token_is_one_line_saying_where_the_token_goes(cluster, tmp_path):
    wrong = {**cluster.env, "RAY_AUTH_TOKEN": "0" * 64}
    line = _sweep_error(cluster, tmp_path / "a", cluster.address, wrong)
    assert "RAY_AUTH_TOKEN_PATH" in line and "$RAY_AUTH_TOKEN" in line and "not the cluster's" in line, line
    home = tmp_path / "home"
    home.mkdir()
    missing = {k: v for k, v in cluster.env.items() if k not in ("RAY_AUTH_TOKEN", "RAY_AUTH_TOKEN_PATH")}
    line = _sweep_error(cluster, tmp_path / "b", cluster.address, {**missing, "HOME": str(home)})
    assert "no Ray token" in line and "~/.ray/auth_token" in line, line
    assert not os.path.exists(home / ".ray" / "auth_token")  # no token of its own made up
