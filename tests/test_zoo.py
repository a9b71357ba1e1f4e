"""rl-zoo3 integration: every shipped config builds, train/enjoy/record-video/-optimize through the
entry point, a frozen eval normaliser, priors from YAML."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml

pytest.importorskip("rl_zoo3")

from sb3_prodvi import registry, zoo
from sb3_prodvi._data import data_dir
from sb3_prodvi.common.normalize import find_normmethod

TINY = {"learning_starts": 100, "buffer_size": 2000, "policy_kwargs": "dict(hidden_dim=16, z_dim=16)"}
SHARED = ("policy", "make_env", "n_timesteps")  # what an entry states besides what differs from the defaults


def _configs():
    return {algo: yaml.safe_load((data_dir("zoo_configs") / f"{algo}.yml").read_text()) for algo in zoo.ALGORITHMS}


def _manager(algo: str, env_id: str, tmp_path):
    """rl-zoo3's own manager (ours, once registered) reading the shipped config, as `prodvi zoo train` does."""
    import argparse

    import rl_zoo3.train

    zoo.register()
    return rl_zoo3.train.ExperimentManager(
        argparse.Namespace(),
        algo,
        env_id,
        str(tmp_path / "logs"),
        verbose=0,
        config=str(data_dir("zoo_configs") / f"{algo}.yml"),
    )


def test_every_config_has_every_registry_task_with_only_what_differs(tmp_path, capsys):
    """rl-zoo3's convention: an entry lists what differs from the algorithm's defaults; the budget
    of a task comes from the registry."""
    import inspect

    import sb3_prodvi

    for spec in registry.ALGORITHMS:
        config = _configs()[spec.name]
        assert set(registry.task_ids()) <= set(config), spec.name
        defaults = {name: p.default for name, p in inspect.signature(getattr(sb3_prodvi, spec.public_name)).parameters.items()}
        for env_id, entry in config.items():
            assert entry["make_env"]["normalize"] is spec.is_prodvi, (spec.name, env_id)
            for key in set(entry) - set(SHARED):
                assert key in defaults and entry[key] != defaults[key], (spec.name, env_id, key)
        for env_id in registry.task_ids():
            hyperparams, saved = _manager(spec.name, env_id, tmp_path).read_hyperparameters()
            assert hyperparams["n_timesteps"] == saved["n_timesteps"] == registry.task(env_id).default_budget
    capsys.readouterr()


def test_every_config_entry_builds_the_papers_model():
    """Each entry's keys go to the constructor (as rl-zoo3 passes them), so a misspelt key fails
    here, and what an entry leaves out is the paper's value (the domain's for aux and the queue)."""
    zoo.register()
    import rl_zoo3
    from rl_zoo3.exp_manager import ExperimentManager

    from sb3_prodvi.envs import make_env
    from sb3_prodvi.hyperparams import NETWORK, OPTIM, VALUE, domain_defaults

    envs = {}
    for algo, config in _configs().items():
        for env_id in registry.task_ids():
            entry = dict(config[env_id])
            env_spec = entry.pop("make_env")
            entry.pop("n_timesteps", None)
            entry = ExperimentManager._preprocess_schedules(entry)
            key = (env_id, tuple(sorted(env_spec.items())))
            if key not in envs:
                envs[key] = make_env(env_id, **env_spec)
            model = rl_zoo3.ALGOS[algo](env=envs[key], buffer_size=10, **entry)  # a small buffer: memory
            assert (model.learning_starts, model.batch_size, model.gamma) == (
                OPTIM.learning_starts,
                OPTIM.batch_size,
                VALUE.gamma,
            ), (algo, env_id)
            assert model.lr_schedule(1.0) == OPTIM.learning_rate
            if registry.algorithm(algo).is_prodvi:
                domain = domain_defaults(env_id)
                assert find_normmethod(model.env).stats.queue_size == domain.norm_queue_size
                assert model.aux_coef == domain.aux_coef
                assert model.policy.hidden_dim == model.policy.z_dim == NETWORK.hidden_dim
            del model
    for env in envs.values():
        env.close()


def _write_conf(tmp_path, **extra):
    entry = {"n_timesteps": 300, "policy": "MlpPolicy", "make_env": {"normalize": True}, "batch_size": 32, **TINY, **extra}
    path = tmp_path / "conf.yml"
    path.write_text(yaml.safe_dump({"Hopper-v5": entry}))
    return path


def _train(tmp_path, conf, *flags):
    zoo.main(
        [
            "train",
            "--algo",
            "prodvi_td3",
            "--env",
            "Hopper-v5",
            "-f",
            str(tmp_path / "logs"),
            "--seed",
            "1",
            "--eval-freq",
            "150",
            "--eval-episodes",
            "2",
            "--conf-file",
            str(conf),
            *flags,
        ]
    )
    return tmp_path / "logs" / "prodvi_td3" / "Hopper-v5_1"


