"""Command line of the eps sweep (``recipes/sweep.py``): :func:`torchrl_abs.sweep.run_sweep` over
the attacks and strengths given; every other option passes to each attack.

    python recipes/sweep.py --robot walker2d                     # quick attacks, out: runs/sweep-walker2d
    python recipes/sweep.py --robot walker2d --preset paper --out runs/sweep-w
"""

from __future__ import annotations

import argparse
import importlib
import os

from torchrl_abs.choices import ATTACK_HELP
from torchrl_abs.cli import add_contract_argument, guarded, parse
from torchrl_abs.cli.attack import passthrough_config

__all__ = ["main", "make_parser"]


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sweep.py",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Every other option is passed to each attack (see de_attack.py --help).",
    )
    p.add_argument("--robot", default="walker2d", help="registered robot with a task (default: walker2d)")
    add_contract_argument(p)
    p.add_argument(
        "--eps",
        type=float,
        nargs="+",
        default=[0.0, 0.01, 0.05, 0.1],
        help="attack strengths (default: 0 0.01 0.05 0.1)",
    )
    p.add_argument(
        "--attacks",
        nargs="+",
        default=["length", "thickness"],
        help="the attacks, each as --attack of de_attack.py: " + ATTACK_HELP + " (default: length thickness)",
    )
    p.add_argument("--out", default=None, help="sweep folder (default: runs/sweep-<robot>)")
    p.add_argument(
        "--no-render", action="store_true", help="skip the comparison animation and filmstrip (default: drawn)"
    )
    p.add_argument("--render-steps", type=int, default=300, help="env steps of the animation (default: 300)")
    return p


def main(argv: list[str] | None = None) -> int:
    parsed = parse(make_parser(), argv, known=True)
    if isinstance(parsed, int):
        return parsed
    args, passthrough = parsed

    def work() -> int:
        base = passthrough_config(passthrough, args.robot, "the sweep")
        out = args.out or os.path.join("runs", f"sweep-{args.robot}")
        rows = importlib.import_module("torchrl_abs.sweep").run_sweep(
            base,
            out,
            eps_values=args.eps,
            attacks=args.attacks,
            render=not args.no_render,
            render_steps=args.render_steps,
            progress=True,
        )
        print(f"sweep of {args.robot}: {len(rows)} rows -> {out}/sweep.csv, sweep.png")
        return 0

    return guarded(work, interrupted="rerun the same command to resume the sweep")
