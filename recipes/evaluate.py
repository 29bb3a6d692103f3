"""Evaluate a policy on its robot's task: return, velocity and fall rate with intervals.

    python recipes/evaluate.py --policy walker2d                      # the shipped policy, 500 episodes
    python recipes/evaluate.py --policy runs/ppo-ant-0/policy.pt --episodes 200 --deterministic
    python recipes/evaluate.py --policy humanoid --json runs/humanoid-eval.json

A thin command line over :func:`torchrl_abs.cli.evaluate.evaluate` (:mod:`torchrl_abs.cli.evaluate_command`).
"""

from __future__ import annotations

import sys

from torchrl_abs.cli.evaluate_command import main

if __name__ == "__main__":
    sys.exit(main())
