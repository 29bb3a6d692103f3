"""The adversarial body-shape attack as a library.

Five lines run the paper's attack on the shipped Walker2d policy::

    >>> from torchrl_abs.attack import AttackConfig, run_attack
    >>> config = AttackConfig(robot="walker2d", attack="length", eps=0.05)   # the quick preset
    >>> result = run_attack(config, out="runs/walker2d-length", progress=True)  # doctest: +SKIP
    >>> print(f"{result.reduction_percent:.1f}% reduction")                   # doctest: +SKIP
    >>> print(result.delta_best_percent)                                       # doctest: +SKIP

:class:`AttackConfig` holds and checks every setting, :func:`run_attack` searches, selects the
reported body on held-out seeds, evaluates it (Eq. 9) and writes the run folder;
:func:`final_evaluation` is the Eq. 9 evaluation on its own.
"""

from torchrl_abs.attack.config import (
    FINAL_SEED_BASE,
    PRESETS,
    SEARCH_SEED_BASE,
    VALIDATION_SEED_BASE,
    AttackConfig,
)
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
    "FINAL_SEED_BASE",
    "PRESETS",
    "RUN_KIND",
    "SEARCH_SEED_BASE",
    "VALIDATION_SEED_BASE",
    "Archive",
    "AttackConfig",
    "AttackResult",
    "episode_seeds",
    "final_evaluation",
    "load_config",
    "make_evaluator",
    "reduction",
    "run_attack",
    "select_heldout",
]
