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

This module is the command line (its parser and :func:`main`): it imports no heavy library, so
``--help`` and a wrong argument answer at once; the evaluation itself is
:func:`torchrl_abs.cli.evaluate.evaluate` (over :func:`torchrl_abs.evaluation.evaluation_summary`),
imported once the arguments are parsed.
"""

from __future__ import annotations

import argparse
import importlib
import os

from torchrl_abs.assets.policies import shipped_policies
from torchrl_abs.cli import add_robot_arguments, guarded, parse, return_format
from torchrl_abs.io import write_json
from torchrl_abs.seeds import EVALUATE_SEED

__all__ = ["main", "make_parser", "summary_line"]


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--policy",
        required=True,
        help=f"a shipped policy name ({sorted(shipped_policies())}), a policy file, torchscript:PATH, "
        "sb3:PATH[?vecnormalize=STATS.pkl] or onnx:PATH[?output=NAME]",
    )
    p.add_argument(
        "--robot",
        default=None,
        help="the robot (default: the policy file's own; needed for torchscript:, sb3: and onnx:)",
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


def summary_line(s: dict) -> str:
    """The line the command prints of an evaluation summary (:func:`torchrl_abs.evaluation.evaluation_summary`)."""
    deterministic = s["deterministic"] or s["policy_info"].get("noise") == "none"
    mode = "deterministic" if deterministic else "stochastic"
    if s["body"]:
        mode += f", body of {s['body']['source']}"
    num = return_format(s["return_mean"])
    lo, hi = s["return_ci95"]
    return (
        f"{s['policy']} ({s['robot']}, {mode}, {s['episodes']} episodes, seed {s['seed']}): "
        f"return {num(s['return_mean'])} ± {num(s['return_std'])} (mean 95% CI [{num(lo)}, "
        f"{num(hi)}]), velocity {s['velocity_mean']:.2f} m/s, "
        f"falls {s['falls']}/{s['episodes']} = {100 * s['fall_rate']:.1f}% "
        f"(95% CI [{100 * s['fall_rate_ci95'][0]:.1f}, {100 * s['fall_rate_ci95'][1]:.1f}]%), {s['seconds']:.0f} s"
    )


def main(argv: list[str] | None = None) -> int:
    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args

    def work() -> int:
        s = importlib.import_module("torchrl_abs.cli.evaluate").evaluate(args, progress=True)  # torch, TorchRL
        print(summary_line(s))
        if args.json:
            os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
            write_json(args.json, s)
        return 0

    return guarded(work, interrupted="nothing was written; run the command again")
