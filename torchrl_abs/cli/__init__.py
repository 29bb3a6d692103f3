"""Command lines of the recipes (``recipes/*.py`` are thin wrappers around these)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from torchrl_abs.mjcf import MISSING_MESHES

__all__ = ["add_robot_arguments", "guarded", "parse"]


def return_format(reference: float) -> Callable[[float], str]:
    """How a command prints returns of the size of ``reference``: hundreds or more to the unit,
    small ones (the H1's metres walked) to 4 significant digits."""
    return (lambda x: f"{x:.0f}") if abs(reference) >= 100 else (lambda x: f"{x:.4g}")


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    """``--register`` and ``--asset-root``, the same on every recipe that loads robots."""
    parser.add_argument(
        "--register", nargs="+", default=(), metavar="MODULE", help="modules that register robots (default: none)"
    )
    parser.add_argument(
        "--asset-root",
        default=None,
        help="folder of a robot read from its upstream repository, with --robot (h1, h1-2, g1: a clone of "
        "unitreerobotics/unitree_rl_gym; default: $UNITREE_RL_GYM)",
    )
    parser.add_argument(
        "--missing-meshes",
        default="error",
        choices=MISSING_MESHES,
        help="a mesh file the asset folder lacks: error (default) names it; drop runs without the geoms that "
        "use it (a stand-in recorded in the run's config and result)",
    )


def parse(parser: argparse.ArgumentParser, argv: list[str] | None, *, known: bool = False):
    """``parser.parse_args(argv)`` (``parse_known_args`` with ``known``), or the exit code when
    argparse has printed the problem or ``--help`` (an ``int``)."""
    try:
        return parser.parse_known_args(argv) if known else parser.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)


def guarded(work: Callable[[], int], *, interrupted: Callable[[], str] | str = "") -> int:
    """Run a command's work and map its failures to exit codes, said in one line on stderr:
    2 for a bad setting (``ValueError``), 1 for the disk, a worker or the cluster (``OSError``,
    ``RuntimeError``; the run folder is kept), 130 for Ctrl-C (``interrupted``: what to do next,
    e.g. the resume command)."""
    from torchrl_abs.envs.worlds import route_mujoco_warnings

    route_mujoco_warnings()  # not into a MUJOCO_LOG.TXT in the working directory
    try:
        return work()
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except (OSError, RuntimeError) as e:
        print(f"error: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        hint = interrupted() if callable(interrupted) else interrupted
        print(f"\ninterrupted{': ' + hint if hint else ''}", file=sys.stderr)
        return 130
