algo:
  batch_size: 256
  buffer_size: 300000
  ent_coef: auto_0.01
  gamma: 0.98
  gradient_steps: 1
  learning_rate: 3.0e-05
  learning_starts: 5000
  policy_kwargs:
    log_std_init: -1.0
    net_arch:
    - 64
    - 64
  tau: 0.01
  train_freq: 1
  use_sde: true
env_kwargs:
  action_repeat: 4
  allocator: svd
  episode_seconds: 10.0
  hold_fraction: 0.5
  random_limits:
  - 0.6
  - 0.7
  residual_channels: commanded
  residual_scale: 0.3
  reward_weights:
    cross_coupling: 20.0
    termination: 4.0
train:
  actor_delay: 50000
  checkpoint_freq: 20000
  eval_episodes: 2
  eval_freq: 25000
  eval_plants: 3
  n_envs: 4
  normalize_reward: true
  randomise:
    plant_pool: 16
    randomise_plant: 1.0
  timesteps: 150000
  torch_threads: 1
  vec_env: dummy
  zero_start: true
