"""Gymnasium v5 (and dm_control walker) locomotion tasks, vectorised over worlds.

Each task reproduces its Gymnasium v5 counterpart term by term (observation layout, reward
terms, healthy termination, reset noise, frame skip) on arrays of shape ``(B, ...)``; the
physics itself is MuJoCo's ``mj_step`` as Gymnasium calls it (see :mod:`.worlds`).
Defaults are Gymnasium's; the source of each constant is the Gymnasium env's ``__init__``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

__all__ = ["AntTask", "DMCWalkerTask", "HumanoidTask", "Task", "Walker2dTask", "get_task"]


#: info terms of the tasks with planar velocity and a contact cost (Ant, Humanoid)
_PLANAR_CONTACT_INFO = ("x_velocity", "y_velocity", "reward_forward", "reward_ctrl", "reward_contact", "reward_survive")


def _planar_contact_reward(velocity, forward, survive, ctrl, contact) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Gymnasium's ``forward + healthy - ctrl - contact`` and its info terms (Ant, Humanoid)."""
    terms = {
        "x_velocity": velocity[:, 0],
        "y_velocity": velocity[:, 1],
        "reward_forward": forward,
        "reward_ctrl": -ctrl,
        "reward_contact": -contact,
        "reward_survive": survive,
    }
    return forward + survive - ctrl - contact, terms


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

    def obs_dim(self, nq: int, nv: int, nbody: int) -> int:
        raise NotImplementedError

    def observation(self, s: dict[str, np.ndarray]) -> np.ndarray:
        raise NotImplementedError

    def position(self, s: dict[str, np.ndarray], body_mass: np.ndarray) -> np.ndarray:
        """(B, 2) planar position whose change over a step is the forward velocity."""
        raise NotImplementedError

    def healthy(self, s: dict[str, np.ndarray], z_range: np.ndarray) -> np.ndarray:
        raise NotImplementedError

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


@dataclass
class Walker2dTask(Task):
    """Gymnasium ``Walker2d-v5``."""

    frame_skip: int = 4
    forward_reward_weight: float = 1.0
    ctrl_cost_weight: float = 1e-3
    healthy_reward: float = 1.0
    healthy_z_range: tuple[float, float] = (0.8, 2.0)
    healthy_angle_range: tuple[float, float] = (-1.0, 1.0)
    reset_noise_scale: float = 5e-3
    info_keys: tuple[str, ...] = ("x_velocity", "reward_forward", "reward_ctrl", "reward_survive")

    def obs_dim(self, nq, nv, nbody):
        return nq - 1 + nv

    def observation(self, s):
        return np.concatenate([s["qpos"][:, 1:], np.clip(s["qvel"], -10, 10)], axis=1)

    def position(self, s, body_mass):
        return np.stack([s["qpos"][:, 0], np.zeros(len(s["qpos"]))], axis=1)

    def healthy(self, s, z_range):
        z, angle = s["qpos"][:, 1], s["qpos"][:, 2]
        lo, hi = self.healthy_angle_range
        return (z_range[:, 0] < z) & (z < z_range[:, 1]) & (lo < angle) & (angle < hi)

    def reward(self, s, action, velocity, healthy):
        forward = self.forward_reward_weight * velocity[:, 0]
        survive = healthy * self.healthy_reward
        ctrl = self.ctrl_cost_weight * np.sum(np.square(action), axis=1)
        terms = {"x_velocity": velocity[:, 0], "reward_forward": forward, "reward_ctrl": -ctrl}
        terms["reward_survive"] = survive
        return forward + survive - ctrl, terms


