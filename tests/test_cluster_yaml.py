"""docs/ray_cluster_aws.yaml, the ``ray up`` config the cluster docs point at: valid for Ray's own
cluster launcher, and its nodes start Ray as the docs' cluster walk does."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import pytest
from _ray_cluster import HEAD, walk_command

yaml = pytest.importorskip("yaml")
pytest.importorskip("ray")

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "docs" / "ray_cluster_aws.yaml"


def _config() -> dict:
    return yaml.safe_load(CONFIG.read_text())


def _validate(config: dict) -> None:
    from ray.autoscaler._private.util import fillout_defaults, validate_config

    validate_config(fillout_defaults(copy.deepcopy(config)))  # what `ray up` checks before it creates anything


def test_the_ray_up_config_passes_rays_cluster_schema_and_a_broken_one_does_not():
    _validate(_config())
    broken = _config()
    broken["head_start_ray_comands"] = broken.pop("head_start_ray_commands")  # a typo `ray up` must refuse
    with pytest.raises(Exception, match="head_start_ray_comands"):
        _validate(broken)


def test_the_ray_up_nodes_start_ray_as_the_docs_walk_does():
    config = _config()
    env, head = walk_command("ray start --head")
    prefix = " ".join(f"{k}={v}" for k, v in env.items())
    assert config["head_start_ray_commands"] == [
        f"{prefix} {' '.join(head)} --autoscaling-config=~/ray_bootstrap_config.yaml"  # the launcher's addition
    ]
    env, worker = walk_command("ray start --address")
    worker_line = " ".join(worker).replace(HEAD, "$RAY_HEAD_IP:" + HEAD.split(":")[1])
    assert config["worker_start_ray_commands"] == [f"{' '.join(f'{k}={v}' for k, v in env.items())} {worker_line}"]
    # the head trains nothing, and every node has the token and the sweep's torch
    assert config["available_node_types"][config["head_node_type"]]["resources"] == {"CPU": 0}
    assert config["file_mounts"]["~/.ray/auth_token"] == "~/.ray/auth_token"
    readme_torch = re.search(r"pip install (torch==\S+)", (ROOT / "README.md").read_text())
    assert readme_torch is not None
    assert any(c.startswith(f"pip install {readme_torch.group(1)} ") for c in config["setup_commands"])
    assert any("[sweep,cloud]" in c for c in config["setup_commands"])


def test_the_readmes_cluster_lines_are_the_docs_walks():
    """The README's short version starts the nodes with the walk's very lines (which tests/test_cluster.py runs)."""
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("### Sweeps on a cluster") :]
    starts = [line.split("#")[0].strip() for line in section.splitlines() if " ray start " in f" {line}"][:2]
    for prefix, line in zip(("ray start --head", "ray start --address"), starts, strict=True):
        env, argv = walk_command(prefix)
        assert line == " ".join([*(f"{k}={v}" for k, v in env.items()), *argv]), line
