algo:
  batch_size: 256
  buffer_size: 300000
  gamma: 0.98
  gradient_steps: 1
  learning_rate: 0.0003
  learning_starts: 5000
  policy_kwargs:
    net_arch:
    - 128
    - 128
  tau: 0.01
  train_freq: 1
env_kwargs:
  allocator: svd
  episode_seconds: 10.0
  hold_fraction: 0.5
  residual_scale: 0.1
  reward_weights:
    cross_coupling: 20.0
    termination: 4.0
train:
  checkpoint_freq: 20000
  eval_episodes: 2
  eval_freq: 20000
  n_envs: 4
  normalize_reward: false
  randomise:
    randomise_plant: 1.0
  timesteps: 150000
  torch_threads: 1
  vec_env: dummy
