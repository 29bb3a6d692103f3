"""torchrl-abs: adversarial body-shape search for legged robots, on TorchRL."""

from torchrl_abs.morphology import ATTACKS, BodyShapeSpace, Part, body_model
from torchrl_abs.robots import Robot, get_robot, register_robot, robot_names

__version__ = "0.1.0"

__all__ = [
    "ATTACKS",
    "BodyShapeSpace",
    "Part",
    "Robot",
    "body_model",
    "get_robot",
    "register_robot",
    "robot_names",
]
