"""The paper's epsilon sweep: attacks at eps in {0, 0.01, 0.05, 0.1} x {length, thickness}.

    python recipes/sweep.py --robot walker2d                     # quick attacks, out: runs/sweep-walker2d
    python recipes/sweep.py --robot walker2d --preset paper --out runs/sweep-w

A thin command line over :func:`torchrl_abs.sweep.run_sweep` (see that module).
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering; must precede importing mujoco

from torchrl_abs.cli.sweep import main

if __name__ == "__main__":
    sys.exit(main())
