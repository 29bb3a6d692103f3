"""Robust training over body shapes (``ppo_train.py --morph uniform|adversarial``).

Training worlds get a body at every reset, drawn by a :class:`BodySampler`:

- ``uniform``: delta uniform in the box ``[-eps, eps]^D`` (domain randomisation over shape); with
  ``morph_vertices`` a share of these draws is a random vertex of the box instead (every part at
  ``+-eps``: the corners where the attacks find their bodies, which uniform draws in D dimensions
  almost never reach);
- ``adversarial``: every ``morph_every`` iterations the in-training adversary
  (:mod:`torchrl_abs.training.adversary`: a small attack, DE or CMA-ES) against the current
  policy finds the body that hurts it most; or, with
  ``morph_optimizer="vertices"``, :func:`sweep_vertices` runs every vertex of the box and the
  ``morph_top`` worst are kept. The bodies found are kept in a :class:`BodyArchive` (the most
  recent ``morph_archive``), and a reset draws from the archive with probability ``morph_share``,
  from the box otherwise.

The :class:`BodyRandomization` transform puts the drawn deltas into the reset TensorDict of the
batched env, for the worlds being reset only (TorchRL's ``"_reset"`` mask), so the collector's
partial resets give each new episode its own body:

    >>> import torch
    >>> from torchrl.envs import TransformedEnv
    >>> from torchrl_abs.envs import MultiBodyEnv
    >>> from torchrl_abs.robust import BodyRandomization, BodySampler
    >>> base = MultiBodyEnv("walker2d", num_worlds=4, attack="length", eps=0.05, seed=0)
    >>> env = TransformedEnv(base, BodyRandomization(BodySampler(base.space.dim, 0.05, seed=0)))
    >>> td = env.reset()
    >>> bool((td["morph", "delta"].abs() <= 0.05).all()), len(set(map(tuple, td["morph", "delta"].tolist())))
    (True, 4)

Sampler and archive state are plain Python values (``state_dict``), saved in the training
checkpoint, so that ``--resume`` continues the same stream of bodies and the same archive.
"""

from __future__ import annotations

import json

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import Transform

from torchrl_abs.attack.vertices import MAX_VERTICES, box_vertices
from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.keys import DELTA_KEY
from torchrl_abs.morphology.diagnostics import mirrored

__all__ = [
    "MAX_VERTICES",
    "BodyArchive",
    "BodyRandomization",
    "BodySampler",
    "box_vertices",
    "sweep_vertices",
]


def sweep_vertices(evaluator, eps: float, episodes: int, seed: int, progress=None) -> tuple[np.ndarray, np.ndarray]:
    """Every vertex of the ``eps`` box of ``evaluator``'s space, ``episodes`` episodes each on the
    common seeds ``seed, seed + 1, ...`` (the same episodes for every vertex, so that the
    vertices are compared on equal terms). Returns the signs (V, D) and the mean returns (V,)."""
    signs = box_vertices(evaluator.space.dim)
    seeds = (int(seed) + torch.arange(int(episodes))).expand(len(signs), int(episodes))
    returns = evaluator.evaluate(torch.as_tensor(eps * signs), episodes, seeds=seeds, progress=progress)
    return signs, returns["return"].mean(-1).numpy()


class BodyArchive:
    """The most recent ``capacity`` adversarial bodies, with the attack's fitness and iteration.
    With ``mirror_names`` (the parts' names) every body added is followed by its mirror image
    (right and left parts swapped, ``morphology.diagnostics.mirrored``) with the same fitness.
    A body already held (the same delta, as a vertex found again) is refreshed, not duplicated:
    its old entry leaves and the new one joins as the most recent."""

    def __init__(self, capacity: int, mirror_names: list[str] | None = None):
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise ValueError(f"morph_archive must be an int >= 1, got {capacity!r}")
        self.capacity = capacity
        self.mirror_names = mirror_names
        self.entries: list[dict] = []  # {"delta": [...], "fitness": float, "iteration": int}

    def __len__(self) -> int:
        return len(self.entries)

    def add(self, delta, fitness: float, iteration: int) -> None:
        deltas = [[float(x) for x in np.asarray(delta, float)]]
        if self.mirror_names is not None:  # the image is not evaluated: it carries the body's fitness
            deltas.append(mirrored(self.mirror_names, deltas[0]))
        for d in deltas:
            self.entries = [e for e in self.entries if e["delta"] != d]
            self.entries.append({"delta": d, "fitness": float(fitness), "iteration": int(iteration)})
        del self.entries[: max(0, len(self.entries) - self.capacity)]

    def deltas(self) -> np.ndarray:
        return np.array([e["delta"] for e in self.entries], dtype=float)

    def strongest(self, k: int) -> list[list[float]]:
        """The ``k`` bodies with the lowest attacked return when they were found (the most recent
        first among equals)."""
        order = sorted(range(len(self.entries)), key=lambda i: (self.entries[i]["fitness"], -i))
        return [list(self.entries[i]["delta"]) for i in order[: max(0, int(k))]]

    def state_dict(self) -> dict:
        return {"capacity": self.capacity, "entries": [dict(e) for e in self.entries]}

    def load_state_dict(self, state: dict) -> None:
        self.capacity = int(state["capacity"])
        self.entries = [dict(e) for e in state["entries"]]


