"""Black-box optimisers with an ask/tell interface on TensorDict populations."""

from torchrl_abs.choices import OPTIMIZERS
from torchrl_abs.evolution.baselines import CMAES, RandomSearch
from torchrl_abs.evolution.de import DifferentialEvolution

__all__ = ["CMAES", "OPTIMIZERS", "DifferentialEvolution", "RandomSearch", "make_optimizer"]


def make_optimizer(name: str, dim: int, eps: float, pop_size: int, *, seed: int = 0, **kwargs):
    """``"de"`` (kwargs: mutation, crossover, bounds, reevaluate_target, init, init_population),
    ``"random"`` or ``"cmaes"`` (kwargs: x0, the start of its mean)."""
    if name == "de":
        return DifferentialEvolution(dim, eps, pop_size, seed=seed, **kwargs)
    if name == "random":
        return RandomSearch(dim, eps, pop_size, seed=seed)
    if name == "cmaes":
        return CMAES(dim, eps, pop_size, seed=seed, **kwargs)
    raise ValueError(f"optimizer must be one of {list(OPTIMIZERS)}, got {name!r}")
