"""Command line of the sim2sim diagnosis (``recipes/diagnose.py``): :func:`torchrl_abs.diagnosis.run_diagnosis`
over the families and strengths given; every other option passes to each attack.

    python recipes/diagnose.py --robot walker2d                 # every family, quick attacks
    python recipes/diagnose.py --robot walker2d --families mass friction latency --eps 0.1 0.3 0.5
"""

from __future__ import annotations

import argparse
import importlib
import os

from torchrl_abs.choices import LATENCY, PHYSICS_FAMILIES
from torchrl_abs.cli import add_contract_argument, guarded, parse
from torchrl_abs.cli.attack import passthrough_config

__all__ = ["main", "make_parser"]


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="diagnose.py",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Every other option is passed to each attack (see de_attack.py --help): --policy, --preset, ...",
    )
    p.add_argument("--robot", default="walker2d", help="registered robot with a task (default: walker2d)")
    add_contract_argument(p)
    p.add_argument(
        "--families",
        nargs="+",
        default=[*PHYSICS_FAMILIES, LATENCY],
        help="the families, each alone: length, thickness, both, "
        + ", ".join(PHYSICS_FAMILIES)
        + ", latency (default: every physical family and latency)",
    )
    p.add_argument(
        "--eps",
        type=float,
        nargs="+",
        default=[0.05, 0.1, 0.2, 0.3, 0.5],
        help="the strengths tried in turn until a family fells the policy (default: 0.05 0.1 0.2 0.3 0.5)",
    )
    p.add_argument(
        "--latencies",
        type=int,
        nargs="+",
        default=[1, 2, 3, 5, 8],
        help="latency: the longest delays tried in turn, in control steps (default: 1 2 3 5 8)",
    )
    p.add_argument(
        "--combined-eps",
        type=float,
        default=0.05,
        help="every family at once at this common eps (latency: its smallest delay) (default: 0.05)",
    )
    p.add_argument(
        "--fall-threshold",
        type=float,
        default=0.5,
        help="a family fells the policy when this share of the held-out episodes fall (default: 0.5)",
    )
    p.add_argument("--out", default=None, help="diagnosis folder (default: runs/diagnose-<robot>)")
    return p


def main(argv: list[str] | None = None) -> int:
    parsed = parse(make_parser(), argv, known=True)
    if isinstance(parsed, int):
        return parsed
    args, passthrough = parsed

    def work() -> int:
        base = passthrough_config(passthrough, args.robot, "the diagnosis").replace(render=False)
        out = args.out or os.path.join("runs", f"diagnose-{args.robot}")
        report = importlib.import_module("torchrl_abs.diagnosis").run_diagnosis(
            base,
            out,
            families=args.families,
            eps_values=args.eps,
            latencies=args.latencies,
            combined_eps=args.combined_eps,
            fall_threshold=args.fall_threshold,
            progress=True,
        )
        felled = [r["family"] for r in report["rows"] if r["felled_at"] is not None]
        print(f"diagnosis of {args.robot}: {len(felled)} of {len(report['rows'])} families fell it -> {out}/table.md")
        return 0

    return guarded(work, interrupted="rerun the same command to resume the diagnosis")
