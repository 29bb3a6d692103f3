"""Does the quick attack report the worst vertex of the box, or a lucky one? The vertex race against
the flat vertex stage, on one policy, measured against every vertex evaluated on many episodes.

    python benchmarks/vertex_race.py --policy walker2d-robust-blind --json runs/vertex-race/walker2d.json

1. Every vertex of the length box at ``--eps`` (2^D bodies, every part at +-eps) plays
   ``--vertex-episodes`` episodes on common seeds disjoint from the attack's streams: the worst
   vertex and its 95% interval are the reference (what the quick attack should find).
2. The quick attack (``AttackConfig`` defaults) runs with ``vertex_race="halving"`` (the default)
   and ``"flat"`` (every vertex the same episodes, the stage before the race), for each of
   ``--seeds``; each reports its strongest body's return (the final evaluation, R x M episodes on
   the final seeds), its ratio to the worst vertex's return, and which vertex it reported.
3. The search's choice replayed on the measured returns: the race and the flat stage's schedules
   run on episodes drawn from each vertex's measured returns (``--replays`` draws), and the share
   of draws whose winner is the worst vertex (or within 5% of its return) is printed for both.

The worst vertex is measured once and cached in the JSON (``--json``); a rerun with the same
settings reuses it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np
import torch

from torchrl_abs.attack import AttackConfig, run_attack
from torchrl_abs.attack.race import race
from torchrl_abs.attack.run import make_evaluator
from torchrl_abs.attack.vertices import box_vertices
from torchrl_abs.evaluation import confidence_interval
from torchrl_abs.io import write_json
from torchrl_abs.policies import load_policy

SEED_BASE = 7_000_000_000  # the vertex measurement's episodes: disjoint from the attack's seed streams


def measure_vertices(policy: str, robot: str, eps: float, episodes: int) -> dict:
    """Every vertex of the length box on ``episodes`` common episodes: their returns (2^D, episodes)."""
    cfg = AttackConfig(robot=robot, policy=policy, eps=eps, render=False).resolved()
    signs = box_vertices(cfg.space.dim)
    evaluator = make_evaluator(cfg, load_policy(policy, robot=robot))
    try:
        t0 = time.perf_counter()
        seeds = (SEED_BASE + torch.arange(episodes)).expand(len(signs), episodes).clone()
        result = evaluator.evaluate(torch.as_tensor(eps * signs), episodes, seeds=seeds)
        seconds = time.perf_counter() - t0
    finally:
        evaluator.close()
    returns = result["return"].double().numpy()
    return {"signs": signs.tolist(), "returns": returns.tolist(), "seconds": seconds, "parts": cfg.space.names}


def replay(returns: np.ndarray, schedule, rng: np.random.Generator) -> int:
    """The winner of ``schedule`` (a race, or one flat round) on episodes drawn from ``returns``:
    every round's episodes drawn anew for each vertex (a common seed makes no common noise here)."""

    def play(bodies, episodes, first):
        cols = rng.integers(0, returns.shape[1], size=(len(bodies), episodes))
        return returns[np.asarray(bodies)[:, None], cols]

    return int(race(len(returns), play, schedule)["order"][0])


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="walker2d-robust-blind")
    p.add_argument("--robot", default="walker2d")
    p.add_argument("--eps", type=float, default=0.05)
    p.add_argument("--vertex-episodes", type=int, default=32, help="episodes per vertex of the reference")
    p.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2], help="attack seeds (none: the replay only)")
    p.add_argument("--replays", type=int, default=2000)
    p.add_argument("--json", default=None, help="the measurements (and the cache of the vertex sweep)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    key = {"policy": args.policy, "robot": args.robot, "eps": args.eps, "vertex_episodes": args.vertex_episodes}
    data = {}
    if args.json and os.path.isfile(args.json):
        with open(args.json) as f:
            data = json.load(f)
    if data.get("key") != key:
        print(f"every vertex of the box on {args.vertex_episodes} episodes ...", flush=True)
        data = {"key": key, "vertices": measure_vertices(args.policy, args.robot, args.eps, args.vertex_episodes)}
        if args.json:
            write_json(args.json, data)
    returns = np.asarray(data["vertices"]["returns"])
    means = returns.mean(1)
    worst = int(np.argmin(means))
    mean, lo, hi = confidence_interval(returns[worst])
    order = np.argsort(means)
    print(f"{len(returns)} vertices x {returns.shape[1]} episodes ({data['vertices']['seconds']:.0f} s)")
    following = ", ".join(f"{means[i]:.0f}" for i in order[1:6])
    print(f"worst vertex {worst}: {mean:.0f} [{lo:.0f}, {hi:.0f}]; the next: {following}")

    rng = np.random.default_rng(0)
    base = AttackConfig(robot=args.robot, policy=args.policy, eps=args.eps, render=False)
    rows = {}
    for mode in ("halving", "flat"):
        cfg = base.replace(vertex_race=mode).resolved()
        schedule = cfg.plan(cfg.space.dim).race
        wins = [replay(returns, schedule, rng) for _ in range(args.replays)]
        near = float(np.mean([means[w] <= 1.05 * means[worst] for w in wins]))
        rows[mode] = {"schedule": [list(r) for r in schedule], "replay_found": float(np.mean(np.equal(wins, worst)))}
        rows[mode]["replay_within_5_percent"] = near
        print(f"{mode}: schedule {schedule}: replayed, the worst vertex wins {rows[mode]['replay_found']:.1%} "
              f"of {args.replays} draws, one within 5% of it {near:.1%}")  # fmt: skip
    for mode in ("halving", "flat"):
        rows[mode]["attacks"] = []
        for seed in args.seeds:
            t0 = time.perf_counter()
            result = run_attack(base.replace(vertex_race=mode, seed=seed))
            attacked = result.attacked_reward["mean"]
            signs = np.sign(np.round(np.asarray(result.delta_best) / args.eps, 6))
            hit = [i for i, s in enumerate(np.asarray(data["vertices"]["signs"])) if np.array_equal(s, signs)]
            run = {
                "seed": seed,
                "attacked": attacked,
                "ratio_to_worst_vertex": attacked / mean,
                "clean": result.clean_reward["mean"],
                "vertex": hit[0] if hit else None,
                "vertex_measured": float(means[hit[0]]) if hit else None,
                "seconds": time.perf_counter() - t0,
            }
            rows[mode]["attacks"].append(run)
            print(f"{mode} seed {seed}: attacked {attacked:.0f} = {run['ratio_to_worst_vertex']:.2f} x the worst "
                  f"vertex ({run['seconds']:.0f} s)", flush=True)  # fmt: skip
    data["worst_vertex"] = {"index": worst, "mean": mean, "ci95": [lo, hi], "signs": data["vertices"]["signs"][worst]}
    data["modes"] = rows
    if args.json:
        write_json(args.json, data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
