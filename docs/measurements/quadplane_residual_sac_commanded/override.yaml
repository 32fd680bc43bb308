env_kwargs: {allocator: wls, residual_scale: 0.2, residual_channels: commanded, action_repeat: 10,
             episode_seconds: 10.0, hold_fraction: 0.5,
             random_limits: [2.0, 2.0, 2.0, 0.5236, 0.5236, 0.5236],
             reward_weights: {tracking: 1.0, cross_coupling: 6.0, effort: 0.0}}
train: {timesteps: 150000, eval_freq: 25000, eval_plants: 3, normalize_reward: true, actor_delay: 50000}
algo: {learning_rate: 0.00003, use_sde: true, ent_coef: auto_0.01,
       policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}
