"""Train a PPO walker with TorchRL on the batched multi-body env.

    python recipes/ppo_train.py --robot walker2d                # tuned preset (about 45 min here)
    python recipes/ppo_train.py --robot ant --preset paper      # the paper's hyperparameters
    python recipes/ppo_train.py --robot walker2d --out runs/w --resume   # continue a killed run
    python recipes/ppo_train.py --robot walker2d --env parallel --num-worlds 8   # TorchRL ParallelEnv

The run folder gets: config.json, checkpoint.pt (every --checkpoint-every iterations),
history.csv and curve.png (training and evaluation returns), TorchRL logger output under
logs/, and at the end policy.pt: one file that ``torchrl_abs.load_policy(path)`` loads.
A thin command line over :func:`torchrl_abs.training.train` (:mod:`torchrl_abs.cli.train`).
"""

from __future__ import annotations

import sys

from torchrl_abs.cli.train import main

if __name__ == "__main__":
    sys.exit(main())
