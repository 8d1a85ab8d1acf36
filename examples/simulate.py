"""Execute a planned move on the simulated planar 2R arm (PyBullet, headless) and read the log.

Run: python examples/simulate.py   (add --gui for PyBullet's window)
"""

import sys

import numpy as np

from robotraj_gym.planning import lspb
from robotraj_gym.sim import Simulator

sim = Simulator("planar2r", "gui" if "--gui" in sys.argv else "direct")  # or "kuka_iiwa", "panda", "xarm6"
try:
    move = lspb([0, 0], [1.5, -1.0], tf=2.0, acc=4.0)  # radians
    free = sim.execute(move)
    print(f"free space: tracking error (rms) per joint {np.round(free.rms_error, 5)} rad, collided: {free.collided}")

    sim.reset()
    sim.add_sphere((1.0, 1.0, 0.1), 0.15)  # a ball in the way of link 2
    blocked = sim.execute(move)
    print(f"with a ball: collided {blocked.collided}, first contact at {blocked.first_contact_time:.2f} s")
finally:
    sim.close()
