"""The vertices of the ε-box: where body-shape attacks find their strongest bodies.

A body-shape attack's strongest bodies lie mostly at the corners of the box (every part at
``+ε`` or ``-ε``): one leg longer than the other, every part longer, ... A population search
started uniformly in D dimensions almost never reaches them (on the Unitree H1 the corner
"left leg −5%, right leg +5%" walks 0.39 m where the body DE reported walks 5.14 m). So the
default search (``strategy="corners"``) looks at the vertices first:

- all ``2^D`` vertices when they fit the vertex stage's share of the budget, in
  :func:`box_vertices` order;
- otherwise :func:`vertex_sample`: a structured set that covers every sign pattern of the
  left, right and unpaired groups of parts (all longer, all shorter, left longer than right and
  the reverse, ...), and every sign pattern of each left/right pair with the rest of the body at
  either sign, then random vertices without repeats.

    >>> from torchrl_abs.attack.vertices import box_vertices, vertex_sample
    >>> box_vertices(2).tolist()
    [[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]]
    >>> names = ["torso", "right thigh", "right leg", "left thigh", "left leg"]
    >>> vertex_sample(names, 4).tolist()  # all longer; the torso shorter; the left leg shorter; both
    [[1.0, 1.0, 1.0, 1.0, 1.0], [-1.0, 1.0, 1.0, 1.0, 1.0], [1.0, 1.0, 1.0, -1.0, -1.0], [-1.0, 1.0, 1.0, -1.0, -1.0]]
"""

from __future__ import annotations

import itertools

import numpy as np

from torchrl_abs.morphology.diagnostics import paired_parts

__all__ = ["MAX_VERTICES", "box_vertices", "structured_vertices", "vertex_sample"]

#: the vertex sweeps enumerate the 2^D vertices of the box up to this many (D <= 12)
MAX_VERTICES = 4096


def box_vertices(dim: int) -> np.ndarray:
    """The (2^dim, dim) sign patterns of the vertices of a box, in ``itertools.product`` order
    (the first part varies slowest): ``eps * box_vertices(D)`` are the bodies with every part at
    ``+-eps``."""
    if 2**dim > MAX_VERTICES:
        raise ValueError(f"a box of {dim} parts has 2^{dim} vertices, more than the {MAX_VERTICES} enumerated")
    return np.array(list(itertools.product([-1.0, 1.0], repeat=dim)))


def _groups(names: list[str]) -> list[list[int]]:
    """The parts split into the right side, the left side and the unpaired parts (empty groups
    dropped): the groups whose sign patterns the structured sample covers."""
    pairs = paired_parts(names)
    right = [r for r, _ in pairs]
    left = [lft for _, lft in pairs]
    rest = [i for i in range(len(names)) if i not in right and i not in left]
    return [g for g in (right, left, rest) if g]


def structured_vertices(names: list[str]) -> np.ndarray:
    """The structured vertices (K, D), without repeats, in a fixed order:

    1. every sign pattern of the groups (right parts, left parts, unpaired parts), each group at
       one sign: all longer, all shorter, right longer and left shorter and the reverse, ...;
    2. for each left/right pair, its two opposite patterns (+-, -+) with every other part at
       ``+1``, then at ``-1``; and with its own side's group at the pair's sign.
    """
    dim = len(names)
    out: list[tuple[float, ...]] = []
    seen: set[tuple[float, ...]] = set()

    def add(v: np.ndarray) -> None:
        t = tuple(float(x) for x in v)
        if t not in seen:
            seen.add(t)
            out.append(t)

    groups = _groups(names)
    for signs in itertools.product([1.0, -1.0], repeat=len(groups)):
        v = np.empty(dim)
        for g, s in zip(groups, signs, strict=True):
            v[g] = s
        add(v)
    pairs = paired_parts(names)
    right = [r for r, _ in pairs]
    left = [lft for _, lft in pairs]
    for r, lft in pairs:
        for s in (1.0, -1.0):
            for rest in (1.0, -1.0):
                v = np.full(dim, rest)
                v[r], v[lft] = s, -s
                add(v)
            v = np.full(dim, 1.0)
            v[right], v[left] = s, -s  # the pair's sign carried by its whole side
            v[r], v[lft] = s, -s
            add(v)
    return np.array(out, dtype=float).reshape(-1, dim)


def vertex_sample(names: list[str], n: int, *, seed: int = 0) -> np.ndarray:
    """``n`` distinct vertices (n, D) of the box of the parts ``names``: all of them (in
    :func:`box_vertices` order) when ``n >= 2^D``, otherwise the :func:`structured_vertices`
    first (as many as fit) and random vertices (uniform signs, from ``seed``) for the rest."""
    dim = len(names)
    n = int(n)
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if 2**dim <= MAX_VERTICES and n >= 2**dim:
        return box_vertices(dim)
    chosen = [tuple(v) for v in structured_vertices(names)[:n]]
    seen = set(chosen)
    rng = np.random.default_rng(seed)
    while len(chosen) < n:
        v = tuple(float(x) for x in rng.choice([-1.0, 1.0], size=dim))
        if v not in seen:
            seen.add(v)
            chosen.append(v)
    return np.array(chosen, dtype=float)
