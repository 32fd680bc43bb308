# PVTOL-v0 pseudo mode (svd inside), the shipped tiltbench/data/policies/pvtol-pseudo-ppo:
# the actuator agent's episodes (30 s, half the axes held, cross-coupling weight 20), the
# learning rate decayed linearly to 0 (RL Zoo's lin_ notation), 10M steps. With 6M steps
# (docs/measurements/pvtol_pseudo_ppo_lin/) the curve had not settled (0.75 deg² of
# cross-coupling at the end, 0.45 at 4M and 5M); with 10M it ends at 0.53 (1030 s).
env_kwargs:
  episode_seconds: 30.0
  hold_fraction: 0.5
  reward_weights:
    cross_coupling: 20.0
    termination: 4.0
train:
  timesteps: 10000000
  n_envs: 64
  eval_freq: 250000
  checkpoint_freq: 2000000
algo:
  learning_rate: lin_3e-4
