"""torchrl-abs: adversarial body-shape search for legged robots, on TorchRL.

Every name loads on first use (the body-shape model and the robots MuJoCo, the envs, policies,
evaluation and optimisers TorchRL), so ``import torchrl_abs`` and every command's ``--help``
stay light.
"""

from __future__ import annotations

import os
import sys

# Offscreen rendering on a machine without a display (a server, CI): MuJoCo picks its OpenGL
# backend when it is imported, from MUJOCO_GL. The recipes set egl; a library user gets the same
# unless they chose a backend, have a display, or imported mujoco before this package.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY") and "mujoco" not in sys.modules:
    os.environ["MUJOCO_GL"] = "egl"

from torchrl_abs.lazy import attach
from torchrl_abs.version import __version__

_LAZY = {
    "ATTACKS": "morphology",
    "BodyShapeSpace": "morphology",
    "Part": "morphology",
    "body_model": "morphology",
    "Robot": "robots",
    "get_robot": "robots",
    "register_robot": "robots",
    "robot_names": "robots",
    "load_policy": "policies",
    "save_policy": "policies",
    "MultiBodyEnv": "envs",
    "MorphologyTransform": "envs",
    "Evaluator": "evaluation",
    "DifferentialEvolution": "evolution",
    "CMAES": "evolution",
    "RandomSearch": "evolution",
    "AttackConfig": "attack",
    "AttackResult": "attack",
    "run_attack": "attack",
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


__getattr__, __dir__ = attach(__name__, _LAZY, submodules=True)