@pytest.fixture
def recorded_evals(monkeypatch):
    """rl-zoo3's EvalCallback, observed: after each evaluation, the eval env's statistics next to the
    training env's (the callback syncs them just before evaluating)."""
    import rl_zoo3.exp_manager
    from stable_baselines3.common.callbacks import EvalCallback

    records = []

    class Recording(EvalCallback):
        def _on_step(self) -> bool:
            evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            result = super()._on_step()
            if evaluating:
                ev, tr = find_normmethod(self.eval_env), find_normmethod(self.training_env)
                records.append((ev.training, ev.obs_rms.mean.copy(), tr.obs_rms.mean.copy(), ev.stats.n_accepted))
            return result

    monkeypatch.setattr(rl_zoo3.exp_manager, "EvalCallback", Recording)
    return records


def test_train_then_enjoy_through_the_entry_point(tmp_path, recorded_evals, capsys):
    run = _train(tmp_path, _write_conf(tmp_path))
    assert (run / "Hopper-v5.zip").is_file() and (run / "evaluations.npz").is_file()
    assert len(np.load(run / "evaluations.npz")["timesteps"]) == 2
    # the eval env's normaliser was frozen: evaluation episodes did not move its statistics
    assert len(recorded_evals) == 2
    for training, eval_mean, train_mean, n_accepted in recorded_evals:
        assert training is False and n_accepted == 0
        np.testing.assert_array_equal(eval_mean, train_mean)
    assert np.any(recorded_evals[-1][2] != 0.0)  # and the training statistics did move

    from sb3_prodvi import ProDVITD3

    saved = ProDVITD3.load(run / "Hopper-v5.zip")
    capsys.readouterr()
    zoo.main(
        [
            "enjoy",
            "--algo",
            "prodvi_td3",
            "--env",
            "Hopper-v5",
            "-f",
            str(tmp_path / "logs"),
            "--exp-id",
            "1",
            "-n",
            "60",
            "--no-render",
        ]
    )
    out = capsys.readouterr().out
    assert "Episode Reward" in out or "Mean reward" in out
    # enjoy's env got the saved statistics (from the model zip), frozen
    import rl_zoo3.utils

    env = rl_zoo3.utils.create_test_env(
        "Hopper-v5",
        stats_path=str(run / "Hopper-v5"),
        should_render=False,
        hyperparams=yaml.unsafe_load((run / "Hopper-v5" / "config.yml").read_text()),
    )
    norm = find_normmethod(env)
    assert norm.training is False
    np.testing.assert_array_equal(norm.stats.first_moment, saved.normalizer_statistics["first_moment"])


def test_train_with_a_prior_from_yaml(tmp_path):
    run = _train(tmp_path, _write_conf(tmp_path, prior=1, prior_kwargs={"n_synthetic": 2000, "epochs": 1, "use_cache": False}))
    from sb3_prodvi import ProDVITD3

    info = ProDVITD3.load(run / "Hopper-v5.zip").prior_info
    assert info is not None and info["k"] == 1 and info["env_id"] == "Hopper-v5"


def test_make_env_next_to_normalize_is_refused(tmp_path):
    with pytest.raises(ValueError, match="make_env"):
        _train(tmp_path, _write_conf(tmp_path, normalize=True))


def test_optimize_two_trials_reports_a_best_trial(tmp_path, capsys):
    zoo.main(
        [
            "train",
            "--algo",
            "prodvi_td3",
            "--env",
            "Hopper-v5",
            "-n",
            "200",
            "-optimize",
            "--n-trials",
            "2",
            "--n-jobs",
            "1",
            "--sampler",
            "random",
            "--pruner",
            "none",
            "--n-evaluations",
            "1",
            "--eval-episodes",
            "1",
            "-f",
            str(tmp_path / "opt"),
            "--seed",
            "1",
            "--no-optim-plots",
            "--conf-file",
            str(_write_conf(tmp_path)),
        ]
    )
    out = capsys.readouterr().out
    assert "Number of finished trials:  2" in out and "Best trial:" in out
    assert "tau" not in out.split("Best trial:")[1]
    assert list((tmp_path / "opt" / "prodvi_td3").glob("report_*.csv"))


def test_the_sampler_proposes_only_arguments_the_algorithms_take():
    import inspect

    import optuna

    from sb3_prodvi import ProDVISAC, ProDVITD3

    for algo, cls in (("prodvi_td3", ProDVITD3), ("prodvi_sac", ProDVISAC)):
        with zoo.trial_context(algo, prior=object(), prior_kwargs={"n_synthetic": 10}) as state:
            params = zoo.sample_prodvi_params(
                optuna.trial.FixedTrial(
                    {
                        "learning_rate": 3e-4,
                        "batch_size": 256,
                        "aux_coef": 10.0,
                        "target_update_interval": 250,
                        "policy_delay": 2,
                        "target_policy_noise": 0.2,
                        "exploration_noise": 0.1,
                        "shrink_alpha": 0.5,
                        "queue_size": 200,
                    }
                ),
                3,
                1,
                {},
            )
            assert state.env_overrides == {"queue_size": 200}
        assert set(params) <= set(inspect.signature(cls.__init__).parameters), algo
        assert params["prior_kwargs"] == {"n_synthetic": 10, "shrink_alpha": 0.5}
        assert ("policy_delay" in params) == (algo == "prodvi_td3")


