# Deep-TD3, the reference agent that normalises the Gym scores: vanilla TD3 (Adam, MSE, Polyak targets,
# no normaliser, no LAP, no aux) with 5-layer spectral-normalised value nets of width 450.
#
# rl-zoo3's convention: an entry holds only what differs from DeepTD3's defaults (the paper's,
# sb3_prodvi/hyperparams.py); without n_timesteps, the task's default budget (sb3_prodvi/registry.py).
# `make_env: {normalize: false}`: float32 observations, DMC flattening and action repeat, no normaliser.

# every entry: the policy and the envs of sb3_prodvi.make_env; also the entry of any other Box env
default: &deep
  policy: MlpPolicy
  make_env:
    normalize: false

# the paper's tasks (sb3_prodvi/registry.py): nothing differs from the defaults
Ant-v5:
  <<: *deep
HalfCheetah-v5:
  <<: *deep
Hopper-v5:
  <<: *deep
Humanoid-v5:
  <<: *deep
Walker2d-v5:
  <<: *deep
dm_control/dog-stand-v0:
  <<: *deep
dm_control/dog-walk-v0:
  <<: *deep
dm_control/dog-trot-v0:
  <<: *deep
dm_control/dog-run-v0:
  <<: *deep
dm_control/humanoid-stand-v0:
  <<: *deep
dm_control/humanoid-walk-v0:
  <<: *deep
dm_control/humanoid-run-v0:
  <<: *deep
