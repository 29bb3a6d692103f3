"""Shipped policies: one <robot>.pt file each, with its training log and curve.

The listing lives here, beside the files, so that a command line lists them without importing
torch (:func:`torchrl_abs.policies.shipped_policies` is this function)."""

from importlib import resources

__all__ = ["shipped_policies"]


def shipped_policies() -> dict[str, str]:
    """Name -> path of the policies shipped inside the package.

    ``<robot>`` is the current policy of a robot; ``<robot>-v<N>`` an earlier one, kept so that
    results measured on it stay reproducible (``load_policy("walker2d-v1")``); ``<robot>-robust``
    one trained against the body-shape attack (``load_policy("walker2d-robust")``).
    """
    return {p.name[: -len(".pt")]: str(p) for p in resources.files(__name__).iterdir() if p.name.endswith(".pt")}
