"""PPO training as a library: :func:`train` returns the policy and its metrics, with or without a
run folder; the body sampler and the in-training adversary are pluggable parts.

=====================  =====================================================================
:mod:`.config`         :class:`PPOConfig` (PPO, env and morphology settings), presets, checks
:mod:`.loop`           :func:`run_training`: the loop itself, writing no file (callbacks)
:mod:`.adversary`      the in-training adversary of ``--morph adversarial``
:mod:`.envs`           the envs a run collects from, its TorchRL logger
:mod:`.run`            :func:`train` / :func:`train_ppo`: run folders, resume, ``--init-from``
:mod:`.adaptation`     :func:`train_adaptive`: the body estimator of a policy blind to its body
=====================  =====================================================================

Its command line is ``recipes/ppo_train.py`` (:mod:`torchrl_abs.cli.train`).
"""

from torchrl_abs import lazy

#: where each name lives, imported on first use: the settings (:mod:`.config`, what the command
#: lines are built from) load without TorchRL, torch or MuJoCo
_LAZY = {
    "AdaptConfig": "config",
    "AdaptResult": "adaptation",
    "train_adaptive": "adaptation",
    "Adversary": "adversary",
    "attack_config": "adversary",
    "make_adversary": "adversary",
    "HYPERPARAMETER_PRESETS": "config",
    "PAPER_HYPERPARAMETERS": "config",
    "EnvSettings": "config",
    "MorphSettings": "config",
    "PPOConfig": "config",
    "PPOSettings": "config",
    "preset_values": "config",
    "read_archive_body": "config",
    "body_settings": "envs",
    "make_logger": "envs",
    "make_train_env": "envs",
    "ReturnScaler": "loop",
    "TrainResult": "loop",
    "make_sampler": "loop",
    "run_training": "loop",
    "widen_inputs": "loop",
    "RESUMABLE": "run",
    "RUN_KIND": "run",
    "load_init_state": "run",
    "train": "run",
    "train_ppo": "run",
    "write_history": "run",
}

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


__getattr__, __dir__ = lazy.attach(__name__, _LAZY)
