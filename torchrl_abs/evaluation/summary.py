"""A policy's episodes on one body, summarised as ``evaluate.py`` reports them (and writes them with
``--json``): :func:`evaluation_summary`; the body of an attack's result: :func:`read_body`. The
evaluate command and the robustness protocol's clean and reference-body evaluations both call them."""

from __future__ import annotations

import os
import time
from collections.abc import Callable

from torchrl_abs.evaluation.base import confidence_interval, evaluate_policy, proportion_interval
from torchrl_abs.evaluation.factory import make_evaluator
from torchrl_abs.io import load_attack_result
from torchrl_abs.seeds import EVALUATE_SEED

__all__ = ["PER_EPISODE", "evaluation_summary", "read_body"]

#: what evaluate_policy(per_episode=True) adds: lists with one value per episode
PER_EPISODE = ("returns", "velocities", "lengths", "falls")


def evaluation_summary(
    robot: str,
    policy,
    episodes: int,
    *,
    policy_name: str,
    body: dict | None = None,
    seed: int = EVALUATE_SEED,
    env: str = "batched",
    worlds: int = 256,
    threads: int = 0,
    deterministic: bool = False,
    max_episode_steps: int = 1000,
    progress: Callable[[int], None] | None = None,
) -> dict:
    """``episodes`` full episodes of the loaded ``policy`` (named ``policy_name`` in the summary) on
    the nominal body, or on ``body`` (:func:`read_body`: its attack, eps and delta), episode ``i``
    from seed ``seed + i``: the return and the fall rate with their 95% intervals, the per-episode
    values, the seconds it took. ``worlds`` caps the worlds (or workers) at once, ``threads`` the
    physics threads (0: every CPU); ``progress(episodes_done)``."""
    shape = {"attack": body["attack"], "eps": body["eps"]} if body else {}
    evaluator = make_evaluator(
        robot,
        policy,
        env=env,
        **shape,
        worlds=min(episodes, worlds),
        deterministic=deterministic,
        threads=threads or None,
        max_episode_steps=max_episode_steps,
    )
    try:
        t0 = time.perf_counter()
        delta = None if body is None else body["delta"]
        ev = evaluate_policy(evaluator, episodes, seed=seed, per_episode=True, progress=progress, delta=delta)
        seconds = time.perf_counter() - t0
        info = evaluator.policy.describe()
    finally:
        evaluator.close()
    _, r_lo, r_hi = confidence_interval(ev["returns"])
    falls = sum(ev["falls"])
    _, f_lo, f_hi = proportion_interval(falls, ev["episodes"])
    return {
        "policy": policy_name,
        "policy_sha256": policy.sha256,
        "robot": robot,
        "env": env,
        "policy_info": info,
        "deterministic": deterministic,
        "seed": seed,
        "max_episode_steps": max_episode_steps,
        "body": body,
        **{k: v for k, v in ev.items() if k not in PER_EPISODE},
        "return_ci95": [r_lo, r_hi],
        "falls": falls,
        "fall_rate_ci95": [f_lo, f_hi],
        "seconds": seconds,
        "per_episode": {k: ev[k] for k in PER_EPISODE},
    }


def read_body(path: str, robot: str) -> dict:
    """The body of an attack's ``result.json`` (or run folder): ``{"source", "attack", "eps", "delta", "parts"}``."""

    file = os.path.join(path, "result.json") if os.path.isdir(path) else path
    if not os.path.exists(file):
        raise ValueError(f"body: no attack result at {file}")
    try:
        file, result = load_attack_result(file)
        body = {
            "source": os.path.abspath(file),
            "attack": result["attack"],
            "eps": float(result["eps"]),
            "delta": [float(x) for x in result["delta_best"]],
            "parts": list(result["parts"]),
        }
        other = result["robot"]
    except ValueError as e:
        raise ValueError(f"body: {e}") from None
    except (KeyError, TypeError) as e:
        raise ValueError(f"body: {file} is not an attack's result.json ({type(e).__name__}: {e})") from None
    if other != robot:
        raise ValueError(f"body: {file} is a body of {other!r}, the policy is for {robot!r}")
    return body
