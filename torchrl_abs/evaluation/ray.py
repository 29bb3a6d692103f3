"""Evaluate attack candidates on a Ray cluster, with the local Evaluator's interface.

    >>> from torchrl_abs.evaluation import RayEvaluator
    >>> ev = RayEvaluator("walker2d", "path/to/policy.pt", num_actors=8, address="auto")  # doctest: +SKIP
    >>> out = ev.evaluate(deltas, episodes=50, seeds=seeds)    # TensorDict [N, M], as Evaluator  # doctest: +SKIP

Each generation's candidates are split into contiguous shares, one per Ray actor; every actor
runs a local :class:`~torchrl_abs.evaluation.Evaluator` (the batched env, the same policy file)
on its share and sends back plain tensors. Because an episode's result depends only on its
body and its seed (the evaluator is batch-invariant), the search proceeds exactly as on one
machine: with the same seed a Ray run and a local run give the same result.

Faults: an actor that dies mid-generation (node lost, process killed) is replaced by a new one
and its share is run again, up to ``max_retries`` times per share. The search checkpoint of
``recipes/de_attack.py`` is unaffected, so ``--resume`` works as locally.

Ray is optional: ``pip install -e ".[ray]"``.
"""

from __future__ import annotations

import contextlib
import os

import numpy as np
import torch
from tensordict import TensorDict

from torchrl_abs.evaluation.base import EPISODE_FIELDS
from torchrl_abs.evaluation.batched import Evaluator
from torchrl_abs.morphology.physics import perturbation_space
from torchrl_abs.policies import load_policy
from torchrl_abs.robots import prepare_robot

__all__ = ["RayEvaluator", "require_ray"]


def require_ray():
    try:
        import ray  # noqa: PLC0415 (optional extra: pip install ray)
    except ImportError:
        raise ImportError("the Ray backend needs Ray: pip install -e '.[ray]' (or pip install 'ray>=2.9')") from None
    return ray


#: seconds to wait for a replacement actor to start before its share goes to a surviving actor
PLACE_TIMEOUT_S = 60.0


class _EvalWorker:
    """The body of a Ray actor: a local Evaluator built from the policy file."""

    def __init__(
        self,
        robot: str,
        policy: str,
        kwargs: dict,
        register: tuple[str, ...] = (),
        asset_root: str | None = None,
        missing_meshes: str = "error",
    ):

        # robots registered by the user's modules exist here too, and robots read from the user's clone
        prepare_robot(robot, register=register, asset_root=asset_root, missing_meshes=missing_meshes)
        torch.set_num_threads(1)
        deterministic = kwargs.get("deterministic", False)
        self.evaluator = Evaluator(robot, load_policy(policy, robot=robot, deterministic=deterministic), **kwargs)

    def evaluate(self, deltas: np.ndarray, episodes: int, seeds: np.ndarray) -> tuple[dict, int]:
        before = self.evaluator.steps_simulated
        out = self.evaluator.evaluate(deltas, episodes, seeds=torch.as_tensor(seeds))
        return {k: out[k].numpy() for k in EPISODE_FIELDS}, self.evaluator.steps_simulated - before

    def pid(self) -> int:
        return os.getpid()

    def node_id(self) -> str:
        """The Ray node this actor runs on (hex id)."""
        import ray  # noqa: PLC0415 (optional extra: pip install ray)

        return ray.get_runtime_context().get_node_id()


