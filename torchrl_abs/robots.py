"""The robot registry: everything the package knows about a robot, in one place.

A robot is an MJCF file read as it is installed (Gymnasium's and dm_control's files are
read, never modified), the locomotion task its worlds run (observation, reward, termination),
the Gymnasium id of that task when there is one, the paper's DE population size, and a table
of display names for its geoms so that reports use the names of the paper's tables ("right
thigh", "left back foot", ...). Which parts exist, their lengths and thicknesses are derived
from the MJCF itself by :mod:`torchrl_abs.morphology`; nothing here is a hand-typed
coordinate. The batched env, training, the attack and the benchmarks all read this registry.

Adding a robot::

    >>> from torchrl_abs.robots import Robot, register_robot
    >>> register_robot(Robot(name="my-hopper", xml_path="/path/to/hopper.xml"))  # doctest: +SKIP
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["Robot", "get_robot", "register_robot", "robot_names", "simulated_robots"]


def _gymnasium_asset(filename: str) -> Callable[[], str]:
    def path() -> str:
        import gymnasium

        return os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", filename)

    return path


def _task(class_name: str) -> Callable[..., object]:
    """A lazy factory of one of :mod:`torchrl_abs.envs.tasks`' tasks (that module imports the
    morphology, which imports this registry)."""

    def make(**overrides):
        from torchrl_abs.envs import tasks

        return getattr(tasks, class_name)(**overrides)

    make.__qualname__ = class_name
    return make


def _dm_control_suite_asset(filename: str) -> Callable[[], str]:
    def path() -> str:
        import dm_control.suite

        return os.path.join(os.path.dirname(dm_control.suite.__file__), filename)

    return path


@dataclass(frozen=True)
class Robot:
    """One robot: its MJCF and the display names of its parts.

    Args:
        name: registry key, e.g. ``"walker2d"``.
        xml_path: path of the MJCF file, or a callable returning it (resolved lazily so that
            importing this module does not import gymnasium or dm_control).
        part_names: geom name -> display name. Geoms not listed keep their MJCF name with
            underscores turned into spaces. Order of parts is always the MJCF order.
        gym_id: the Gymnasium id whose task this robot runs (``None`` if none).
        exclude_geoms: geoms that are not body parts (e.g. decorations).
        task: factory ``task(**overrides) -> Task`` of the locomotion task the batched env
            runs for this robot (``None``: the robot has a body-shape model but no task, so it
            can be drawn and exported, not simulated, trained or attacked).
        paper_pop_size: the DE population size of the paper's experiments (2 x its thickness
            dimensions); ``None``: the attack uses 2 x the dimensions of the searched space.
    """

    name: str
    xml_path: str | Callable[[], str]
    part_names: dict[str, str] = field(default_factory=dict)
    gym_id: str | None = None
    exclude_geoms: tuple[str, ...] = ()
    task: Callable[..., object] | None = None
    paper_pop_size: int | None = None

    def make_task(self, **overrides):
        """The robot's task with keyword overrides of its constants (ValueError without one)."""
        if self.task is None:
            raise ValueError(f"robot {self.name!r} has no task: register it with Robot(task=...) to simulate it")
        return self.task(**overrides)

    def resolve_xml_path(self) -> str:
        path = self.xml_path() if callable(self.xml_path) else self.xml_path
        if not os.path.isfile(path):
            raise FileNotFoundError(f"MJCF file of robot {self.name!r} not found: {path}")
        return path

    def display_name(self, geom_name: str) -> str:
        return self.part_names.get(geom_name, geom_name.replace("_", " "))


# Gymnasium's Walker2d names its first leg "thigh/leg/foot" and the second "*_left"; the
# paper (Table I) calls the first one the right leg.
WALKER2D = Robot(
    name="walker2d",
    xml_path=_gymnasium_asset("walker2d_v5.xml"),
    gym_id="Walker2d-v5",
    task=_task("Walker2dTask"),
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
)

# The paper's Table II follows Gymnasium's body names front_left_leg, front_right_leg,
# back_leg, right_back_leg (in this order). Geometrically (x forward, y left) these hips sit
# front-left, back-left, back-right and front-right: see the README.
ANT = Robot(
    name="ant",
    xml_path=_gymnasium_asset("ant.xml"),
    gym_id="Ant-v5",
    task=_task("AntTask"),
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
)

HUMANOID = Robot(
    name="humanoid",
    xml_path=_gymnasium_asset("humanoid.xml"),
    gym_id="Humanoid-v5",
    task=_task("HumanoidTask"),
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
)

DMC_WALKER = Robot(
    name="dmc-walker",
    xml_path=_dm_control_suite_asset("walker.xml"),
    gym_id=None,
    task=_task("DMCWalkerTask"),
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
)

_REGISTRY: dict[str, Robot] = {r.name: r for r in (WALKER2D, ANT, HUMANOID, DMC_WALKER)}


def robot_names() -> list[str]:
    """Names of the registered robots."""
    return list(_REGISTRY)


def simulated_robots() -> list[str]:
    """Names of the registered robots that have a task (the batched env can run them)."""
    return [name for name, robot in _REGISTRY.items() if robot.task is not None]


def get_robot(name: str | Robot) -> Robot:
    """Look a robot up by name (a :class:`Robot` is returned as it is)."""
    if isinstance(name, Robot):
        return name
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"robot must be one of {robot_names()}, got {name!r}") from None


def register_robot(robot: Robot, *, overwrite: bool = False) -> Robot:
    """Add a robot to the registry so that it can be addressed by name."""
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a Robot, got {type(robot).__name__}")
    if robot.name in _REGISTRY and not overwrite:
        raise ValueError(f"robot {robot.name!r} is already registered (pass overwrite=True)")
    _REGISTRY[robot.name] = robot
    return robot
