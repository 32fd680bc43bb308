# TD3 beside the shipped quadrotor-residual-sac recipe (quadrotor_residual_sac_sweep), seeds
# 0-2: the same env, training length, evaluations, actor delay and learning rate; TD3's
# deterministic actor explores with Gaussian action noise of std 0.1 (the packaged td3
# default) instead of gSDE and an entropy bonus.
name: quadrotor-residual-td3-seeds
grid:
  env_id: [tiltbench/Quadrotor-v0]
  action_mode: [residual]
  algo: [td3]
  seed: [0, 1, 2]
config:
  env_kwargs: {residual_scale: 0.2, residual_channels: commanded, action_repeat: 4,
               hold_fraction: 0.5, episode_seconds: 10.0, random_limits: [1.5, 0.6, 0.6, 0.8],
               reward_weights: {tracking: 1.0, cross_coupling: 6.0}}
  train: {timesteps: 150000, eval_freq: 25000, eval_plants: 3, normalize_reward: true,
          actor_delay: 50000, n_envs: 4, randomise: {randomise_plant: 1.0}}
  algo: {learning_rate: 0.00003, action_noise: 0.1, policy_kwargs: {net_arch: [64, 64]}}
