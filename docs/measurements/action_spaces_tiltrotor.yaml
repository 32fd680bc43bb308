# The action-space experiment on Tiltrotor-v0 (benchmarks/action_spaces.py --config): every arm
# flies the same episodes, the per-phase attitude-hold task of docs/measurements/
# tiltrotor_hold_ppo/ at transition II (both thrust vectoring and the elevons act, Table 3):
# random roll/pitch/yaw steps, half the axes held, the agent deciding at 50 Hz
# (action_repeat 4, gamma 0.99), errors paid as log(1 + |e|/scale) with an alive bonus above
# their bound. actuator_about_trim applies to the actuator arm only (pseudo actions are
# moments about the trim's).
env_kwargs:
  phase: transition_2
  hold_fraction: 0.5
  action_repeat: 4
  actuator_about_trim: true
  reward_weights: {tracking: 0.0, cross_coupling: 0.0, tracking_distance: 1.0,
                   cross_coupling_distance: 1.0, termination: 0.0, alive: 10.0}
algo:
  gamma: 0.99
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
train:
  n_envs: 64
  eval_freq: 100000
  checkpoint_freq: 250000
