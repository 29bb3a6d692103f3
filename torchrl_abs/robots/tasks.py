"""Gymnasium v5 (and dm_control walker) locomotion tasks, vectorised over worlds.

Each task reproduces its Gymnasium v5 counterpart term by term (observation layout, reward
terms, healthy termination, reset noise, frame skip) on arrays of shape ``(B, ...)``; the
physics itself is MuJoCo's ``mj_step`` as Gymnasium calls it (see :mod:`.worlds`).
Defaults are Gymnasium's; the source of each constant is the Gymnasium env's ``__init__``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import mujoco
import numpy as np
from dm_control.utils import rewards

from torchrl_abs.robots.pd import PDLaw

__all__ = [
    "GYMNASIUM_TASKS",
    "STANDING_FRACTION",
    "DMCWalkerTask",
    "LocomotionTask",
    "PDTask",
    "Task",
    "gymnasium_task",
    "initial_health",
]


def _window(lo: float, hi: float) -> str:
    return f"({lo:g}, {hi:g})"


@dataclass
class Task:
    """A locomotion task: what the worlds record after a step and how it becomes a transition.

    Attributes:
        frame_skip: physics steps per env step.
        max_episode_steps: truncation horizon (Gymnasium's TimeLimit).
        healthy_z_range: window of the root height outside of which the robot has fallen.
        reset_noise_scale: scale of the reset noise on qpos / qvel.
        needs_cfrc_ext: the observation or reward uses ``cfrc_ext`` (mj_rnePostConstraint).
        step_stage: forward stages computed at the new state after a step
            (``mjSTAGE_VEL`` for dm_control, whose physics step ends with ``mj_step1``).
        fields: per-world MjData fields the task reads after a step (besides qpos, qvel).
    """

    frame_skip: int = 4
    max_episode_steps: int = 1000
    healthy_z_range: tuple[float, float] = (0.8, 2.0)
    reset_noise_scale: float = 5e-3
    terminate_when_unhealthy: bool = True
    needs_cfrc_ext: bool = False
    step_stage: int = int(mujoco.mjtStage.mjSTAGE_NONE)
    fields: tuple[str, ...] = ()
    info_keys: tuple[str, ...] = field(default=())
    #: actions are bounded by the actuators' ``ctrlrange`` (False: any real action, e.g. PD targets)
    action_bounded: bool = True
    #: the task steps a torque PD law (``worlds.step_pd``): the batched env's ``backend="auto"`` then
    #: picks the C loop of ThreadWorlds where it is available (no return to Python per physics step)
    prefers_native_pd: ClassVar[bool] = False

    def advance(self, worlds, action: np.ndarray, active: np.ndarray | None) -> None:
        """One env step of physics: Gymnasium's ``ctrl <- action; mj_step(nstep=frame_skip)``
        (``active``: the worlds to step, ``None`` for all)."""
        worlds.step(action, self.frame_skip, worlds=active, stage=self.step_stage)

    def settle(self, worlds, reset: np.ndarray) -> None:
        """Physics run at reset after the initial state is set (default: none)."""

    def check_model(self, model: mujoco.MjModel) -> None:
        """ValueError if the task cannot run on ``model`` (default: any model)."""

    def obs_dim(self, nq: int, nv: int, nbody: int) -> int:
        raise NotImplementedError

    def observation(self, s: dict[str, np.ndarray]) -> np.ndarray:
        raise NotImplementedError

    def position(self, s: dict[str, np.ndarray], body_mass: np.ndarray) -> np.ndarray:
        """(B, 2) planar position whose change over a step is the forward velocity."""
        raise NotImplementedError

    def healthy(self, s: dict[str, np.ndarray], z_range: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def fall_rules(self) -> list[str]:
        """The rules that end an episode before its time limit, one phrase each with its setting
        (empty: the task's own ``healthy``, or none when it does not terminate)."""
        return []

    def unhealthy_reasons(self, s: dict[str, np.ndarray], z_range: np.ndarray) -> list[str]:
        """Why world 0 of the state ``s`` is not healthy: one sentence per rule it breaks, naming the
        setting and the value (empty when it is healthy). A task of its own may say more."""
        return [] if bool(np.asarray(self.healthy(s, z_range))[0]) else ["the task's healthy() is False"]

    def reward(self, s, action, velocity, healthy) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        raise NotImplementedError

    def reset_noise(self, rng: np.random.Generator, n: int, nq: int, nv: int) -> tuple[np.ndarray, np.ndarray]:
        s = self.reset_noise_scale
        return rng.uniform(-s, s, size=(n, nq)), rng.uniform(-s, s, size=(n, nv))

    def reset_state(
        self, rng: np.random.Generator, init_qpos: np.ndarray, model: mujoco.MjModel
    ) -> tuple[np.ndarray, np.ndarray]:
        """(n, nq) qpos and (n, nv) qvel to start episodes from, given each world's ``qpos0``."""
        noise_q, noise_v = self.reset_noise(rng, len(init_qpos), model.nq, model.nv)
        return init_qpos + noise_q, noise_v


#: a PD robot's default fall height (:class:`PDTask` ``min_base_height``): this share of its base's
#: standing height (the Unitree humanoids': 0.6 / 1.06 m for the H1s, 0.45 / 0.79 m for the G1)
STANDING_FRACTION = 0.58

#: MjData fields the observation terms read, in Gymnasium's order (bodies from 1: the world is left out)
OBS_TERMS = ("cinert", "cvel", "qfrc_actuator", "cfrc_ext")
POSITIONS = ("root_x", "root_body_xy", "mass_center")
QVEL_NOISE = ("uniform", "normal")


@dataclass
class LocomotionTask(Task):
    """A Gymnasium MuJoCo locomotion task as configuration (one class, a dict of values per env).

    What Gymnasium's v5 locomotion envs are made of, term by term:

    Attributes:
        skip_qpos: leading ``qpos`` entries left out of the observation (the root's x, or x and y).
        qvel_clip: clip of ``qvel`` in the observation (``None``: unclipped).
        obs_terms: further observation terms, in Gymnasium's order, each over bodies 1..:
            ``"cinert"``, ``"cvel"``, ``"qfrc_actuator"`` (from entry ``qfrc_actuator_skip``),
            ``"cfrc_ext"`` (clipped to ``contact_force_range`` if given).
        forward_from: what the forward velocity differentiates: ``"root_x"`` (``qpos[0]``),
            ``"root_body_xy"`` (the root body's x, y) or ``"mass_center"`` (the x, y of the
            centre of mass).
        forward_reward_weight, healthy_reward, ctrl_cost_weight, contact_cost_weight: the reward
            ``w_f v_x + healthy_reward * healthy - ctrl_cost_weight |a|^2 - contact cost``.
        contact_force_range: clip of ``cfrc_ext`` in the observation and the contact cost (Ant).
        contact_cost_range: clip of the contact cost itself (Humanoid).
        z_index: ``qpos`` index of the root height checked against the healthy z window
            (``None``: no height check); ``z_inclusive``: the window includes its ends (Ant).
        angle_index, healthy_angle_range: ``qpos`` index of the root pitch and its window.
        healthy_state_range: window of every entry of ``(qpos, qvel)[2:]`` (Hopper).
        require_finite: a state with a non-finite entry is unhealthy (Ant).
        qvel_noise: reset noise of ``qvel``, ``"uniform"`` in ``[-s, s]`` or ``"normal"`` ``s N(0, 1)``.
    """

    skip_qpos: int = 1
    qvel_clip: float | None = None
    obs_terms: tuple[str, ...] = ()
    qfrc_actuator_skip: int = 0
    forward_from: str = "root_x"
    forward_reward_weight: float = 1.0
    healthy_reward: float = 0.0
    ctrl_cost_weight: float = 0.0
    contact_cost_weight: float = 0.0
    contact_force_range: tuple[float, float] | None = None
    contact_cost_range: tuple[float, float] = (-np.inf, np.inf)
    z_index: int | None = None
    z_inclusive: bool = False
    angle_index: int | None = None
    healthy_angle_range: tuple[float, float] = (-np.inf, np.inf)
    healthy_state_range: tuple[float, float] | None = None
    require_finite: bool = False
    qvel_noise: str = "uniform"

    def __post_init__(self):
        unknown = [t for t in self.obs_terms if t not in OBS_TERMS]
        if unknown:
            raise ValueError(f"obs_terms must be among {list(OBS_TERMS)}, got {unknown}")
        if self.forward_from not in POSITIONS:
            raise ValueError(f"forward_from must be one of {list(POSITIONS)}, got {self.forward_from!r}")
        if self.qvel_noise not in QVEL_NOISE:
            raise ValueError(f"qvel_noise must be one of {list(QVEL_NOISE)}, got {self.qvel_noise!r}")
        contact = "cfrc_ext" in self.obs_terms or self.contact_cost_weight > 0
        self.needs_cfrc_ext = contact
        needed = [t for t in OBS_TERMS if t in self.obs_terms or (t == "cfrc_ext" and contact)]
        needed += {"root_x": [], "root_body_xy": ["xpos"], "mass_center": ["xipos"]}[self.forward_from]
        self.fields = tuple(needed)
        keys = ["x_velocity"] + (["y_velocity"] if self.forward_from != "root_x" else [])
        keys += ["reward_forward", "reward_ctrl"] + (["reward_contact"] if contact else [])
        if self.healthy_reward or self.terminate_when_unhealthy:
            keys.append("reward_survive")
        self.info_keys = tuple(keys)

    def obs_dim(self, nq, nv, nbody):
        sizes = {"cinert": 10 * (nbody - 1), "cvel": 6 * (nbody - 1), "cfrc_ext": 6 * (nbody - 1)}
        sizes["qfrc_actuator"] = nv - self.qfrc_actuator_skip
        return nq - self.skip_qpos + nv + sum(sizes[t] for t in self.obs_terms)

    def _contact_forces(self, s):
        f = s["cfrc_ext"]
        return f if self.contact_force_range is None else np.clip(f, *self.contact_force_range)

    def observation(self, s):
        n = len(s["qpos"])
        qvel = s["qvel"] if self.qvel_clip is None else np.clip(s["qvel"], -self.qvel_clip, self.qvel_clip)
        parts = [s["qpos"][:, self.skip_qpos :], qvel]
        for term in self.obs_terms:
            if term == "qfrc_actuator":
                parts.append(s["qfrc_actuator"][:, self.qfrc_actuator_skip :])
            elif term == "cfrc_ext":
                parts.append(self._contact_forces(s)[:, 1:].reshape(n, -1))
            else:
                parts.append(s[term][:, 1:].reshape(n, -1))
        return np.concatenate(parts, axis=1)

    def position(self, s, body_mass):
        if self.forward_from == "root_x":
            return np.stack([s["qpos"][:, 0], np.zeros(len(s["qpos"]))], axis=1)
        if self.forward_from == "root_body_xy":
            return s["xpos"][:, 1, :2].copy()
        # Gymnasium's mass_center: sum_b m_b xipos_b / sum_b m_b, x and y
        num = np.einsum("wb,wbj->wj", body_mass, s["xipos"])
        return (num / body_mass.sum(axis=1, keepdims=True))[:, :2]

    def healthy(self, s, z_range):
        qpos, qvel = s["qpos"], s["qvel"]
        ok = np.ones(len(qpos), dtype=bool)
        if self.require_finite:
            ok &= np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1)
        if self.z_index is not None:
            z = qpos[:, self.z_index]
            if self.z_inclusive:
                ok &= (z_range[:, 0] <= z) & (z <= z_range[:, 1])
            else:
                ok &= (z_range[:, 0] < z) & (z < z_range[:, 1])
        if self.angle_index is not None:
            lo, hi = self.healthy_angle_range
            angle = qpos[:, self.angle_index]
            ok &= (lo < angle) & (angle < hi)
        if self.healthy_state_range is not None:
            lo, hi = self.healthy_state_range
            state = np.concatenate([qpos, qvel], axis=1)[:, 2:]  # Gymnasium's state_vector()[2:]
            ok &= ((lo < state) & (state < hi)).all(axis=1)
        return ok

    def fall_rules(self):
        rules = []
        if self.z_index is not None:
            rules.append(f"qpos[{self.z_index}] outside healthy_z_range {_window(*self.healthy_z_range)}")
        if self.angle_index is not None:
            rules.append(f"qpos[{self.angle_index}] outside healthy_angle_range {_window(*self.healthy_angle_range)}")
        if self.healthy_state_range is not None:
            rules.append(f"any of state_vector()[2:] outside healthy_state_range {_window(*self.healthy_state_range)}")
        if self.require_finite:
            rules.append("a non-finite state")
        return rules

    def unhealthy_reasons(self, s, z_range):
        qpos, qvel = s["qpos"][0], s["qvel"][0]
        out = []
        if self.require_finite and not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
            out.append("the state has non-finite entries (require_finite)")
        if self.z_index is not None:
            z, (lo, hi) = qpos[self.z_index], z_range[0]
            inside = lo <= z <= hi if self.z_inclusive else lo < z < hi
            if not inside:
                out.append(
                    f"the root height qpos[{self.z_index}] = {z:.4g} is outside healthy_z_range {_window(lo, hi)}"
                )
        if self.angle_index is not None:
            (lo, hi), angle = self.healthy_angle_range, qpos[self.angle_index]
            if not lo < angle < hi:
                out.append(
                    f"the root angle qpos[{self.angle_index}] = {angle:.4g} rad is outside healthy_angle_range "
                    f"{_window(lo, hi)}"
                )
        if self.healthy_state_range is not None:
            lo, hi = self.healthy_state_range
            state = np.concatenate([qpos, qvel])[2:]
            bad = np.flatnonzero(~((lo < state) & (state < hi)))
            if len(bad):
                out.append(
                    f"state_vector()[2:] entry {bad[0]} = {state[bad[0]]:.4g} is outside healthy_state_range "
                    f"{_window(lo, hi)}"
                )
        return out

    def reward(self, s, action, velocity, healthy):
        forward = self.forward_reward_weight * velocity[:, 0]
        survive = healthy * self.healthy_reward
        ctrl = self.ctrl_cost_weight * np.sum(np.square(action), axis=1)
        terms = {"x_velocity": velocity[:, 0]}
        if self.forward_from != "root_x":
            terms["y_velocity"] = velocity[:, 1]
        terms.update(reward_forward=forward, reward_ctrl=-ctrl)
        reward = forward + survive - ctrl
        if "reward_contact" in self.info_keys:
            contact = self.contact_cost_weight * np.sum(np.square(self._contact_forces(s)), axis=(1, 2))
            contact = np.clip(contact, *self.contact_cost_range)
            terms["reward_contact"] = -contact
            reward = reward - contact
        if "reward_survive" in self.info_keys:
            terms["reward_survive"] = survive
        return reward, terms

    def reset_noise(self, rng, n, nq, nv):
        s = self.reset_noise_scale
        qpos = rng.uniform(-s, s, size=(n, nq))
        qvel = (
            rng.uniform(-s, s, size=(n, nv)) if self.qvel_noise == "uniform" else s * rng.standard_normal(size=(n, nv))
        )
        return qpos, qvel


#: Gymnasium's v5 MuJoCo locomotion envs as configurations of :class:`LocomotionTask`; the source
#: of every value is the env's ``__init__`` (and ``is_healthy``, ``_get_obs``, ``reset_model``)
GYMNASIUM_TASKS: dict[str, dict] = {
    "Walker2d-v5": dict(
        frame_skip=4,
        skip_qpos=1,
        qvel_clip=10.0,
        ctrl_cost_weight=1e-3,
        healthy_reward=1.0,
        healthy_z_range=(0.8, 2.0),
        z_index=1,
        angle_index=2,
        healthy_angle_range=(-1.0, 1.0),
        reset_noise_scale=5e-3,
    ),
    "Hopper-v5": dict(
        frame_skip=4,
        skip_qpos=1,
        qvel_clip=10.0,
        ctrl_cost_weight=1e-3,
        healthy_reward=1.0,
        healthy_z_range=(0.7, np.inf),
        z_index=1,
        angle_index=2,
        healthy_angle_range=(-0.2, 0.2),
        healthy_state_range=(-100.0, 100.0),
        reset_noise_scale=5e-3,
    ),
    "HalfCheetah-v5": dict(
        frame_skip=5,
        skip_qpos=1,
        ctrl_cost_weight=0.1,
        healthy_z_range=(-np.inf, np.inf),
        terminate_when_unhealthy=False,
        reset_noise_scale=0.1,
        qvel_noise="normal",
    ),
    "Ant-v5": dict(
        frame_skip=5,
        skip_qpos=2,
        obs_terms=("cfrc_ext",),
        forward_from="root_body_xy",
        ctrl_cost_weight=0.5,
        contact_cost_weight=5e-4,
        contact_force_range=(-1.0, 1.0),
        healthy_reward=1.0,
        healthy_z_range=(0.2, 1.0),
        z_index=2,
        z_inclusive=True,
        require_finite=True,
        reset_noise_scale=0.1,
        qvel_noise="normal",
    ),
    "Humanoid-v5": dict(
        frame_skip=5,
        skip_qpos=2,
        obs_terms=("cinert", "cvel", "qfrc_actuator", "cfrc_ext"),
        qfrc_actuator_skip=6,
        forward_from="mass_center",
        forward_reward_weight=1.25,
        ctrl_cost_weight=0.1,
        contact_cost_weight=5e-7,
        contact_cost_range=(-np.inf, 10.0),
        healthy_reward=5.0,
        healthy_z_range=(1.0, 2.0),
        z_index=2,
        reset_noise_scale=1e-2,
    ),
}


def gymnasium_task(gym_id: str, **overrides) -> LocomotionTask:
    """The :class:`LocomotionTask` of a Gymnasium v5 env id, with keyword overrides of its values."""
    if gym_id not in GYMNASIUM_TASKS:
        raise ValueError(f"gym_id must be one of {list(GYMNASIUM_TASKS)}, got {gym_id!r}")
    return LocomotionTask(**{**GYMNASIUM_TASKS[gym_id], **overrides})


@dataclass
class DMCWalkerTask(Task):
    """dm_control ``walker``-``walk`` (``suite.load("walker", "walk")``).

    Observation: ``orientations`` (xx, xz of every body's frame, 14), ``height`` (torso z)
    and ``velocity`` (qvel, 9), concatenated in that order. Reward:
    ``stand * (5 * move + 1) / 6`` with dm_control's tolerances. No termination; 1000 steps
    of 25 ms (10 physics steps). Episodes start from dm_control's random joint angles.
    """

    frame_skip: int = 10
    move_speed: float = 1.0
    stand_height: float = 1.2
    healthy_z_range: tuple[float, float] = (-np.inf, np.inf)
    terminate_when_unhealthy: bool = False
    step_stage: int = int(mujoco.mjtStage.mjSTAGE_VEL)
    fields: tuple[str, ...] = ("xmat", "xpos", "sensordata")
    info_keys: tuple[str, ...] = ("x_velocity", "standing", "upright", "move")

    def obs_dim(self, nq, nv, nbody):
        return 2 * (nbody - 1) + 1 + nv

    def observation(self, s):
        n = len(s["qpos"])
        orient = s["xmat"].reshape(n, -1, 9)[:, 1:, [0, 2]].reshape(n, -1)
        return np.concatenate([orient, s["xpos"][:, 1, 2:3], s["qvel"]], axis=1)

    def position(self, s, body_mass):
        return np.zeros((len(s["qpos"]), 2))

    def healthy(self, s, z_range):
        return np.ones(len(s["qpos"]), dtype=bool)

    def reward(self, s, action, velocity, healthy):
        n = len(s["qpos"])
        height = s["xpos"][:, 1, 2]
        upright_zz = s["xmat"].reshape(n, -1, 9)[:, 1, 8]
        speed = s["sensordata"][:, 0]  # torso_subtreelinvel, x
        standing = rewards.tolerance(height, bounds=(self.stand_height, np.inf), margin=self.stand_height / 2)
        upright = (1 + upright_zz) / 2
        stand = (3 * standing + upright) / 4
        move = rewards.tolerance(
            speed, bounds=(self.move_speed, np.inf), margin=self.move_speed / 2, value_at_margin=0.5, sigmoid="linear"
        )
        reward = stand if self.move_speed == 0 else stand * (5 * move + 1) / 6
        return reward, {"x_velocity": speed, "standing": standing, "upright": upright, "move": move}

    def reset_state(self, rng, init_qpos, model):
        # dm_control's randomize_limited_and_rotational_joints: limited hinges and slides
        # uniform in their range, unlimited hinges uniform in [-pi, pi], the rest at qpos0
        qpos = init_qpos.copy()
        n = len(qpos)
        for j in range(model.njnt):
            adr = model.jnt_qposadr[j]
            jtype = int(model.jnt_type[j])
            if model.jnt_limited[j] and jtype in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                qpos[:, adr] = rng.uniform(*model.jnt_range[j], size=n)
            elif not model.jnt_limited[j] and jtype == int(mujoco.mjtJoint.mjJNT_HINGE):
                qpos[:, adr] = rng.uniform(-np.pi, np.pi, size=n)
        return qpos, np.zeros((n, model.nv))


@dataclass
class PDTask(Task):
    """A policy trained with legged_gym conventions (Isaac Gym, Unitree's ``unitree_rl_gym``), run as
    its authors deploy it in MuJoCo (``deploy/deploy_mujoco/deploy_mujoco.py``).

    The policy acts at ``1 / (physics_dt * decimation)`` Hz; its action sets PD targets
    ``target = action * action_scale + default_angles`` and every physics step applies
    ``tau = (target - q) * kp + (0 - dq) * kd`` to the actuated joints (``qpos[7:]``, ``qvel[6:]``
    of a free-floating base). The observation is upstream's, term by term and in float32:
    base angular velocity x ``ang_vel_scale``, projected gravity, ``command * cmd_scale``,
    ``(q - default_angles) * dof_pos_scale``, ``dq * dof_vel_scale``, the last action and
    ``sin, cos`` of a gait phase of period ``gait_period`` s on a clock counting physics steps
    from the start of the episode. An episode starts as upstream's loop does: ``decimation``
    physics steps towards the default angles, then the first observation.

    Reward: the base's forward displacement (m) in the step, so that an episode's return is the
    distance walked. A fall ends the episode: the base below ``min_base_height`` m, or the base's
    z axis tilted more than ``max_tilt`` rad from the vertical. Reset noise: uniform in
    ``[-reset_noise_scale, reset_noise_scale]`` on the joint angles and on every velocity (the
    base's position and orientation start as in the MJCF).

    ``min_base_height=None`` (default): :data:`STANDING_FRACTION` (58%) of the base's height in the
    model's initial pose, set by :meth:`check_model` (the Unitree humanoids give theirs: 0.6 m for the
    H1s, 0.45 m for the G1, the same share of their standing pelvis).
    """

    kp: tuple[float, ...] = ()
    kd: tuple[float, ...] = ()
    default_angles: tuple[float, ...] = ()
    action_scale: float = 0.25
    ang_vel_scale: float = 0.25
    dof_pos_scale: float = 1.0
    dof_vel_scale: float = 0.05
    cmd_scale: tuple[float, float, float] = (2.0, 2.0, 0.25)
    command: tuple[float, float, float] = (0.5, 0.0, 0.0)
    gait_period: float = 0.8
    physics_dt: float = 0.002
    decimation: int = 10
    min_base_height: float | None = None
    max_tilt: float = 1.0
    frame_skip: int = 10
    healthy_z_range: tuple[float, float] = (0.6, np.inf)
    reset_noise_scale: float = 0.02
    action_bounded: bool = False
    info_keys: tuple[str, ...] = ("x_velocity", "tilt")
    prefers_native_pd: ClassVar[bool] = True  # the law runs in the worlds' step (step_pd)

    def __post_init__(self):
        n = len(self.default_angles)
        if n < 1 or len(self.kp) != n or len(self.kd) != n:
            raise ValueError(
                f"kp, kd and default_angles must have one entry per actuated joint, got {len(self.kp)}, "
                f"{len(self.kd)} and {n}"
            )
        if isinstance(self.decimation, bool) or not isinstance(self.decimation, int) or self.decimation < 1:
            raise ValueError(f"decimation must be an int >= 1, got {self.decimation!r}")
        if not self.physics_dt > 0 or not self.gait_period > 0:
            raise ValueError(f"physics_dt and gait_period must be > 0, got {self.physics_dt}, {self.gait_period}")
        self.frame_skip = self.decimation
        if self.min_base_height is not None:
            self.healthy_z_range = (float(self.min_base_height), np.inf)
        # upstream's dtypes: the yaml's arrays as float32, the scales as Python floats
        self._kp = np.asarray(self.kp, dtype=np.float32)
        self._kd = np.asarray(self.kd, dtype=np.float32)
        self._zero = np.zeros_like(self._kd)
        self._law = None  # the PDLaw of pd_law(), made at the first step
        self._default = np.asarray(self.default_angles, dtype=np.float32)
        self._cmd = np.asarray(self.command, dtype=np.float32) * np.asarray(self.cmd_scale, dtype=np.float32)
        self._phase: np.ndarray = np.zeros((0, 2), dtype=np.float32)

    @property
    def num_joints(self) -> int:
        return len(self.default_angles)

    def check_model(self, model):
        """ValueError unless ``model`` is a free-floating robot with one motor per PD joint at ``physics_dt``."""
        n = self.num_joints
        if model.nq != 7 + n or model.nv != 6 + n or model.nu != n:
            raise ValueError(
                f"a PD task of {n} joints needs a free base and {n} actuated joints (nq {7 + n}, nv {6 + n}, "
                f"nu {n}); the model has nq {model.nq}, nv {model.nv}, nu {model.nu}"
            )
        if model.opt.timestep != self.physics_dt:
            raise ValueError(
                f"the model's timestep {model.opt.timestep} is not the task's physics_dt {self.physics_dt}"
            )
        if self.min_base_height is None:  # from the standing height: the base's z in the initial pose
            self.min_base_height = round(STANDING_FRACTION * float(model.qpos0[2]), 4)
            self.healthy_z_range = (self.min_base_height, np.inf)

    def pd_law(self):
        """The :class:`~torchrl_abs.robots.pd.PDLaw` of upstream's loop, ``tau = (target - q) * kp +
        (0 - dq) * kd`` on ``qpos[7:]``, ``qvel[6:]`` into actuators ``0..n-1`` (the float32 gains kept)."""
        n = np.arange(self.num_joints)
        return PDLaw(kp=self._kp, kd=self._kd, qpos_adr=7 + n, qvel_adr=6 + n, actuator_ids=n)

    def _pd(self, worlds, target: np.ndarray, active: np.ndarray | None) -> None:
        # upstream's ``for _ in range(decimation): ctrl = (target - q) * kp + (0 - dq) * kd; mj_step``,
        # stepped by the worlds (in C where they can): the same float64 arithmetic, bit for bit
        law = getattr(self, "_law", None)  # (a subclass's own __post_init__ may not set it)
        if law is None:
            law = self._law = self.pd_law()
        if getattr(worlds, "pd", None) is not law:
            worlds.set_pd(law)
        worlds.step_pd(target, self.decimation, worlds=active)

    def advance(self, worlds, action, active):
        target = action.astype(np.float32) * self.action_scale + self._default
        self._pd(worlds, target, active)

    def settle(self, worlds, reset):
        target = np.broadcast_to(self._default, (worlds.num_worlds, self.num_joints))
        self._pd(worlds, target, np.asarray(reset))

    def obs_dim(self, nq, nv, nbody):
        return 9 + 3 * self.num_joints + 2

    def _phase_table(self, steps: int) -> np.ndarray:
        """(steps + 1, 2) float32 sin, cos of the gait phase after env step k, computed as upstream
        does, one Python float at a time."""
        if len(self._phase) <= steps:
            rows = []
            for k in range(max(2 * steps, 1024) + 1):
                count = (k + 1) * self.decimation * self.physics_dt
                phase = count % self.gait_period / self.gait_period
                rows.append((np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)))
            self._phase = np.asarray(rows, dtype=np.float32)
        return self._phase

    @staticmethod
    def gravity(quat: np.ndarray) -> np.ndarray:
        """(B, 3) gravity in the base frame from (B, 4) quaternions (w, x, y, z), as upstream."""
        qw, qx, qy, qz = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
        g = np.empty((len(quat), 3))
        g[:, 0] = 2 * (-qz * qx + qw * qy)
        g[:, 1] = -2 * (qz * qy + qw * qx)
        g[:, 2] = 1 - 2 * (qw * qw + qz * qz)
        return g

    def observation(self, s):
        qpos, qvel = s["qpos"], s["qvel"]
        n, j = len(qpos), self.num_joints
        steps = s["step_count"]
        obs = np.empty((n, self.obs_dim(0, 0, 0)), dtype=np.float32)
        obs[:, :3] = qvel[:, 3:6] * self.ang_vel_scale
        obs[:, 3:6] = self.gravity(qpos[:, 3:7])
        obs[:, 6:9] = self._cmd
        obs[:, 9 : 9 + j] = (qpos[:, 7:] - self._default) * self.dof_pos_scale
        obs[:, 9 + j : 9 + 2 * j] = qvel[:, 6:] * self.dof_vel_scale
        obs[:, 9 + 2 * j : 9 + 3 * j] = s["last_action"]
        obs[:, 9 + 3 * j :] = self._phase_table(int(steps.max(initial=0)))[steps]
        return obs

    def position(self, s, body_mass):
        return s["qpos"][:, :2].copy()

    def tilt(self, s) -> np.ndarray:
        """(B,) angle (rad) between the base's z axis and the vertical."""
        return np.arccos(np.clip(-self.gravity(s["qpos"][:, 3:7])[:, 2], -1.0, 1.0))

    def healthy(self, s, z_range):
        return (s["qpos"][:, 2] > z_range[:, 0]) & (self.tilt(s) <= self.max_tilt)

    def fall_rules(self):
        lo = self.healthy_z_range[0]
        return [f"base height qpos[2] <= {lo:g} m (min_base_height)", f"tilt > {self.max_tilt:g} rad (max_tilt)"]

    def unhealthy_reasons(self, s, z_range):
        out = []
        z, lo = s["qpos"][0, 2], z_range[0, 0]
        if not z > lo:
            out.append(f"the base height qpos[2] = {z:.4g} m is not above min_base_height = {lo:g} m")
        tilt = self.tilt(s)[0]
        if not tilt <= self.max_tilt:
            out.append(f"the base is tilted {tilt:.4g} rad from the vertical, more than max_tilt = {self.max_tilt:g}")
        return out

    def reward(self, s, action, velocity, healthy):
        dt = self.physics_dt * self.decimation
        return velocity[:, 0] * dt, {"x_velocity": velocity[:, 0], "tilt": self.tilt(s)}

    def reset_state(self, rng, init_qpos, model):
        n, sc = len(init_qpos), self.reset_noise_scale
        qpos = init_qpos.copy()
        qpos[:, 7:] += rng.uniform(-sc, sc, size=(n, model.nq - 7))
        return qpos, rng.uniform(-sc, sc, size=(n, model.nv))


