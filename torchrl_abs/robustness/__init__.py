"""The robustness protocol as a library: policies compared under body-shape attack, a robustness
card per policy and eps.

    >>> from torchrl_abs.robustness import RobustnessConfig, run_protocol
    >>> config = RobustnessConfig(policies={"vanilla": "walker2d"}, eps=(0.05,), quick=True)
    >>> result = run_protocol(config, "runs/card")                                   # doctest: +SKIP
    >>> print(result.page("vanilla", 0.05))                                           # doctest: +SKIP

=====================  =====================================================================
:mod:`.config`         :class:`RobustnessConfig` (every setting, the budgets), its checks
:mod:`.protocol`       :func:`run_protocol`, :class:`ProtocolResult`: the folder, rows, cards
:mod:`.measures`       the measures of one policy at one eps, each a file of the keyed cache
:mod:`.table`          ``table.md`` and ``protocol.png``
=====================  =====================================================================

Its command line is ``recipes/robustness.py`` (:mod:`torchrl_abs.cli.robustness`), built from the
config's fields.
"""

from torchrl_abs import lazy

#: where each name lives, imported on first use: the settings (:mod:`.config`, what the command
#: line is built from) load without TorchRL, torch or MuJoCo
_LAZY = {
    "BUDGETS": "config",
    "FULL": "config",
    "QUICK": "config",
    "RUN_KIND": "config",
    "RobustnessConfig": "config",
    "parse_policies": "config",
    "MERGE_MATCH": "protocol",
    "ProtocolResult": "protocol",
    "run_protocol": "protocol",
    "Measure": "measures",
    "KINDS": "table",
    "LABELS": "table",
    "markdown_table": "table",
    "plot": "table",
}

__all__ = [
    "BUDGETS",
    "FULL",
    "KINDS",
    "LABELS",
    "MERGE_MATCH",
    "QUICK",
    "RUN_KIND",
    "Measure",
    "ProtocolResult",
    "RobustnessConfig",
    "markdown_table",
    "parse_policies",
    "plot",
    "run_protocol",
]


__getattr__, __dir__ = lazy.attach(__name__, _LAZY)
