# Tiltrotor-v0 attitude hold at one flight phase (phase: set with the env option), actuator
# mode: random roll/pitch/yaw steps of 10 s with half the axes held (their error is the
# cross-coupling term), the agent deciding at 50 Hz (action_repeat 4, gamma 0.99), actions
# about the phase's trim, the errors paid as log(1 + norm) with an alive bonus above their
# bound (envs/rewards.py; the quad-plane's recipe, docs/agents.md).
env_kwargs:
  phase: transition_3
  hold_fraction: 0.5
  action_repeat: 4
  actuator_about_trim: true
  reward_weights: {tracking: 0.0, cross_coupling: 0.0, tracking_distance: 1.0,
                   cross_coupling_distance: 1.0, termination: 0.0, alive: 10.0}
algo:
  gamma: 0.99
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
train:
  timesteps: 4000000
  n_envs: 64
  eval_freq: 100000
  checkpoint_freq: 250000
