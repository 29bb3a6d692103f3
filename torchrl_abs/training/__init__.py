"""PPO training as a library: :func:`train` returns the policy and its metrics, with or without a
run folder; the body sampler and the in-training adversary are pluggable parts.

=====================  =====================================================================
:mod:`.config`         :class:`PPOConfig` (PPO, env and morphology settings), presets, checks
:mod:`.loop`           :func:`run_training`: the loop itself, writing no file (callbacks)
:mod:`.adversary`      the in-training adversary of ``--morph adversarial``
:mod:`.envs`           the envs a run collects from, its TorchRL logger
:mod:`.run`            :func:`train` / :func:`train_ppo`: run folders, resume, ``--init-from``
:mod:`.adaptive`       :func:`train_adaptive`: the body estimator of a policy blind to its body
=====================  =====================================================================

Its command line is ``recipes/ppo_train.py`` (:mod:`torchrl_abs.cli.train`).
"""

from torchrl_abs.training.adaptive import AdaptConfig, AdaptResult, train_adaptive
from torchrl_abs.training.adversary import Adversary, attack_config, make_adversary
from torchrl_abs.training.config import (
    HYPERPARAMETER_PRESETS,
    PAPER_HYPERPARAMETERS,
    EnvSettings,
    MorphSettings,
    PPOConfig,
    PPOSettings,
    preset_values,
    read_archive_body,
)
from torchrl_abs.training.envs import body_settings, make_logger, make_train_env
from torchrl_abs.training.loop import ReturnScaler, TrainResult, make_sampler, run_training, widen_inputs
from torchrl_abs.training.run import RESUMABLE, RUN_KIND, load_init_state, train, train_ppo, write_history

__all__ = [
    "HYPERPARAMETER_PRESETS",
    "PAPER_HYPERPARAMETERS",
    "RESUMABLE",
    "RUN_KIND",
    "AdaptConfig",
    "AdaptResult",
    "Adversary",
    "EnvSettings",
    "MorphSettings",
    "PPOConfig",
    "PPOSettings",
    "ReturnScaler",
    "TrainResult",
    "attack_config",
    "body_settings",
    "load_init_state",
    "make_adversary",
    "make_logger",
    "make_sampler",
    "make_train_env",
    "preset_values",
    "read_archive_body",
    "run_training",
    "train",
    "train_adaptive",
    "train_ppo",
    "widen_inputs",
    "write_history",
]
