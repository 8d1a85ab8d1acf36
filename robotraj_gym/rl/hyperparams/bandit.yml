# The reward-model bandit (robotraj_gym/rl/bandit.py), in the RL Baselines3 Zoo's layout so that
# `robotraj train --algo bandit` reads it like the others (the Zoo itself has no such algorithm).
# n_timesteps counts training episodes, each judging all of its candidate plans without physics;
# n_envs is the number of worker processes that label them.
RoboTraj/ViaPoint2R-v0:
  n_timesteps: 1000
  n_envs: 2
  policy: RewardModel
  net_arch: [256, 256]
  learning_rate: !!float 1e-3
  batch_size: 1024
  epochs: 20
  weight_decay: 0.0
