# A variant of override.yaml (the shipped transition agent) for the one thing that agent gets
# wrong: it holds the nose 1.6-3.3 deg below the profile's pitch, so the rotors never tilt to
# level flight. Near the reference log1p(tracking) is flat (a 2 deg error of the 10 deg error
# scale costs 0.04 per period); tracking_distance, log(1 + |e / scale|) per channel, costs
# 0.18 there and stays bounded below ~2.3 a channel over the envelope, under the alive bonus
# of 20. The learning rate decays linearly to 0 (RL Zoo's lin_), which settled the PVTOL
# pseudo agent's late curve. Everything else as override.yaml.
env_kwargs:
  scenario: transition
  action_repeat: 4
  reward_weights: {tracking: 0.0, cross_coupling: 0.0, tracking_distance: 1.0,
                   cross_coupling_distance: 1.0, termination: 0.0, alive: 20.0}
algo:
  gamma: 0.99
  learning_rate: lin_3e-4
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
train:
  timesteps: 3000000
  n_envs: 64
  eval_freq: 250000
  checkpoint_freq: 500000
