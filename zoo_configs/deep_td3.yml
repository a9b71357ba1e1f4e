# Deep-TD3, the reference agent that normalises the Gym scores: vanilla TD3 (Adam, MSE, Polyak targets,
# no normaliser, no LAP, no aux) with 5-layer spectral-normalised value nets of width 450.
# `make_env: {normalize: false}`: float32 observations, DMC flattening and action repeat, no normaliser.

Ant-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

HalfCheetah-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

Hopper-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

Humanoid-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

Walker2d-v5:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

dm_control/dog-run-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

dm_control/dog-stand-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

dm_control/dog-trot-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

dm_control/dog-walk-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

dm_control/humanoid-run-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

dm_control/humanoid-stand-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

dm_control/humanoid-walk-v0:
  n_timesteps: 500000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005

# any other Box env (e.g. your own): the Gym settings
default:
  n_timesteps: 1000000
  policy: MlpPolicy
  make_env:
    normalize: false
  learning_rate: 3.0e-4
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 256
  gamma: 0.99
  exploration_noise: 0.1
  policy_delay: 2
  target_policy_noise: 0.2
  target_noise_clip: 0.5
  tau: 0.005
