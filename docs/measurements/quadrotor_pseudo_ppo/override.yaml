# Quadrotor-v0 pseudo mode (wls inside, the profile's default): the shipped actuator agent's
# settings (quadrotor_actuator_ppo/override_trim_log.yaml) for the other action space, so the
# two differ only in what the agent commands: [T, M_x, M_y, M_z] about hover through the
# allocator, or the four thrusts about the trim. 3M agent steps, seed 0.
env_kwargs:
  hold_fraction: 0.5
  reward_weights: {tracking: 0.0, cross_coupling: 0.0, tracking_log: 1.0,
                   cross_coupling_log: 5.0, termination: 0.0, alive: 10.0}
algo:
  gamma: 0.99
  policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}
train:
  timesteps: 3000000
  n_envs: 64
  eval_freq: 250000
  checkpoint_freq: 1000000
