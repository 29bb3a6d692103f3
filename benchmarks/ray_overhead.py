"""Overhead of the Ray backend against the local one, on the quick default attack, in one run.

    python benchmarks/ray_overhead.py                     # shipped walker2d policy, quick preset
    python benchmarks/ray_overhead.py --policy runs/ppo-walker2d-0/policy.pt --json out.json

Runs the attack (:func:`torchrl_abs.attack.run_attack`, what recipes/de_attack.py runs) twice with
the same seed (local, then ``backend="ray"`` with one actor per CPU), checks that both end with the
same delta_best, and prints the per-generation wall
times, their ratio, and a scaling estimate for N machines from the measured times:

    T_gen(N machines of c cores) ~= T_local * C_here / (N * c) + overhead_per_generation

where T_local is the local per-generation time on this machine's C_here cores and the
overhead is the measured Ray-minus-ideal time per generation (task dispatch, result transfer,
the slowest share). Episode lengths vary across candidates, so shares finish unevenly: the
estimate is a lower bound that holds while NP is large against the number of actors.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import ast
import csv
import dataclasses
import json
import tempfile
import time

import numpy as np

from torchrl_abs.attack import AttackConfig, run_attack

HERE = os.path.dirname(os.path.abspath(__file__))


def parse_settings(items: list[str]) -> dict:
    """``["generations=5", "strategy=paper"]`` -> AttackConfig fields (a value read as a Python
    literal where it is one, else as text; the config checks them)."""
    known = {f.name for f in dataclasses.fields(AttackConfig)}
    settings = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.replace("-", "_")
        if not sep or key not in known:
            raise SystemExit(f"expected KEY=VALUE with KEY an AttackConfig field, got {item!r}")
        try:
            settings[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            settings[key] = text
    return settings


def per_generation_times(run: str) -> np.ndarray:
    with open(os.path.join(run, "history.csv")) as f:
        wall = np.array([float(r["wall_time_s"]) for r in csv.DictReader(f)])
    return np.diff(np.concatenate([[0.0], wall]))


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default=None, help="policy file (default: shipped walker2d)")
    p.add_argument("--robot", default="walker2d")
    p.add_argument("--json", default=None)
    p.add_argument("extra", nargs="*", metavar="KEY=VALUE", help="more attack settings (AttackConfig fields)")
    return p


def main(argv: list[str] | None = None) -> None:
    args = make_parser().parse_args(argv)
    base = AttackConfig(robot=args.robot, policy=args.policy, render=False, seed=0, **parse_settings(args.extra))
    cpus = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as tmp:
        runs = {}
        for backend in ("local", "ray"):
            out = os.path.join(tmp, backend)
            t0 = time.perf_counter()
            cfg = base.replace(backend="ray", ray_actors=cpus, threads=1) if backend == "ray" else base
            run_attack(cfg, out, progress=True)
            total = time.perf_counter() - t0
            with open(os.path.join(out, "result.json")) as f:
                result = json.load(f)
            runs[backend] = {"total_s": total, "gen_s": per_generation_times(out), "result": result}
    same = runs["local"]["result"]["delta_best"] == runs["ray"]["result"]["delta_best"]
    t_local = float(np.median(runs["local"]["gen_s"][1:]))
    t_ray = float(np.median(runs["ray"]["gen_s"][1:]))
    overhead = max(0.0, t_ray - t_local)
    print(f"\nquick attack, {args.robot}, {cpus} CPUs: same delta_best local vs ray: {same}")
    print(f"  per-generation wall time (median): local {t_local:.2f} s, ray {t_ray:.2f} s, ratio {t_ray / t_local:.2f}")
    print(f"  whole run incl. start-up: local {runs['local']['total_s']:.1f} s, ray {runs['ray']['total_s']:.1f} s")
    print(f"  Ray overhead per generation: {overhead:.2f} s")
    print("  estimate for N machines of 16 cores (same generation):")
    for n in (1, 4, 16, 64):
        est = t_local * cpus / (n * 16) + overhead
        print(f"    N = {n:3d}: ~{est:.2f} s per generation ({t_local / est:.1f}x this machine)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "cpus": cpus,
                    "same_result": same,
                    "local_gen_s": t_local,
                    "ray_gen_s": t_ray,
                    "ratio": t_ray / t_local,
                    "local_total_s": runs["local"]["total_s"],
                    "ray_total_s": runs["ray"]["total_s"],
                    "overhead_per_generation_s": overhead,
                },
                f,
                indent=2,
            )


if __name__ == "__main__":
    main()
