# the same on 8 environments per gradient step (half the updates per env step), the actor held 25k steps
env_kwargs: {allocator: nullspace, scenario: transition, residual_scale: 0.15, residual_channels: commanded,
             action_repeat: 4, reward_weights: {tracking: 1.0, cross_coupling: 4.0, effort: 0.0}}
train: {timesteps: 200000, n_envs: 8, eval_freq: 25000, eval_episodes: 1, eval_plants: 3, normalize_reward: true,
        actor_delay: 25000}
algo: {learning_rate: 0.00003, use_sde: true, ent_coef: auto_0.01,
       policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}
