env_kwargs: {allocator: svd, residual_scale: 0.3, residual_channels: commanded, action_repeat: 4,
             episode_seconds: 10.0, hold_fraction: 0.5, random_limits: [0.6, 0.7],
             reward_weights: {cross_coupling: 20.0, termination: 4.0}}
train: {timesteps: 150000, eval_freq: 25000, eval_plants: 3, normalize_reward: true, actor_delay: 50000}
algo: {learning_rate: 0.00003, use_sde: true, ent_coef: auto_0.01,
       policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}
