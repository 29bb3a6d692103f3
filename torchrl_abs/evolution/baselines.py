"""Baselines with DE's ask/tell interface: random search and CMA-ES (the ``cma`` library).

Both minimise in the box ``[-eps, eps]^dim``, ask ``pop_size`` candidates per generation
and keep the best candidate seen. Their state checkpoints as plain tensors: CMA-ES is
restored by replaying its recorded (candidates, fitness) history from the seed, which
reproduces ``cma``'s internal state exactly without unpickling anything.
"""

from __future__ import annotations

import cma
import numpy as np
import torch
from tensordict import TensorDict

from torchrl_abs.evolution.de import checked_fitness

__all__ = ["CMAES", "RandomSearch"]


class _Tracker:
    def _init_tracking(self, dim: int, eps: float, pop_size: int) -> None:
        if dim < 1:
            raise ValueError(f"dim must be >= 1, got {dim}")
        if not eps > 0:
            raise ValueError(f"eps must be > 0, got {eps}")
        if pop_size < 2:
            raise ValueError(f"pop_size must be >= 2, got {pop_size}")
        self.dim, self.eps, self.pop_size = int(dim), float(eps), int(pop_size)
        self.best_delta = torch.zeros(self.dim, dtype=torch.float64)
        self.best_fitness = float("inf")
        self.generation = 0
        self.evaluations = 0
        self._pending: TensorDict | None = None

    def _candidates(self, deltas: torch.Tensor) -> TensorDict:
        n = len(deltas)
        return TensorDict(
            {"delta": deltas, "index": torch.arange(n), "is_trial": torch.ones(n, dtype=torch.bool)}, batch_size=[n]
        )

    def _check_tell(self, candidates: TensorDict) -> torch.Tensor:
        fit = checked_fitness(self._pending, candidates)
        best = int(torch.argmin(fit))
        if float(fit[best]) < self.best_fitness:
            self.best_fitness, self.best_delta = float(fit[best]), self._pending["delta"][best].clone()
        self.evaluations += len(fit)
        self.generation += 1
        return fit

    def _tracking_state(self) -> dict:
        return {
            "best_delta": self.best_delta,
            "best_fitness": self.best_fitness,
            "generation": self.generation,
            "evaluations": self.evaluations,
        }

    def _load_tracking_state(self, state: dict) -> None:
        self.best_delta, self.best_fitness = state["best_delta"].clone(), float(state["best_fitness"])
        self.generation, self.evaluations = int(state["generation"]), int(state["evaluations"])
        self._pending = None


class RandomSearch(_Tracker):
    """Uniform samples from the eps-box, ``pop_size`` per generation."""

    def __init__(self, dim: int, eps: float, pop_size: int, *, seed: int = 0):
        self._init_tracking(dim, eps, pop_size)
        self._gen = torch.Generator().manual_seed(int(seed))

    def ask(self) -> TensorDict:
        if self._pending is None:
            u = torch.rand((self.pop_size, self.dim), generator=self._gen, dtype=torch.float64)
            self._pending = self._candidates((u * 2 - 1) * self.eps)
        return self._pending.clone()

    def tell(self, candidates: TensorDict) -> None:
        self._check_tell(candidates)
        self._pending = None

    def state_dict(self) -> dict:
        return {**self._tracking_state(), "rng": self._gen.get_state()}

    def load_state_dict(self, state: dict) -> None:
        self._load_tracking_state(state)
        self._gen.set_state(state["rng"])


class CMAES(_Tracker):
    """Bounded CMA-ES from ``cma`` (starts at ``x0``, by default delta = 0, with sigma0 =
    ``sigma0_frac * eps``; an ``x0`` on the box's face, such as a vertex, is moved a hair inside)."""

    def __init__(self, dim: int, eps: float, pop_size: int, *, seed: int = 0, sigma0_frac: float = 0.3, x0=None):
        self._init_tracking(dim, eps, pop_size)
        self._seed, self._sigma0 = int(seed), float(sigma0_frac) * self.eps
        self._x0 = np.zeros(self.dim) if x0 is None else np.asarray(x0, dtype=np.float64).reshape(-1)
        if self._x0.shape != (self.dim,) or not np.isfinite(self._x0).all():
            raise ValueError(f"x0 must be {self.dim} finite values, got {x0!r}")
        self._x0 = np.clip(self._x0, -self.eps * (1 - 1e-6), self.eps * (1 - 1e-6))
        self._cma = cma
        self._history: list[tuple[torch.Tensor, torch.Tensor]] = []
        self._es = self._new_es()

    def _new_es(self):
        rng = np.random.default_rng(self._seed)  # own stream: cma's default is numpy's global one
        opts = {
            "bounds": [-self.eps, self.eps],
            "popsize": self.pop_size,
            "seed": self._seed + 1,  # cma treats seed 0 as "random"
            "randn": lambda *shape: rng.standard_normal(shape),
            "verbose": -9,
        }
        return self._cma.CMAEvolutionStrategy(self._x0.copy(), self._sigma0, opts)

    def ask(self) -> TensorDict:
        if self._pending is None:
            x = np.asarray(self._es.ask(), dtype=np.float64)
            self._pending = self._candidates(torch.as_tensor(x).clamp(-self.eps, self.eps))
            self._raw = x
        return self._pending.clone()

    def tell(self, candidates: TensorDict) -> None:
        fit = self._check_tell(candidates)
        self._es.tell(list(self._raw), fit.tolist())
        self._history.append((torch.as_tensor(self._raw), fit.clone()))
        self._pending = None

    def state_dict(self) -> dict:
        return {
            **self._tracking_state(),
            "history_x": [x for x, _ in self._history],
            "history_f": [f for _, f in self._history],
        }

    def load_state_dict(self, state: dict) -> None:
        self._es = self._new_es()
        self._history = []
        for x, f in zip(state["history_x"], state["history_f"], strict=True):
            asked = np.asarray(self._es.ask(), dtype=np.float64)
            if not np.allclose(asked, x.numpy(), rtol=0, atol=1e-12):
                raise ValueError("CMA-ES replay diverged from the recorded history (different cma version?)")
            self._es.tell(list(asked), f.tolist())
            self._history.append((x, f))
        self._load_tracking_state(state)
