"""``python -m torchrl_abs``: the package's commands (:mod:`torchrl_abs.cli.main`)."""

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering; before mujoco is imported

from torchrl_abs.cli.main import main

if __name__ == "__main__":
    sys.exit(main())
