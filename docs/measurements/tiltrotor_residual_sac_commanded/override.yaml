# the shipped quadrotor-residual-sac recipe (gated correction, actor held 50k steps, gSDE log std -1) on the tiltrotor transition
env_kwargs: {allocator: nullspace, scenario: transition, residual_scale: 0.15, residual_channels: commanded,
             action_repeat: 4, reward_weights: {tracking: 1.0, cross_coupling: 4.0, effort: 0.0}}
train: {timesteps: 150000, eval_freq: 25000, eval_episodes: 1, eval_plants: 3, normalize_reward: true,
        actor_delay: 50000}
algo: {learning_rate: 0.00003, use_sde: true, ent_coef: auto_0.01,
       policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}