def initial_health(task: Task, model: mujoco.MjModel, *, seed: int = 0) -> list[str]:
    """Why the untouched robot is unhealthy the moment an episode starts: the task's reset state of
    ``model`` (its reset noise drawn from ``seed``), one sentence per rule it breaks, each with the
    value, the setting and what to set; empty when the robot starts healthy. Call it after
    ``task.check_model(model)`` (which settles defaults that depend on the model)."""
    qpos, qvel = task.reset_state(np.random.default_rng(seed), model.qpos0[None].copy(), model)
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos[0], qvel[0]
    mujoco.mj_forward(model, data)
    s = {"qpos": qpos, "qvel": qvel, "step_count": np.zeros(1, dtype=np.int64)}
    s["last_action"] = np.zeros((1, model.nu), dtype=np.float32)
    for name in task.fields:
        s[name] = np.asarray(getattr(data, name))[None].copy()
    reasons = task.unhealthy_reasons(s, np.asarray(task.healthy_z_range, dtype=float)[None])
    return [reason + _hint(task, model, data, reason) for reason in reasons]


def _hint(task, model, data, reason: str) -> str:
    """What to set for one broken rule of :func:`initial_health`."""
    if reason.startswith("the root height"):
        i = task.z_index
        joint = next((j for j in range(model.njnt) if model.jnt_qposadr[j] == i), None)
        slide = joint is not None and model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_SLIDE
        if slide:
            offset = float(data.xpos[model.jnt_bodyid[joint], 2]) - float(data.qpos[i])
            if abs(offset) > 1e-6:
                lo, hi = task.healthy_z_range
                name = model.joint(joint).name or f"#{joint}"
                return (
                    f": qpos[{i}] is the displacement of the slide joint {name!r} from where the MJCF places its "
                    f"body (at z = {offset:.4g} m when qpos[{i}] = 0; a slide joint without ref starts at 0), "
                    f'not its height: give the joint ref="{offset:.4g}" in the MJCF, or set healthy_z_range to '
                    f"{_window(lo - offset, hi - offset)}"
                )
        return ": set healthy_z_range around the robot's standing height, or z_index to the qpos entry of its height"
    if reason.startswith("the root angle"):
        return ": set angle_index to the qpos entry of the root's pitch, or widen healthy_angle_range"
    if reason.startswith("the base height"):
        return (
            f": set min_base_height below the base's standing height (default None: {STANDING_FRACTION:.0%} of the "
            "height it starts at)"
        )
    if reason.startswith("the base is tilted"):
        return ": start the robot upright (its free joint's quaternion in the MJCF or keyframe), or raise max_tilt"
    if reason.startswith("state_vector"):
        return ": widen healthy_state_range"
    return ""
