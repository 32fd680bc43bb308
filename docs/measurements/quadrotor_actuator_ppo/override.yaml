# Quadrotor-v0, actuator mode (the four rotor speeds), PPO: the PVTOL actuator agent's
# lessons (tiltbench/training/configs/sb3.yaml) and nothing tuned for this vehicle: half the
# channels held in the random steps (hold_fraction 0.5, else the cross-coupling cost is never
# paid in training) and that cost weighted 20; the profile's 10 s episodes and default
# termination weight; 3M agent steps. One run, seed 0.
env_kwargs:
  hold_fraction: 0.5
  reward_weights: {cross_coupling: 20.0}
train:
  timesteps: 3000000
  n_envs: 64
  eval_freq: 250000
  checkpoint_freq: 1000000
