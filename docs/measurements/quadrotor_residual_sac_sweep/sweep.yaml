# The shipped quadrotor-residual-sac recipe over three seeds: how much the time until the
# agent first tracks at 0.8x the classical loop on three drawn plants depends on the seed.
name: quadrotor-residual-sac-seeds
grid:
  env_id: [tiltbench/Quadrotor-v0]
  action_mode: [residual]
  algo: [sac]
  seed: [0, 1, 2]
config:
  env_kwargs: {residual_scale: 0.2, residual_channels: commanded, action_repeat: 4,
               hold_fraction: 0.5, episode_seconds: 10.0, random_limits: [1.5, 0.6, 0.6, 0.8],
               reward_weights: {tracking: 1.0, cross_coupling: 6.0}}
  train: {timesteps: 150000, eval_freq: 25000, eval_plants: 3, normalize_reward: true,
          actor_delay: 50000, n_envs: 4, randomise: {randomise_plant: 1.0}}
  algo: {learning_rate: 0.00003, use_sde: true, ent_coef: auto_0.01,
         policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}
