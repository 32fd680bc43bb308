# the shipped quadplane-actuator-ppo config (tiltbench/training/configs/sb3.yaml) with CAPS, evaluated every 125k steps
train: {caps: {temporal: 1.0, spatial: 0.5}, eval_freq: 125000, timesteps: 3000000}
