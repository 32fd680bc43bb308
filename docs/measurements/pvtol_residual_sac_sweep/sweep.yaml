# The quadrotor's residual SAC recipe (the shipped quadrotor-residual-sac: the correction on the
# commanded channels only, the actor held for the first 50k steps while the critics learn,
# gSDE with log std -1, learning rate 3e-5, reward normalised) on the PVTOL's residual env
# (the packaged pvtol residual env_kwargs and plant randomisation), seeds 0-1.
name: pvtol-residual-sac-seeds
grid:
  env_id: [tiltbench/PVTOL-v0]
  action_mode: [residual]
  algo: [sac]
  seed: [0, 1]
config:
  env_kwargs: {allocator: svd, residual_scale: 0.3, residual_channels: commanded,
               action_repeat: 4, episode_seconds: 10.0, hold_fraction: 0.5,
               random_limits: [0.6, 0.7],
               reward_weights: {cross_coupling: 20.0, termination: 4.0}}
  train: {timesteps: 150000, eval_freq: 25000, eval_plants: 3, normalize_reward: true,
          actor_delay: 50000, n_envs: 4, randomise: {randomise_plant: 1.0, plant_pool: 16}}
  algo: {learning_rate: 0.00003, use_sde: true, ent_coef: auto_0.01,
         policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}
