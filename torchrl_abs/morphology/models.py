"""The body-shape model of each robot: the capsule model (:class:`~.body.BodyModel`) or, for a
robot made of mesh links (``Robot.links``), the mesh-link model (:class:`~.links.LinkBodyModel`)."""

from __future__ import annotations

from torchrl_abs.morphology.base import ShapeModel
from torchrl_abs.morphology.body import BodyModel
from torchrl_abs.morphology.links import LinkBodyModel
from torchrl_abs.robots import Robot, get_robot
from torchrl_abs.robots.registry import ROBOT_CHECKS

__all__ = ["body_model", "make_body_model"]

_CACHE: dict[str, ShapeModel] = {}


def make_body_model(robot: str | Robot) -> ShapeModel:
    """A new body-shape model of a robot: :class:`~torchrl_abs.morphology.links.LinkBodyModel` for
    a robot made of mesh links (``Robot.links``), else :class:`~torchrl_abs.morphology.BodyModel`
    (capsule parts)."""
    robot = get_robot(robot)
    return LinkBodyModel(robot) if robot.links else BodyModel(robot)


def body_model(robot: str | Robot) -> ShapeModel:
    """The body-shape model of a robot (:func:`make_body_model`), cached per robot (read-only:
    share it freely)."""
    robot = get_robot(robot)
    cached = _CACHE.get(robot.name)
    if cached is None or cached.robot is not robot:
        cached = _CACHE[robot.name] = make_body_model(robot)
    return cached


def _check_body_model(robot: Robot) -> None:
    """The registry's check that this layer adds: the robot's body-shape model can be built."""
    make_body_model(robot)


ROBOT_CHECKS.append(_check_body_model)
