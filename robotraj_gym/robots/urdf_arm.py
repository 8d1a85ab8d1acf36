"""Arms described by URDF files from ``pybullet_data``, with PyBullet kinematics.

Each :class:`UrdfArm` owns one PyBullet ``DIRECT`` client (never the
implicit default client), so any number of arms can live in one process and
none of them disturbs a simulator's client. Kinematics is PyBullet's:
forward kinematics from ``getLinkState(..., computeForwardKinematics=1)``,
Jacobians from ``calculateJacobian``, inverse kinematics from
``calculateInverseKinematics`` refined by damped least squares on those two.

PyBullet reports link poses in single precision (about 6e-8 m at 1 m), which
is far below the IK tolerances used here (1e-6 m, 1e-5 rad).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pybullet
import pybullet_data
from numpy.typing import ArrayLike, NDArray
from pybullet_utils.bullet_client import BulletClient
from scipy.spatial.transform import Rotation

from ..validation import rigid_transform, stack_of
from ._bullet import connect_quietly
from ._protocol import IKStep
from .errors import LIMIT_TOL, IKError, WorkspaceError, warn_outside_limits

__all__ = ["ARMS", "ORIENTATION_TOL", "POSITION_TOL", "ArmSpec", "UrdfArm", "load_arm", "pose"]

#: IK succeeds when the position error is below this (m) ...
POSITION_TOL = 1e-6
#: ... and the orientation error (rotation angle) below this (rad).
ORIENTATION_TOL = 1e-5

# Damped least squares: starting, smallest and largest damping (lambda),
# the largest joint step per iteration (rad), and iteration budgets for a
# cold solve and a servo tick.
_DLS_DAMPING = 1e-2
_DLS_MIN_DAMPING = 1e-6
_DLS_MAX_DAMPING = 10.0
_DLS_MAX_STEP = 0.2
_DLS_ITERATIONS = 100
_TRACK_ITERATIONS = 20
# A target this far (relative) beyond the reach bound still counts as inside.
_REACH_RTOL = 1e-6
# Global IK: quasi-random starts inside the joint limits, after the local
# ones (the seed and PyBullet's solution from it) fail; a fixed generator
# keeps every solve reproducible.
_GLOBAL_STARTS = 12
_GLOBAL_SEED = 20240607
# Iterations of the limit-free solve that tells "out of reach" from "a joint
# at its limit" (it starts at the best effort, already close).
_DIAGNOSE_ITERATIONS = 40


@dataclass(frozen=True)
class ArmSpec:
    """Where an arm's URDF is and how it is used here."""

    urdf: str  # relative to pybullet_data
    ee_link: str  # the link whose frame is the end effector
    home: tuple[float, ...]  # a comfortable, non-singular configuration (rad)
    fixed: dict[str, float] = field(default_factory=dict)  # movable joints held still: name -> position


