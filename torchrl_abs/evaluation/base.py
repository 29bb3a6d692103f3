"""What every evaluator shares: the :class:`EpisodeEvaluator` protocol and its one result type (a
TensorDict ``[N, M]`` of :data:`EPISODE_FIELDS`), the per-episode action noise, the memory checks,
and the summaries of episodes (:func:`evaluate_policy`, confidence intervals)."""

from __future__ import annotations

from statistics import NormalDist
from typing import Protocol, runtime_checkable

import numpy as np
import torch
from tensordict import TensorDict

from torchrl_abs.morphology import BodyShapeSpace

__all__ = [
    "EPISODE_FIELDS",
    "EpisodeEvaluator",
    "EpisodeNoise",
    "available_memory",
    "body_capacity",
    "check_memory",
    "confidence_interval",
    "evaluate_policy",
    "proportion_interval",
    "require_memory",
]

#: the fields of every evaluator's result, a TensorDict [N, M] (N bodies, M episodes each):
#: ``return`` (float64), ``length`` (env steps), ``fell`` (terminated before the time limit),
#: ``unstable`` (the simulation diverged), ``x_velocity`` (mean forward velocity, m/s)
EPISODE_FIELDS = ("return", "length", "fell", "unstable", "x_velocity")


@runtime_checkable
class EpisodeEvaluator(Protocol):
    """N bodies x M episodes of one policy -> TensorDict [N, M] of :data:`EPISODE_FIELDS`.

    The batched evaluator (:class:`~torchrl_abs.evaluation.Evaluator`), TorchRL's serial and
    parallel envs (:class:`~torchrl_abs.evaluation.GymEvaluator`) and Ray
    (:class:`~torchrl_abs.evaluation.RayEvaluator`) implement it; :func:`~torchrl_abs.evaluation.make_evaluator`
    picks one. Episode ``(i, j)`` plays body ``deltas[i]`` from seed ``seeds[i, j]`` (default
    ``j``: common random numbers); ``progress(episodes_done)`` is called as episodes finish.
    ``steps_simulated`` counts env steps; ``close()`` frees the workers (also on ``with`` exit).
    """

    space: BodyShapeSpace
    steps_simulated: int

    def evaluate(self, deltas, episodes: int, seeds=None, progress=None) -> TensorDict: ...

    def close(self) -> None: ...


#: resident bytes a world needs besides its action-noise table (its MjData and compiled model
#: touch about 0.5-1 MB; the 13-14 MB arena MuJoCo reserves per MjData is not touched), with margin
WORLD_BYTES = 2 * 2**20


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux ``MemAvailable``), or None if unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def require_memory(need: int, what: str, hint: str = "") -> None:
    """ValueError if ``need`` bytes (``what`` needs them, named in the message) exceed 80% of the
    memory this machine has available (unknown: no check)."""
    have = available_memory()
    if have is not None and need > 0.8 * have:
        raise ValueError(
            f"{what} need about {need / 2**30:.1f} GiB, more than 80% of the {have / 2**30:.1f} GiB this machine "
            f"has available{hint}"
        )


#: the share of the memory available at an evaluator's start that the compiled bodies in flight may take
BODIES_MEMORY_SHARE = 0.6


def body_capacity(model_bytes: int, reserved: int = 0) -> int | None:
    """How many distinct compiled bodies of ``model_bytes`` each may be in flight at once: those that
    fit :data:`BODIES_MEMORY_SHARE` of the available memory less ``reserved`` bytes (``None``:
    unknown, no limit). ValueError if not even one fits."""
    have = available_memory()
    if have is None:
        return None
    cap = int((BODIES_MEMORY_SHARE * have - reserved) // max(int(model_bytes), 1))
    if cap < 1:
        raise ValueError(
            f"one compiled body of this robot takes {model_bytes / 2**20:.0f} MiB: with {have / 2**30:.1f} GiB "
            "available, not even one fits beside the worlds (free memory, or use fewer worlds)"
        )
    return cap


def check_memory(num_worlds: int, max_episode_steps: int, nu: int) -> None:
    """ValueError naming the settings if ``num_worlds`` worlds with their noise tables would not fit."""
    need = int(num_worlds) * (WORLD_BYTES + int(max_episode_steps) * int(nu) * 4)
    require_memory(need, f"worlds ({num_worlds}) x max_episode_steps ({max_episode_steps})")


class EpisodeNoise:
    """Standard-normal action noise per episode: ``(max_steps, act_dim)`` drawn from its seed."""

    def __init__(self, max_steps: int, act_dim: int):
        self.max_steps, self.act_dim = int(max_steps), int(act_dim)

    def table(self, seed: int) -> torch.Tensor:
        g = torch.Generator().manual_seed(int(seed) & 0x7FFF_FFFF_FFFF_FFFF)
        return torch.randn((self.max_steps, self.act_dim), generator=g)


@torch.no_grad()
def evaluate_policy(
    evaluator: EpisodeEvaluator, episodes: int, *, seed: int = 0, per_episode: bool = False, progress=None, delta=None
) -> dict:
    """Full episodes of the evaluator's policy on the clean body (or on the body ``delta``, (D,),
    in the evaluator's body-shape space), episode ``i`` with seed ``seed + i``.

    Returns mean/std return, mean forward velocity (m/s), fall rate and mean length; with
    ``per_episode`` also the lists ``returns``, ``velocities``, ``lengths`` and ``falls``.
    Same seed, same episodes (reset noise and action noise come from each episode's seed).
    """
    episodes = int(episodes)
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    body = torch.zeros(1, evaluator.space.dim, dtype=torch.float64)
    if delta is not None:
        body = torch.as_tensor(evaluator.space.validate(np.asarray(delta, float)), dtype=torch.float64).reshape(1, -1)
    seeds = (int(seed) + torch.arange(episodes)).reshape(1, episodes)
    out = evaluator.evaluate(body, episodes, seeds=seeds, progress=progress)[0]
    returns, lengths = out["return"].numpy(), out["length"].numpy()
    velocities, falls = out["x_velocity"].numpy(), out["fell"].numpy() | out["unstable"].numpy()
    summary = {
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "velocity_mean": float(np.mean(velocities)),
        "fall_rate": float(np.mean(falls)),
        "length_mean": float(np.mean(lengths)),
        "episodes": episodes,
    }
    if per_episode:
        summary.update(
            returns=returns.tolist(),
            velocities=velocities.tolist(),
            lengths=lengths.tolist(),
            falls=[bool(f) for f in falls],
        )
    return summary


def confidence_interval(samples, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and a normal-approximation confidence interval of the mean: ``(mean, lo, hi)``."""
    x = np.asarray(samples, dtype=np.float64).reshape(-1)
    mean = float(x.mean())
    if len(x) < 2:
        return mean, mean, mean

    z = NormalDist().inv_cdf(0.5 + level / 2)
    half = z * float(x.std(ddof=1)) / np.sqrt(len(x))
    return mean, mean - half, mean + half


def proportion_interval(successes: int, trials: int, level: float = 0.95) -> tuple[float, float, float]:
    """A rate and its Wilson score interval: ``(rate, lo, hi)`` (e.g. a fall rate from k of n).

    Wilson's interval stays inside [0, 1] and is not degenerate at 0 of n, unlike the normal
    approximation: 0 falls in 50 episodes still admits a true rate up to 7%.
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"need 0 <= successes <= trials and trials >= 1, got {successes} of {trials}")

    z = NormalDist().inv_cdf(0.5 + level / 2)
    p, n = successes / trials, trials
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return p, max(0.0, float(centre - half)), min(1.0, float(centre + half))
