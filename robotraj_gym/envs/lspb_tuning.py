"""``RoboTraj/LSPBTuning-v0``: choose the LSPB's accelerations and duration for a move."""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from ..planning import Trajectory, lspb_via
from ..robots import ARMS
from ..validation import choice, positive, positive_per_joint
from ._common import check_action, merge_weights, try_plan
from ._executors import KinematicExecutor, PhysicsExecutor
from ._move_task import MoveTask
from ._state import EpisodeStateMixin
from ._task import Scenario
from ._world import SimWorld
from .via_point_2r import planar_arm

__all__ = ["DEFAULT_ACCELERATION_LIMITS", "LSPB_REWARD_WEIGHTS", "LSPBTuningEnv"]

#: Default reward weights (see the class docstring).
LSPB_REWARD_WEIGHTS = MappingProxyType(
    {
        "success": 1.0,  # bonus: at the goal (goal_tolerance) without overshooting it
        "duration": 0.5,  # per unit of duration / minimum duration (>= 1)
        "saturation": 2.0,  # per unit of the fraction of ticks a joint torque is at its effort limit
        "tracking": 10.0,  # per rad of tracking-error RMS
        "overshoot": 10.0,  # per rad the arm passes beyond the goal
        "joint_limits": 0.5,
        "infeasible": 2.0,  # acceleration too small for the duration
        "invalid": 2.0,
    }
)

#: The "manufacturer's" acceleration limits (rad/s^2): the 2R's motors cannot
#: give joint 1 its 15 rad/s^2 with the arm stretched (about 7.7 at 20 N m),
#: so the best choice depends on the configuration.
DEFAULT_ACCELERATION_LIMITS = {"planar2r": (15.0, 30.0), "kuka_iiwa": 10.0, "panda": 10.0, "xarm6": 10.0}

_MIN_FRACTION = 0.1  # the smallest acceleration the action can ask for, as a fraction of the limit
_MAX_STRETCH = 3.0  # the longest duration, as a multiple of the minimum time
_SPEED_CAP = 3.0  # rad/s: URDF speeds above this are capped for planning
_RUN_TERMS = ("success", "duration", "saturation", "tracking", "overshoot", "joint_limits")  # charged by a run


