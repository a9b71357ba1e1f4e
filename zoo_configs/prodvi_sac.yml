# ProDVISAC (the paper's backbone with SAC) for rl-zoo3, through `prodvi zoo train --algo prodvi_sac`.
# Every value is the paper's (sb3_prodvi/hyperparams.py). target_update_interval counts value updates
# between hard copies of the critic target (not SB3's Polyak steps).
#
# Variants: aux: false ("w/o Aux"); prior: 1 | 2 | 3 | path (+ ProDVI) with
#   prior_kwargs: {n_synthetic: 7000000, alpha: 0.5, epochs: 5, seed: 0}
# `make_env`: the NormMethod-normalised envs of sb3_prodvi.make_env (see prodvi_td3.yml).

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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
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
  ent_coef: auto
  target_entropy: auto
  target_update_interval: 250
  policy_kwargs: "dict(hidden_dim=450, z_dim=450)"
