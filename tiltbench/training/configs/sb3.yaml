# Default Stable-Baselines3 settings for `tiltbench train`, per algorithm, then per environment
# and action mode (deeper keys override). Keys:
#   algo:       keyword arguments of the SB3 algorithm class (PPO, SAC, TD3); learning_rate and
#               clip_range also take "lin_<start>", a linear decay from <start> to 0
#   env_kwargs: keyword arguments of the environment (gym.make)
#   train:      n_envs, timesteps, eval_freq, eval_episodes, checkpoint_freq, normalize_reward,
#               eval_scenarios (final evaluation; default the seeds' scenarios of the env),
#               final_episodes (per scenario, default 2), vec_env (batched | dummy |
#               subproc), torch_threads, zero_start (residual mode: the agent starts at the
#               classical loop, its action layer zeroed; default true), actor_delay (SAC,
#               TD3: environment steps in which only the critics learn; default 0;
#               tiltbench/training/actor_delay.py)
# How these were chosen: SB3's PPO defaults with gamma 0.98 (a 0.25 s horizon at the 5 ms
# control rate), then a 4-point sweep (with the earlier 2 envs x 2048-step rollouts, minibatch
# 256) on PVTOL-v0 pseudo (svd), PPO, 150k steps, seed 1,
# tracking MSE on 3 random-step episodes: log_std_init -1 → 409 deg², gamma 0.99 → 339,
# learning_rate 1e-3 → 306, log_std_init 0 → 22.6 (PID + svd on the same episodes: 28.9).
# log_std_init 0 is kept. SAC and TD3 settings are SB3-style defaults except the quadrotor's
# residual SAC below.
#
# Training environments: the batched VecEnv (vec_env: batched, one process), n_envs envs. PPO
# steps 64 envs with 128-step rollouts (8192 samples, as n_steps 2048 x 4 envs) and minibatches
# of 1024 (8 per epoch): the many-envs / short-rollout / large-minibatch layout used for fast
# simulators; minibatch 256 halved the throughput (PVTOL actuator, 64 envs: 11.4k against
# 23.6k env-steps/s, measured). torch runs on one thread (torch_threads), leaving the second
# core to the environments. SAC/TD3 take one gradient step per 4 env steps (4 envs,
# train_freq 1).
defaults:
  train: {n_envs: 64, timesteps: 200000, eval_freq: 20000, eval_episodes: 2,
          checkpoint_freq: 20000, normalize_reward: true, vec_env: batched, torch_threads: 1}
  ppo:
    algo: {learning_rate: 0.0003, n_steps: 128, batch_size: 1024, n_epochs: 10, gamma: 0.98,
           gae_lambda: 0.95, clip_range: 0.2, ent_coef: 0.0,
           policy_kwargs: {net_arch: [64, 64], log_std_init: 0.0}}
  sac:
    train: {n_envs: 4}
    algo: {learning_rate: 0.0003, buffer_size: 300000, batch_size: 256, gamma: 0.98, tau: 0.01,
           learning_starts: 5000, train_freq: 1, gradient_steps: 1,
           policy_kwargs: {net_arch: [128, 128]}}
  td3:  # Gaussian exploration noise of std 0.1 (RL Zoo's TD3 default; SB3's TD3 has none)
    train: {n_envs: 4}
    algo: {learning_rate: 0.0003, buffer_size: 300000, batch_size: 256, gamma: 0.98,
           learning_starts: 5000, train_freq: 1, gradient_steps: 1, action_noise: 0.1,
           policy_kwargs: {net_arch: [128, 128]}}
