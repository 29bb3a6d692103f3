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

from torchrl_abs.attack.checks import Checked, preflight
from torchrl_abs.attack.config import BUDGET_PRESETS, AttackConfig
from torchrl_abs.attack.run import (
    RUN_KIND,
    AttackResult,
    episode_seeds,
    final_evaluation,
    load_config,
    make_evaluator,
    reduction,
    run_attack,
)
from torchrl_abs.attack.selection import Archive, select_heldout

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
