# ProDVITD3 (the paper's backbone, "AnonMethod" + TD3) for rl-zoo3, through `prodvi zoo train`.
#
# rl-zoo3's convention: an entry holds only what differs from the algorithm's defaults for that task.
# The defaults are the paper's (sb3_prodvi/hyperparams.py, as ProDVITD3's constructor takes them; the
# aux coefficient and NormMethod's episode queue follow the task's domain, Gym or DMC), and an entry
# without n_timesteps runs the task's default budget (sb3_prodvi/registry.py: Gym 1M, DMC 500k).
#
# Variants, as documented keys (in an entry, or on the command line with -params):
#   aux: false                       the "w/o Aux" rows (aux_coef is then unused)
#   prior: 1                         + ProDVI: distil prior #1 of the env (shipped, or your user priors
#                                    root first); a path to a prior folder works too; prior: 2 / 3 for
#                                    the robustness study
#   prior_kwargs: {n_synthetic: 7000000, shrink_alpha: 0.5, epochs: 5, seed: 0}
#                                    distillation settings (sensitivity study: n_synthetic, shrink_alpha)
# `make_env` builds the train and eval envs with sb3_prodvi.make_env (NormMethod normaliser with the
# domain's episode queue, float32 observations, DMC flattening and action repeat 2); the eval env's
# statistics are frozen and synced from the training env.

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
