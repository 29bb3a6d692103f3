"""The evaluation of ``recipes/evaluate.py``: :func:`evaluate` loads the policy, runs its episodes
and summarises them (return, velocity and fall rate with intervals). The command line, its parser
and its help are :mod:`torchrl_abs.cli.evaluate_command` (light: it imports this module once the
arguments are parsed); :func:`main` and :func:`make_parser` are re-exported here.
"""

from __future__ import annotations

import argparse

import torch
from tqdm import tqdm

from torchrl_abs.cli.evaluate_command import main, make_parser
from torchrl_abs.evaluation import PER_EPISODE, evaluation_summary, read_body
from torchrl_abs.io import check_output_file
from torchrl_abs.policies import load_policy, load_policy_file
from torchrl_abs.robots import get_task, prepare_robot, simulated_robots

__all__ = ["PER_EPISODE", "evaluate", "main", "make_parser", "read_body"]


def evaluate(args: argparse.Namespace, *, progress: bool = False) -> dict:
    """Load, run and summarise (:func:`torchrl_abs.evaluation.evaluation_summary`); ValueError names a bad argument."""
    for name in ("episodes", "worlds", "max_episode_steps"):
        if getattr(args, name) < 1:
            raise ValueError(f"{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.json:  # checked before the evaluation, not after it
        check_output_file(args.json, "json")
    if not 0 <= args.seed <= 2**62:
        raise ValueError(f"seed must be an integer in [0, 2**62], got {args.seed}")

    prepare_robot(args.robot, register=args.register, asset_root=args.asset_root, missing_meshes=args.missing_meshes)
    if args.robot is not None:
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
    torch.set_num_threads(1)
    with tqdm(total=args.episodes, desc=f"evaluating {args.policy}", unit="ep", disable=not progress) as bar:
        return evaluation_summary(
            robot,
            policy,
            args.episodes,
            policy_name=args.policy,
            body=body,
            seed=args.seed,
            env=args.env,
            worlds=args.worlds,
            threads=args.threads,
            deterministic=args.deterministic,
            max_episode_steps=args.max_episode_steps,
            progress=lambda n: bar.update(n - bar.n),
        )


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
