"""Adversarial body-shape search (Azakami et al., SMC 2022, Algorithm 1) against a fixed policy.

    python recipes/de_attack.py                                   # quick attack on the shipped Walker2d policy
    python recipes/de_attack.py --robot walker2d --attack length --eps 0.05 --preset paper --out runs/w-len
    python recipes/de_attack.py --resume runs/w-len              # continue a killed run
    python recipes/de_attack.py --optimizer cmaes --out runs/w-cma   # baselines: random | cmaes
    python recipes/de_attack.py --help                           # every option with its default

A thin command line over :func:`torchrl_abs.attack.run_attack` (see torchrl_abs/cli/attack.py).
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering; must precede importing mujoco

from torchrl_abs.cli.attack import main

if __name__ == "__main__":
    sys.exit(main())
