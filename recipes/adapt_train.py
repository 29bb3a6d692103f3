"""Train a policy blind to its body that estimates it from its own history (Rapid Motor Adaptation).

    python recipes/adapt_train.py --teacher walker2d-robust --out runs/walker2d-adaptive
    python recipes/adapt_train.py --out runs/walker2d-adaptive --resume   # continue a killed run

The teacher is a policy that observes its body (``ppo_train.py --observe-body true``); the run
trains the estimator that replaces the body in its observation. A thin command line over
:func:`torchrl_abs.training.adaptation.train_adaptive` (:mod:`torchrl_abs.cli.adapt`).
"""

from __future__ import annotations

import sys

from torchrl_abs.cli.adapt import main

if __name__ == "__main__":
    sys.exit(main())
