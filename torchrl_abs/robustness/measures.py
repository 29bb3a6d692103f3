"""The protocol's measures of one policy at one eps, each a JSON file of the study's keyed cache
(:meth:`torchrl_abs.study.Study.cached`: reused when it was measured with the same settings, so a
moved or cloned results folder is reused as it is), each through the evaluator protocol
(:mod:`torchrl_abs.evaluation`):

- :func:`evaluation`: full episodes on the nominal body or on the reference's adversarial body
  (what ``evaluate.py`` reports: :func:`~torchrl_abs.evaluation.evaluation_summary`);
- :func:`worst_vertex`: every vertex of the box, the worst few again, the worst held out;
- :func:`certificate`: uniform bodies of the box and the exact bound (:func:`~torchrl_abs.certificate.certify`);
- :func:`transfer`: the strongest body in the plain Gymnasium env.

Each takes ``measure``, what the protocol measures with: its settings, robot and study.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

from torchrl_abs.attack.vertices import MAX_VERTICES
from torchrl_abs.certificate import certify
from torchrl_abs.evaluation import (
    confidence_interval,
    evaluate_policy,
    evaluation_summary,
    make_evaluator,
    read_body,
)
from torchrl_abs.morphology.physics import perturbation_space
from torchrl_abs.policies import load_policy
from torchrl_abs.robots import get_robot
from torchrl_abs.robust import sweep_vertices
from torchrl_abs.robustness.config import RobustnessConfig
from torchrl_abs.seeds import EVALUATE_SEED, VERTEX_RECHECK_SEED, VERTEX_SELECTION_SEED
from torchrl_abs.study import Study

__all__ = ["Measure", "certificate", "evaluation", "transfer", "worst_vertex"]


@dataclass(frozen=True)
class Measure:
    """What the measures of a protocol share: its resolved settings, its robot, its study (the
    folder and the cache), whether to show progress bars, and ``emit(event)`` for each measure made
    or reused (``{"measure", "policy", "eps", "result", "reused"}``; ``None``: nobody listens)."""

    config: RobustnessConfig
    robot: str
    study: Study
    progress: bool = False
    emit: Callable[[dict], None] | None = None

    def cached(self, measure: str, name: str, eps: float, file: str, key, compute, key_of=None) -> dict:
        """The study's cached file ``<name>/<file>`` (made by ``compute`` unless reused), announced by ``emit``."""
        data, reused = self.study.cached(os.path.join(name, file), key, compute, key_of=key_of)
        if self.emit is not None:
            self.emit({"measure": measure, "policy": name, "eps": eps, "result": data, "reused": reused})
        return data

    def bar(self, total: int, desc: str, unit: str = "it"):
        return tqdm(total=total, desc=desc, unit=unit, disable=not self.progress)

    def box_evaluator(self, policy: str, eps: float):
        """The batched evaluator of ``policy`` in the eps box of the protocol's attack."""
        loaded = load_policy(policy, robot=self.robot)
        return make_evaluator(
            self.robot, loaded, attack=self.config.attack, eps=eps, max_episode_steps=self.config.max_episode_steps
        )


def _summary_key(data: dict) -> dict:
    """The settings an evaluation summary was measured with (its body by attack, eps and delta, not by
    the path it was read from)."""
    b = data["body"]
    body = [b["attack"], b["eps"], [float(x) for x in b["delta"]]] if b else None
    return {
        "policy": data["policy"],
        "episodes": data["episodes"],
        "max_episode_steps": data.get("max_episode_steps"),
        "body": body,
    }


def evaluation(
    m: Measure, measure: str, name: str, policy: str, eps: float, file: str, episodes: int, body: str | None = None
) -> dict:
    """``episodes`` full episodes of ``policy`` on the nominal body, or on the body of the attack run
    folder ``body``, from ``evaluate.py``'s seeds: its summary (``measure``: ``"clean"`` or
    ``"reference"``), in ``<name>/<file>``."""
    read = read_body(body, m.robot) if body else None
    key = {
        "policy": policy,
        "episodes": episodes,
        "max_episode_steps": m.config.max_episode_steps,
        "body": [read["attack"], read["eps"], read["delta"]] if read else None,
    }

    def compute() -> dict:
        with m.bar(episodes, f"evaluating {policy}", unit="ep") as bar:
            return evaluation_summary(
                m.robot,
                load_policy(policy, robot=m.robot),
                episodes,
                policy_name=policy,
                body=read,
                max_episode_steps=m.config.max_episode_steps,
                progress=lambda n: bar.update(n - bar.n),
            )

    return m.cached(measure, name, eps, file, key, compute, key_of=_summary_key)


