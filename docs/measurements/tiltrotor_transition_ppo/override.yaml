# The whole seed 002 transition as the training episode (Tiltrotor-v0, scenario "transition",
# pseudo mode, nullspace inside): the agent decides at 50 Hz (action_repeat 4) with a 2 s
# horizon (gamma 0.99); each episode is 50 s (2500 agent steps, 10000 control periods).
# The reward: the tracking and cross-coupling costs on a log scale (log1p) with an alive bonus
# of 20 per period above their largest sum inside the envelope, and no termination lump. With
# the quadratic costs and the default termination weight (6 per period left), an agent that
# diverges pays less by crashing sooner: episodes fell from 277 to 151 agent steps over the
# first 100k steps of that run.
env_kwargs:
  scenario: transition
  action_repeat: 4
  reward_weights: {tracking: 0.0, cross_coupling: 0.0, tracking_log: 1.0,
                   cross_coupling_log: 1.0, termination: 0.0, alive: 20.0}
# 3M agent steps: with 800k on the calibrated tiltrotor the curve was still falling (final
# pitch 15 deg², yaw 233 deg² held at 0); with 3M, 5.6 and 9 deg² (metrics.json of the shipped agent).
# log_std_init -1: the default std of 1 (30 N m of roll per unit) ends most 50 s episodes early
algo:
  gamma: 0.99
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
train:
  timesteps: 3000000
  n_envs: 64
  eval_freq: 250000
  checkpoint_freq: 500000
