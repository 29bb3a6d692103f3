"""A race among the vertices of the box: successive halving, so that the episodes go where the
strongest bodies are.

A vertex stage that gives every one of 128 vertices the same two or five episodes picks its
winner by noise: a walker's return on a body is bimodal (it walks or it falls), and the best of
128 noisy means is biased low (the winner's curse). Successive halving (Karnin, Koren and Somekh,
ICML 2013; the bandit arm of Hyperband) spends the same episodes in rounds instead: every vertex
a few episodes, the stronger half (lower return) of them more, and so on, until ``keep`` vertices
are left, each measured on many episodes. Every round plays new common seeds (the same episodes
for every body of the round); a body is ranked by the mean of every episode it played.

    >>> from torchrl_abs.attack.race import race, race_schedule
    >>> race_schedule(128, 672, keep=8, most_first=8, most=32)  # Walker2d's 2^7 vertices, the quick budget
    ((128, 1), (64, 2), (32, 4), (16, 8), (8, 16))
    >>> import numpy as np
    >>> true = np.arange(16.0)                                 # body 0 is the strongest
    >>> def play(bodies, episodes, first):                     # noiseless episodes
    ...     return np.repeat(true[bodies, None], episodes, axis=1)
    >>> schedule = race_schedule(16, 64, keep=2)
    >>> schedule
    ((16, 1), (8, 2), (4, 4), (2, 8))
    >>> out = race(16, play, schedule)
    >>> out["order"][:3].tolist(), out["played"].tolist()[:3]
    ([0, 1, 2], [15, 15, 7])
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["race", "race_schedule"]


def race_schedule(
    candidates: int, budget: int, *, keep: int, first: int = 1, most_first: int | None = None, most: int | None = None
) -> tuple[tuple[int, int], ...]:
    """The rounds of a race within ``budget`` episodes: ``((bodies, episodes each), ...)``.

    Each round keeps the strongest half of the last (at least ``keep``) until ``keep`` are left,
    and the rounds share ``budget`` equally (Karnin et al.'s schedule), so that the fewer bodies
    of a later round play more episodes each: the first round every one of ``candidates`` bodies
    on ``first`` episodes or more (at most ``most_first``), the last ``keep`` bodies on many. When
    not every candidate fits such a first round, the first round takes up to half of ``budget``
    (as many candidates as fit, on ``first`` episodes each) and the other half races them down to
    ``keep``, each round keeping the strongest ``1/eta`` (the smallest ``eta >= 2`` whose rounds
    fit). ``most`` caps the episodes one body plays in all (the later rounds scaled down to it).
    The schedule may spend less than ``budget``, never more, but for a first round of two bodies
    on ``first`` episodes, which it always holds."""
    candidates, budget, first = int(candidates), int(budget), max(1, int(first))
    if candidates < 1:
        raise ValueError(f"a race needs at least one body, got {candidates}")
    most_first = max(first, int(most_first or first))
    sizes = _halvings(candidates, keep, 2)
    share = budget // len(sizes)
    if candidates * first <= share:  # every candidate fits an equal share: the classic schedule
        each = max(first, min(most_first, share // candidates))
        later = [max(1, share // s) for s in sizes[1:]]
        return _capped(sizes, each, later, most)
    n = int(min(candidates, max(2, budget // 2 // first)))
    rest = budget - n * first
    for eta in range(2, n + 1):
        sizes = _halvings(n, keep, eta)
        if len(sizes) == 1 or rest < sizes[-1]:
            break
        later = [max(1, rest // (len(sizes) - 1) // s) for s in sizes[1:]]
        rounds = _capped(sizes, first, later, most)
        if sum(s * e for s, e in rounds[1:]) <= rest:
            return rounds
    return ((n, first),)


def _halvings(n: int, keep: int, eta: int) -> list[int]:
    """The sizes of a race's rounds: ``n``, then ``1/eta`` of the last (at least ``keep``, at most
    half of ``n``) until that many are left."""
    keep = max(1, min(int(keep), n // 2))
    sizes = [n]
    while sizes[-1] > keep:
        sizes.append(max(keep, math.ceil(sizes[-1] / eta)))
    return sizes


def _capped(sizes: list[int], each: int, later: list[int], most: int | None) -> tuple[tuple[int, int], ...]:
    """The rounds ``(size, episodes)``, the later rounds' episodes scaled down so that one body plays
    at most ``most`` in all."""
    if most is not None and later and each + sum(later) > most:
        scale = max(0, most - each) / sum(later)
        later = [max(1, int(e * scale)) for e in later]
    return tuple(zip(sizes, [each, *later], strict=True))


def race(
    n: int,
    play: Callable[[np.ndarray, int, int], np.ndarray],
    schedule: tuple[tuple[int, int], ...],
    *,
    progress: Callable[[int], None] | None = None,
) -> dict:
    """Run the race of ``schedule`` among bodies ``0..n-1``.

    Args:
        n: the bodies (the first round's size).
        play: ``play(bodies (k,), episodes, first)`` -> (k, episodes) returns (an array or a
            tensor): each of ``bodies`` on the same ``episodes`` seeds, the round's, which start
            ``first`` episodes into the race's stream (every round new seeds).
        schedule: :func:`race_schedule`'s rounds.
        progress: called with the episodes played so far.

    Returns:
        ``{"mean" (n,), "played" (n,), "order" (n,), "rounds"}`` (numpy arrays): each body's mean
        over the episodes it played and how many; the bodies from strongest to weakest (the last
        round's by mean, then those out in the round before, ..., each round's by its mean); the
        schedule as it ran.
    """
    if not schedule or schedule[0][0] != n:
        raise ValueError(f"the schedule's first round must hold all {n} bodies, got {schedule}")
    sums = np.zeros(n)
    played = np.zeros(n, dtype=np.int64)
    alive = np.arange(n)
    out: list[np.ndarray] = []  # the bodies each round left behind, in the order they left
    first = done = 0
    for r, (size, episodes) in enumerate(schedule):
        if r > 0:  # the strongest `size` of the last round go on, ties to the earlier body
            order = alive[np.argsort(sums[alive] / played[alive], kind="stable")]
            alive, dropped = order[:size], order[size:]
            out.append(dropped)
        returns = np.asarray(play(alive, episodes, first), dtype=np.float64)
        if returns.shape != (len(alive), episodes):
            raise ValueError(f"play returned shape {returns.shape}, expected ({len(alive)}, {episodes})")
        sums[alive] += returns.sum(-1)
        played[alive] += episodes
        first += episodes
        done += returns.size
        if progress is not None:
            progress(done)
    mean = sums / np.maximum(played, 1)
    order = [alive[np.argsort(mean[alive], kind="stable")]]
    for dropped in reversed(out):
        order.append(dropped[np.argsort(mean[dropped], kind="stable")])
    return {"mean": mean, "played": played, "order": np.concatenate(order), "rounds": [list(r) for r in schedule]}