class BodySampler:
    """Draws the body deltas of reset worlds: from ``archive`` with probability ``share`` (when it
    holds any), otherwise from the box ``[-eps, eps]^dim``: a random vertex of it (each part
    ``+-eps`` with equal odds) with probability ``vertices``, uniform in it otherwise. Seeded; its
    state round-trips."""

    def __init__(
        self,
        dim: int,
        eps: float,
        *,
        share: float = 0.0,
        archive: BodyArchive | None = None,
        seed: int = 0,
        vertices: float = 0.0,
    ):
        if not 0.0 < float(eps) < 1.0:
            raise ValueError(f"morph_eps must be in (0, 1), got {eps!r}")
        if not 0.0 <= float(share) <= 1.0:
            raise ValueError(f"morph_share must be in [0, 1], got {share!r}")
        if not 0.0 <= float(vertices) <= 1.0:
            raise ValueError(f"morph_vertices must be in [0, 1], got {vertices!r}")
        self.dim, self.eps, self.share, self.vertices = int(dim), float(eps), float(share), float(vertices)
        self.archive = archive
        self.rng = np.random.default_rng(seed)
        self.drawn = 0  # deltas drawn so far
        self.from_archive = 0  # of which from the archive
        self.at_vertices = 0  # of which drawn at a vertex of the box (an archive draw may replace one)

    def sample(self, n: int) -> np.ndarray:
        """(n, dim) deltas."""
        out = self.rng.uniform(-self.eps, self.eps, size=(n, self.dim))
        if self.vertices > 0:  # drawn only when used: a run without vertices keeps its stream of bodies
            corner = self.rng.random(n) < self.vertices
            out[corner] = self.eps * self.rng.choice([-1.0, 1.0], size=(int(corner.sum()), self.dim))
            self.at_vertices += int(corner.sum())
        if self.archive is not None and len(self.archive) and self.share > 0:
            pick = self.rng.random(n) < self.share
            if pick.any():
                bodies = self.archive.deltas()
                out[pick] = bodies[self.rng.integers(len(bodies), size=int(pick.sum()))]
                self.from_archive += int(pick.sum())
        self.drawn += n
        return out

    def state_dict(self) -> dict:
        return {
            "rng": json.dumps(self.rng.bit_generator.state),  # PCG64's 128-bit ints, as text
            "drawn": self.drawn,
            "from_archive": self.from_archive,
            "at_vertices": self.at_vertices,
            "archive": None if self.archive is None else self.archive.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        self.rng.bit_generator.state = json.loads(state["rng"])
        self.drawn, self.from_archive = int(state["drawn"]), int(state["from_archive"])
        self.at_vertices = int(state.get("at_vertices", 0))  # checkpoints from before morph_vertices
        if state.get("archive") is not None and self.archive is not None:
            self.archive.load_state_dict(state["archive"])


class BodyRandomization(Transform):
    """At every reset, give the worlds being reset new bodies from ``sampler``.

    The base env must be a :class:`~torchrl_abs.envs.MultiBodyEnv` whose ``eps`` is at least the
    sampler's. Worlds not being reset keep their bodies (the env rebuilds only reset worlds).
    """

    def __init__(self, sampler: BodySampler):
        super().__init__(in_keys=[], out_keys=[], in_keys_inv=[], out_keys_inv=[])
        self.sampler = sampler

    def _base(self):
        base = self.parent.base_env
        if not isinstance(base, MultiBodyEnv):
            raise ValueError(f"BodyRandomization needs a MultiBodyEnv as base env, got {type(base).__name__}")
        if base.space.dim != self.sampler.dim or base.space.eps < self.sampler.eps:
            raise ValueError(
                f"BodyRandomization: the sampler draws {self.sampler.dim} parts in eps {self.sampler.eps}, "
                f"the env takes {base.space.dim} parts in eps {base.space.eps}"
            )
        return base

    def _reset_env_preprocess(self, tensordict: TensorDictBase | None) -> TensorDictBase:
        base = self._base()
        B = base.batch_size[0]
        if tensordict is None:
            tensordict = TensorDict({}, batch_size=base.batch_size, device=base.device)
        mask = np.ones(B, dtype=bool)
        if "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(B).cpu().numpy().astype(bool)
        delta = base.delta  # (B, D) what every world carries now
        if mask.any():
            delta[mask] = self.sampler.sample(int(mask.sum()))
        tensordict.set(DELTA_KEY, torch.as_tensor(delta, dtype=torch.float64, device=base.device))
        return tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict
