"""docs/priors.rst "Your own environment", run as written: describe -> hand-written prior.py -> seal ->
check -> train, on InvertedPendulum-v5 (an env the package ships no prior for), via the CLI."""

from __future__ import annotations

import json
import re
import shlex
import textwrap
from pathlib import Path

import pytest

from sb3_prodvi.cli import main
from sb3_prodvi.prior.store import load_prior

ENV = "InvertedPendulum-v5"
PAGE = Path(__file__).resolve().parents[1] / "docs" / "priors.rst"

NOTES = """A cart slides along a rail; a pole hinged on the cart is to be kept upright.
obs[0] is the cart position (m), obs[1] the pole angle from vertical (rad), obs[2] the cart
velocity (m/s), obs[3] the pole angular velocity (rad/s). action[0] pushes the cart.
"""

# A tiny physics prior: the textbook cart-pole, one explicit Euler step of dt = 0.04 s.
PRIOR = """import numpy as np

DT = 0.04  # seconds per env step (self.dt in description.py)
GRAVITY = 9.81
POLE_LENGTH = 0.6
FORCE_PER_ACTION = 0.5  # cart acceleration (m/s^2) per unit of action


def do_simulation(observation, action):
    x, theta = observation[..., 0], observation[..., 1]
    x_dot, theta_dot = observation[..., 2], observation[..., 3]
    x_acc = FORCE_PER_ACTION * np.clip(action[..., 0], -3.0, 3.0)
    theta_acc = (GRAVITY * np.sin(theta) - np.cos(theta) * x_acc) / POLE_LENGTH
    x_dot_next = x_dot + DT * x_acc
    theta_dot_next = theta_dot + DT * theta_acc
    return np.stack([x + DT * x_dot_next, theta + DT * theta_dot_next, x_dot_next, theta_dot_next], axis=-1)
"""


@pytest.fixture
def isolated(tmp_path, monkeypatch):
    monkeypatch.setenv("PRODVI_PRIORS", str(tmp_path / "user-priors"))  # nothing read from or left in ~
    monkeypatch.setenv("PRODVI_CACHE", str(tmp_path / "cache"))
    return tmp_path


def _code_blocks(section: str, language: str) -> list[str]:
    """The dedented ``.. code-block:: <language>`` blocks of a reST text, in order."""
    pattern = rf"^( *)\.\. code-block:: {language}\n\n((?:(?:\1 +.*)?\n)+)"
    return [textwrap.dedent(m.group(2)).strip("\n") + "\n" for m in re.finditer(pattern, section, re.MULTILINE)]


def _readme_walk() -> tuple[str, str, list[list[str]]]:
    """The notes, the prior.py and the prodvi commands of docs/priors.rst's "Your own environment"."""
    text = PAGE.read_text(encoding="utf-8")
    section = text[text.index("Your own environment\n---") :]
    section = section[: section.index("\n.. _sandbox:")]
    notes = re.search(r"cat > notes.txt <<'EOF'\n(.*?)\nEOF\n", _code_blocks(section, "bash")[0], re.DOTALL).group(1) + "\n"
    program = _code_blocks(section, "python")[0]
    commands = []
    for block in _code_blocks(section, "bash"):
        for line in block.replace("\\\n", " ").splitlines():
            if line.startswith("prodvi "):
                commands.append(shlex.split(line, comments=True)[1:])
    return notes, program, commands


