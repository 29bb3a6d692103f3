"""The evaluation of ``recipes/evaluate.py``: :func:`evaluate` loads the policy, runs its episodes
and summarises them (return, velocity and fall rate with intervals). The command line, its parser
and its help are :mod:`torchrl_abs.cli.evaluate_command` (light: it imports this module once the
arguments are parsed); :func:`main` and :func:`make_parser` are re-exported here.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import torch
from tqdm import tqdm

from torchrl_abs.cli.evaluate_command import main, make_parser
from torchrl_abs.evaluation import confidence_interval, evaluate_policy, make_evaluator, proportion_interval
from torchrl_abs.io import check_output_file
from torchrl_abs.policies import load_policy, load_policy_file
from torchrl_abs.robots import get_task, load_robot_modules, provide_robot, simulated_robots

__all__ = ["PER_EPISODE", "evaluate", "main", "make_parser", "read_body"]

#: what evaluate_policy(per_episode=True) adds: lists with one value per episode
PER_EPISODE = ("returns", "velocities", "lengths", "falls")


def evaluate(args: argparse.Namespace, *, progress: bool = False) -> dict:
    """Load, run and summarise; ValueError names a bad argument."""
    for name in ("episodes", "worlds", "max_episode_steps"):
        if getattr(args, name) < 1:
            raise ValueError(f"{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.json:  # checked before the evaluation, not after it
        check_output_file(args.json, "json")
    if not 0 <= args.seed <= 2**62:
        raise ValueError(f"seed must be an integer in [0, 2**62], got {args.seed}")

    load_robot_modules(args.register)
    if args.robot is not None:
        provide_robot(args.robot, args.asset_root, missing_meshes=args.missing_meshes)
        get_task(args.robot)  # the robot named first (every one, the closest name), before the policy is blamed
    policy = load_policy(args.policy, deterministic=args.deterministic, robot=args.robot)
    robot = args.robot or getattr(policy, "robot", None)
    if robot is None:
        raise ValueError(f"robot: {args.policy} does not say which robot it is for: pass --robot")
    if robot not in simulated_robots():
        raise ValueError(
            f"policy {args.policy} is for robot {robot!r}, which is not registered: {_register_hint(args)}"
        )
    body = read_body(args.body, robot) if args.body else None
    shape = {"attack": body["attack"], "eps": body["eps"]} if body else {}
    torch.set_num_threads(1)
    evaluator = make_evaluator(
        robot,
        policy,
        env=args.env,
        **shape,
        worlds=min(args.episodes, args.worlds),
        deterministic=args.deterministic,
        threads=args.threads or None,
        max_episode_steps=args.max_episode_steps,
    )
    t0 = time.perf_counter()
    with tqdm(total=args.episodes, desc=f"evaluating {args.policy}", unit="ep", disable=not progress) as bar:
        ev = evaluate_policy(
            evaluator,
            args.episodes,
            seed=args.seed,
            per_episode=True,
            progress=lambda n: bar.update(n - bar.n),
            delta=None if body is None else body["delta"],
        )
    seconds = time.perf_counter() - t0
    evaluator.close()
    _, r_lo, r_hi = confidence_interval(ev["returns"])
    falls = sum(ev["falls"])
    _, f_lo, f_hi = proportion_interval(falls, ev["episodes"])
    return {
        "policy": args.policy,
        "policy_sha256": policy.sha256,
        "robot": robot,
        "env": args.env,
        "policy_info": evaluator.policy.describe(),
        "deterministic": args.deterministic,
        "seed": args.seed,
        "max_episode_steps": args.max_episode_steps,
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
    try:
        with open(file) as f:
            result = json.load(f)
        body = {
            "source": os.path.abspath(file),
            "attack": result["attack"],
            "eps": float(result["eps"]),
            "delta": [float(x) for x in result["delta_best"]],
            "parts": list(result["parts"]),
        }
        other = result["robot"]
    except FileNotFoundError:
        raise ValueError(f"body: no attack result at {file}") from None
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"body: {file} is not an attack's result.json ({type(e).__name__}: {e})") from None
    if other != robot:
        raise ValueError(f"body: {file} is a body of {other!r}, the policy is for {robot!r}")
    return body


def _register_hint(args) -> str:
    """What to pass for a policy of a robot that is not registered: the modules its training run
    recorded, when its file says."""
    try:
        modules = list(load_policy_file(args.policy).get("config", {}).get("register", []))
    except Exception:  # not a project policy file: nothing recorded
        modules = []
    if modules:
        return f"pass --register {' '.join(modules)} (the modules its training run registered robots with)"
    return "pass --register MODULE, the module that registers it"
