# PPO for the RoboTraj envs, in the RL Baselines3 Zoo format (one entry per env id), read by
# `robotraj train` and by `python -m rl_zoo3.train --conf-file` alike. Episodes are one step:
# gamma = 0 and gae_lambda = 1; "lin_X" is a learning rate falling linearly from X to 0 over the run.
# Tuned on ViaPoint2R-v0 (rollouts of 512, a 128x128 net): 88% held-out success after 100k steps.
RoboTraj/ViaPoint2R-v0: &ppo
  n_timesteps: 100000
  policy: MlpPolicy
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  learning_rate: lin_5e-4
  gamma: 0.0
  gae_lambda: 1.0
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-1.0)"
RoboTraj/SequentialVia2R-v0: *ppo
RoboTraj/ViaPointArm-v0: *ppo
RoboTraj/LSPBTuning-v0: *ppo