def test_record_video(tmp_path):
    """In a subprocess: rendering needs MUJOCO_GL=egl, which the rest of the suite leaves disabled."""
    probe = subprocess.run(
        [
            sys.executable,
            "-c",
            "import gymnasium as gym; "
            "e = gym.make('Hopper-v5', render_mode='rgb_array'); e.reset(); assert e.render().shape[-1] == 3",
        ],
        env={**os.environ, "MUJOCO_GL": "egl"},
        capture_output=True,
        timeout=120,
    )
    if probe.returncode != 0:
        pytest.skip("no offscreen OpenGL (EGL) on this machine")
    run = _train(tmp_path, _write_conf(tmp_path))
    assert run.is_dir()
    script = textwrap.dedent(f"""
        from sb3_prodvi import zoo
        zoo.main(["record-video", "--algo", "prodvi_td3", "--env", "Hopper-v5", "-f", {str(tmp_path / "logs")!r},
                  "--exp-id", "1", "-n", "40", "-o", {str(tmp_path / "video")!r}])
    """)
    subprocess.run(
        [sys.executable, "-c", script], env={**os.environ, "MUJOCO_GL": "egl"}, check=True, capture_output=True, timeout=600
    )
    assert list((tmp_path / "video").glob("*.mp4"))


def test_prodvi_zoo_subcommand_passes_flags_through(tmp_path):
    from sb3_prodvi.cli import main

    conf = _write_conf(tmp_path)
    assert (
        main(
            [
                "zoo",
                "train",
                "--algo",
                "prodvi_td3",
                "--env",
                "Hopper-v5",
                "-n",
                "150",
                "-f",
                str(tmp_path / "logs"),
                "--eval-freq",
                "-1",
                "--seed",
                "2",
                "--conf-file",
                str(conf),
            ]
        )
        == 0
    )
    assert (tmp_path / "logs" / "prodvi_td3" / "Hopper-v5_1" / "Hopper-v5.zip").is_file()
    assert main(["zoo", "fly"]) == 2


def test_a_tuned_trial_merges_into_the_yaml_prior_kwargs_and_make_env(tmp_path, monkeypatch):
    """rl-zoo3's ``--trial-id`` path replaces whole keys with a stored trial's parameters: the shrink
    coefficient and the NormMethod queue size must merge into the YAML's prior_kwargs and make_env."""
    import optuna
    import rl_zoo3.exp_manager
    from stable_baselines3.common.callbacks import EvalCallback

    from sb3_prodvi import ProDVITD3

    queues = []

    class Recording(EvalCallback):
        def _on_step(self) -> bool:  # SB3's extension point
            training, evaluation = find_normmethod(self.training_env), find_normmethod(self.eval_env)
            queues.append((training.stats.queue_size, evaluation.stats.queue_size))
            return super()._on_step()

    monkeypatch.setattr(rl_zoo3.exp_manager, "EvalCallback", Recording)
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study = optuna.create_study(storage=storage, study_name="tuned", direction="maximize")
    space = {
        "learning_rate": optuna.distributions.FloatDistribution(1e-4, 1e-3, log=True),
        "shrink_alpha": optuna.distributions.CategoricalDistribution([0.2, 0.5, 0.8, 1.0]),
        "queue_size": optuna.distributions.CategoricalDistribution([50, 200, 400]),
    }
    for lr in (3e-4, 1e-3):  # trials 0 and 1: rl-zoo3 loads a stored trial only for a non-zero id
        study.add_trial(
            optuna.trial.create_trial(
                params={"learning_rate": lr, "shrink_alpha": 0.8, "queue_size": 50}, distributions=space, value=0.0
            )
        )
    conf = _write_conf(
        tmp_path,
        prior=1,
        prior_kwargs={"n_synthetic": 1000, "epochs": 1, "use_cache": False},
        make_env={"normalize": True, "queue_size": 200},
    )
    run = _train(tmp_path, conf, "--storage", storage, "--study-name", "tuned", "--trial-id", "1")
    model = ProDVITD3.load(run / "Hopper-v5.zip")
    assert model.lr_schedule(1.0) == pytest.approx(1e-3)  # trial 1, not trial 0 nor the YAML
    settings = model.prior_info["kwargs"]
    assert (settings["shrink_alpha"], settings["n_synthetic"], settings["epochs"]) == (0.8, 1000, 1)
    assert queues and set(queues) == {(50, 50)}  # the trial's queue size, in both envs, over the YAML's 200
