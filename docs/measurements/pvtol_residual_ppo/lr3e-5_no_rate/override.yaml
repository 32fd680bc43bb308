env_kwargs: {reward_weights: {cross_coupling: 20.0, termination: 4.0, action_rate: 0.0}}
algo: {learning_rate: 0.00003, clip_range: 0.1, ent_coef: 0.0}
train: {normalize_reward: false}
