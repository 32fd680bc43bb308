env_kwargs: {allocator: wls, residual_scale: 0.2, action_repeat: 10, episode_seconds: 10.0,
             hold_fraction: 0.5, random_limits: [2.0, 2.0, 2.0, 0.5236, 0.5236, 0.5236],
             reward_weights: {tracking: 1.0, cross_coupling: 4.0, effort: 0.0}}
train: {timesteps: 600000, eval_freq: 100000, eval_episodes: 2, eval_plants: 2,
        normalize_reward: true}
algo: {learning_rate: 0.00003, n_epochs: 5, clip_range: 0.1, gamma: 0.99,
       policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}}
