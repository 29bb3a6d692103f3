"""torchrl-abs: adversarial body-shape search for legged robots, on TorchRL.

Every name loads on first use (the body-shape model and the robots MuJoCo, the envs, policies,
evaluation and optimisers TorchRL), so ``import torchrl_abs`` and every command's ``--help``
stay light.
"""

from __future__ import annotations

import importlib
import os
import sys

# Offscreen rendering on a machine without a display (a server, CI): MuJoCo picks its OpenGL
# backend when it is imported, from MUJOCO_GL. The recipes set egl; a library user gets the same
# unless they chose a backend, have a display, or imported mujoco before this package.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY") and "mujoco" not in sys.modules:
    os.environ["MUJOCO_GL"] = "egl"

from torchrl_abs.version import __version__

_LAZY = {
    "ATTACKS": "torchrl_abs.morphology",
    "BodyShapeSpace": "torchrl_abs.morphology",
    "Part": "torchrl_abs.morphology",
    "body_model": "torchrl_abs.morphology",
    "Robot": "torchrl_abs.robots",
    "get_robot": "torchrl_abs.robots",
    "register_robot": "torchrl_abs.robots",
    "robot_names": "torchrl_abs.robots",
    "load_policy": "torchrl_abs.policies",
    "save_policy": "torchrl_abs.policies",
    "MultiBodyEnv": "torchrl_abs.envs",
    "MorphologyTransform": "torchrl_abs.envs",
    "Evaluator": "torchrl_abs.evaluation",
    "DifferentialEvolution": "torchrl_abs.evolution",
    "CMAES": "torchrl_abs.evolution",
    "RandomSearch": "torchrl_abs.evolution",
    "AttackConfig": "torchrl_abs.attack",
    "AttackResult": "torchrl_abs.attack",
    "run_attack": "torchrl_abs.attack",
}

__all__ = [
    "ATTACKS",
    "CMAES",
    "AttackConfig",
    "AttackResult",
    "BodyShapeSpace",
    "DifferentialEvolution",
    "Evaluator",
    "MorphologyTransform",
    "MultiBodyEnv",
    "Part",
    "RandomSearch",
    "Robot",
    "__version__",
    "body_model",
    "get_robot",
    "load_policy",
    "register_robot",
    "robot_names",
    "run_attack",
    "save_policy",
]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    if not name.startswith("_"):  # a subpackage not imported yet: torchrl_abs.robots, ...
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module 'torchrl_abs' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
