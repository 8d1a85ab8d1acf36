"""An arm loaded into one simulator's PyBullet client.

The robot models of :mod:`robotraj_gym.robots` know kinematics; this module
knows what the servo loop needs from the loaded body: PyBullet joint indices
(looked up by the model's joint names, so any robot that writes a URDF
works), effort and velocity limits, link names for contact reports, held
joints (Panda's fingers), and which link pairs may collide with each other.
"""

from __future__ import annotations

import os

import numpy as np
import pybullet

from ..chapter import EXAMPLE_7_1_ARM
from ..robots import ARMS, Planar2R, load_arm
from ..validation import positive_per_joint

__all__ = ["PLANAR_BASE_HEIGHT", "ROBOT_NAMES", "SimArm", "resolve_robot"]

#: Names :class:`~robotraj_gym.sim.Simulator` accepts for ``robot``.
ROBOT_NAMES = ("planar2r", *ARMS)

#: Height (m) of the planar 2R's base above the ground: its links turn in the
#: horizontal plane z = 0.1 m, clear of the floor.
PLANAR_BASE_HEIGHT = 0.1

# Joints held at a fixed position (Panda's fingers) get this position gain.
_HOLD_GAIN = 0.5


def resolve_robot(robot):
    """The robot model for a name (``"planar2r"``, ``"kuka_iiwa"``, ...) or a model object."""
    if isinstance(robot, str):
        if robot == "planar2r":
            return Planar2R(**EXAMPLE_7_1_ARM)
        if robot in ARMS:
            return load_arm(robot)
        raise ValueError(f"unknown robot {robot!r}; known robots: {', '.join(ROBOT_NAMES)} (or pass a robot object)")
    needed = ("urdf", "n_joints", "joint_names", "joint_limits", "velocity_limits", "effort_limits", "home")
    missing = [name for name in needed if not hasattr(robot, name)]
    if missing:
        raise TypeError(f"robot {robot!r} lacks {', '.join(missing)} (see robotraj_gym.robots for the interface)")
    return robot


def robot_label(model) -> str:
    """A short name for logs: the arm's name, or ``planar2r``."""
    return getattr(model, "name", None) or ("planar2r" if isinstance(model, Planar2R) else type(model).__name__.lower())


