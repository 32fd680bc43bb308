algo:
  batch_size: 1024
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.99
  learning_rate: 0.0003
  n_epochs: 10
  n_steps: 128
  policy_kwargs:
    log_std_init: -1.0
    net_arch:
    - 64
    - 64
env_kwargs:
  action_repeat: 4
  actuator_about_trim: true
  hold_fraction: 0.5
  phase: vtol
  reward_weights:
    alive: 10.0
    cross_coupling: 0.0
    cross_coupling_distance: 1.0
    termination: 0.0
    tracking: 0.0
    tracking_distance: 1.0
train:
  checkpoint_freq: 250000
  eval_episodes: 2
  eval_freq: 100000
  n_envs: 64
  normalize_reward: true
  timesteps: 1000000
  torch_threads: 1
  vec_env: batched
