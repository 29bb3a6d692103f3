"""Noise-aware selection: which evaluated body the attack reports.

The fitness of a body is a mean of M noisy episodes. The best of many noisy means is biased
low (the winner's curse): on the shipped Ant policy the search's best candidate scored 3068 on
its 10 search seeds and 4951 on fresh ones. So the attack keeps an :class:`Archive` of every
evaluation, takes the ``k`` best distinct bodies (each body's mean over all its evaluations:
DE re-evaluates its targets every generation), re-evaluates them on held-out seeds that the
search never used, with more episodes, and reports the winner of that validation.

    >>> import torch
    >>> archive = Archive(dim=2)
    >>> archive.add(torch.tensor([[0.0, 0.0], [0.1, 0.0]], dtype=torch.float64), torch.tensor([3.0, 1.0]))
    >>> archive.top(1)[0].tolist()
    [[0.1, 0.0]]
"""

from __future__ import annotations

from collections.abc import Callable

import torch

__all__ = ["Archive", "select_heldout"]


class Archive:
    """Every (delta, fitness) an optimiser was told, grouped by distinct delta.

    Args:
        dim: D, the length of ``delta``.
    """

    def __init__(self, dim: int):
        self.dim = int(dim)
        self._index: dict[bytes, int] = {}
        self.deltas: list[torch.Tensor] = []
        self.sums: list[float] = []
        self.counts: list[int] = []

    def __len__(self) -> int:
        return len(self.deltas)

    def add(self, deltas: torch.Tensor, fitness: torch.Tensor) -> None:
        """Record evaluations: ``deltas`` (N, D), ``fitness`` (N,) (each an M-episode mean)."""
        deltas = torch.as_tensor(deltas, dtype=torch.float64).reshape(-1, self.dim)
        fitness = torch.as_tensor(fitness, dtype=torch.float64).reshape(-1)
        for d, f in zip(deltas, fitness.tolist(), strict=True):
            key = d.numpy().tobytes()
            i = self._index.get(key)
            if i is None:
                self._index[key] = len(self.deltas)
                self.deltas.append(d.clone())
                self.sums.append(f)
                self.counts.append(1)
            else:
                self.sums[i] += f
                self.counts[i] += 1

    def mean(self, delta: torch.Tensor) -> tuple[float, int]:
        """Mean search fitness and number of evaluations of ``delta`` (KeyError if never seen)."""
        i = self._index[torch.as_tensor(delta, dtype=torch.float64).numpy().tobytes()]
        return self.sums[i] / self.counts[i], self.counts[i]

    def top(self, k: int, *, include: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The ``k`` distinct bodies of lowest mean fitness: ``(deltas (k, D), means (k,), counts (k,))``.

        ``include`` (D,) is always among them (first), e.g. the optimiser's own best.
        """
        means = torch.tensor([s / c for s, c in zip(self.sums, self.counts, strict=True)], dtype=torch.float64)
        order = torch.argsort(means, stable=True).tolist()
        if include is not None:
            first = self._index[torch.as_tensor(include, dtype=torch.float64).numpy().tobytes()]
            order = [first] + [i for i in order if i != first]
        order = order[: max(0, int(k))]
        if not order:
            return torch.zeros(0, self.dim, dtype=torch.float64), torch.zeros(0), torch.zeros(0, dtype=torch.long)
        return (
            torch.stack([self.deltas[i] for i in order]),
            means[order],
            torch.tensor([self.counts[i] for i in order]),
        )

    # state as plain tensors (torch.load(weights_only=True) reads it back)
    def state_dict(self) -> dict:
        if not self.deltas:
            return {"deltas": torch.zeros(0, self.dim, dtype=torch.float64), "sums": torch.zeros(0), "counts": []}
        return {
            "deltas": torch.stack(self.deltas),
            "sums": torch.tensor(self.sums, dtype=torch.float64),
            "counts": torch.tensor(self.counts),
        }

    def load_state_dict(self, state: dict) -> None:
        self._index.clear()
        self.deltas = [d.clone() for d in state["deltas"]]
        self.sums = [float(s) for s in state["sums"]]
        self.counts = [int(c) for c in state["counts"]]
        for i, d in enumerate(self.deltas):
            self._index[d.numpy().tobytes()] = i


def select_heldout(
    archive: Archive,
    evaluate: Callable[[torch.Tensor], torch.Tensor],
    k: int,
    *,
    search_best: torch.Tensor | None = None,
) -> dict:
    """Re-evaluate the ``k`` best distinct bodies of ``archive`` and pick the lowest.

    Args:
        archive: every evaluation of the search.
        evaluate: ``evaluate(deltas (k, D)) -> (k,)`` held-out fitness (episodes on seeds the
            search never used; the same seeds for every body).
        k: how many bodies to validate (at least 1).
        search_best: the optimiser's own best (its lowest single evaluation), validated first.

    Returns:
        ``{"delta": (D,), "index": i, "candidates": [...]}``, each candidate with its
        ``delta``, ``search_fitness`` (mean over its search evaluations), ``search_evaluations``
        and ``heldout_fitness``; ``index`` is the chosen one (lowest held-out fitness, ties to
        the better search mean).
    """
    if k < 1:
        raise ValueError(f"k must be >= 1, got {k}")
    deltas, means, counts = archive.top(k, include=search_best)
    heldout = torch.as_tensor(evaluate(deltas), dtype=torch.float64).reshape(-1)
    if heldout.shape != (len(deltas),):
        raise ValueError(f"evaluate returned shape {tuple(heldout.shape)}, expected ({len(deltas)},)")
    order = sorted(range(len(deltas)), key=lambda i: (float(heldout[i]), float(means[i])))
    chosen = order[0]
    candidates = [
        {
            "delta": deltas[i].tolist(),
            "search_fitness": float(means[i]),
            "search_evaluations": int(counts[i]),
            "heldout_fitness": float(heldout[i]),
        }
        for i in range(len(deltas))
    ]
    return {"delta": deltas[chosen].clone(), "index": chosen, "candidates": candidates}
