# the shipped pvtol-actuator-ppo config with CAPS and an action-rate cost
env_kwargs: {reward_weights: {cross_coupling: 20.0, termination: 4.0, action_rate: 1.0}}
train: {caps: {temporal: 1.0, spatial: 0.5}, eval_freq: 250000}
