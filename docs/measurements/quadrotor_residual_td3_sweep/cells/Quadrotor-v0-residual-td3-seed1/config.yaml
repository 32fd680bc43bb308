algo:
  action_noise: 0.1
  batch_size: 256
  buffer_size: 300000
  gamma: 0.98
  gradient_steps: 1
  learning_rate: 3.0e-05
  learning_starts: 5000
  policy_kwargs:
    net_arch:
    - 64
    - 64
  train_freq: 1
env_kwargs:
  action_repeat: 4
  episode_seconds: 10.0
  hold_fraction: 0.5
  random_limits:
  - 1.5
  - 0.6
  - 0.6
  - 0.8
  residual_channels: commanded
  residual_scale: 0.2
  reward_weights:
    cross_coupling: 6.0
    tracking: 1.0
train:
  actor_delay: 50000
  checkpoint_freq: 20000
  eval_episodes: 2
  eval_freq: 25000
  eval_plants: 3
  n_envs: 4
  normalize_reward: true
  randomise:
    randomise_plant: 1.0
  timesteps: 150000
  torch_threads: 1
  vec_env: dummy
  zero_start: true
