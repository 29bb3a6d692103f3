"""One home for the package's lazy exports (PEP 562): a subpackage names where each of its public
names lives, and the module holding it is imported the first time the name is used.

So ``from torchrl_abs.attack import AttackConfig`` loads the attack's settings without the search,
TorchRL or MuJoCo, and ``--help`` of every command line parses before those libraries load::

    _LAZY = {"AttackConfig": "config", "run_attack": "run"}
    __all__ = sorted(_LAZY)
    __getattr__, __dir__ = lazy.attach(__name__, _LAZY)
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping


def attach(
    package: str, table: Mapping[str, str], *, submodules: bool = False
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``: ``table`` maps each lazy name to the submodule
    (relative to ``package``) that defines it; ``submodules``: any other public name is tried as a
    subpackage not imported yet (``torchrl_abs.robots``). A name found neither way raises
    AttributeError, as a module's missing attribute does."""

    def __getattr__(name: str) -> object:
        if name in table:
            return getattr(importlib.import_module(f"{package}.{table[name]}"), name)
        if submodules and not name.startswith("_"):
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as e:
                if e.name != f"{package}.{name}":
                    raise
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        namespace = vars(sys.modules[package])
        return sorted({*namespace, *namespace.get("__all__", ()), *table})

    return __getattr__, __dir__