def test_readme_walk_through_on_inverted_pendulum(isolated, monkeypatch, capsys):
    notes, program, commands = _readme_walk()
    assert [c[0] for c in commands] == ["describe", "seal", "check", "train"]
    assert program == PRIOR and notes == NOTES  # the docs show what this test runs
    monkeypatch.chdir(isolated)
    (isolated / "notes.txt").write_text(notes)
    folder = isolated / "my-pendulum"
    describe, seal, check, train = commands

    # 1. describe, with the user's notes, into the prior folder
    assert main(describe) == 0
    description = (folder / "description.py").read_text()
    assert "class InvertedPendulum" in description and "pole angle from vertical" in description
    assert "self.action_low = [-3.0]" in description and "self.dt = 0.04" in description

    # 2. a hand-written prior.py, sealed: dims, bounds and hash from the env, honest metadata
    (folder / "prior.py").write_text(program)
    capsys.readouterr()
    assert main(seal) == 0
    assert "sealed my-pendulum for InvertedPendulum-v5 (obs_dim 4, act_dim 1" in capsys.readouterr().out
    meta = json.loads((folder / "meta.json").read_text())
    assert (meta["env_id"], meta["obs_dim"], meta["act_dim"]) == (ENV, 4, 1)
    assert (meta["action_low"], meta["action_high"]) == ([-3.0], [3.0])
    assert meta["model"] == "none (hand-written)" and "hand-written" in meta["provenance"]
    assert meta["check"].startswith("passed") and (folder / "analysis.md").is_file()
    assert load_prior(folder).content_hash == meta["content_hash"]

    # 3. check
    assert main(check) == 0
    report = capsys.readouterr().out
    assert "verdict: OK" in report and "batched" in report

    # 4. train a tiny run with that prior folder
    assert train[train.index("--synthetic") + 1] == "2000" and train[train.index("--steps") + 1] == "300"
    run = isolated / "run"
    assert main([*train, "--device", "cpu", "--out", str(run)]) == 0
    out = capsys.readouterr().out
    assert "prior #1: 2000 synthetic transitions (0 failed)" in out and "final evaluation return" in out
    result = json.loads((run / "result.json").read_text())
    assert result["prior"]["content_hash"] == meta["content_hash"] and result["steps"] == 300


def test_seal_refuses_a_program_that_fails_the_check(isolated, capsys):
    folder = isolated / "bad"
    folder.mkdir()
    (folder / "prior.py").write_text("import numpy as np\n\ndef do_simulation(observation, action):\n    return np.zeros(3)\n")
    assert main(["seal", str(folder), "--env", ENV]) == 2
    captured = capsys.readouterr()
    assert "output shape (3,), expected (4,)" in captured.out  # the check report
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and "fails the sandbox check, not sealed" in err[0]
    assert not (folder / "meta.json").exists()


def test_a_prior_folder_is_for_one_env(isolated, capsys):
    folder = isolated / "p"
    folder.mkdir()
    (folder / "prior.py").write_text(PRIOR)
    assert main(["seal", str(folder), "--env", ENV]) == 0
    assert main(["train", "Pendulum-v1", "--prior-path", str(folder), "--steps", "10"]) == 2
    assert f"holds a prior for '{ENV}', not for 'Pendulum-v1'" in capsys.readouterr().err
    assert main(["train", ENV, "--prior", "2", "--prior-path", str(folder), "--steps", "10"]) == 2
    assert "is prior #1, not #2" in capsys.readouterr().err


def test_entry_point_and_gym_packages_register_a_users_env(isolated, monkeypatch, capsys):
    package = isolated / "pkg"
    package.mkdir()
    (package / "my_envs.py").write_text(
        "import gymnasium as gym\nfrom gymnasium.envs.classic_control.pendulum import PendulumEnv\n\n\n"
        "class MyPendulum(PendulumEnv):\n    pass\n\n\n"
        "gym.register(id='MyRegisteredPendulum-v0', entry_point='my_envs:MyPendulum', max_episode_steps=200)\n"
    )
    monkeypatch.syspath_prepend(str(package))
    assert main(["describe", "MyPendulum-v0", "--entry-point", "my_envs:MyPendulum"]) == 0
    assert "class MyPendulum" in capsys.readouterr().out
    assert main(["describe", "MyRegisteredPendulum-v0", "--gym-packages", "my_envs"]) == 0
    assert "obs[2]" in capsys.readouterr().out
    assert main(["describe", "X-v0", "--entry-point", "my_envs:Nope"]) == 2
    assert "has no attribute 'Nope'" in capsys.readouterr().err
    assert main(["describe", "X-v0", "--gym-packages", "no_such_module_here"]) == 2
