# ProDVITD3 (the paper's backbone, "AnonMethod" + TD3) for rl-zoo3, through `prodvi zoo train`.
# Every value is the paper's (Table "Default hyperparameters"; sb3_prodvi/hyperparams.py).
#
# Variants, as documented keys (edit here, or on the command line with -params):
#   aux: false                       the "w/o Aux" rows (aux_coef is then unused)
#   prior: 1                         + ProDVI: distil prior #1 of the env (shipped, or your user priors
#                                    root first); a path to a prior folder works too; prior: 2 / 3 for
#                                    the robustness study
#   prior_kwargs: {n_synthetic: 7000000, alpha: 0.5, epochs: 5, seed: 0}
#                                    distillation settings (sensitivity study: n_synthetic, alpha)
# `make_env` builds the train and eval envs with sb3_prodvi.make_env (NormMethod normaliser with the
# domain's episode queue, float32 observations, DMC flattening and action repeat 2); the eval env's
# statistics are frozen and synced from the training env.

Ant-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 200
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 10.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

HalfCheetah-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 200
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 10.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

Hopper-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 200
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 10.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

Humanoid-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 200
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 10.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

Walker2d-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 200
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 10.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

dm_control/dog-run-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 400
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 2.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

dm_control/dog-stand-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 400
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 2.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

dm_control/dog-trot-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 400
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 2.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

dm_control/dog-walk-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 400
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 2.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

dm_control/humanoid-run-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 400
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 2.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

dm_control/humanoid-stand-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 400
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 2.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

dm_control/humanoid-walk-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 400
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 2.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"

# any other Box env (e.g. your own): the Gym settings
default:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: true
    queue_size: 200
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  aux: true
  aux_coef: 10.0
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"
