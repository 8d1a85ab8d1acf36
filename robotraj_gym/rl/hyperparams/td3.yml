# TD3 for the RoboTraj envs, in the RL Baselines3 Zoo format (one entry per env id), read by
# `robotraj train` and by `python -m rl_zoo3.train --conf-file` alike. Episodes are one step: gamma = 0.
RoboTraj/ViaPoint2R-v0: &td3
  n_timesteps: 60000
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 100000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.0
  policy_kwargs: "dict(net_arch=[128, 128])"
RoboTraj/SequentialVia2R-v0: *td3
RoboTraj/ViaPointArm-v0: *td3
RoboTraj/LSPBTuning-v0: *td3
