"""Plan Example 7.1 with LSPB and a via-point move with Craig's LSPB, then sample them for a servo.

Run: python examples/plan.py
"""

import numpy as np

from robotraj_gym.planning import cubic, lspb, lspb_via

# Example 7.1: two joints, 10 -> 90 deg and 25 -> 60 deg in 1.5 s at 200 deg/s^2.
move = lspb([10, 25], [90, 60], tf=1.5, acc=200)
print("Example 7.1: blend times tb =", np.round(move.tb, 4), "s; cruise speeds =", np.round(move.v_max, 2), "deg/s")
print("  halfway (t = 0.75 s) the joints are at", move.position(0.75), "deg")

# The same move as one cubic: no cruise phase, and a higher peak speed than LSPB's.
smooth = cubic([10, 25], [90, 60], tf=1.5)
peak = np.abs(smooth.sample(0.005).qd).max(axis=0)
print("  a cubic in the same time peaks at", np.round(peak, 2), "deg/s")

# Through via points (one joint, degrees): Craig's LSPB passes near, not through, the interior points.
via = lspb_via([[10], [35], [25], [10]], durations=[2, 1, 3], acc=50)
print(
    "LSPB through 35 and 25 deg: blends",
    np.round(via.tb[:, 0], 3),
    "s; misses a via point by",
    round(float(np.max(via.via_error)), 3),
    "deg",
)

# Servo setpoints every 5 ms, what the simulated motors follow.
s = via.sample(0.005)
print(f"  {len(s.t)} setpoints over {via.duration:.2f} s; peak speed {np.abs(s.qd).max():.1f} deg/s")
