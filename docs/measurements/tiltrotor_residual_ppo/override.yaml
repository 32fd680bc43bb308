env_kwargs: {allocator: nullspace, scenario: transition, residual_scale: 0.15, action_repeat: 4,
             reward_weights: {tracking: 1.0, cross_coupling: 4.0, effort: 0.0}}
train: {timesteps: 1000000, eval_freq: 100000, eval_episodes: 1, eval_plants: 2,
        normalize_reward: true}
algo: {learning_rate: 0.00003, n_epochs: 5, clip_range: 0.1, gamma: 0.98,
       policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}}
