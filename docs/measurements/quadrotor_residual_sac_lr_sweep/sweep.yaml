# The packaged quadrotor residual SAC (tiltbench/training/configs/sb3.yaml, the shipped
# quadrotor-residual-sac's recipe) at a third and at three times its learning rate of 3e-5,
# seed 0; the recipe itself with seed 0 is quadrotor_residual_sac_sweep's seed-0 cell.
name: quadrotor-residual-sac-learning-rate
grid:
  env_id: [tiltbench/Quadrotor-v0]
  action_mode: [residual]
  algo: [sac]
  seed: [0]
  hyperparameters:
    algo.learning_rate: [0.00001, 0.0001]
