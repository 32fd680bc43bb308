env_kwargs:
  episode_seconds: 30.0
  hold_fraction: 0.5
  reward_weights:
    cross_coupling: 20.0
    termination: 4.0
train:
  timesteps: 6000000
  n_envs: 64
  eval_freq: 250000
  checkpoint_freq: 1000000
algo:
  learning_rate: lin_3e-4
  policy_kwargs: {net_arch: [64, 64], log_std_init: -0.5}
