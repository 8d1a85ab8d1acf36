# SAC for the RoboTraj envs, in the RL Baselines3 Zoo format (one entry per env id), read by
# `robotraj train` and by `python -m rl_zoo3.train --conf-file` alike.
# One action is a whole trajectory, so an episode is a one-step contextual bandit: gamma = 0.
# SAC is robotraj train's default algorithm: on ViaPoint2R-v0 it reached 90% held-out success in
# 20k steps where tuned PPO reached 88% in 100k (README, "Training agents").
RoboTraj/ViaPoint2R-v0: &sac
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.0
  train_freq: 1
  policy_kwargs: "dict(net_arch=[128, 128])"
RoboTraj/SequentialVia2R-v0: *sac
RoboTraj/ViaPointArm-v0: *sac
RoboTraj/LSPBTuning-v0: *sac
