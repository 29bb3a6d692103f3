"""The in-training adversary of ``--morph adversarial``: every ``morph_every`` iterations it attacks
the current policy and adds the bodies it finds to the archive the body sampler draws from.

An adversary is any callable ``adversary(actor, archive, iteration) -> dict`` (the metrics of the
history row); :func:`make_adversary` builds the one the config names: a small attack
(:func:`~torchrl_abs.attack.run_attack` with DE or CMA-ES), or a sweep of the box's vertices.
Pass your own to :func:`torchrl_abs.training.train` to train against another search.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np
import torch

from torchrl_abs.attack import AttackConfig, run_attack
from torchrl_abs.evaluation import make_evaluator
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.robust import BodyArchive, sweep_vertices
from torchrl_abs.seeds import ATTACK_MAX_SEED, TRAINING_ATTACK_SEED_FACTOR, VERTEX_SWEEP_SEED
from torchrl_abs.training.config import PPOConfig

__all__ = ["Adversary", "attack_config", "make_adversary"]


class Adversary(Protocol):
    """Attacks the current policy; the bodies it finds join ``archive``; returns history metrics."""

    def __call__(self, actor, archive: BodyArchive, iteration: int) -> dict: ...


def attack_config(cfg: PPOConfig, index: int, init_bodies=()) -> AttackConfig:
    """The :class:`~torchrl_abs.attack.AttackConfig` of the ``index``-th attack of an adversarial
    training run: the ``morph_*`` budget, one final repeat, no held-out selection, no pictures;
    its own seed per attack; ``init_bodies`` (archived bodies, ``morph_seed``) in DE's initial
    population. Algorithm 1 alone (``strategy="paper"``), as the runs trained with it: the
    corners come from ``morph_optimizer="vertices"`` and ``morph_vertices``."""
    m = cfg.morph
    return AttackConfig(
        robot=cfg.robot,
        attack=m.attack,
        eps=m.eps,
        optimizer=m.optimizer,
        strategy="paper",
        init=m.init,
        pop_size=m.pop_size,
        generations=m.generations,
        episodes=m.episodes,
        repeats=1,
        select_top=0,
        worlds=max(4, min(256, m.pop_size * m.episodes)),
        threads=cfg.env.threads,
        max_episode_steps=cfg.env.max_episode_steps,
        seed=(cfg.seed * TRAINING_ATTACK_SEED_FACTOR + index) % (ATTACK_MAX_SEED + 1),
        init_bodies=tuple(tuple(float(x) for x in b) for b in init_bodies),
        render=False,
    )


def make_adversary(cfg: PPOConfig) -> Adversary | None:
    """The adversary of ``cfg`` (None unless ``morph`` is ``adversarial``). The training's torch RNG
    is left as it was (the attack draws its own), and the policy is back in training mode after."""
    if cfg.morph.mode != "adversarial":
        return None
    search: Callable = _sweep_vertices if cfg.morph.optimizer == "vertices" else _search

    def adversary(actor, archive: BodyArchive, iteration: int) -> dict:
        index = iteration // cfg.morph.every
        rng = torch.get_rng_state()
        t0 = time.perf_counter()
        actor.eval()
        try:
            row = search(cfg, actor, archive, iteration, index)
        finally:
            actor.train()
            torch.set_rng_state(rng)
            torch.set_num_threads(1)
        return {**row, "morph/archive_size": len(archive), "time/attack": time.perf_counter() - t0}

    return adversary


def _search(cfg: PPOConfig, actor, archive: BodyArchive, iteration: int, index: int) -> dict:
    """``--morph-optimizer de|cmaes``: one small attack from the ``morph_seed`` strongest archived
    bodies; its best body joins the archive (with its mirror image under ``--morph-mirror``)."""
    result = run_attack(attack_config(cfg, index, archive.strongest(cfg.morph.seed)), policy=actor)
    attacked = result.attacked_reward["mean"]
    archive.add(result.delta_best, attacked, iteration)
    return {
        "morph/attack_clean": result.clean_reward["mean"],
        "morph/attack_return": attacked,
        "morph/attack_reduction_percent": result.reduction_percent,
    }


def _sweep_vertices(cfg: PPOConfig, actor, archive: BodyArchive, iteration: int, index: int) -> dict:
    """``--morph-optimizer vertices``: every vertex of the box, ``morph_episodes`` episodes each on
    this sweep's common seeds; the ``morph_top`` worst join the archive (worst last, so that it is
    the most recent), each with its mirror image under ``--morph-mirror``."""
    m = cfg.morph
    episodes = 2 ** BodyShapeSpace(cfg.robot, m.attack, m.eps).dim * m.episodes
    evaluator = make_evaluator(
        cfg.robot,
        actor,
        attack=m.attack,
        eps=m.eps,
        worlds=min(256, episodes),
        threads=cfg.env.threads or None,
        max_episode_steps=cfg.env.max_episode_steps,
    )
    try:
        seed = VERTEX_SWEEP_SEED + index * m.episodes
        signs, returns = sweep_vertices(evaluator, m.eps, m.episodes, seed)
    finally:
        evaluator.close()
    order = np.argsort(returns, kind="stable")
    for i in order[: m.top][::-1]:
        archive.add(m.eps * signs[i], float(returns[i]), iteration)
    return {
        "morph/attack_return": float(returns[order[0]]),
        "morph/vertex_mean": float(returns.mean()),
        "morph/vertex_top_mean": float(returns[order[: m.top]].mean()),
    }
