"""``torchrl-abs`` (or ``python -m torchrl_abs``): every recipe from anywhere, and what is available.

    torchrl-abs robots                 # the registered robots and the parts each attack changes
    torchrl-abs robots --robot NAME    # one robot: its control step, what ends an episode, its parts
    torchrl-abs policies               # the shipped policies: robot, observation, what they are
    torchrl-abs attack --help          # recipes/de_attack.py
    torchrl-abs evaluate --policy walker2d --episodes 100
    torchrl-abs train --robot walker2d --out runs/w        # recipes/ppo_train.py
    torchrl-abs adapt --teacher walker2d-robust --out runs/a   # recipes/adapt_train.py
    torchrl-abs robustness --quick --policy vanilla=walker2d --eps 0.05 --out runs/card
    torchrl-abs sweep --help
    torchrl-abs diagnose --families mass friction latency   # recipes/diagnose.py
    torchrl-abs export runs/attack body.xml   # a run's strongest body, for any simulator
    torchrl-abs leaderboard examples/leaderboard/manifest.yaml --out runs/board

Works from any folder (the recipes need the repository); the resume commands the recipes print
after Ctrl-C are of this form, with the run folder's full path.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from torchrl_abs.cli import add_robot_arguments, guarded, parse

#: each command's module (imported when it is run: none of them imports a heavy library before
#: its arguments are parsed) and what it does
COMMANDS = {
    "attack": ("torchrl_abs.cli.attack", "the body-shape attack (recipes/de_attack.py)"),
    "evaluate": ("torchrl_abs.cli.evaluate_command", "a policy's return and fall rate (recipes/evaluate.py)"),
    "train": ("torchrl_abs.cli.train", "PPO training (recipes/ppo_train.py)"),
    "adapt": (
        "torchrl_abs.cli.adapt",
        "a policy blind to its body, from a teacher that sees it (recipes/adapt_train.py)",
    ),
    "robustness": (
        "torchrl_abs.cli.robustness",
        "policies compared, robustness cards (recipes/robustness.py)",
    ),
    "sweep": ("torchrl_abs.cli.sweep", "the eps sweep (recipes/sweep.py)"),
    "diagnose": ("torchrl_abs.cli.diagnose", "which physical mismatch fells a policy first (recipes/diagnose.py)"),
    "export": ("torchrl_abs.cli.export", "a run's strongest body as a standalone MJCF, meshes beside it"),
    "leaderboard": ("torchrl_abs.cli.leaderboard", "walking policies ranked by their robustness cards"),
}


def _robots():
    """:mod:`torchrl_abs.robots` (MuJoCo), imported by the listings, not by the other commands."""
    return importlib.import_module("torchrl_abs.robots")


def _morphology():
    """:mod:`torchrl_abs.morphology` (MuJoCo), imported by the listings."""
    return importlib.import_module("torchrl_abs.morphology")


def _policies():
    """:mod:`torchrl_abs.policies` (torch), imported by the listing of the shipped policies."""
    return importlib.import_module("torchrl_abs.policies")


def list_robots(register=()) -> str:
    """Every registered robot with a task: its Gymnasium id and the parts of each attack."""

    robots = _robots()
    robots.load_robot_modules(tuple(register))
    lines = []
    for name in robots.simulated_robots():
        robot = robots.get_robot(name)
        lines.append(f"{name}" + (f" (Gymnasium: {robot.gym_id})" if robot.gym_id else ""))
        for attack in ("length", "thickness"):
            try:
                parts = _morphology().BodyShapeSpace(name, attack, 0.05).names
            except ValueError as e:
                lines.append(f"  {attack}: not available ({e})")
                continue
            lines.append(f"  {attack} ({len(parts)} parts): {', '.join(parts)}")
    for name, (_, env, get) in sorted(robots.PROVIDED_ROBOTS.items()):
        if name not in robots.simulated_robots():
            lines.append(f"{name} (read from a clone of its upstream repository: --asset-root DIR or ${env}; {get})")
    return "\n".join(lines)


def robots_command(argv: list[str]) -> int:
    """``torchrl-abs robots [--robot NAME] [--register MODULE ...] [--asset-root DIR]``."""
    p = argparse.ArgumentParser(prog="torchrl-abs robots", description="The registered robots and their parts.")
    p.add_argument("--robot", default=None, help="one robot in detail: its file, control step, episode end, parts")
    add_robot_arguments(p)
    p.contract_policy = None  # --contract sets --robot only
    args = parse(p, argv)
    if isinstance(args, int):
        return args

    def work() -> int:
        robots = _robots()
        robots.prepare_robot(
            args.robot, register=args.register, asset_root=args.asset_root, missing_meshes=args.missing_meshes
        )
        if args.robot is None:
            print(list_robots())
            return 0
        print(importlib.import_module("torchrl_abs.morphology.models").describe_robot(args.robot))
        return 0

    return guarded(work)


def list_policies() -> str:
    """Every shipped policy: its robot and, for a policy that observes its body, the space."""

    policies = _policies()
    lines = []
    for name in sorted(policies.shipped_policies()):
        policy = policies.load_policy(name)
        body = policy.policy_spec.body_observation
        seen = f", observes its body's {body[0]} deltas (eps {body[1]:g})" if body else ""
        if hasattr(policy, "teacher_spec"):
            seen = f", blind: estimates its body's {policy.body_attack} deltas from {policy.history} steps of history"
        lines.append(f"{name}: robot {policy.robot}{seen}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        for name, (_, text) in COMMANDS.items():
            print(f"  {name:<11} {text}")
        print("  robots      the registered robots and their parts (--register MODULE ... for a user's own)")
        print("  policies    the shipped policies")
        return 0
    command, rest = argv[0], argv[1:]
    if command == "robots":
        return robots_command(rest)
    if command == "policies":
        return guarded(lambda: print(list_policies()) or 0)
    if command not in COMMANDS:
        known = [*COMMANDS, "robots", "policies"]
        print(f"error: command must be one of {known}, got {command!r}", file=sys.stderr)
        return 2

    return importlib.import_module(COMMANDS[command][0]).main(rest)


if __name__ == "__main__":
    sys.exit(main())
