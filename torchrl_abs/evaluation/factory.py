"""The one place that picks an evaluator: :func:`make_evaluator`."""

from __future__ import annotations

from torchrl_abs.choices import BACKENDS, ENVS
from torchrl_abs.evaluation.base import EpisodeEvaluator
from torchrl_abs.evaluation.batched import Evaluator
from torchrl_abs.evaluation.gym import GymEvaluator
from torchrl_abs.evaluation.ray import RayEvaluator

__all__ = ["make_evaluator"]


def make_evaluator(
    robot: str,
    policy,
    *,
    env: str = "batched",
    backend: str = "local",
    attack: str = "length",
    eps: float = 0.05,
    worlds: int = 256,
    deterministic: bool = False,
    max_episode_steps: int = 1000,
    threads: int | None = None,
    policy_name: str | None = None,
    ray_actors: int | None = None,
    ray_address: str | None = None,
    register: tuple[str, ...] = (),
    asset_root: str | None = None,
    missing_meshes: str = "error",
) -> EpisodeEvaluator:
    """The evaluator of ``policy`` on ``robot`` in the ``attack`` box of ``eps``, where the
    episodes run (:mod:`torchrl_abs.choices`: ``env`` batched / serial / parallel, ``backend``
    local / ray).

    ``worlds``: worlds of the batched env, worker envs of serial / parallel (episodes at once).
    Ray's actors load the policy from its file (``policy_name``: a name :func:`~torchrl_abs.policies.load_policy`
    reads on every node) and import ``register`` first, and read ``asset_root`` with
    ``missing_meshes`` for a robot of :data:`~torchrl_abs.robots.PROVIDED_ROBOTS`.
    """
    if env not in ENVS:
        raise ValueError(f"env must be one of {list(ENVS)}, got {env!r}")
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if env != "batched":
        if backend != "local":
            raise ValueError(f"backend {backend!r} runs the batched env: use env 'batched' with it")
        return GymEvaluator(
            robot,
            policy,
            attack=attack,
            eps=eps,
            workers=worlds,
            parallel=env == "parallel",
            deterministic=deterministic,
            max_episode_steps=max_episode_steps,
        )
    common = dict(
        attack=attack,
        eps=eps,
        num_worlds=worlds,
        deterministic=deterministic,
        max_episode_steps=max_episode_steps,
        num_threads=threads or None,
    )
    if backend == "ray":
        if policy_name is None:
            raise ValueError("backend 'ray': its actors load the policy from its file: give policy_name")
        return RayEvaluator(
            robot,
            policy_name,
            num_actors=ray_actors,
            address=ray_address,
            register=tuple(register),
            asset_root=asset_root,
            missing_meshes=missing_meshes,
            **common,
        )
    return Evaluator(robot, policy, **common)
