"""Sim2sim diagnosis: which physical mismatch (mass, friction, joints, actuators, latency) fells a policy first.

    python recipes/diagnose.py --robot walker2d                  # every family, quick attacks
    python recipes/diagnose.py --robot walker2d --families mass friction latency --out runs/diag-w

A thin command line over :func:`torchrl_abs.diagnosis.run_diagnosis` (see that module).
"""

from __future__ import annotations

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering; must precede importing mujoco

from torchrl_abs.cli.diagnose import main

if __name__ == "__main__":
    sys.exit(main())
