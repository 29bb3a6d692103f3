"""The adversarial body-shape attack as a library.

Five lines run the paper's attack on the shipped Walker2d policy::

    >>> from torchrl_abs.attack import AttackConfig, run_attack
    >>> config = AttackConfig(robot="walker2d", attack="length", eps=0.05)   # the quick preset
    >>> result = run_attack(config, out="runs/walker2d-length", progress=True)  # doctest: +SKIP
    >>> print(f"{result.reduction_percent:.1f}% reduction")                   # doctest: +SKIP
    >>> print(result.delta_best_percent)                                       # doctest: +SKIP

:class:`AttackConfig` holds and checks every setting, :func:`preflight` checks it against this
machine (files, memory, the policy, OpenGL) before anything is written, :func:`run_attack` searches, selects the
reported body on held-out seeds, evaluates it (Eq. 9) and writes the run folder;
:func:`final_evaluation` is the Eq. 9 evaluation on its own.
"""

from torchrl_abs import lazy

#: where each name lives, imported on first use: the config alone (``torchrl_abs.attack.config``,
#: what the command line is built from) loads without the search, TorchRL or MuJoCo
_LAZY = {
    "Checked": "checks",
    "preflight": "checks",
    "BUDGET_PRESETS": "config",
    "AttackConfig": "config",
    "RUN_KIND": "run",
    "AttackResult": "run",
    "episode_seeds": "run",
    "final_evaluation": "run",
    "load_config": "run",
    "make_evaluator": "run",
    "reduction": "run",
    "run_attack": "run",
    "Archive": "selection",
    "select_heldout": "selection",
}

__all__ = [
    "BUDGET_PRESETS",
    "RUN_KIND",
    "Archive",
    "AttackConfig",
    "AttackResult",
    "Checked",
    "episode_seeds",
    "final_evaluation",
    "load_config",
    "make_evaluator",
    "preflight",
    "reduction",
    "run_attack",
    "select_heldout",
]


__getattr__, __dir__ = lazy.attach(__name__, _LAZY)