class LSPBTuningEnv(EpisodeStateMixin, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """Pick per-joint blend accelerations and the duration of an LSPB move (the chapter's Example 7.1 choice).

    The chapter plans Example 7.1 with an acceleration "within the
    manufacturer's limit"; here that choice is the action. A fixed move
    (start, optionally ``n_vias`` via points, goal) is planned with
    :func:`~robotraj_gym.planning.lspb_via` from the chosen accelerations and
    duration and executed once; the reward trades the duration against
    torque saturation, tracking error and overshoot. Too small an
    acceleration for the duration is infeasible (the chapter's eq. 7.6
    condition) and ends the episode with a penalty.

    **Action space**: ``Box(-1, 1, (n + 1,), float32)``, ``n`` joints.

    ========  ================================================================
    entry     meaning
    ========  ================================================================
    0 .. n-1  blend acceleration of joint j: ``acc_limit_j * (0.1 + 0.9 (a+1)/2)``
    n         duration: ``T_min * (1 + (a+1)/2 * 2)``, from the minimum time
              ``T_min`` at the acceleration and speed limits to three times it
    ========  ================================================================

    **Observation space**: ``Box(float32, ((2 + n_vias) n + 1,))``: start
    joints, via joints (if any), goal joints (rad, within the joint limits),
    and ``T_min`` (s, in [0, 20]).

    **Reward** (``reward_weights`` overrides :data:`LSPB_REWARD_WEIGHTS`)::

        r = 1.0 * success - 0.5 * T / T_min - 2.0 * saturation
            - 10 * tracking RMS (rad) - 10 * overshoot (rad)
            - 0.5 * [limit exceeded] - 2.0 * [infeasible] - 2.0 * [invalid]

    ``saturation`` is the largest fraction of ticks any joint's torque spent
    at its effort limit; with ``physics=False`` the torques are the ideal
    motion's inverse dynamics (:mod:`robotraj_gym.sim.kinematic`), tracking
    error and overshoot are zero. ``success``: final error and overshoot
    both within ``goal_tolerance``.

    **Starting state**: at rest at the start; start, goal (and vias) drawn
    from the reset seed (the 2R: as in :class:`ViaPoint2REnv`; arms: within
    ``home +- 0.6`` rad); ``options`` may fix ``"start"``, ``"goal"``,
    ``"vias"``.

    **Episode end**: after one step (terminated; through ``gymnasium.make``
    also truncated, by the ``TimeLimit`` of the spec's
    ``max_episode_steps=1``).

    **info**: ``success``, ``duration``, ``minimum_duration``,
    ``saturation``, ``peak_torque_ratio`` (largest |torque| / effort
    limit), ``tracking_rms``, ``overshoot``, ``final_error``,
    ``accelerations``, ``infeasible``, ``message``, ``invalid_action``,
    ``invalid_reason``, ``joint_limit_violation``, ``reward_terms`` (every
    term, 0 where not charged), and ``log`` when ``return_log=True`` (None
    when nothing ran): the same keys after every step. When nothing ran,
    the arm stayed at the start: zero duration, saturation, torque,
    tracking error and overshoot, ``final_error`` the whole move, and
    ``accelerations`` NaN for an unusable action.

    **Arguments**: ``robot="planar2r"`` (or ``"kuka_iiwa"``, ``"panda"``,
    ``"xarm6"``), ``n_vias=0``, ``physics=True``, ``acceleration_limits``
    (rad/s^2, default :data:`DEFAULT_ACCELERATION_LIMITS`),
    ``goal_tolerance=0.02`` (rad), ``reward_weights=None``,
    ``control="position"``, ``return_log=False``, ``render_mode``,
    ``render_size=(320, 240)``.

    **Version History**

    * v0, issue K: ``reward_terms`` always holds every term, ``log`` is
      always there with ``return_log=True``; the spec has
      ``max_episode_steps=1``.
      Copies (``deepcopy``, ``pickle``, ``cloudpickle``) are independent
      envs in the same state (before, they failed or shared the original's
      PyBullet client); ``save_state`` / ``restore_state`` /
      ``remove_state``, ``evaluate_actions`` and a public ``scenario`` and
      ``world`` are new.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4, "autoreset_mode": AutoresetMode.SAME_STEP}
    EPISODE_FIELDS = ("_scenario", "_final_q")

    action_space: gym.spaces.Box[np.float32]
    observation_space: gym.spaces.Box[np.float32]

    def __init__(
        self,
        robot: str = "planar2r",
        n_vias: int = 0,
        physics: bool = True,
        acceleration_limits=None,
        goal_tolerance: float = 0.02,
        reward_weights=None,
        control: str = "position",
        return_log: bool = False,
        render_mode: str | None = None,
        render_size=(320, 240),
    ):
        choice("robot", robot, ("planar2r", *ARMS))
        choice("render_mode", render_mode, self.metadata["render_modes"], none_ok=True)
        choice("n_vias", n_vias, (0, 1, 2))
        self.robot_name, self.n_vias, self.physics = robot, int(n_vias), bool(physics)
        model = _planar_model() if robot == "planar2r" else robot
        self._world = SimWorld(model, gui=render_mode == "human", sim_options={"control": control})
        self.model = self._world.sim.robot
        n = self.model.n_joints
        limits = DEFAULT_ACCELERATION_LIMITS[robot] if acceleration_limits is None else acceleration_limits
        self.acc_limit = positive_per_joint("acceleration_limits", limits, n).copy()
        self.v_max = np.minimum(np.asarray(self.model.velocity_limits, dtype=float), _SPEED_CAP)
        self.goal_tolerance = positive("goal_tolerance", goal_tolerance)
        self.weights = merge_weights(LSPB_REWARD_WEIGHTS, reward_weights)
        self.return_log, self.render_mode = bool(return_log), render_mode
        self.render_size = tuple(int(v) for v in render_size)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (n + 1,), np.float32)
        self.task = MoveTask(self.model, self.n_vias, self.v_max, self.acc_limit, self.goal_tolerance)
        self.observation_space = self.task.observation_space
        # the kinematic run computes the ideal motion's torques: saturation is what this task is about
        self.ideal_executor = KinematicExecutor(self._world, torques=True)
        self.executor = PhysicsExecutor(self._world) if self.physics else self.ideal_executor
        self._scenario: Scenario | None = None

    # ----------------------------------------------------------------- reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        scenario = self._scenario = self.task.new_scenario(self.np_random, dict(options or {}))
        self._final_q = scenario.start
        if self.render_mode == "human":
            self._world.sim.reset(scenario.start)
        return self._observe(), {"minimum_duration": self.minimum_duration}

    @property
    def _nominal(self) -> NDArray[np.float64]:
        return self._require_scenario().extra["nominal"]

    @property
    def minimum_duration(self) -> float:
        """The move's duration at the acceleration and speed limits (s)."""
        return float(self._nominal.sum())

    def _require_points(self) -> NDArray[np.float64]:
        """Start, vias and goal of the episode ``(n_vias + 2, n)``."""
        return self._require_scenario().extra["points"]

    def _observe(self) -> NDArray[np.float32]:
        scenario = self._require_scenario()
        return self.task.observe(scenario, scenario.start, np.zeros_like(scenario.start))

    # ------------------------------------------------------- reference actions
    def encode(self, acc: np.ndarray, stretch: float) -> np.ndarray:
        """The action (float32) asking for blend accelerations ``acc`` and a duration ``stretch`` x T_min."""
        unit = np.append(
            (np.asarray(acc, dtype=float) / self.acc_limit - _MIN_FRACTION) / (1.0 - _MIN_FRACTION),
            (stretch - 1.0) / (_MAX_STRETCH - 1.0),
        )
        return np.clip(2.0 * unit - 1.0, -1.0, 1.0).astype(np.float32)

    def straight_action(self) -> np.ndarray:
        """The plan at the limits: full acceleration, minimum time (the baselines' ``straight``).

        What a planner that trusts the manufacturer's limits and ignores the
        motors' torque does.
        """
        return self.encode(self.acc_limit, 1.0)

    def heuristic_action(self) -> np.ndarray:
        """The baselines' ``heuristic`` for this env: half the acceleration limit, and 10% more than the time it needs."""
        points = self._require_points()
        acc = 0.5 * self.acc_limit
        needed, _ = try_plan(lambda: _lspb_via(points, v_max=self.v_max, acc=acc))
        stretch = 1.1 * needed.duration / self.minimum_duration if needed is not None else _MAX_STRETCH
        return self.encode(acc, min(max(stretch, 1.0), _MAX_STRETCH))

    # ------------------------------------------------------------------ step
    def decode(self, action: np.ndarray) -> tuple[np.ndarray, float]:
        """Accelerations (rad/s^2, per joint) and the duration stretch of a checked action."""
        unit = (np.asarray(action, dtype=float) + 1.0) / 2.0
        acc = self.acc_limit * (_MIN_FRACTION + (1.0 - _MIN_FRACTION) * unit[:-1])
        return acc, 1.0 + unit[-1] * (_MAX_STRETCH - 1.0)

    def step(self, action: NDArray[np.float32]) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        points = self._require_points()
        checked = check_action(action, self.action_space)
        info: dict[str, Any] = {
            "success": False,
            "duration": 0.0,
            "minimum_duration": self.minimum_duration,
            "saturation": 0.0,
            "peak_torque_ratio": 0.0,
            "tracking_rms": 0.0,
            "overshoot": 0.0,
            "final_error": float(np.abs(points[-1] - points[0]).max()),  # the arm stays at the start
            "accelerations": np.full(self.model.n_joints, np.nan),
            "infeasible": False,
            "message": "",
            "invalid_action": checked.invalid,
            "invalid_reason": checked.reason or "",
            "joint_limit_violation": False,
        }
        if self.return_log:
            info["log"] = None  # nothing executed (yet)
        w = self.weights
        # every term on every step: one not charged is 0
        terms = {"invalid": -w["invalid"] * float(checked.invalid), "infeasible": 0.0}
        terms.update(dict.fromkeys(_RUN_TERMS, 0.0))
        if checked.value is not None:
            acc, stretch = self.decode(checked.value)
            info["accelerations"] = acc
            trajectory, message = try_plan(lambda: _lspb_via(points, durations=self._nominal * stretch, acc=acc))
            if trajectory is None:
                info.update(infeasible=True, message=message)
                terms["infeasible"] = -w["infeasible"]
            else:
                terms.update(self._run(trajectory, info))
        info["reward_terms"] = terms
        if self.render_mode == "human":
            self.render()
        return self._observe(), float(sum(terms.values())), True, False, info

    def _run(self, trajectory: Trajectory, info: dict[str, Any]) -> dict[str, float]:
        scenario = self._require_scenario()
        log = self.executor.run(trajectory, scenario).log
        self._final_q = np.array(log.q[-1])
        measures = self.task.judge(scenario, log)
        info.update(measures)
        if self.return_log:
            info["log"] = log
        return self.task.run_terms(self.weights, measures, self.minimum_duration)

    # ---------------------------------------------------------------- render
    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() without a render_mode: pass render_mode='rgb_array' or 'human' to the constructor"
            )
            return None
        if self._scenario is not None:
            self._world.sim.reset(self._final_q)
        if self.render_mode == "human":
            return None
        return self._world.render(*self.render_size)


def _planar_model():
    return planar_arm()


def _lspb_via(points, **kwargs):
    return lspb_via(points, **kwargs)