class RayEvaluator:
    """Split candidate evaluation over Ray actors; same ``evaluate`` as the local Evaluator.

    Args:
        robot: robot name.
        policy: policy file path or shipped policy name (loaded by every actor).
        num_actors: actors (by default one per CPU Ray reports, at most 64).
        address: Ray cluster address (``None``: start or reuse a local instance; ``"auto"``:
            the running cluster).
        cpus_per_actor: CPUs reserved per actor (its physics threads).
        max_retries: re-runs of a share whose actor died, before giving up.
        register: modules every actor imports first (robots registered with ``--register``).
        asset_root: the asset folder of a robot read from its upstream repository (``h1``), as seen
            from every node; missing_meshes: its stand-in for missing mesh files (:mod:`torchrl_abs.mjcf`).
        **evaluator_kwargs: passed to each actor's Evaluator (attack, eps, num_worlds, ...).
    """

    def __init__(
        self,
        robot: str,
        policy: str,
        *,
        num_actors: int | None = None,
        address: str | None = None,
        cpus_per_actor: float = 1,
        max_retries: int = 3,
        register: tuple[str, ...] = (),
        asset_root: str | None = None,
        missing_meshes: str = "error",
        **evaluator_kwargs,
    ):
        ray = require_ray()
        if not ray.is_initialized():
            init = {"address": address, "ignore_reinit_error": True, "log_to_driver": False}
            if address is None:
                init["include_dashboard"] = False
            ray.init(**init)
        self._ray = ray
        self.space = perturbation_space(
            robot, evaluator_kwargs.get("attack", "length"), evaluator_kwargs.get("eps", 0.05)
        )
        if num_actors is None:
            num_actors = max(1, min(64, int(ray.cluster_resources().get("CPU", 1) // cpus_per_actor)))
        if num_actors < 1:
            raise ValueError(f"num_actors must be >= 1, got {num_actors}")
        threads = evaluator_kwargs.pop("num_threads", None) or max(1, int(cpus_per_actor))
        self._args = (
            robot,
            str(policy),
            {**evaluator_kwargs, "num_threads": threads},
            tuple(register),
            asset_root,
            missing_meshes,
        )
        self._remote = ray.remote(num_cpus=cpus_per_actor, max_restarts=0)(_EvalWorker)
        self._cpus_per_actor = float(cpus_per_actor)
        self.actors = [self._new_actor() for _ in range(int(num_actors))]
        self.max_retries = int(max_retries)
        self.steps_simulated = 0
        self.replaced = 0  # actors replaced after a failure

    def _new_actor(self):
        return self._remote.remote(*self._args)

    def _lost_errors(self) -> tuple[type[BaseException], ...]:
        """Errors that mean an actor or its node is gone (not an error of the evaluation itself)."""
        ex = self._ray.exceptions
        names = ("RayActorError", "ActorDiedError", "ActorUnavailableError", "NodeDiedError", "ObjectLostError")
        return tuple(getattr(ex, n) for n in names if hasattr(ex, n))

    def _replace(self, dead):
        """Drop a dead actor; its work goes to a new actor if one can be placed within
        ``PLACE_TIMEOUT_S`` (a killed process freed its CPUs), else to a surviving actor (a lost
        node took its CPUs with it). RuntimeError if no actor is left and none can be placed."""
        self.actors = [a for a in self.actors if a != dead]
        with contextlib.suppress(Exception):
            self._ray.kill(dead)
        free = self._ray.available_resources().get("CPU", 0.0)
        if free >= self._cpus_per_actor or not self.actors:
            actor = self._new_actor()
            ready, _ = self._ray.wait([actor.__ray_ready__.remote()], timeout=PLACE_TIMEOUT_S)
            if ready:
                self.actors.append(actor)
                return actor
            with contextlib.suppress(Exception):
                self._ray.kill(actor)
            if not self.actors:
                raise RuntimeError(
                    f"no Ray actor is left and none could be placed within {PLACE_TIMEOUT_S} s "
                    "(the cluster has no free CPU for one)"
                )
        self._next = (getattr(self, "_next", -1) + 1) % len(self.actors)
        return self.actors[self._next]

    def close(self) -> None:
        for a in self.actors:
            self._ray.kill(a)
        self.actors = []

    def evaluate(self, deltas, episodes: int, seeds=None, progress=None) -> TensorDict:
        """(N, D) deltas x M episodes -> TensorDict [N, M], exactly as :meth:`Evaluator.evaluate`.

        ``progress(episodes_done)`` is called as each actor's share comes back.
        """
        deltas = np.asarray(self.space.validate(deltas.numpy() if hasattr(deltas, "numpy") else deltas, batch=True))
        N, M = deltas.shape[0], int(episodes)
        if M < 1:
            raise ValueError(f"episodes must be >= 1, got {episodes}")
        seeds = np.broadcast_to(np.arange(M), (N, M)) if seeds is None else np.asarray(seeds, dtype=np.int64)
        shares = [s for s in np.array_split(np.arange(N), len(self.actors)) if len(s)]
        results: dict[int, dict] = {}
        attempts = dict.fromkeys(range(len(shares)), 0)
        owner = {k: self.actors[k] for k in range(len(shares))}
        pending = {owner[k].evaluate.remote(deltas[idx], M, seeds[idx]): k for k, idx in enumerate(shares)}
        lost = self._lost_errors()
        while pending:
            ready, _ = self._ray.wait(list(pending), num_returns=1)
            ref = ready[0]
            k = pending.pop(ref)
            try:
                fields, steps = self._ray.get(ref)
            except lost as e:
                attempts[k] += 1
                if attempts[k] > self.max_retries:
                    raise RuntimeError(f"share {k} failed {attempts[k]} times: {e}") from e
                owner[k] = self._replace(owner[k])  # run the share again elsewhere: same episodes, same result
                self.replaced += 1
                pending[owner[k].evaluate.remote(deltas[shares[k]], M, seeds[shares[k]])] = k
                continue
            results[k] = fields
            self.steps_simulated += steps
            if progress is not None:
                progress(sum(len(shares[j]) for j in results) * M)
        out = {f: torch.as_tensor(np.concatenate([results[k][f] for k in range(len(shares))])) for f in EPISODE_FIELDS}
        return TensorDict(out, batch_size=[N, M])

    def __enter__(self) -> RayEvaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
