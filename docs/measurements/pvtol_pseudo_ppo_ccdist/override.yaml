# PVTOL-v0 pseudo mode (svd inside): the shipped pseudo agent's run (pvtol_pseudo_ppo_lin10m:
# 30 s episodes, half the axes held, cross-coupling weight 20, termination 4, learning rate
# decayed linearly to 0) with one change aimed at its pitch-varying cross-coupling (1.05 deg²,
# target 0.5): the held axes also pay cross_coupling_distance, log(1 + |e / scale|) per held
# channel, which is linear near the reference where the quadratic cost flattens (a 1 deg held
# error of the 10 deg scale costs 20 x 0.01 = 0.2 per period quadratically, and 5 x 0.095 =
# 0.48 here). 6M steps (the lin run reached 1.57 deg² at 6M, 1.05 at 10M).
env_kwargs:
  episode_seconds: 30.0
  hold_fraction: 0.5
  reward_weights:
    cross_coupling: 20.0
    cross_coupling_distance: 5.0
    termination: 4.0
train:
  timesteps: 6000000
  n_envs: 64
  eval_freq: 500000
  checkpoint_freq: 2000000
algo:
  learning_rate: lin_3e-4
