# ProDVISAC (the paper's backbone with SAC) for rl-zoo3, through `prodvi zoo train --algo prodvi_sac`.
#
# rl-zoo3's convention: an entry holds only what differs from the algorithm's defaults for that task.
# The defaults are the paper's (sb3_prodvi/hyperparams.py, as ProDVISAC's constructor takes them;
# target_update_interval counts value updates between hard copies of the critic target), and an
# entry without n_timesteps runs the task's default budget (sb3_prodvi/registry.py).
#
# Variants: aux: false ("w/o Aux"); prior: 1 | 2 | 3 | path (+ ProDVI) with
#   prior_kwargs: {n_synthetic: 7000000, shrink_alpha: 0.5, epochs: 5, seed: 0}
# `make_env`: the NormMethod-normalised envs of sb3_prodvi.make_env (see prodvi_td3.yml).

# every entry: the policy and the envs of sb3_prodvi.make_env; also the entry of any other Box env
default: &prodvi
  policy: MlpPolicy
  make_env:
    normalize: true

# the paper's tasks (sb3_prodvi/registry.py): nothing differs from the defaults
Ant-v5:
  <<: *prodvi
HalfCheetah-v5:
  <<: *prodvi
Hopper-v5:
  <<: *prodvi
Humanoid-v5:
  <<: *prodvi
Walker2d-v5:
  <<: *prodvi
dm_control/dog-stand-v0:
  <<: *prodvi
dm_control/dog-walk-v0:
  <<: *prodvi
dm_control/dog-trot-v0:
  <<: *prodvi
dm_control/dog-run-v0:
  <<: *prodvi
dm_control/humanoid-stand-v0:
  <<: *prodvi
dm_control/humanoid-walk-v0:
  <<: *prodvi
dm_control/humanoid-run-v0:
  <<: *prodvi
