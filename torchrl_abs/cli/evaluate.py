"""Evaluate a policy on its robot's Gymnasium v5 task: return, velocity and fall rate with intervals.

    python recipes/evaluate.py --policy walker2d                      # the shipped policy, 500 episodes
    python recipes/evaluate.py --policy runs/ppo-ant-0/policy.pt --episodes 200 --deterministic
    python recipes/evaluate.py --policy humanoid --json runs/humanoid-eval.json

Runs full episodes (1000 steps unless the policy falls) on the batched env, whose task is
Gymnasium's bit for bit, with the stochastic policy as in the paper (``--deterministic``: the
Gaussian's mean), on the attack's episode loop: episode i has seed ``--seed`` + i (its reset
noise and its action noise), so a rerun repeats every episode. Prints the mean return with its
95% confidence interval, the forward velocity, and the fall rate (episodes that terminated
before the time limit) with its Wilson 95% interval: 50 episodes pin a fall rate only to about
+-6 points, so the default is 500.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import torch
from tqdm import tqdm

from torchrl_abs.cli import add_robot_arguments, guarded, parse, return_format
from torchrl_abs.evaluation import confidence_interval, evaluate_policy, make_evaluator, proportion_interval
from torchrl_abs.io import check_output_file, write_json
from torchrl_abs.policies import load_policy, load_policy_file, shipped_policies
from torchrl_abs.robots import load_robot_modules, provide_robot, simulated_robots
from torchrl_abs.seeds import EVALUATE_SEED

#: what evaluate_policy(per_episode=True) adds: lists with one value per episode
PER_EPISODE = ("returns", "velocities", "lengths", "falls")


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--policy",
        required=True,
        help=f"a shipped policy name ({sorted(shipped_policies())}), a policy file, torchscript:PATH or "
        "sb3:PATH[?vecnormalize=STATS.pkl]",
    )
    p.add_argument(
        "--robot", default=None, help="the robot (default: the policy file's own; needed for torchscript: and sb3:)"
    )
    add_robot_arguments(p)
    p.add_argument("--episodes", type=int, default=500, help="episodes to run, >= 1 (default: 500)")
    p.add_argument(
        "--deterministic",
        action="store_true",
        help="act with the Gaussian's mean instead of sampling (default: sample, as in training)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=EVALUATE_SEED,
        help=f"seed of the episodes; episode i uses seed + i (default: {EVALUATE_SEED}, as ppo_train's final "
        "evaluation)",
    )
    p.add_argument(
        "--env",
        default="batched",
        choices=["batched", "serial", "parallel"],
        help="batched (MultiBodyEnv) or TorchRL SerialEnv / ParallelEnv of Gymnasium workers (default: batched)",
    )
    p.add_argument(
        "--worlds", type=int, default=256, help="worlds simulated at once, workers of serial/parallel (default: 256)"
    )
    p.add_argument("--threads", type=int, default=0, help="physics threads (default: 0, all CPUs)")
    p.add_argument("--max-episode-steps", type=int, default=1000, help="episode length, >= 1 (default: 1000)")
    p.add_argument(
        "--body",
        default=None,
        metavar="RESULT",
        help="evaluate on an attack's body instead of the nominal one: an attack's result.json or its run "
        "folder (its attack, eps and delta_best; e.g. does another policy survive the body that felled this one?) "
        "(default: the nominal body)",
    )
    p.add_argument(
        "--json",
        default=None,
        metavar="FILE",
        help="also write the summary (and per-episode values) here (default: print only)",
    )
    return p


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
        if args.robot not in simulated_robots():  # the robot named first, before the policy is blamed
            raise ValueError(f"robot must be one of {simulated_robots()}, got {args.robot!r}")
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


def main(argv: list[str] | None = None) -> int:
    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args

    def work() -> int:
        s = evaluate(args, progress=True)
        deterministic = s["deterministic"] or s["policy_info"].get("noise") == "none"
        mode = "deterministic" if deterministic else "stochastic"
        if s["body"]:
            mode += f", body of {s['body']['source']}"
        num = return_format(s["return_mean"])
        lo, hi = s["return_ci95"]
        print(
            f"{s['policy']} ({s['robot']}, {mode}, {s['episodes']} episodes, seed {s['seed']}): "
            f"return {num(s['return_mean'])} ± {num(s['return_std'])} (mean 95% CI [{num(lo)}, "
            f"{num(hi)}]), velocity {s['velocity_mean']:.2f} m/s, "
            f"falls {s['falls']}/{s['episodes']} = {100 * s['fall_rate']:.1f}% "
            f"(95% CI [{100 * s['fall_rate_ci95'][0]:.1f}, {100 * s['fall_rate_ci95'][1]:.1f}]%), {s['seconds']:.0f} s"
        )
        if args.json:
            os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
            write_json(args.json, s)
        return 0

    return guarded(work, interrupted="nothing was written; run the command again")
