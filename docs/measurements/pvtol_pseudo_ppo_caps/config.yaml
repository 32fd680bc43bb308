algo:
  batch_size: 1024
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.98
  learning_rate: lin_3e-4
  n_epochs: 10
  n_steps: 128
  policy_kwargs:
    log_std_init: 0.0
    net_arch:
    - 64
    - 64
env_kwargs:
  allocator: svd
  episode_seconds: 30.0
  hold_fraction: 0.5
  reward_weights:
    cross_coupling: 20.0
    termination: 4.0
train:
  caps:
    spatial: 0.5
    temporal: 1.0
  checkpoint_freq: 2000000
  eval_episodes: 2
  eval_freq: 250000
  n_envs: 64
  normalize_reward: true
  timesteps: 6000000
  torch_threads: 1
  vec_env: batched
