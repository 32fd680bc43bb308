# Quadrotor-v0 actuator mode, second run. The first (override.yaml: the PVTOL agent's
# settings, 3M steps) left the envelope in every evaluation episode (tracking MSE 392-1688,
# return -8.3e5 at the end): commands about the range's middle and a quadratic cost that pays
# more for drifting than for crashing. This run takes the quad-plane actuator agent's
# remedies (tiltbench/training/configs/sb3.yaml): actions about the hover trim, the costs as
# log(1 + cost) with an alive bonus of 10 per period and no termination lump, gamma 0.99,
# log_std_init -1; the PVTOL's held channels (hold_fraction 0.5) with the held channels' log
# cost weighted 5. 3M agent steps, seed 0. On the env that still ended episodes 10 m away in
# x or y it left the envelope in every evaluation too (override_trim_log_10m_envelope_
# evaluations.json); on the env without that bound it is the shipped quadrotor-actuator-ppo.
env_kwargs:
  actuator_about_trim: true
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
