"""Which walking policies keep their gait on the strongest body found? A robustness leaderboard.

    torchrl-abs leaderboard examples/leaderboard/manifest.yaml --out runs/board \\
        --asset-root unitree_rl_gym=~/unitree_rl_gym --skip-missing

Each entry of the manifest (docs/leaderboard.md: a policy with its robot, or a deploy contract) gets
its robustness card (the robustness protocol at the manifest's budget: one eps, the quick preset by
default) and its diagnosis (which physical mismatch, and which delay, fells it first), in
``--out/entries/<name>/``; ``leaderboard.md``, ``leaderboard.html`` (one file, opens offline, the
table sorts by the column clicked), ``leaderboard.json`` and ``share.png`` rank them by the strongest
body's share of the clean return, most robust first, with every command that made them.

Everything is checked before anything runs (``--check``: only that, with each entry's commands).
Run the same command again after Ctrl-C or a crash: finished entries are reused as they are, the
one that was running resumes its attacks. This module is the command line; the board is
:func:`torchrl_abs.leaderboard.run_leaderboard`, imported once the arguments are parsed.
"""

from __future__ import annotations

import argparse
import importlib

from torchrl_abs.cli import guarded, parse

__all__ = ["main", "make_parser"]


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="torchrl-abs leaderboard", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("manifest", help="the board's manifest (YAML: budget and entries; docs/leaderboard.md)")
    p.add_argument("--out", required=True, help="folder of the board: its entries' runs, the page, the table")
    p.add_argument(
        "--asset-root",
        action="append",
        default=[],
        metavar="NAME=DIR",
        help="the folder of an asset root the manifest declares (repeated; default: its env variable, else its path)",
    )
    p.add_argument(
        "--skip-missing",
        action="store_true",
        help="leave out the entries under a root with no folder, named on the page (default: refuse them)",
    )
    p.add_argument(
        "--page-only",
        action="store_true",
        help="measure nothing: the page of the entries measured so far, the others named as not measured yet",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="check every entry and print its commands; nothing runs, nothing is written (default: run)",
    )
    return p


def main(argv: list[str] | None = None) -> int:
    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args

    def work() -> int:
        manifest_module = importlib.import_module("torchrl_abs.leaderboard.manifest")
        roots = manifest_module.parse_asset_roots(args.asset_root)
        # the manifest checked whole before torch, TorchRL and MuJoCo load
        manifest = manifest_module.load_manifest(args.manifest, roots, skip_missing=args.skip_missing)
        board = importlib.import_module("torchrl_abs.leaderboard.board")
        if args.check:
            for plan in board.plan_leaderboard(manifest, args.out):
                print(f"{plan.entry.name}:")
                print("\n".join(f"  {command}" for command in plan.commands(args.out).values()))
            for name, why in manifest.skipped:
                print(f"{name}: left out ({why})")
            return 0
        tqdm = importlib.import_module("tqdm.auto").tqdm
        with tqdm(total=len(manifest.entries), desc="leaderboard", unit="entry") as bar:

            def progress(event: dict) -> None:
                if event["stage"] == "entry":
                    bar.set_postfix_str(f"{event['entry']}{' (reused)' if event['reused'] else ''}")
                    bar.update(1)

            result = board.run_leaderboard(
                manifest, args.out, progress=True, progress_fn=progress, page_only=args.page_only
            )
        print(f"leaderboard of {len(result.rows)} entries -> {result.out}/leaderboard.md, leaderboard.html")
        return 0

    return guarded(work, interrupted="run the same command again: finished entries are reused, the last one resumed")
