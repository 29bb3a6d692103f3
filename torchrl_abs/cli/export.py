"""``torchrl-abs export RUN_FOLDER OUT.xml``: a run's strongest body as a standalone MJCF
(:func:`torchrl_abs.morphology.export.export_run`), with the mesh files it reads copied into
``meshes/`` beside it, to load in any simulator (``mujoco.MjModel.from_xml_path(OUT.xml)``).

    torchrl-abs export runs/attack-walker2d body.xml                 # an attack run's delta_best
    torchrl-abs export results/h1-cards-quick/h1 h1-strongest.xml    # a robustness card's strongest body
    torchrl-abs export results/cards cards.xml --card vanilla@0.05   # one card of several
    torchrl-abs export runs/attack-h1 h1-nominal.xml --which nominal # the robot the run started from
"""

from __future__ import annotations

import argparse
import importlib

from torchrl_abs.cli import guarded, parse

__all__ = ["main", "make_parser"]

#: the bodies it writes (torchrl_abs.morphology.export.EXPORT_WHICH, without importing MuJoCo)
WHICH = ("best", "nominal")


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="torchrl-abs export", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "run_folder",
        metavar="RUN_FOLDER",
        help="an attack run folder (config.json, result.json), a robustness folder, one policy's folder in it, "
        "or a card-<attack>-eps<eps>.json",
    )
    p.add_argument("out", metavar="OUT.xml", help="the MJCF to write (its meshes go to meshes/ beside it)")
    p.add_argument(
        "--which",
        default="best",
        choices=WHICH,
        help="best (default): the run's strongest body; nominal: delta = 0, the robot the run started from",
    )
    p.add_argument(
        "--card", default=None, help="a robustness folder's card: POLICY or POLICY@EPS (default: its only one)"
    )
    p.add_argument("--force", action="store_true", help="overwrite OUT.xml and mesh files of the same name")
    p.add_argument(
        "--asset-root",
        default=None,
        help="the upstream clone of a robot read from one (h1, h1-2, g1), if it moved since the run "
        "(default: the folder the run recorded)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args

    def work() -> int:
        export = importlib.import_module("torchrl_abs.morphology.export")
        done = export.export_run(
            args.run_folder, args.out, which=args.which, card=args.card, force=args.force, asset_root=args.asset_root
        )
        meshes = f", {len(done['files'])} mesh files in meshes/" if done["files"] else ""
        print(f"{done['robot']} {done['attack']} eps {done['eps']:g}: {done['source']} -> {done['out']}{meshes}")
        return 0  # its notes (latency, stand-ins) are logged on stderr

    return guarded(work)
