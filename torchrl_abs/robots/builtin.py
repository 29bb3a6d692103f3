"""The built-in robots: Gymnasium v5's Walker2d, Ant, Humanoid, Hopper and HalfCheetah, and
dm_control's walker, registered when :mod:`torchrl_abs.robots` is imported; and, for the RL Zoo's
agents trained on gym's MuJoCo v3 envs, ``walker2d-v3`` and ``hopper-v3`` (Gymnasium's v4 envs,
which are gym's v3 on the ``mujoco`` bindings: the same XMLs, observations and rewards).

Their MJCF files are read where the installed ``gymnasium`` and ``dm_control`` packages keep
them (found without importing those packages), never copied or modified.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from torchrl_abs.robots.registry import Robot, register_robot
from torchrl_abs.robots.tasks import GYMNASIUM_TASKS, DMCWalkerTask, LocomotionTask, gymnasium_task

__all__ = [
    "ANT",
    "BUILTIN_ARENA_BYTES",
    "BUILTIN_ROBOTS",
    "DMC_WALKER",
    "GYMNASIUM_V4_TASKS",
    "HALF_CHEETAH",
    "HOPPER",
    "HOPPER_V3",
    "HUMANOID",
    "WALKER2D",
    "WALKER2D_V3",
    "V4LocomotionTask",
]


def _package_file(package: str, *parts: str) -> Callable[[], str]:
    """A function returning the path of a file inside an installed package (found, not imported)."""

    def path() -> str:
        spec = importlib.util.find_spec(package)
        if spec is None or not spec.submodule_search_locations:
            raise FileNotFoundError(f"the package {package!r} is not installed (pip install {package.split('.')[0]})")
        return os.path.join(next(iter(spec.submodule_search_locations)), *parts)

    return path


def _gymnasium_asset(filename: str) -> Callable[[], str]:
    return _package_file("gymnasium", "envs", "mujoco", "assets", filename)


def _dm_control_suite_asset(filename: str) -> Callable[[], str]:
    return _package_file("dm_control.suite", filename)


def _task(name: str) -> Callable[..., object]:
    """The task factory of a Gymnasium id of :data:`GYMNASIUM_TASKS`."""
    if name not in GYMNASIUM_TASKS:
        raise ValueError(f"no Gymnasium task {name!r}: one of {sorted(GYMNASIUM_TASKS)}")

    def make(**overrides):
        return gymnasium_task(name, **overrides)

    make.__qualname__ = name
    return make


#: the arena of the built-in robots' worlds: their tasks use 5-45 KB of it (measured by tests/test_worlds.py
#: on falling bodies at the edge of a 10% attack); MuJoCo's default would reserve 6-15 MB per world
BUILTIN_ARENA_BYTES = 1 << 20

# Gymnasium's Walker2d names its first leg "thigh/leg/foot" and the second "*_left"; the
# paper (Table I) calls the first one the right leg.
WALKER2D = Robot(
    name="walker2d",
    xml_path=_gymnasium_asset("walker2d_v5.xml"),
    gym_id="Walker2d-v5",
    task=_task("Walker2d-v5"),
    paper_pop_size=14,
    part_names={
        "torso_geom": "torso",
        "thigh_geom": "right thigh",
        "leg_geom": "right leg",
        "foot_geom": "right foot",
        "thigh_left_geom": "left thigh",
        "leg_left_geom": "left leg",
        "foot_left_geom": "left foot",
    },
    arena_bytes=BUILTIN_ARENA_BYTES,
)

# The paper's Table II follows Gymnasium's body names front_left_leg, front_right_leg,
# back_leg, right_back_leg (in this order). Geometrically (x forward, y left) these hips sit
# front-left, back-left, back-right and front-right: see the README.
ANT = Robot(
    name="ant",
    xml_path=_gymnasium_asset("ant.xml"),
    gym_id="Ant-v5",
    task=_task("Ant-v5"),
    paper_pop_size=26,
    part_names={
        "torso_geom": "torso",
        "aux_1_geom": "left front thigh",
        "left_leg_geom": "left front leg",
        "left_ankle_geom": "left front foot",
        "aux_2_geom": "right front thigh",
        "right_leg_geom": "right front leg",
        "right_ankle_geom": "right front foot",
        "aux_3_geom": "left back thigh",
        "back_leg_geom": "left back leg",
        "third_ankle_geom": "left back foot",
        "aux_4_geom": "right back thigh",
        "rightback_leg_geom": "right back leg",
        "fourth_ankle_geom": "right back foot",
    },
    arena_bytes=BUILTIN_ARENA_BYTES,
)

HUMANOID = Robot(
    name="humanoid",
    xml_path=_gymnasium_asset("humanoid.xml"),
    gym_id="Humanoid-v5",
    task=_task("Humanoid-v5"),
    paper_pop_size=38,
    part_names={
        "torso1": "torso",
        "head": "head",
        "uwaist": "upper waist",
        "lwaist": "lower waist",
        "butt": "pelvis",
        "right_thigh1": "right thigh",
        "right_shin1": "right leg",
        "right_foot": "right foot",
        "left_thigh1": "left thigh",
        "left_shin1": "left leg",
        "left_foot": "left foot",
        "right_uarm1": "right upper arm",
        "right_larm": "right lower arm",
        "right_hand": "right hand",
        "left_uarm1": "left upper arm",
        "left_larm": "left lower arm",
        "left_hand": "left hand",
    },
    arena_bytes=BUILTIN_ARENA_BYTES,
)

DMC_WALKER = Robot(
    name="dmc-walker",
    xml_path=_dm_control_suite_asset("walker.xml"),
    gym_id=None,
    task=DMCWalkerTask,
    paper_pop_size=14,  # as Walker2d: the same seven parts
    part_names={
        "torso": "torso",
        "right_thigh": "right thigh",
        "right_leg": "right leg",
        "right_foot": "right foot",
        "left_thigh": "left thigh",
        "left_leg": "left leg",
        "left_foot": "left foot",
    },
    arena_bytes=BUILTIN_ARENA_BYTES,
)

# Gymnasium's Hopper-v5 and HalfCheetah-v5: the same LocomotionTask as the others, registered the
# way a user registers a robot (a Robot with its MJCF, task and Gymnasium id)
HOPPER = Robot(
    name="hopper",
    xml_path=_gymnasium_asset("hopper.xml"),
    gym_id="Hopper-v5",
    task=_task("Hopper-v5"),
    part_names={"torso_geom": "torso", "thigh_geom": "thigh", "leg_geom": "leg", "foot_geom": "foot"},
    arena_bytes=BUILTIN_ARENA_BYTES,
)

HALF_CHEETAH = Robot(
    name="halfcheetah",
    xml_path=_gymnasium_asset("half_cheetah.xml"),
    gym_id="HalfCheetah-v5",
    task=_task("HalfCheetah-v5"),
    part_names={
        "torso": "torso",
        "head": "head",
        "bthigh": "back thigh",
        "bshin": "back shin",
        "bfoot": "back foot",
        "fthigh": "front thigh",
        "fshin": "front shin",
        "ffoot": "front foot",
    },
    arena_bytes=BUILTIN_ARENA_BYTES,
)


@dataclass
class V4LocomotionTask(LocomotionTask):
    """A :class:`LocomotionTask` rewarded as Gymnasium's v4 envs (and gym's v3) reward it: with
    ``terminate_when_unhealthy`` the healthy reward comes on every step, the one that ends the
    episode included (``float(is_healthy or terminate_when_unhealthy) * healthy_reward``; v5
    gives it only while healthy, so a v4 episode that falls earns ``healthy_reward`` more)."""

    def reward(self, s, action, velocity, healthy):
        if self.terminate_when_unhealthy:
            healthy = np.ones_like(healthy)
        return super().reward(s, action, velocity, healthy)


#: Gymnasium's Walker2d-v4 and Hopper-v4 (gym's v3 envs on the mujoco bindings) as configurations of
#: :class:`V4LocomotionTask`: the v4 env's ``__init__``, ``is_healthy``, ``_get_obs`` and
#: ``reset_model`` hold the same values as v5's (:data:`~torchrl_abs.robots.tasks.GYMNASIUM_TASKS`);
#: what differs is the reward of the falling step and, for Walker2d, the XML (walker2d.xml's right
#: foot has friction 0.9, v5's 1.9). ``tests/test_zoo.py`` checks them against Gymnasium's v4 envs.
GYMNASIUM_V4_TASKS: dict[str, dict] = {
    "Walker2d-v4": dict(GYMNASIUM_TASKS["Walker2d-v5"]),
    "Hopper-v4": dict(GYMNASIUM_TASKS["Hopper-v5"]),
}


def _v4_task(name: str) -> Callable[..., object]:
    """The task factory of a Gymnasium v4 id of :data:`GYMNASIUM_V4_TASKS`."""

    def make(**overrides):
        return V4LocomotionTask(**{**GYMNASIUM_V4_TASKS[name], **overrides})

    make.__qualname__ = name
    return make


# The RL Zoo's Walker2d-v3 / Hopper-v3 agents: gym's v3 envs ran these XMLs through mujoco-py
# (MuJoCo 2.x); Gymnasium's v4 envs run them through the mujoco bindings, as these robots do
WALKER2D_V3 = Robot(
    name="walker2d-v3",
    xml_path=_gymnasium_asset("walker2d.xml"),
    gym_id="Walker2d-v4",
    task=_v4_task("Walker2d-v4"),
    paper_pop_size=14,
    part_names=dict(WALKER2D.part_names),
    arena_bytes=BUILTIN_ARENA_BYTES,
)

HOPPER_V3 = Robot(
    name="hopper-v3",
    xml_path=_gymnasium_asset("hopper.xml"),
    gym_id="Hopper-v4",
    task=_v4_task("Hopper-v4"),
    part_names=dict(HOPPER.part_names),
    arena_bytes=BUILTIN_ARENA_BYTES,
)

#: the built-in robots, in the order ``robot_names()`` lists them
BUILTIN_ROBOTS: tuple[Robot, ...] = (
    WALKER2D,
    ANT,
    HUMANOID,
    DMC_WALKER,
    HOPPER,
    HALF_CHEETAH,
    WALKER2D_V3,
    HOPPER_V3,
)

for _robot in BUILTIN_ROBOTS:
    register_robot(_robot, validate=False)  # their files are the installed packages' own: checked by the tests
