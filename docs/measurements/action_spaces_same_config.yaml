env_kwargs: {episode_seconds: 10.0, hold_fraction: 0.5, reward_weights: {cross_coupling: 20.0}}
train: {eval_freq: 40000}
