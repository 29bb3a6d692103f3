"""Robots: the registry (data that every other layer reads), the locomotion tasks, the built-in
robots and Unitree's humanoids.

The layer sits below the body-shape models (:mod:`torchrl_abs.morphology`) and the envs: its
modules import nothing of the package but :mod:`torchrl_abs.mjcf`.

===========================  ==================================================================
:mod:`.registry`             :class:`Robot`, :class:`Link` and the registry (``get_robot`` ...)
:mod:`.tasks`                the locomotion tasks (Gymnasium v5 terms, dm_control walker, PD)
:mod:`.builtin`              Gymnasium's and dm_control's robots, registered on import
:mod:`.unitree`              Unitree's H1, H1-2 and G1, registered from a user's clone
===========================  ==================================================================
"""

from torchrl_abs.robots import builtin
from torchrl_abs.robots.registry import (
    PROVIDED_ROBOTS,
    Link,
    Robot,
    check_initial_health,
    get_robot,
    get_task,
    load_robot_modules,
    prepare_robot,
    provide_robot,
    register_robot,
    robot_names,
    simulated_robots,
    validate_robot,
)

__all__ = [
    "PROVIDED_ROBOTS",
    "Link",
    "Robot",
    "builtin",
    "check_initial_health",
    "get_robot",
    "get_task",
    "load_robot_modules",
    "prepare_robot",
    "provide_robot",
    "register_robot",
    "robot_names",
    "simulated_robots",
    "validate_robot",
]
