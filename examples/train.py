"""Train a small SAC agent for a few thousand steps and compare it with the straight move.

A smoke-sized run (about a minute); `robotraj train` with its defaults is the real one.
Run: python examples/train.py [OUT_DIR]
"""

import sys
import tempfile

from robotraj_gym.rl import TrainConfig, evaluate_baseline, evaluate_model, train

out = sys.argv[1] if len(sys.argv) > 1 else tempfile.mkdtemp(prefix="robotraj-train-")
config = TrainConfig(
    env_id="RoboTraj/ViaPoint2R-v0",
    algo="sac",
    timesteps=1_000,
    eval_every=500,
    eval_episodes=10,
    out=out,
    physics=False,  # kinematic episodes: the quickest way to see the loop run
    progress_bar=False,
)
result = train(config)
print("model written to", result.model_path)

learned = evaluate_model(result.model_path, episodes=20)
straight = evaluate_baseline("straight", episodes=20, env_kwargs={"physics": False})
for ev in (learned, straight):  # the same 20 held-out seeds, with 95% Wilson intervals
    s = ev.success
    print(f"{ev.name:14s} success {s.mean:.0%} [{s.low:.0%}, {s.high:.0%}], mean duration {ev.duration.mean:.2f} s")