envs:
  # PVTOL: with every axis commanded in the random steps the cross-coupling term is always 0
  # in training and the agents left 8 deg² on the held axis of the seed's experiments, so half
  # the channels are held (hold_fraction 0.5) and that term weighs 20 (PPO actuator mode,
  # 3M steps, measured on the seed 000 scenarios: weight 4 gave pitch-varying 2.8 / yaw-varying
  # 0.41 deg² of cross-coupling; weight 20 with 10 s episodes 19.5 / 0.56 (the held yaw drifts
  # over the seed's 20 s holds, longer than an episode); with 30 s episodes 0.52 / 1.62).
  # 6M steps: the README's shipped agents (tiltbench/data/policies/).
  # termination 4: the weight these were trained with (the default is now 13 for the PVTOL,
  # see envs/rewards.py termination_weight).
  tiltbench/PVTOL-v0:
    pseudo:
      env_kwargs: {allocator: svd, episode_seconds: 10.0, hold_fraction: 0.5,
                   reward_weights: {cross_coupling: 20.0, termination: 4.0}}
      train: {timesteps: 6000000}
    actuator:
      env_kwargs: {episode_seconds: 30.0, hold_fraction: 0.5,
                   reward_weights: {cross_coupling: 20.0, termination: 4.0}}
      train: {timesteps: 6000000}
    # residual: PID + svd fly, the agent adds up to 30 % of the pseudo-control scale (pseudo
    # space), deciding at 50 Hz (action_repeat 4; PID and svd still run at 200 Hz), on a plant
    # drawn per episode (train.randomise: one of 16 plants of the PlantProfile at spread 1),
    # random steps up to 34 / 40 deg (the held-out preset's large steps reach 30 deg) with
    # half the axes held, the held axes' error weighted 60. Measured, seed 0 (the shipped
    # pvtol-residual-ppo, docs/agents.md "Residual agents"): 0.76x the classical tracking with
    # 0.09 deg² on the held axes (final evaluation, model), 0.73x on three drawn plants (0.8x
    # first at 660k steps). With weight 20: 0.84x at 606k steps, 0.78x at 1.2M with the held
    # axis past its bound on the held-out preset. Earlier: scale 0.1 at 200 Hz, 1M steps:
    # 0.98x with the held axis rising to 0.84 deg². Small PPO steps (learning rate 3e-5, clip
    # 0.1, 5 epochs, log_std -1.5, no reward normalisation): at 1e-4 or 3e-4 the policy left
    # the classical loop and diverged.
    residual:
      env_kwargs: {allocator: svd, residual_scale: 0.3, action_repeat: 4, episode_seconds: 10.0,
                   hold_fraction: 0.5, random_limits: [0.6, 0.7],
                   reward_weights: {cross_coupling: 60.0, termination: 4.0}}
      train: {timesteps: 1200000, normalize_reward: false, eval_plants: 3,
              randomise: {randomise_plant: 1.0, plant_pool: 16}}
      ppo: {algo: {learning_rate: 0.00003, n_epochs: 5, clip_range: 0.1,
                   policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}}}
  # Quad-plane: the agent decides at 50 Hz (action_repeat 10; the allocator and INDI still run
  # at 500 Hz) with gamma 0.99 (a 2 s horizon). Earlier runs crashed in every evaluation: with
  # the quadratic tracking cost, drifting far costs more per period than any termination
  # weight or alive bonus (10 m off: 100 per period; PPO pseudo/wls with alive 30: episodes
  # fell from 118 to 65 agent steps in 100k steps). Now the tracking cost is paid as
  # log(1 + cost) (tracking_log, below 9 per period over the envelope) with an alive bonus of
  # 10 per period and no termination lump, so staying in the envelope always pays (docs/
  # agents.md). Actuator actions are about the trim (the range's middle is 65 % of hover speed
  # and -32 deg of elevation: 2M steps, final tracking MSE 296; about the trim, 5M: 17.7,
  # classical 11.7). Measured, seed 0, final evaluation, the held-out manoeuvre (position m² /
  # attitude deg², mean of x,y,z / phi,theta; docs/measurements/quadplane_agents/; INDI + sqp
  # in the benchmark: 0.048 / 3.70):
  #   actuator, profile random limits (20, 20, 30 deg), 5M steps, 482 s: 0.104 / 38.0
  #   actuator, random limits 30 deg on every angle (kept, shipped), 5M, 611 s: 0.143 / 24.2
  #   actuator, tracking_distance (log(1 + |e|/scale) per channel, alive 25), 5M: 1.57 / 66.3
  #   pseudo/wls, profile limits, 2M steps, 1149 s: 0.367 / 45.0
  #   pseudo/wls, 30 deg limits (kept, shipped), 2M, 1136 s: 0.256 / 13.3
  # The manoeuvre holds 20 deg of roll and pitch at once, the corner of the profile's random
  # steps; the wider steps cover it. log_std_init 0 drifted (tracking MSE 8.8e5 at 80k).
  tiltbench/QuadPlane-v0:
    pseudo:
      env_kwargs: {allocator: wls, episode_seconds: 10.0, action_repeat: 10,
                   random_limits: [2.0, 2.0, 2.0, 0.5236, 0.5236, 0.5236],
                   reward_weights: {tracking: 0.0, tracking_log: 1.0, termination: 0.0,
                                    alive: 10.0}}
      train: {timesteps: 2000000, eval_freq: 100000, checkpoint_freq: 250000}
      ppo: {algo: {gamma: 0.99, policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}}
    actuator:
      env_kwargs: {episode_seconds: 10.0, action_repeat: 10, actuator_about_trim: true,
                   random_limits: [2.0, 2.0, 2.0, 0.5236, 0.5236, 0.5236],
                   reward_weights: {tracking: 0.0, tracking_log: 1.0, termination: 0.0,
                                    alive: 10.0}}
      train: {timesteps: 5000000, eval_freq: 100000, checkpoint_freq: 250000}
      ppo: {algo: {gamma: 0.99, policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}}
  # Quadrotor residual: PID + the env's wls fly, the agent adds up to 20 % of the pseudo-control
  # scale at 50 Hz (action_repeat 4), random steps up to 1.5 m / 34 / 34 / 46 deg with half the
  # channels held and the held error weighing 6, a plant drawn per episode, every evaluation
  # also on three drawn plants. The shipped quadrotor-residual-ppo (PPO below, 800k steps) and
  # quadrotor-residual-sac (SAC below: the correction on the commanded channels only, the actor
  # held for the first 50k steps while the critics learn, gSDE with log std -1; 150k steps)
  # were trained with these (docs/agents.md "Residual agents"; the SAC over seeds 0-2:
  # docs/measurements/quadrotor_residual_sac_sweep/; its learning rate 3e-5 against 1e-5 and
  # 1e-4, seed 0: docs/measurements/quadrotor_residual_sac_lr_sweep/, only 3e-5 reaches 0.8x
  # the loop on the drawn plants within 150k steps). TD3 with the SAC recipe's env, length,
  # actor delay and learning rate (docs/measurements/quadrotor_residual_td3_sweep/, seeds 0-2)
  # leaves the loop once its actor learns and ends at 1.8-2.6x it: no TD3 entry here.
  tiltbench/Quadrotor-v0:
    residual:
      env_kwargs: {residual_scale: 0.2, action_repeat: 4, hold_fraction: 0.5, episode_seconds: 10.0,
                   random_limits: [1.5, 0.6, 0.6, 0.8],
                   reward_weights: {tracking: 1.0, cross_coupling: 6.0}}
      train: {eval_plants: 3, randomise: {randomise_plant: 1.0}}
      ppo:
        train: {timesteps: 800000, eval_freq: 50000, normalize_reward: false}
        algo: {learning_rate: 0.00003, n_epochs: 5, clip_range: 0.1,
               policy_kwargs: {net_arch: [64, 64], log_std_init: -1.5}}
      sac:
        env_kwargs: {residual_channels: commanded}
        train: {timesteps: 150000, eval_freq: 25000, actor_delay: 50000}
        algo: {learning_rate: 0.00003, use_sde: true, ent_coef: auto_0.01,
               policy_kwargs: {net_arch: [64, 64], log_std_init: -1.0}}
  tiltbench/Tiltrotor-v0:
    pseudo:
      env_kwargs: {allocator: nullspace}
    actuator:
      env_kwargs: {}
