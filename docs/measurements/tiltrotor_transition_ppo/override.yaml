# The whole seed 002 transition as the training episode (Tiltrotor-v0, scenario "transition",
# pseudo mode, nullspace inside): the agent decides at 50 Hz (action_repeat 4) with a 2 s
# horizon (gamma 0.99); each episode is 50 s (2500 agent steps, 10000 control periods).
env_kwargs:
  scenario: transition
  action_repeat: 4
# log_std_init -1: the default std of 1 (30 N m of roll per unit) ends most 50 s episodes early
algo:
  gamma: 0.99
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
train:
  timesteps: 800000
  n_envs: 64
  eval_freq: 200000
  checkpoint_freq: 200000