#: The arms shipped with pybullet_data that :func:`load_arm` knows.
ARMS = {
    "kuka_iiwa": ArmSpec("kuka_iiwa/model.urdf", "lbr_iiwa_link_7", (0.0, 0.5, 0.0, -1.2, 0.0, 1.0, 0.0)),
    "panda": ArmSpec(
        "franka_panda/panda.urdf",
        "panda_grasptarget",
        (0.0, -0.4, 0.0, -2.2, 0.0, 1.9, 0.785),
        {"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
    ),
    "xarm6": ArmSpec("xarm/xarm6_robot.urdf", "link6", (0.0, -0.4, -0.6, 0.0, 1.0, 0.0)),
}


def load_arm(name: str) -> UrdfArm:
    """The arm ``name`` ("kuka_iiwa", "panda" or "xarm6") in its own PyBullet client."""
    if name not in ARMS:
        raise ValueError(f"unknown arm {name!r}; known arms: {', '.join(ARMS)}")
    return UrdfArm(name, ARMS[name])


def _rotation_error(target: Rotation, current: Rotation) -> NDArray[np.float64]:
    """World-frame rotation vector that turns ``current`` into ``target``."""
    rotvec: NDArray[np.float64] = (target * current.inv()).as_rotvec()
    return rotvec


class UrdfArm:
    """A fixed-base serial arm loaded from a URDF, kinematics by PyBullet.

    Attributes
    ----------
    name, urdf_path
        Arm name and absolute path of its URDF (what a simulator loads).
    joint_names, joint_indices
        The controlled joints, in order, and their PyBullet joint indices.
    joint_limits : (n, 2)
        Position limits (rad) read from the URDF with ``getJointInfo``.
    velocity_limits, effort_limits : (n,)
        Velocity (rad/s) and effort (N m) limits from the URDF.
    ee_link_name, ee_link_index
        The end-effector link.
    fixed_joints : dict
        PyBullet index -> position of movable joints held still (Panda's
        fingers), which a simulator should hold too.
    home : (n,)
        A non-singular configuration used as the default IK seed.

    A pose is a 4 x 4 homogeneous transform of the end-effector link frame
    in the world (the base sits at the origin). ``task = "spatial"``.
    """

    task = "spatial"

    # Set by _read_joints from the URDF (PyBullet hands them over untyped).
    joint_names: tuple[str, ...]
    joint_indices: tuple[int, ...]
    n_joints: int
    joint_limits: NDArray[np.float64]
    effort_limits: NDArray[np.float64]
    velocity_limits: NDArray[np.float64]
    ee_link_name: str
    ee_link_index: int
    fixed_joints: dict[int, float]
    _dof_indices: list[int]
    _arm_slots: NDArray[np.intp]
    _dof_template: NDArray[np.float64]
    _parents: dict[int, int]

    def __init__(self, name: str, spec: ArmSpec) -> None:
        self.name = name
        self.spec = spec
        self.urdf_path = Path(pybullet_data.getDataPath()) / spec.urdf
        self._client: BulletClient | None = connect_quietly(pybullet.DIRECT)
        self._body: int = self._bullet.loadURDF(os.fspath(self.urdf_path), useFixedBase=True)
        self._cache_key: bytes | None = None  # the q the client's joints are set to
        self._read_joints(spec)
        self.home: NDArray[np.float64] = np.clip(np.array(spec.home, dtype=float), *self.joint_limits.T)
        self.home.setflags(write=False)
        self._center, self.reach = self._workspace_sphere()

    @property
    def _bullet(self) -> BulletClient:
        """This arm's PyBullet client, while it is open."""
        if self._client is None:
            raise RuntimeError(f"{self.name}: the arm is closed (its PyBullet client is disconnected)")
        return self._client

    def _read_joints(self, spec: ArmSpec) -> None:
        c, body = self._bullet, self._body
        infos = [c.getJointInfo(body, j) for j in range(c.getNumJoints(body))]
        links = {info[12].decode(): info[0] for info in infos}
        if spec.ee_link not in links:
            raise ValueError(f"{self.urdf_path} has no link {spec.ee_link!r}")
        self.ee_link_name, self.ee_link_index = spec.ee_link, links[spec.ee_link]
        movable = [info for info in infos if info[2] != pybullet.JOINT_FIXED]
        arm = [info for info in movable if info[1].decode() not in spec.fixed]
        self.joint_names = tuple(info[1].decode() for info in arm)
        self.joint_indices = tuple(info[0] for info in arm)
        self.n_joints = len(arm)
        self.joint_limits = np.array([(info[8], info[9]) for info in arm], dtype=float)
        self.effort_limits = np.array([info[10] for info in arm], dtype=float)
        self.velocity_limits = np.array([info[11] for info in arm], dtype=float)
        for arr in (self.joint_limits, self.effort_limits, self.velocity_limits):
            arr.setflags(write=False)
        held = [info for info in movable if info[1].decode() in spec.fixed]
        self.fixed_joints = {info[0]: float(spec.fixed[info[1].decode()]) for info in held}
        # PyBullet's Jacobian and IK work on all movable joints (in index
        # order); these map the arm's joints into that vector.
        self._dof_indices = [info[0] for info in movable]
        self._arm_slots = np.array([self._dof_indices.index(j) for j in self.joint_indices])
        self._dof_template = np.array([self.fixed_joints.get(j, 0.0) for j in self._dof_indices])
        self._parents = {info[0]: info[16] for info in infos}
        for index, value in self.fixed_joints.items():
            c.resetJointState(body, index, value, 0.0)

    def __repr__(self) -> str:
        return f"UrdfArm({self.name!r}, n_joints={self.n_joints}, ee={self.ee_link_name!r})"

    def __reduce__(self) -> tuple[type[UrdfArm], tuple[str, ArmSpec]]:
        # A copy (deepcopy, pickle, cloudpickle) is the same arm in a PyBullet client of its own:
        # copying the client's handle would share the physics server, and the copy's
        # disconnect would close the original's.
        return (UrdfArm, (self.name, self.spec))

    # -------------------------------------------------------------- client
    def close(self) -> None:
        """Disconnect this arm's PyBullet client (idempotent)."""
        client = getattr(self, "_client", None)
        if client is not None:
            try:
                client.disconnect()
            except pybullet.error:
                pass
            self._client = None

    def __enter__(self) -> UrdfArm:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def urdf(self, path: str | os.PathLike[str] | None = None) -> Path:
        """The URDF file of this arm (shipped with pybullet_data; ``path`` must be None)."""
        if path is not None:
            raise ValueError(
                f"{self.name} uses the URDF shipped with pybullet_data ({self.urdf_path}); it is not rewritten"
            )
        return self.urdf_path

    # ----------------------------------------------------------- low level
    def _check_q(self, q: ArrayLike) -> NDArray[np.float64]:
        return stack_of("q", q, self.n_joints, hint=f"one value per joint of {self.name}")

    def _set(self, q: NDArray[np.float64]) -> None:
        key = q.tobytes()
        if key == self._cache_key:
            return
        reset = self._bullet.resetJointState
        for index, value in zip(self.joint_indices, q.tolist(), strict=True):
            reset(self._body, index, value, 0.0)
        self._cache_key = key

    def _link_state(self, q: NDArray[np.float64], link: int) -> tuple[Any, ...]:
        self._set(q)
        state: tuple[Any, ...] = self._bullet.getLinkState(self._body, link, computeForwardKinematics=1)
        return state

    def _frame(self, q: NDArray[np.float64], link: int) -> tuple[NDArray[np.float64], Rotation]:
        state = self._link_state(q, link)
        return np.array(state[4]), Rotation.from_quat(state[5])

    def _jacobian(self, q: NDArray[np.float64], link: int) -> NDArray[np.float64]:
        self._set(q)
        dofs = self._dof_template.copy()
        dofs[self._arm_slots] = q
        zeros = [0.0] * dofs.size
        # localPosition [0, 0, 0] is the origin of the link's URDF frame (what
        # fk reports): checked against finite differences in the tests.
        linear, angular = self._bullet.calculateJacobian(self._body, link, [0.0, 0.0, 0.0], dofs.tolist(), zeros, zeros)
        return np.vstack([np.asarray(linear, dtype=float), np.asarray(angular, dtype=float)])[:, self._arm_slots]

    def _link(self, link: str | int | None) -> int:
        if link is None:
            return self.ee_link_index
        if isinstance(link, str):
            c = self._bullet
            for j in range(c.getNumJoints(self._body)):
                if c.getJointInfo(self._body, j)[12].decode() == link:
                    return j
            raise ValueError(f"{self.name} has no link {link!r}")
        return int(link)

    # ----------------------------------------------------------- kinematics
    def fk(self, q: ArrayLike, link: str | int | None = None) -> NDArray[np.float64]:
        """4 x 4 world pose of the end effector (or of ``link``, a name or index).

        ``q`` of shape (n,) gives (4, 4); (..., n) gives (..., 4, 4).
        """
        qs = self._check_q(q)
        self._warn_outside_limits(qs)
        index = self._link(link)
        flat = qs.reshape(-1, self.n_joints)
        out = np.empty((flat.shape[0], 4, 4))
        for k, qk in enumerate(flat):
            pos, rot = self._frame(qk, index)
            out[k] = _homogeneous(pos, rot)
        return out.reshape((*qs.shape[:-1], 4, 4))

    def _warn_outside_limits(self, qs: NDArray[np.float64]) -> None:
        names = [f"joint {j + 1} ({name})" for j, name in enumerate(self.joint_names)]
        warn_outside_limits(self.name, qs, self.joint_limits, names)

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Geometric Jacobian (6 x n): rows vx, vy, vz, wx, wy, wz of the
        end-effector frame origin in world coordinates."""
        qs = self._check_q(q)
        if qs.ndim != 1:
            stacked = np.stack([self.jacobian(qk) for qk in qs.reshape(-1, self.n_joints)])
            return stacked.reshape((*qs.shape[:-1], 6, self.n_joints))
        return self._jacobian(qs, self.ee_link_index)

    def manipulability(self, q: ArrayLike) -> float:
        """Yoshikawa's measure ``sqrt(det(J J^T))``: zero on a singularity."""
        J = self.jacobian(q)
        return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))

    def is_singular(self, q: ArrayLike, tol: float = 1e-6) -> bool:
        """True when the manipulability is at most ``tol``."""
        return self.manipulability(q) <= tol

    # ------------------------------------------------------------ workspace
    def _workspace_sphere(self) -> tuple[NDArray[np.float64], float]:
        """Centre (the first joint's origin) and an upper bound on the reach.

        Consecutive joint origins on one link keep their distance in every
        configuration, so the sum of those distances from the first arm
        joint to the end effector bounds how far the tool can get.
        """
        chain = [self.ee_link_index]
        while chain[-1] != self.joint_indices[0]:
            chain.append(self._parents[chain[-1]])
        points = np.array([self._frame(self.home, link)[0] for link in chain])
        return points[-1], float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())

    def check_reachable(self, position: ArrayLike, what: str = "target") -> None:
        """Raise :class:`WorkspaceError` if ``position`` is beyond the arm's reach."""
        distance = float(np.linalg.norm(np.asarray(position, dtype=float) - self._center))
        if distance > self.reach * (1.0 + _REACH_RTOL):  # single-precision link states at full stretch
            raise WorkspaceError.outside(position, distance, 0.0, self.reach, what)

    # ------------------------------------------------------------------- IK
    def _check_pose(self, pose: ArrayLike, name: str = "pose") -> tuple[NDArray[np.float64], Rotation]:
        T = rigid_transform(name, pose)
        return T[:3, 3].copy(), Rotation.from_matrix(T[:3, :3])

    def _errors(
        self, q: NDArray[np.float64], position: NDArray[np.float64], rotation: Rotation
    ) -> tuple[NDArray[np.float64], float, float]:
        pos, rot = self._frame(q, self.ee_link_index)
        err = np.concatenate([position - pos, _rotation_error(rotation, rot)])
        return err, float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))

    def _refine(
        self,
        q: ArrayLike,
        position: NDArray[np.float64],
        rotation: Rotation,
        iterations: int,
        *,
        limited: bool = True,
    ) -> tuple[NDArray[np.float64], bool, float, float]:
        """Damped least squares, dq = J^T (J J^T + lambda^2 I)^-1 e, clipped to the limits
        (unless ``limited`` is False: then the limits are ignored).

        The damping adapts (Levenberg-Marquardt): a step that lowers the
        error is taken and the damping relaxed; one that does not is refused
        and the damping raised. Near a singularity this stops the iterates
        from bouncing across it.
        """
        lo, hi = self.joint_limits.T if limited else (np.full(self.n_joints, -np.inf), np.full(self.n_joints, np.inf))
        qk: NDArray[np.float64] = np.clip(np.array(q, dtype=float), lo, hi)
        err, pe, oe = self._errors(qk, position, rotation)
        damping = _DLS_DAMPING
        for _ in range(iterations):
            if pe < POSITION_TOL and oe < ORIENTATION_TOL:
                return qk, True, pe, oe
            step = _dls_step(self._jacobian(qk, self.ee_link_index), err, damping, qk, lo, hi)
            biggest = np.abs(step).max()
            if biggest > _DLS_MAX_STEP:
                step *= _DLS_MAX_STEP / biggest
            trial: NDArray[np.float64] = np.clip(qk + step, lo, hi)
            trial_err, trial_pe, trial_oe = self._errors(trial, position, rotation)
            if trial_err @ trial_err < err @ err:
                qk, err, pe, oe = trial, trial_err, trial_pe, trial_oe
                damping = max(damping / 3.0, _DLS_MIN_DAMPING)
            else:
                damping = min(damping * 4.0, _DLS_MAX_DAMPING)
        return qk, pe < POSITION_TOL and oe < ORIENTATION_TOL, pe, oe

    def _pybullet_ik(
        self, seed: NDArray[np.float64], position: NDArray[np.float64], rotation: Rotation
    ) -> NDArray[np.float64]:
        self._set(seed)
        self._cache_key = None  # the solver moves the joints
        dofs = self._dof_template.copy()
        dofs[self._arm_slots] = seed
        lower = self._dof_template.copy()
        upper = self._dof_template.copy()
        lower[self._arm_slots], upper[self._arm_slots] = self.joint_limits.T
        solution = self._bullet.calculateInverseKinematics(
            self._body,
            self.ee_link_index,
            position.tolist(),
            rotation.as_quat().tolist(),
            lowerLimits=lower.tolist(),
            upperLimits=upper.tolist(),
            jointRanges=(upper - lower + 1e-9).tolist(),
            restPoses=dofs.tolist(),
            maxNumIterations=200,
            residualThreshold=1e-10,
        )
        self._reset_cache_to(seed)
        return np.asarray(solution, dtype=float)[self._arm_slots]

    def _reset_cache_to(self, q: NDArray[np.float64]) -> None:
        self._cache_key = None
        self._set(q)

    def ik(self, pose: ArrayLike, q_seed: ArrayLike | None = None, *, what: str = "pose") -> NDArray[np.float64]:
        """Joint angles that put the end effector at ``pose`` (4 x 4), within the joint limits.

        Local first: a seed that already reaches the pose is returned as it
        is; otherwise PyBullet's solver starts from ``q_seed`` (``home`` by
        default), and its answer, then the seed itself, are refined by damped
        least squares until the position error is below 1e-6 m and the
        orientation error below 1e-5 rad. When neither converges the solve
        goes global: PyBullet and the refinement from fixed quasi-random
        starts inside the limits, keeping the solution nearest the seed.

        Raises :class:`WorkspaceError` when the position is beyond the arm's
        reach and :class:`IKError` (with the residual and the best
        configuration) when no start converges; when the pose is reachable
        with the limits ignored, the error names the joint pinned at its
        limit. ``what`` names the pose in the messages.
        """
        position, rotation = self._check_pose(pose, what)
        self.check_reachable(position, what)
        seed = self.home if q_seed is None else self._check_q(q_seed).reshape(self.n_joints)
        lo, hi = self.joint_limits.T
        inside = np.clip(seed, lo, hi)
        _, pe, oe = self._errors(inside, position, rotation)
        if pe < POSITION_TOL and oe < ORIENTATION_TOL:
            return inside
        tries: list[tuple[NDArray[np.float64], float, float]] = []
        for start in (self._pybullet_ik(seed, position, rotation), seed):
            q, ok, pe, oe = self._refine(start, position, rotation, _DLS_ITERATIONS)
            if ok:
                return q
            tries.append((q, pe, oe))
        solutions = []
        for start in self._global_starts():
            q, ok, pe, oe = self._refine(
                self._pybullet_ik(start, position, rotation), position, rotation, _DLS_ITERATIONS
            )
            if ok:
                solutions.append(q)
            tries.append((q, pe, oe))
        if solutions:  # the branch nearest the seed
            return min(solutions, key=lambda q: float(np.sum((q - seed) ** 2)))
        q, pe, oe = min(tries, key=lambda t: t[1] + t[2])  # the closest attempt; the first of equals
        raise self._ik_error(q, pe, oe, position, rotation, what)

    def _global_starts(self) -> NDArray[np.float64]:
        """``home`` and fixed quasi-random configurations inside the limits (the same every call)."""
        lo, hi = self.joint_limits.T
        lo, hi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
        rng = np.random.default_rng(_GLOBAL_SEED)
        return np.vstack([self.home, lo + (hi - lo) * rng.random((_GLOBAL_STARTS, self.n_joints))])

    def _limit_free(
        self, q: NDArray[np.float64], position: NDArray[np.float64], rotation: Rotation
    ) -> NDArray[np.float64] | None:
        """A limit-free solve from ``q`` (a best effort, already close): the
        configuration that reaches the pose with the limits ignored, or None
        when the pose stays out of reach without them too."""
        free, ok, _, _ = self._refine(q, position, rotation, _DIAGNOSE_ITERATIONS, limited=False)
        return free if ok else None

    def _beyond_limits(self, free: NDArray[np.float64]) -> tuple[int, float] | None:
        """The joint ``free`` takes furthest beyond its limits, with that limit; None when all are inside."""
        lo, hi = self.joint_limits.T
        beyond = np.maximum(lo - free, free - hi)
        j = int(np.argmax(beyond))
        if beyond[j] <= LIMIT_TOL:  # this close to a limit is pinned there (the solver clips to it exactly)
            return None
        return j, float(hi[j] if free[j] > hi[j] else lo[j])

    def _ik_error(
        self,
        q: NDArray[np.float64],
        pe: float,
        oe: float,
        position: NDArray[np.float64],
        rotation: Rotation,
        what: str,
    ) -> IKError:
        residual = (
            f"position error {pe:.3g} m (tolerance {POSITION_TOL:g}), "
            f"orientation error {oe:.3g} rad (tolerance {ORIENTATION_TOL:g})"
        )
        free = self._limit_free(q, position, rotation)
        culprit = None if free is None else self._beyond_limits(free)
        if free is None or culprit is None:
            return IKError(
                f"{self.name}: IK did not converge for {what}: {residual}",
                position_error=pe,
                orientation_error=oe,
                q=q,
                what=what,
            )
        j, limit = culprit
        side = "upper" if limit == self.joint_limits[j, 1] else "lower"
        return IKError(
            f"{self.name}: {what} is out of reach within the joint limits: joint {j + 1} ({self.joint_names[j]}) "
            f"is pinned at its {side} limit {limit:.6g} rad (best effort: {residual}); without the limits "
            f"the pose is reached with joint {j + 1} at {free[j]:.6g} rad",
            position_error=pe,
            orientation_error=oe,
            q=q,
            joint=j,
            limit=limit,
            q_unlimited=free,
            what=what,
        )

    def ik_endpoint(
        self, pose: ArrayLike, *, q_seed: ArrayLike | None = None, elbow: str | None = None, what: str = "pose"
    ) -> NDArray[np.float64]:
        """The configuration a plan starts or ends in: :meth:`ik` from ``q_seed`` (global
        when the local solve fails, the solution nearest ``q_seed``).

        ``elbow`` names a branch of the planar arm and must be None here;
        ``what`` names the pose in the errors.
        """
        if elbow is not None:
            raise ValueError(f"elbow={elbow!r} applies to the planar 2R arm only; {self.name} takes a q_seed instead")
        return self.ik(pose, q_seed, what=what)

    def ik_track(self, pose: ArrayLike, q_seed: ArrayLike) -> IKStep:
        """IK for one servo tick, warm-started from the previous tick's ``q_seed``.

        Damped least squares from the seed usually converges in one or two
        iterations; only when it does not is PyBullet's solver asked (which
        may land on another branch: the planner's jump test sees that).
        Never raises for a finite pose: an unreachable one returns the best
        effort with ``reached=False``, ``error = (position, orientation)``
        and the ``cause``: ``"joint_limit"`` (with the ``joint``) when a
        limit-free solve reaches the pose, else ``"workspace"``.
        """
        position, rotation = self._check_pose(pose)
        seed = self._check_q(q_seed).reshape(self.n_joints)
        q, ok, pe, oe = self._refine(seed, position, rotation, _TRACK_ITERATIONS)
        if not ok:
            start = self._pybullet_ik(seed, position, rotation)
            q2, ok2, pe2, oe2 = self._refine(start, position, rotation, _DLS_ITERATIONS)
            if ok2 or pe2 + oe2 < pe + oe:
                q, ok, pe, oe = q2, ok2, pe2, oe2
        if ok:
            return IKStep(q, True, (pe, oe))
        distance = float(np.linalg.norm(position - self._center))
        free = None if distance > self.reach * (1.0 + _REACH_RTOL) else self._limit_free(q, position, rotation)
        if free is None:
            return IKStep(q, False, (pe, oe), "workspace")
        culprit = self._beyond_limits(free)
        if culprit is None:  # the bounded solve stalled; the free one stayed inside the limits
            _, pe, oe = self._errors(free, position, rotation)
            return IKStep(free, True, (pe, oe))
        return IKStep(q, False, (pe, oe), "joint_limit", culprit[0])


