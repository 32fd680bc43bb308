algo:
  batch_size: 1024
  clip_range: 0.1
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.98
  learning_rate: 3.0e-05
  n_epochs: 5
  n_steps: 128
  policy_kwargs:
    log_std_init: -1.5
    net_arch:
    - 64
    - 64
env_kwargs:
  action_repeat: 4
  allocator: svd
  episode_seconds: 10.0
  hold_fraction: 0.5
  random_limits:
  - 0.6
  - 0.7
  residual_scale: 0.3
  reward_weights:
    cross_coupling: 60.0
    termination: 4.0
train:
  checkpoint_freq: 20000
  eval_episodes: 2
  eval_freq: 20000
  eval_plants: 3
  n_envs: 64
  normalize_reward: false
  randomise:
    plant_pool: 16
    randomise_plant: 1.0
  timesteps: 1200000
  torch_threads: 1
  vec_env: dummy
  zero_start: true
