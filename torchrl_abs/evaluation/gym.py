"""Evaluate bodies on TorchRL's own env stack: ``SerialEnv`` / ``ParallelEnv`` of Gymnasium workers.

    >>> import torch
    >>> from torchrl_abs import load_policy
    >>> from torchrl_abs.evaluation import GymEvaluator
    >>> ev = GymEvaluator("walker2d", load_policy("walker2d"), workers=2, parallel=False, max_episode_steps=50)
    >>> ev.evaluate(torch.zeros(1, 7), episodes=2)["return"].shape   # [N, M], as Evaluator's
    torch.Size([1, 2])

Every worker is ``TransformedEnv(GymEnv(<the robot's Gymnasium id>), MorphologyTransform(robot))``:
each candidate body arrives with the reset as ``("morph", "delta")`` and is compiled into the
worker's own Gymnasium env, and each episode's seed seeds that env's reset noise exactly as
``env.reset(seed=...)`` does. The policy's action noise comes from the same per-episode tables
as in :class:`~torchrl_abs.evaluation.Evaluator`, so for the built-in robots an episode of a
given seed is the batched env's episode of that seed (the physics is the same ``mj_step``):
the same returns up to float rounding. It is slower than the batched env (one process per
worker, Gymnasium's Python loop), and there for users whose pipelines are built on TorchRL's
env stack, or to check the batched env against Gymnasium on their own policy.

Episodes run in waves of ``workers`` episodes (one per worker); a worker whose episode ended
idles until the wave ends. Gymnasium does not report a diverged simulation, so ``unstable`` is
always False here.
"""

from __future__ import annotations

import ctypes
import functools
import multiprocessing
import os
import signal
import sys
import warnings

import torch
from tensordict import TensorDict
from torchrl.envs import Compose, EnvCreator, GymEnv, ParallelEnv, SerialEnv, TransformedEnv
from torchrl.envs.gym_like import default_info_dict_reader

from torchrl_abs.envs import ActionDelay, MorphologyTransform
from torchrl_abs.envs.worlds import route_mujoco_warnings
from torchrl_abs.evaluation.base import EpisodeNoise, require_memory
from torchrl_abs.keys import DELTA_KEY, SEED_KEY
from torchrl_abs.morphology.physics import perturbation_space
from torchrl_abs.policies.adapters import as_policy
from torchrl_abs.robots import get_robot

__all__ = ["WORKER_BYTES", "GymEvaluator", "check_worker_memory", "die_with_parent", "max_workers"]

#: memory of one ParallelEnv worker process (Python, torch, MuJoCo, one Gymnasium env), measured
#: about 140 MB on Walker2d; counted by the memory check before the workers start
WORKER_BYTES = 160 * 2**20


