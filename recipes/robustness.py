"""Compare policies under body-shape attack: clean, random bodies, a fresh attack, another's adversarial body.

    python recipes/robustness.py --policy vanilla=walker2d --policy robust=runs/walker2d-uniform/policy.pt \\
        --out runs/robustness

A thin command line over :mod:`torchrl_abs.cli.robustness` (the library: :func:`torchrl_abs.robustness.run_protocol`).
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering (the cards' pictures); must precede importing mujoco

from torchrl_abs.cli.robustness import main

if __name__ == "__main__":
    sys.exit(main())
