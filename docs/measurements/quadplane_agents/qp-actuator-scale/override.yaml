env_kwargs:
  error_scale: [0.5, 0.5, 0.5, 0.08727, 0.08727, 0.08727]
  reward_weights: {tracking: 0.0, tracking_log: 1.0, termination: 0.0, alive: 15.0}
algo:
  learning_rate: lin_3e-4
