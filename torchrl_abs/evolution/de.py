"""Differential evolution as an ask/tell optimiser on TensorDict populations.

Exactly Algorithm 1 of Azakami et al. (SMC 2022), best/1/bin:

* initial population ``delta ~ U[-eps, eps]^D`` (NP individuals), evaluated once (or, with
  ``init="vertices"``, random vertices of the box: every component at ``-eps`` or ``+eps``);
* mutation ``v_i = delta_best + F (delta_r1 - delta_r2)`` with ``r1``, ``r2``, ``i`` distinct
  and ``delta_best`` the best individual found so far;
* binomial crossover: ``u_ij = v_ij`` if ``r_ij <= CR`` or ``j == j_r(i)``, else ``delta_ij``;
* the box ``||u||_inf <= eps`` enforced: components out of range are redrawn uniformly in it
  (as scipy does) or clipped;
* greedy selection with ``<=``: the trial replaces its target if its fitness is not worse;
  ``delta_best`` and ``G_min`` follow accepted trials that beat ``G_min``.

``F`` is fixed or dithered ``U(F_lo, F_hi)`` once per generation (scipy's default, which the
paper's code used). The fitness is noisy (a mean of M episodes), so by default the targets
are re-evaluated together with the trials every generation, as Algorithm 1 does
(``reevaluate_target=True``); ``False`` keeps each target's fitness from when it was accepted.

The optimiser knows nothing about robots::

    >>> de = DifferentialEvolution(dim=3, eps=0.05, pop_size=8, seed=0)
    >>> while de.generation < 20:
    ...     cand = de.ask()                          # TensorDict [N]: "delta" (N, 3)
    ...     de.tell(cand.set("fitness", (cand["delta"] ** 2).sum(-1)))
    >>> de.best_delta.shape
    torch.Size([3])
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from torchrl_abs.choices import INITS

__all__ = ["INITS", "DifferentialEvolution", "checked_fitness"]


def checked_fitness(pending: TensorDict | None, candidates: TensorDict) -> torch.Tensor:
    """The (N,) float64 fitness that ``tell`` received, checked against the pending ask.

    Shared by every optimiser's ``tell``: a tell without an ask, without fitness, for other
    candidates than those asked, or with non-finite fitness is an error.
    """
    if pending is None:
        raise RuntimeError("tell() without a pending ask()")
    if "fitness" not in candidates.keys():
        raise ValueError("candidates must carry 'fitness' (N,)")
    if not torch.equal(candidates["delta"], pending["delta"]):
        raise ValueError("tell() got candidates that are not the ones of the last ask()")
    fit = candidates["fitness"].to(torch.float64).reshape(-1)
    if not torch.isfinite(fit).all():
        raise ValueError("fitness must be finite")
    return fit


class DifferentialEvolution:
    """best/1/bin differential evolution, minimising, in the box ``[-eps, eps]^dim``.

    Args:
        dim: D, the number of components of ``delta``.
        eps: half-width of the box.
        pop_size: NP >= 4.
        mutation: ``F`` as a float, or ``(lo, hi)`` to dither ``F ~ U(lo, hi)`` per generation.
        crossover: CR in [0, 1].
        bounds: ``"resample"`` (redraw out-of-box components uniformly) or ``"clip"``.
        init: the initial population: ``"uniform"`` in the box (Algorithm 1) or ``"vertices"``,
            every component at ``-eps`` or ``+eps`` (the sign of the same uniform draw, so
            the random stream is the same). Not in the paper: body-shape attacks find their
            strongest bodies mostly near the faces of the box, and vertices start there.
        reevaluate_target: evaluate the targets again every generation (Algorithm 1).
        seed: seed of the optimiser's own generator.
        init_population: (K, D) individuals, K <= NP, in the box, that replace the first K of
            the uniformly drawn initial population (e.g. adversarial bodies found before, so that
            the search starts from the strongest known body); the rest stays uniform, with the
            same random stream as without them.

    Each :meth:`ask` returns a TensorDict of candidates with ``"delta"`` (N, D), ``"index"``
    (N,) (the individual it belongs to) and ``"is_trial"`` (N,); :meth:`tell` takes the same
    TensorDict with ``"fitness"`` (N,) added. The first ask is the initial population (N = NP);
    later asks are the NP trials, followed by the NP targets if ``reevaluate_target``.
    """

    def __init__(
        self,
        dim: int,
        eps: float,
        pop_size: int,
        *,
        mutation: float | tuple[float, float] = (0.5, 1.0),
        crossover: float = 0.7,
        bounds: str = "resample",
        reevaluate_target: bool = True,
        seed: int = 0,
        init: str = "uniform",
        init_population=None,
    ):
        if dim < 1:
            raise ValueError(f"dim must be >= 1, got {dim}")
        if not eps > 0:
            raise ValueError(f"eps must be > 0, got {eps}")
        if pop_size < 4:
            raise ValueError(f"pop_size must be >= 4 (mutation needs i, r1, r2 distinct), got {pop_size}")
        if isinstance(mutation, (tuple, list)):
            lo, hi = (float(m) for m in mutation)
            if not 0 <= lo <= hi <= 2:
                raise ValueError(f"mutation (lo, hi) must satisfy 0 <= lo <= hi <= 2, got {mutation}")
            self.mutation = (lo, hi)
        else:
            if not 0 <= float(mutation) <= 2:
                raise ValueError(f"mutation must be in [0, 2], got {mutation}")
            self.mutation = float(mutation)
        if not 0 <= crossover <= 1:
            raise ValueError(f"crossover must be in [0, 1], got {crossover}")
        if bounds not in ("resample", "clip"):
            raise ValueError(f"bounds must be one of ['resample', 'clip'], got {bounds!r}")
        if init not in INITS:
            raise ValueError(f"init must be one of {list(INITS)}, got {init!r}")
        self.dim, self.eps, self.pop_size = int(dim), float(eps), int(pop_size)
        self.crossover, self.bounds, self.reevaluate_target = float(crossover), bounds, bool(reevaluate_target)
        self._gen = torch.Generator().manual_seed(int(seed))
        self.population = self._uniform((self.pop_size, self.dim))
        if init == "vertices":
            corner = torch.full_like(self.population, self.eps)
            self.population = torch.where(self.population < 0, -corner, corner)
        if init_population is not None and len(init_population):
            init = torch.as_tensor(init_population, dtype=torch.float64)
            if init.ndim != 2 or init.shape[1] != self.dim or init.shape[0] > self.pop_size:
                raise ValueError(
                    f"init_population must be (K, {self.dim}) with K <= pop_size {self.pop_size}, "
                    f"got shape {tuple(init.shape)}"
                )
            if not torch.isfinite(init).all() or init.abs().max() > self.eps * (1 + 1e-9):
                raise ValueError(f"init_population must lie in the box [-{self.eps:g}, {self.eps:g}]^{self.dim}")
            self.population[: init.shape[0]] = init.clamp(-self.eps, self.eps)
        self.fitness = torch.full((self.pop_size,), float("inf"), dtype=torch.float64)
        self.best_delta = self.population[0].clone()
        self.best_fitness = float("inf")
        self.generation = 0  # mutation generations completed (the initial evaluation is 0)
        self.evaluations = 0
        self._pending: TensorDict | None = None
        self.last_F = float("nan")

    # ------------------------------------------------------------------ helpers
    def _uniform(self, shape) -> torch.Tensor:
        return (torch.rand(shape, generator=self._gen, dtype=torch.float64) * 2 - 1) * self.eps

    def _distinct_pairs(self) -> tuple[torch.Tensor, torch.Tensor]:
        """r1, r2 per individual, with r1, r2 and i distinct."""
        n = self.pop_size
        # sample from the n-1 indices != i, then r2 from the n-2 indices != i, r1
        a = torch.randint(0, n - 1, (n,), generator=self._gen)
        b = torch.randint(0, n - 2, (n,), generator=self._gen)
        i = torch.arange(n)
        r1 = a + (a >= i).long()
        lo, hi = torch.minimum(i, r1), torch.maximum(i, r1)
        r2 = b + (b >= lo).long()
        r2 = r2 + (r2 >= hi).long()
        return r1, r2

    def mutate(self, F: float) -> torch.Tensor:
        """(NP, D) mutants ``delta_best + F (delta_r1 - delta_r2)``."""
        r1, r2 = self._distinct_pairs()
        return self.best_delta.unsqueeze(0) + F * (self.population[r1] - self.population[r2])

    def cross(self, mutants: torch.Tensor) -> torch.Tensor:
        """Binomial crossover of mutants with the population; ``j_r`` always taken."""
        take = torch.rand((self.pop_size, self.dim), generator=self._gen, dtype=torch.float64) <= self.crossover
        j_r = torch.randint(0, self.dim, (self.pop_size,), generator=self._gen)
        take[torch.arange(self.pop_size), j_r] = True
        return torch.where(take, mutants, self.population)

    def enforce_bounds(self, trials: torch.Tensor) -> torch.Tensor:
        out = (trials < -self.eps) | (trials > self.eps)
        if self.bounds == "clip":
            return trials.clamp(-self.eps, self.eps)
        return torch.where(out, self._uniform(trials.shape), trials)

    def _draw_F(self) -> float:
        if isinstance(self.mutation, tuple):
            lo, hi = self.mutation
            return lo + (hi - lo) * float(torch.rand((), generator=self._gen, dtype=torch.float64))
        return self.mutation

    # ------------------------------------------------------------------ ask/tell
    def ask(self) -> TensorDict:
        """The candidates to evaluate next (asking twice without telling returns the same)."""
        if self._pending is not None:
            return self._pending.clone()
        idx = torch.arange(self.pop_size)
        if not torch.isfinite(self.fitness).all():  # the initial population
            cand = TensorDict(
                {
                    "delta": self.population.clone(),
                    "index": idx,
                    "is_trial": torch.zeros(self.pop_size, dtype=torch.bool),
                },
                batch_size=[self.pop_size],
            )
        else:
            self.last_F = self._draw_F()
            trials = self.enforce_bounds(self.cross(self.mutate(self.last_F)))
            deltas, index, is_trial = [trials], [idx], [torch.ones(self.pop_size, dtype=torch.bool)]
            if self.reevaluate_target:
                deltas.append(self.population.clone())
                index.append(idx)
                is_trial.append(torch.zeros(self.pop_size, dtype=torch.bool))
            cand = TensorDict(
                {"delta": torch.cat(deltas), "index": torch.cat(index), "is_trial": torch.cat(is_trial)},
                batch_size=[len(deltas) * self.pop_size],
            )
        self._pending = cand
        return cand.clone()

    def tell(self, candidates: TensorDict) -> None:
        """Selection with the fitness of the candidates from the last :meth:`ask`."""
        fit = checked_fitness(self._pending, candidates)
        is_trial = self._pending["is_trial"]
        self.evaluations += len(fit)
        if not is_trial.any():  # initial population
            self.fitness = fit.clone()
            best = int(torch.argmin(self.fitness))
            self.best_delta, self.best_fitness = self.population[best].clone(), float(self.fitness[best])
        else:
            trials, trial_fit = self._pending["delta"][is_trial], fit[is_trial]
            if self.reevaluate_target:
                self.fitness = fit[~is_trial].clone()
            for i in range(self.pop_size):  # Algorithm 1, lines 9-17, in order of i
                if trial_fit[i] <= self.fitness[i]:
                    self.population[i] = trials[i]
                    self.fitness[i] = trial_fit[i]
                    if trial_fit[i] < self.best_fitness:
                        self.best_fitness = float(trial_fit[i])
                        self.best_delta = trials[i].clone()
            self.generation += 1
        self._pending = None

    # ------------------------------------------------------------------ state
    def state_dict(self) -> dict:
        return {
            "population": self.population.clone(),
            "fitness": self.fitness.clone(),
            "best_delta": self.best_delta.clone(),
            "best_fitness": self.best_fitness,
            "generation": self.generation,
            "evaluations": self.evaluations,
            "rng": self._gen.get_state(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.population, self.fitness = state["population"].clone(), state["fitness"].clone()
        self.best_delta, self.best_fitness = state["best_delta"].clone(), float(state["best_fitness"])
        self.generation, self.evaluations = int(state["generation"]), int(state["evaluations"])
        self._gen.set_state(state["rng"])
        self._pending = None
