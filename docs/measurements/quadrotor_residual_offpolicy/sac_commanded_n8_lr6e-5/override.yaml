# the shipped quadrotor-residual-sac config with 8 environments per gradient step (half the updates per env step) and twice the learning rate
env_kwargs: {residual_scale: 0.2, residual_channels: commanded, action_repeat: 4, hold_fraction: 0.5,
             episode_seconds: 10.0, random_limits: [1.5, 0.6, 0.6, 0.8],
             reward_weights: {tracking: 1.0, cross_coupling: 6.0}}
train: {timesteps: 200000, n_envs: 8, eval_freq: 25000, eval_plants: 3, normalize_reward: true, actor_delay: 50000}
algo: {learning_rate: 0.00006, use_sde: true, ent_coef: auto_0.01,
       policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}