class SimArm:
    """The arm's body in a client, with what the servo loop and the log need.

    Attributes
    ----------
    body : int
        PyBullet body id.
    joints : list of int
        PyBullet indices of the controlled joints, in the model's order.
    effort, max_velocity : list of float
        Per joint: the URDF effort limit (sent as ``forces``) and velocity
        limit (installed as the motor's ``maxVelocity``).
    link_names : dict
        PyBullet link index -> name (``-1`` is the base).
    ee_link : int
        The end-effector (tool) link index.
    can_self_collide, can_touch_floor : bool
        Whether two of its links, or a link and the floor, can ever touch:
        if neither can and there is no obstacle, no contact query is needed.
    """

    def __init__(self, client, model, *, self_collision: bool, floor: int | None = None):
        self.client = client
        self.model = model
        self.base_position = (
            (0.0, 0.0, PLANAR_BASE_HEIGHT) if getattr(model, "task", "") == "planar" else (0.0, 0.0, 0.0)
        )
        flags = (
            pybullet.URDF_USE_SELF_COLLISION | pybullet.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT if self_collision else 0
        )
        self.body = client.loadURDF(os.fspath(model.urdf()), self.base_position, useFixedBase=True, flags=flags)
        infos = [client.getJointInfo(self.body, j) for j in range(client.getNumJoints(self.body))]
        self._infos = infos
        self.link_names = {-1: client.getBodyInfo(self.body)[0].decode(), **{i[0]: i[12].decode() for i in infos}}
        self.joints = self._joint_indices(infos)
        self.n_joints = len(self.joints)
        self.effort = self._efforts()
        self.max_velocity = [float(v) if v > 0 else 1e9 for v in np.asarray(model.velocity_limits, dtype=float)]
        self.joint_limits = np.array(model.joint_limits, dtype=float)
        self.held = dict(getattr(model, "fixed_joints", {}) or {})
        self.ee_link = self._ee_link()
        self.can_self_collide = False
        # A planar arm turns in a plane above the floor; other arms may reach it.
        self.can_touch_floor = getattr(model, "task", "") != "planar"
        self._zero_link_damping()
        self._ignore_floor_under_base(floor)
        self.go_to(np.asarray(model.home, dtype=float))
        self._hold_fixed_joints()
        if self_collision:
            self._filter_self_collision()
        self.lever_arms = self._lever_arms()

    # ---------------------------------------------------------------- setup
    def _lever_arms(self) -> np.ndarray:
        """Per controlled joint, a bound (m) on how far any point it moves lies from its axis, in every pose.

        Joint j moves its child link and everything beyond it. A point of
        link i lies within r_i (its frame origin to the farthest corner of
        its bounding box) of that origin, which lies within the joint
        offsets |o_l - o_parent(l)| summed down the chain from o_j, and o_j
        is on the axis. Offsets and r_i are rigid, so measuring them once
        at ``home`` bounds all poses. The contact monitor turns these into
        a bound on how fast the arm can approach an obstacle.
        """
        c, body = self.client, self.body
        links = sorted(i for i in self.link_names if i >= 0)
        parent = {i: self._infos[i][16] for i in links}
        origins = {-1: np.asarray(c.getBasePositionAndOrientation(body)[0])}
        for state, link in zip(c.getLinkStates(body, links), links, strict=False) if links else ():
            origins[link] = np.asarray(state[4])
        reach = {}
        for link, origin in origins.items():
            lo, hi = (np.asarray(v) for v in c.getAABB(body, link))
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            reach[link] = float(np.linalg.norm(corners - origin, axis=1).max())

        def depth_from(joint: int, link: int) -> float | None:
            """Offsets from joint's origin down to link's origin, or None when link does not hang below joint."""
            total = 0.0
            while link != joint:
                if link == -1:
                    return None
                total += float(np.linalg.norm(origins[link] - origins[parent[link]]))
                link = parent[link]
            return total

        arms = []
        for joint in self.joints:
            below = [(depth, link) for link in links if (depth := depth_from(joint, link)) is not None]
            arms.append(max(depth + reach[link] for depth, link in below))
        return np.array(arms)

    def _joint_indices(self, infos) -> list[int]:
        by_name = {info[1].decode(): info[0] for info in infos}
        missing = [name for name in self.model.joint_names if name not in by_name]
        if missing:
            raise ValueError(f"the URDF of {self.model!r} has no joint named {', '.join(missing)}")
        return [by_name[name] for name in self.model.joint_names]

    def _efforts(self) -> list[float]:
        # A zero effort would leave the motors unable to move the arm at all.
        return positive_per_joint(f"effort_limits of {self.model!r}", self.model.effort_limits, self.n_joints).tolist()

    def _ee_link(self) -> int:
        index = getattr(self.model, "ee_link_index", None)
        if index is not None:
            return int(index)
        name = getattr(self.model, "ee_link_name", None)
        for link, link_name in self.link_names.items():
            if link_name == name:
                return link
        return max(self.link_names)  # the last link of the chain

    def _zero_link_damping(self) -> None:
        """Make the arm the URDF's rigid-body model, the one inverse dynamics assumes.

        Bullet damps every link by default (0.04), and PyBullet applies the
        URDF's joint damping explicitly: the xArm6's 1 N m s/rad on a wrist
        of 1e-4 kg m^2 flips its velocity between -100 and +100 rad/s at the
        1 ms step as soon as the motors let go (computed-torque control).
        """
        for link in self.link_names:
            self.client.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0)
        for index in self.joints:
            self.client.changeDynamics(self.body, index, jointDamping=0.0)

    def _ignore_floor_under_base(self, floor: int | None) -> None:
        """No contacts between the floor and the base or the first moving link
        where they already touch at ``home`` (the xArm6's first link reaches a
        millimetre into the floor it is bolted to): they cannot move apart."""
        if floor is None:
            return
        self.client.setCollisionFilterPair(floor, self.body, -1, -1, 0)
        self.go_to(np.asarray(self.model.home, dtype=float))
        self.client.performCollisionDetection()
        for point in self.client.getContactPoints(self.body, floor):
            if self._movable_path_length(point[3], -1) <= 1:
                self.client.setCollisionFilterPair(floor, self.body, -1, point[3], 0)

    def _hold_fixed_joints(self) -> None:
        for index, position in self.held.items():
            force = float(self._infos[index][10]) or 100.0
            self.client.resetJointState(self.body, index, position, 0.0)
            self.client.setJointMotorControl2(
                self.body,
                index,
                pybullet.POSITION_CONTROL,
                targetPosition=position,
                force=force,
                positionGain=_HOLD_GAIN,
            )

    def _movable_path_length(self, a: int, b: int) -> int:
        """Number of movable joints between links ``a`` and ``b`` in the tree."""

        def ancestry(link):
            chain = [link]
            while chain[-1] != -1:
                chain.append(self._infos[chain[-1]][16])
            return chain

        up_a, up_b = ancestry(a), ancestry(b)
        common = next(link for link in up_a if link in up_b)
        between = up_a[: up_a.index(common)] + up_b[: up_b.index(common)]
        return sum(1 for link in between if self._infos[link][2] != pybullet.JOINT_FIXED)

    def _filter_self_collision(self) -> None:
        """Switch off link pairs that can never be a real self-collision.

        Two kinds: links at most one movable joint apart (rigidly attached or
        neighbours: URDF meshes overlap at every joint) and pairs already in
        contact at ``home`` (Panda's fingers, its hand and link 7), which
        would otherwise be reported, and pushed apart, at every tick. What is
        left decides :attr:`can_self_collide` (the planar 2R: nothing, its
        only two links are neighbours).
        """
        client, body = self.client, self.body
        links = [link for link in self.link_names if client.getCollisionShapeData(body, link)]
        pairs = {(a, b) for i, a in enumerate(links) for b in links[i + 1 :]}
        off = {(a, b) for a, b in pairs if self._movable_path_length(a, b) <= 1}
        for a, b in off:
            client.setCollisionFilterPair(body, body, a, b, 0)
        client.performCollisionDetection()
        for point in client.getContactPoints(body, body):
            pair = (min(point[3], point[4]), max(point[3], point[4]))
            client.setCollisionFilterPair(body, body, pair[0], pair[1], 0)
            off.add(pair)
        self.can_self_collide = bool(pairs - off)

    def install_velocity_limits(self) -> None:
        """Give every joint motor its URDF velocity limit as ``maxVelocity``.

        ``setJointMotorControlArray`` (used at every tick because it is one
        call for all joints) has no ``maxVelocity`` argument, but the clamp a
        ``setJointMotorControl2`` call installs on a motor stays until it is
        set again, so it is installed here once per run.
        """
        states = self.client.getJointStates(self.body, self.joints)
        for index, state, force, speed in zip(self.joints, states, self.effort, self.max_velocity, strict=True):
            self.client.setJointMotorControl2(
                self.body, index, pybullet.POSITION_CONTROL, targetPosition=state[0], force=force, maxVelocity=speed
            )

    # ---------------------------------------------------------------- state
    def go_to(self, q, qd=None) -> None:
        """Put the joints at ``q``, at rest (zero velocity, explicitly) or moving at ``qd``."""
        speeds = np.zeros(len(self.joints)) if qd is None else np.asarray(qd, dtype=float)
        for index, value, speed in zip(self.joints, np.asarray(q, dtype=float).tolist(), speeds.tolist(), strict=True):
            self.client.resetJointState(self.body, index, value, speed)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint positions and velocities."""
        states = self.client.getJointStates(self.body, self.joints)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def tool_position(self) -> np.ndarray:
        """World position of the tool link's frame origin."""
        return np.array(self.client.getLinkState(self.body, self.ee_link, computeForwardKinematics=1)[4])

    def tool_path(self, q: np.ndarray) -> np.ndarray:
        """World tool positions ``(N, 3)`` for configurations ``q`` ``(N, n)``, from the model's kinematics."""
        q = np.asarray(q, dtype=float).reshape(-1, self.n_joints)
        if getattr(self.model, "task", "") == "planar":
            xy = self.model.fk(q)[:, :2]
            return np.column_stack([xy, np.full(len(xy), self.base_position[2])])
        return np.asarray(self.model.fk(q))[:, :3, 3] + np.asarray(self.base_position)

    def all_dof_positions(self, q: list[float]) -> list[float]:
        """``q`` of the controlled joints, extended to every movable joint (held joints at their position)."""
        if not self.held:
            return q
        full = {index: value for index, value in zip(self.joints, q, strict=True)}
        full.update(self.held)
        return [full[info[0]] for info in self._infos if info[2] != pybullet.JOINT_FIXED]

    def dof_slots(self) -> list[int]:
        """Where the controlled joints sit in the vector of every movable joint."""
        movable = [info[0] for info in self._infos if info[2] != pybullet.JOINT_FIXED]
        return [movable.index(j) for j in self.joints]