@dataclass
class AntTask(Task):
    """Gymnasium ``Ant-v5`` (contact forces in the observation, main body 1)."""

    frame_skip: int = 5
    forward_reward_weight: float = 1.0
    ctrl_cost_weight: float = 0.5
    contact_cost_weight: float = 5e-4
    healthy_reward: float = 1.0
    healthy_z_range: tuple[float, float] = (0.2, 1.0)
    contact_force_range: tuple[float, float] = (-1.0, 1.0)
    reset_noise_scale: float = 0.1
    needs_cfrc_ext: bool = True
    fields: tuple[str, ...] = ("cfrc_ext", "xpos")
    info_keys: tuple[str, ...] = _PLANAR_CONTACT_INFO

    def obs_dim(self, nq, nv, nbody):
        return nq - 2 + nv + 6 * (nbody - 1)

    def _contact(self, s):
        return np.clip(s["cfrc_ext"], *self.contact_force_range)

    def observation(self, s):
        n = len(s["qpos"])
        return np.concatenate([s["qpos"][:, 2:], s["qvel"], self._contact(s)[:, 1:].reshape(n, -1)], axis=1)

    def position(self, s, body_mass):
        return s["xpos"][:, 1, :2].copy()

    def healthy(self, s, z_range):
        finite = np.isfinite(s["qpos"]).all(axis=1) & np.isfinite(s["qvel"]).all(axis=1)
        z = s["qpos"][:, 2]
        return finite & (z_range[:, 0] <= z) & (z <= z_range[:, 1])

    def reward(self, s, action, velocity, healthy):
        forward = velocity[:, 0] * self.forward_reward_weight
        survive = healthy * self.healthy_reward
        ctrl = self.ctrl_cost_weight * np.sum(np.square(action), axis=1)
        contact = self.contact_cost_weight * np.sum(np.square(self._contact(s)), axis=(1, 2))
        return _planar_contact_reward(velocity, forward, survive, ctrl, contact)

    def reset_noise(self, rng, n, nq, nv):
        s = self.reset_noise_scale
        return rng.uniform(-s, s, size=(n, nq)), s * rng.standard_normal(size=(n, nv))


@dataclass
class HumanoidTask(Task):
    """Gymnasium ``Humanoid-v5`` (cinert, cvel, qfrc_actuator and cfrc_ext observed)."""

    frame_skip: int = 5
    forward_reward_weight: float = 1.25
    ctrl_cost_weight: float = 0.1
    contact_cost_weight: float = 5e-7
    contact_cost_range: tuple[float, float] = (-np.inf, 10.0)
    healthy_reward: float = 5.0
    healthy_z_range: tuple[float, float] = (1.0, 2.0)
    reset_noise_scale: float = 1e-2
    needs_cfrc_ext: bool = True
    fields: tuple[str, ...] = ("cfrc_ext", "cinert", "cvel", "qfrc_actuator", "xipos")
    info_keys: tuple[str, ...] = _PLANAR_CONTACT_INFO

    def obs_dim(self, nq, nv, nbody):
        return (nq - 2) + nv + 10 * (nbody - 1) + 6 * (nbody - 1) + (nv - 6) + 6 * (nbody - 1)

    def observation(self, s):
        n = len(s["qpos"])
        return np.concatenate(
            [
                s["qpos"][:, 2:],
                s["qvel"],
                s["cinert"][:, 1:].reshape(n, -1),
                s["cvel"][:, 1:].reshape(n, -1),
                s["qfrc_actuator"][:, 6:],
                s["cfrc_ext"][:, 1:].reshape(n, -1),
            ],
            axis=1,
        )

    def position(self, s, body_mass):
        # Gymnasium's mass_center: sum_b m_b xipos_b / sum_b m_b, x and y
        num = np.einsum("wb,wbj->wj", body_mass, s["xipos"])
        return (num / body_mass.sum(axis=1, keepdims=True))[:, :2]

    def healthy(self, s, z_range):
        z = s["qpos"][:, 2]
        return (z_range[:, 0] < z) & (z < z_range[:, 1])

    def reward(self, s, action, velocity, healthy):
        forward = self.forward_reward_weight * velocity[:, 0]
        survive = healthy * self.healthy_reward
        ctrl = self.ctrl_cost_weight * np.sum(np.square(s["ctrl"]), axis=1)
        contact = np.clip(
            self.contact_cost_weight * np.sum(np.square(s["cfrc_ext"]), axis=(1, 2)), *self.contact_cost_range
        )
        return _planar_contact_reward(velocity, forward, survive, ctrl, contact)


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
        from dm_control.utils import rewards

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


def get_task(robot, **overrides) -> Task:
    """The task of a registered robot (its :attr:`Robot.task`), with keyword overrides of its constants."""
    from torchrl_abs.robots import get_robot, simulated_robots

    entry = get_robot(robot)
    if entry.task is None:
        raise ValueError(f"robot must be one of {simulated_robots()} for the batched env, got {entry.name!r}")
    return entry.make_task(**overrides)