def max_workers() -> int:
    """The most worker processes a parallel evaluation starts by default: the CPUs it may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def die_with_parent() -> None:
    """In a worker process: exit when the parent process dies, even by SIGKILL (Linux
    ``PR_SET_PDEATHSIG``; workers ignore SIGINT, so without it they would outlive a killed run).
    Elsewhere a no-op. Not for the main process: it would die with the shell that started it."""

    if multiprocessing.parent_process() is None or not sys.platform.startswith("linux"):
        return

    parent = multiprocessing.parent_process().pid
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent:  # the parent died before the call: nobody to signal us
        os._exit(1)


def deaf_to_ctrl_c() -> None:
    """In a worker process: ignore SIGINT. A terminal's Ctrl-C reaches the whole process group; the
    main process stops its workers itself (a worker that died of it first would print its own
    ``KeyboardInterrupt`` traceback and take the step it ran down with it). Not in the main process."""
    if multiprocessing.parent_process() is not None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _make_worker(gym_id: str, robot: str, attack: str, eps: float, max_episode_steps: int):
    die_with_parent()
    deaf_to_ctrl_c()
    route_mujoco_warnings()  # in a worker process too: not into a MUJOCO_LOG.TXT in its working directory
    base = GymEnv(gym_id, max_episode_steps=max_episode_steps)
    base.set_info_dict_reader(default_info_dict_reader(["x_velocity"]))
    morph = MorphologyTransform(robot, attack=attack, eps=eps)
    if morph.max_latency:  # an attack with a latency family: the delay of each delta
        return TransformedEnv(base, Compose(morph, ActionDelay(morph.max_latency)))
    return TransformedEnv(base, morph)


def check_worker_memory(workers: int) -> None:
    """ValueError naming the workers if their processes would not fit in the memory available."""

    require_memory(
        int(workers) * WORKER_BYTES, f"worlds: {workers} worker processes", ": use fewer worlds, or env 'batched'"
    )


class GymEvaluator:
    """Run N bodies x M episodes on a TorchRL ``SerialEnv`` / ``ParallelEnv`` of Gymnasium workers.

    Args:
        robot: a registered robot with a Gymnasium id (``Robot.gym_id``).
        policy: anything :func:`torchrl_abs.policies.adapters.as_policy` wraps.
        attack, eps: the body-shape space of the candidates.
        workers: W, worker envs (episodes per wave); with ``parallel``, at most
            :func:`max_workers` (the CPUs) unless ``max_processes`` says otherwise.
        parallel: ``ParallelEnv`` (one process per worker, each bound to this process: it exits
            when this one dies) instead of ``SerialEnv``.
        max_processes: the most worker processes of ``parallel`` (default: :func:`max_workers`).
        deterministic, max_episode_steps: as for :class:`~torchrl_abs.evaluation.Evaluator`.
    """

    def __init__(
        self,
        robot: str,
        policy,
        *,
        attack: str = "length",
        eps: float = 0.05,
        workers: int = 4,
        parallel: bool = True,
        deterministic: bool = False,
        max_episode_steps: int = 1000,
        max_processes: int | None = None,
    ):

        gym_id = get_robot(robot).gym_id
        if gym_id is None:
            raise ValueError(
                f"env 'serial' / 'parallel' needs a Gymnasium id: robot {robot!r} has none (use 'batched')"
            )
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ValueError(f"workers must be an int >= 1, got {workers!r}")
        if parallel:
            cap = max_workers() if max_processes is None else max_processes
            if isinstance(cap, bool) or not isinstance(cap, int) or cap < 1:
                raise ValueError(f"max_processes must be an int >= 1, got {max_processes!r}")
            workers = min(workers, cap)
            check_worker_memory(workers)
        self.space = perturbation_space(robot, attack, eps)
        self.robot, self.max_steps, self.workers = robot, int(max_episode_steps), workers
        make = functools.partial(_make_worker, gym_id, robot, attack, eps, self.max_steps)
        self.env = (ParallelEnv if parallel else SerialEnv)(workers, EnvCreator(make) if parallel else make)
        self.policy = as_policy(policy, deterministic=deterministic)
        if self.policy.body_observation is not None:
            raise ValueError(
                "env: the policy observes its own body, which the Gymnasium workers do not show it: use env 'batched'"
            )
        nu = self.env.action_spec.shape[-1]
        self.policy.check_sizes(self.env.observation_spec["observation"].shape[-1], nu, robot)
        self.noise = EpisodeNoise(self.max_steps, nu)
        self.steps_simulated = 0

    def close(self) -> None:
        if not self.env.is_closed:
            self.env.close()

    @torch.no_grad()
    def evaluate(self, deltas, episodes: int, seeds=None, progress=None) -> TensorDict:
        """(N, D) deltas x M episodes -> TensorDict [N, M] with ``return``, ``length``, ``fell``,
        ``unstable`` (False) and ``x_velocity``, as :meth:`Evaluator.evaluate`."""
        deltas = torch.as_tensor(self.space.validate(deltas, batch=True))
        N, M, W = deltas.shape[0], int(episodes), self.workers
        if M < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        seeds = torch.arange(M).expand(N, M) if seeds is None else torch.as_tensor(seeds, dtype=torch.int64)
        if seeds.shape != (N, M):
            raise ValueError(f"seeds must have shape ({N}, {M}), got {tuple(seeds.shape)}")
        flat_delta, flat_seed, total = deltas.repeat_interleave(M, dim=0), seeds.reshape(-1), N * M
        out = {
            "return": torch.zeros(total, dtype=torch.float64),
            "length": torch.zeros(total, dtype=torch.int64),
            "fell": torch.zeros(total, dtype=torch.bool),
            "unstable": torch.zeros(total, dtype=torch.bool),
            "x_velocity": torch.zeros(total, dtype=torch.float64),
        }
        done_count = 0
        for start in range(0, total, W):
            ids = torch.arange(start, min(start + W, total))
            n = len(ids)
            # idle workers of the last wave replay the wave's first episode (their results are dropped)
            wave = torch.cat([ids, ids[:1].expand(W - n)])
            reset = TensorDict({DELTA_KEY: flat_delta[wave], SEED_KEY: flat_seed[wave]}, batch_size=[W])
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message=".*step.*terminated.*")
                td = self.env.reset(reset)
                self.policy.reset(torch.arange(W), W)  # a policy with a memory starts every episode afresh
                noise = torch.stack([self.noise.table(int(s)) for s in flat_seed[wave]])
                alive = torch.ones(W, dtype=torch.bool)
                ret = torch.zeros(W, dtype=torch.float64)
                vel = torch.zeros(W, dtype=torch.float64)
                length = torch.zeros(W, dtype=torch.int64)
                fell = torch.zeros(W, dtype=torch.bool)
                t = 0
                while alive[:n].any():
                    obs = td["observation"].to(torch.float32)  # as the batched env hands it to the policy
                    td["action"] = self.policy.actions(obs, noise[:, min(t, self.max_steps - 1)])
                    td = self.env.step(td)
                    nxt = td["next"]
                    self.steps_simulated += int(alive[:n].sum())
                    ret += torch.where(alive, nxt["reward"].reshape(W).to(torch.float64), 0.0)
                    vel += torch.where(alive, nxt["x_velocity"].reshape(W).to(torch.float64), 0.0)
                    length += alive.long()
                    term = nxt["terminated"].reshape(W)
                    fell |= alive & term & (length < self.max_steps)
                    alive &= ~nxt["done"].reshape(W)
                    td = nxt.exclude("reward", "done", "terminated", "truncated")
                    t += 1
            e = ids
            out["return"][e] = ret[:n]
            out["length"][e] = length[:n]
            out["fell"][e] = fell[:n]
            out["x_velocity"][e] = vel[:n] / length[:n].clamp(min=1)
            done_count += n
            if progress is not None:
                progress(done_count)
        return TensorDict({k: v.reshape(N, M) for k, v in out.items()}, batch_size=[N, M])

    def __enter__(self) -> GymEvaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
