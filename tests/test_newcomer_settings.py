"""Issue 16's newcomer test: a default changed in ``hyperparams.py`` reaches the component that uses
it (and an old saved model keeps what it was saved with).

Each test copies the package, changes one field of one settings object in the copy's
``hyperparams.py`` (``LAP = dataclasses.replace(LAP, priority_exponent=0.6)``, appended: through the
settings object, not by matching the text of its definition) and runs real code against the copy
in a fresh interpreter (real MuJoCo envs, real training steps). A component that ignored the
setting, or kept a second copy of the number, turns these red.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import sb3_prodvi

PACKAGE = Path(sb3_prodvi.__file__).parent


def package_with(tmp_path: Path, settings: str, **fields: object) -> Path:
    """A copy of the package whose ``hyperparams.py`` ends by replacing ``fields`` of the settings
    object named ``settings`` (``package_with(tmp_path, "LAP", priority_exponent=0.6)``); every module
    reads its defaults from that object after hyperparams.py has run."""
    from sb3_prodvi import hyperparams

    current = getattr(hyperparams, settings)
    for name, value in fields.items():
        assert getattr(current, name) != value, f"{settings}.{name} is {value!r} already: this test changes nothing"
    root = tmp_path / "edited"
    shutil.copytree(PACKAGE, root / "sb3_prodvi", ignore=shutil.ignore_patterns("__pycache__"))
    path = root / "sb3_prodvi" / "hyperparams.py"
    changes = ", ".join(f"{name}={value!r}" for name, value in fields.items())
    path.write_text(
        path.read_text(encoding="utf-8") + f"\n{settings} = __import__('dataclasses').replace({settings}, {changes})\n",
        encoding="utf-8",
    )
    return root


def run_with(root: Path, code: str, *args: str) -> str:
    """Run ``code`` in a fresh interpreter that imports the package from ``root``; its stdout."""
    prelude = f"import sb3_prodvi; assert sb3_prodvi.__file__.startswith({str(root)!r}), sb3_prodvi.__file__\n"
    env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1"}
    out = subprocess.run(
        [sys.executable, "-c", prelude + textwrap.dedent(code), *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=root,
        env=env,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_a_the_lap_priority_exponent_is_one_edit(tmp_path):
    """(a) ``LAPSettings.priority_exponent`` 0.4 -> 0.6: the buffer a ProDVI model builds, and the
    priorities its value updates write, use 0.6."""
    root = package_with(tmp_path, "LAP", priority_exponent=0.6)
    run_with(
        root,
        """
        import torch as th
        from sb3_prodvi import ProDVITD3, make_env
        model = ProDVITD3("MlpPolicy", make_env("Pendulum-v1", seed=0), learning_starts=64, batch_size=32,
                          buffer_size=500, seed=0, policy_kwargs=dict(hidden_dim=16, z_dim=16))
        model.learn(80)
        buffer = model.replay_buffer
        assert model.n_updates > 0 and buffer.priority_exponent == 0.6, buffer.priority_exponent
        buffer.sample(8)
        buffer.update_priorities_from_td(th.full((8,), 1e6))  # far above any TD error of the run
        assert abs(buffer.max_priority / 1e6 ** 0.6 - 1) < 1e-5, buffer.max_priority  # float32 td
    """,
    )


def test_c_normmethod_clip_10_to_5_is_one_edit_and_old_models_keep_10(tmp_path):
    """(c) ``NormMethodSettings.clip_obs`` 10 -> 5: new envs clip at 5 and the synthetic data too
    (its clip is NormMethod's, not a second number); a model saved with 10 says and uses 10."""
    from sb3_prodvi import ProDVITD3, make_env

    old_model = ProDVITD3(
        "MlpPolicy",
        make_env("Hopper-v5", seed=0),
        learning_starts=50,
        batch_size=32,
        buffer_size=500,
        seed=0,
        policy_kwargs=dict(hidden_dim=16, z_dim=16),
    )
    old_model.learn(120)
    old_model.save(tmp_path / "saved_with_10.zip")

    root = package_with(tmp_path, "NORM", clip_obs=5.0)
    run_with(
        root,
        """
        import sys
        import numpy as np
        from sb3_prodvi import ProDVITD3, make_env
        from sb3_prodvi.distill import DistillConfig
        from sb3_prodvi.experiments.studies.probe import ProbeConfig
        from sb3_prodvi.hyperparams import PRODVI
        huge = np.full((1, 11), 1e6)

        env = make_env("Hopper-v5", seed=0)
        assert env.settings.clip_obs == 5.0 and np.abs(env.normalize_obs(huge)).max() == 5.0
        assert DistillConfig().with_clip().obs_clip == ProbeConfig().obs_clip == 5.0
        assert not hasattr(PRODVI, "obs_clip")  # one name: NORM.clip_obs

        old = ProDVITD3.load(sys.argv[1], env="Hopper-v5")
        norm = old.get_vec_normalize_env()
        assert norm.settings.clip_obs == 10.0 and np.abs(norm.normalize_obs(huge)).max() == 10.0
        assert norm.settings.iqr_factor == 1.5 and norm.settings.min_episodes_for_exclusion == 10
    """,
        str(tmp_path / "saved_with_10.zip"),
    )


def test_the_huber_delta_is_one_edit_and_zips_saved_before_it_was_saved_keep_the_papers(tmp_path):
    """``ValueUpdateSettings.huber_delta`` 1 -> 2: a new model trains with 2; a zip written before the
    model saved it (no ``huber_delta`` in its data) loads with the 1 it was trained with."""
    from sb3_prodvi import ProDVITD3, make_env
    from tests.test_td3 import _rewrite_saved_data

    model = ProDVITD3(
        "MlpPolicy",
        make_env("Pendulum-v1", seed=0),
        learning_starts=50,
        buffer_size=500,
        seed=0,
        policy_kwargs=dict(hidden_dim=16, z_dim=16),
    )
    model.save(tmp_path / "older.zip")
    _rewrite_saved_data(tmp_path / "older.zip", lambda data: data.pop("huber_delta"))

    root = package_with(tmp_path, "VALUE", huber_delta=2.0)
    run_with(
        root,
        """
        import sys
        from sb3_prodvi import ProDVITD3
        assert ProDVITD3("MlpPolicy", "Pendulum-v1", buffer_size=100).huber_delta == 2.0
        assert ProDVITD3.load(sys.argv[1], env="Pendulum-v1").huber_delta == 1.0
    """,
        str(tmp_path / "older.zip"),
    )