def worst_vertex(m: Measure, name: str, policy: str, eps: float) -> dict | None:
    """The vertex check: every vertex of the box on ``vertex_episodes`` common episodes, the
    ``vertex_top`` worst again on M other episodes, the worst of those held out on ``body_episodes``
    more (evaluate.py's seeds); ``None`` above :data:`~torchrl_abs.attack.vertices.MAX_VERTICES`
    vertices or with ``vertex_episodes`` 0."""
    cfg = m.config
    dim = perturbation_space(m.robot, cfg.attack, eps).dim
    if cfg.vertex_episodes == 0 or 2**dim > MAX_VERTICES:
        return None
    key = {
        "policy": policy,
        "attack": cfg.attack,
        "eps": eps,
        "vertex_episodes": cfg.vertex_episodes,
        "vertex_top": cfg.vertex_top,
        "recheck_episodes": cfg.episodes,
        "episodes": cfg.body_episodes,
        "max_episode_steps": cfg.max_episode_steps,
    }

    def compute() -> dict:
        start = time.perf_counter()
        evaluator = m.box_evaluator(policy, eps)
        try:
            k = cfg.vertex_episodes
            with m.bar(2**dim * k, f"vertices of {name}") as bar:
                signs, returns = sweep_vertices(
                    evaluator, eps, k, VERTEX_SELECTION_SEED, progress=lambda n: bar.update(n - bar.n)
                )
            # the few worst, again on M episodes of other seeds: a 2-episode mean picks the unlucky
            # vertex of a policy that falls now and then as readily as the one that always falls
            top = np.argsort(returns, kind="stable")[: cfg.vertex_top]
            seeds = (VERTEX_RECHECK_SEED + torch.arange(cfg.episodes)).expand(len(top), cfg.episodes)
            bodies = torch.as_tensor(eps * signs[top])
            recheck = evaluator.evaluate(bodies, cfg.episodes, seeds=seeds)["return"].mean(-1).numpy()
            worst = int(top[int(np.argmin(recheck))])
            # on the episodes of evaluate.py's default seed, as the clean and reference evaluations
            held = evaluate_policy(
                evaluator, cfg.body_episodes, seed=EVALUATE_SEED, per_episode=True, delta=eps * signs[worst]
            )
        finally:
            evaluator.close()
        mean, lo, hi = confidence_interval(held["returns"])
        return {
            "vertices": len(signs),
            "signs": signs[worst].astype(int).tolist(),
            "delta": (eps * signs[worst]).tolist(),
            "selection_return": float(returns[worst]),
            "recheck": [
                {
                    "signs": signs[i].astype(int).tolist(),
                    "selection_return": float(returns[i]),
                    "recheck_return": float(r),
                }
                for i, r in zip(top, recheck, strict=True)
            ],
            "return_mean": mean,
            "return_ci95": [lo, hi],
            "fall_rate": held["fall_rate"],
            "vertex_returns": returns.tolist(),
            "seconds": time.perf_counter() - start,
        }

    return m.cached("vertex", name, eps, f"vertices-{cfg.attack}-eps{eps:g}.json", key, compute)


def certificate(m: Measure, name: str, policy: str, eps: float, clean: float) -> dict | None:
    """The certificate over the box (:func:`~torchrl_abs.certificate.certify`) against the clean
    return ``clean``; ``None`` with ``certify_bodies`` 0."""
    cfg = m.config
    if cfg.certify_bodies == 0:
        return None
    key = {
        "policy": policy,
        "attack": cfg.attack,
        "eps": eps,
        "bodies": cfg.certify_bodies,
        "episodes": cfg.certify_episodes,
        "threshold": cfg.certify_threshold,
        "clean": clean,
        "max_episode_steps": cfg.max_episode_steps,
    }

    def compute() -> dict:
        start = time.perf_counter()
        evaluator = m.box_evaluator(policy, eps)
        try:
            with m.bar(cfg.certify_bodies * cfg.certify_episodes, f"certificate of {name}") as bar:
                cert = certify(
                    evaluator,
                    clean,
                    bodies=cfg.certify_bodies,
                    episodes=cfg.certify_episodes,
                    threshold=cfg.certify_threshold,
                    progress=lambda n: bar.update(n - bar.n),
                )
        finally:
            evaluator.close()
        return {**cert, "seconds": time.perf_counter() - start}

    return m.cached("certificate", name, eps, f"certificate-{cfg.attack}-eps{eps:g}.json", key, compute)


def transfer(m: Measure, name: str, policy: str, eps: float, delta) -> dict | None:
    """The body ``delta`` in the plain Gymnasium env (TorchRL SerialEnv of Gymnasium workers with the
    MorphologyTransform), and the nominal body on the same seeds (evaluate.py's). ``None`` for
    robots without a Gymnasium id, policies that observe their body, or ``transfer_episodes`` 0."""
    cfg = m.config
    gym_id = get_robot(m.robot).gym_id
    if cfg.transfer_episodes == 0 or gym_id is None:  # decided before the policy is loaded
        return None
    loaded = load_policy(policy, robot=m.robot)
    spec = getattr(loaded, "policy_spec", None)
    if spec is not None and spec.body_observation is not None:
        return None
    delta = [float(x) for x in delta]
    n = cfg.transfer_episodes
    key = {"policy": policy, "attack": cfg.attack, "eps": eps, "delta": delta, "episodes": n}

    def compute() -> dict:
        evaluator = make_evaluator(
            m.robot, loaded, env="serial", attack=cfg.attack, eps=eps, worlds=min(n, 4),
            max_episode_steps=cfg.max_episode_steps,
        )  # fmt: skip
        try:
            bodies = torch.tensor([[0.0] * len(delta), delta], dtype=torch.float64)
            seeds = (EVALUATE_SEED + torch.arange(n)).expand(2, n)
            r = evaluator.evaluate(bodies, n, seeds=seeds)
        finally:
            evaluator.close()
        rows = {}
        for k, body in enumerate(("clean", "body")):
            rows[body] = {"return_mean": float(r["return"][k].mean()), "fall_rate": float(r["fell"][k].double().mean())}
        share = rows["body"]["return_mean"] / rows["clean"]["return_mean"]
        return {"gym_id": gym_id, "episodes": n, **rows, "share_of_clean": share}

    return m.cached("transfer", name, eps, f"transfer-{cfg.attack}-eps{eps:g}.json", key, compute)