def _dls_step(
    J: NDArray[np.float64],
    err: NDArray[np.float64],
    damping: float,
    q: NDArray[np.float64],
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
) -> NDArray[np.float64]:
    """One damped least-squares step; a joint at a limit that the step pushes
    further out is held (its column removed) and the step solved again with
    the others, so a redundant arm moves round the limit instead of stalling
    against it."""
    held = np.zeros(q.size, dtype=bool)
    for _ in range(q.size):
        Jh = np.where(held, 0.0, J)
        step: NDArray[np.float64] = Jh.T @ np.linalg.solve(Jh @ Jh.T + damping**2 * np.eye(J.shape[0]), err)
        outward = ~held & (((q <= lo) & (step < 0.0)) | ((q >= hi) & (step > 0.0)))
        if not outward.any():
            return step
        held |= outward
    return np.zeros_like(q)


def _homogeneous(position: NDArray[np.float64], rotation: Rotation) -> NDArray[np.float64]:
    T = np.eye(4)
    T[:3, :3] = rotation.as_matrix()
    T[:3, 3] = position
    return T


def pose(position: ArrayLike, rotation: Rotation | None = None) -> NDArray[np.float64]:
    """A 4 x 4 pose from a position and a :class:`~scipy.spatial.transform.Rotation`
    (identity when None): a convenience for building targets."""
    rot = Rotation.identity() if rotation is None else rotation
    return _homogeneous(np.asarray(position, dtype=float), rot)
