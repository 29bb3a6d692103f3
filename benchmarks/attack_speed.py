"""Time to a 90% reward reduction: the authors' method against ``run_attack``, side by side.

    python benchmarks/attack_speed.py                       # Walker2d length, eps 0.05, 2 repeats each
    python benchmarks/attack_speed.py --repeats 3 --cap-minutes 60 --json benchmarks/results/attack_speed.json

Both sides attack the same policy (the shipped Walker2d unless ``--policy``), robot and eps:

  authors   the paper's code as it ran, without its per-step rendering: scipy's
            ``differential_evolution`` (``strategy="best1bin"``, its default mutation and
            recombination, ``popsize=2`` so that NP = 2 x 7 = 14), each fitness the mean return
            of M = 50 serial episodes of the stochastic policy in one Gymnasium ``Walker2d-v5``
            built from the candidate's MJCF file, one process.
  ours      :func:`torchrl_abs.attack.run_attack` with its quick settings (NP 8, M 8, common
            random numbers, the batched env on all cores).

Each side records its best body with a timestamp at every generation. Afterwards (not timed)
every recorded body is evaluated on the same held-out seeds, and a side's time is that of its
first generation whose body reaches the threshold (a reward reduction of 90% against the clean
body on those seeds); "> cap" if it never does within ``--cap-minutes``. The repeats are
interleaved (ours, authors, ours, authors, ...; ``--ours-repeats`` may give our side more) because
the machine is noisy; the script prints each side's times, the medians and their ratio. Run it
from a checkout that does not change while it runs (it imports the package lazily).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time

import numpy as np
import torch

HELDOUT_SEED_BASE = 5_000_000_000  # disjoint from every seed stream of the attack


def authors_side(policy_name: str, eps: float, episodes: int, cap_s: float, seed: int) -> list[dict]:
    """scipy DE over serial Gymnasium episodes; returns [{time_s, generation, delta}] per generation."""
    import gymnasium
    from scipy.optimize import differential_evolution
    from tensordict import TensorDict

    from torchrl_abs import BodyShapeSpace
    from torchrl_abs.policies import load_policy

    space = BodyShapeSpace("walker2d", "length", eps)
    policy = load_policy(policy_name, robot="walker2d")  # samples its actions, as the paper's PPO did
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    folder = tempfile.mkdtemp(prefix="authors-")
    xml = os.path.join(folder, "walker.xml")

    def fitness(delta: np.ndarray) -> float:
        space.write_xml(delta, xml)  # the authors rewrote the robot's XML for every candidate
        env = gymnasium.make("Walker2d-v5", xml_file=xml)
        total = 0.0
        with torch.no_grad():
            for _ in range(episodes):
                obs, _ = env.reset(seed=int(rng.integers(2**31)))
                done = False
                while not done:
                    td = TensorDict({"observation": torch.as_tensor(obs, dtype=torch.float32)[None]}, [1])
                    action = policy(td)["action"][0].numpy()
                    obs, reward, terminated, truncated, _ = env.step(action)
                    total += reward
                    done = terminated or truncated
        env.close()
        return total / episodes  # the mean return, which DE minimises

    records: list[dict] = []
    t0 = time.perf_counter()

    def callback(intermediate_result) -> bool:
        records.append(
            {
                "time_s": time.perf_counter() - t0,
                "generation": len(records),
                "delta": np.asarray(intermediate_result.x).tolist(),
            }
        )
        return time.perf_counter() - t0 > cap_s

    differential_evolution(
        fitness,
        bounds=[(-eps, eps)] * space.dim,
        strategy="best1bin",
        popsize=2,  # NP = popsize x D = 14
        maxiter=100,
        polish=False,  # the time counted is per generation; polishing comes after the search
        seed=seed,
        callback=callback,
        init="latinhypercube",
    )
    return records


def our_side(policy_name: str, eps: float, cap_s: float, seed: int) -> list[dict]:
    from torchrl_abs.attack import AttackConfig, run_attack

    records: list[dict] = []
    t0 = time.perf_counter()

    def on_generation(row: dict) -> None:
        records.append(
            {"time_s": time.perf_counter() - t0, "generation": row["generation"], "delta": row["best_delta"]}
        )

    cfg = AttackConfig(robot="walker2d", policy=policy_name, attack="length", eps=eps, seed=seed, render=False)
    cfg = cfg.replace(select_top=0, repeats=1)  # only the search is timed; the evaluation below is common
    run_attack(cfg, on_generation=on_generation)
    return records


def heldout_returns(policy_name: str, eps: float, deltas: list[list[float]], episodes: int) -> np.ndarray:
    """Mean return of each body on the same held-out seeds (clean body first)."""
    from torchrl_abs.evaluation import Evaluator
    from torchrl_abs.policies import load_policy

    ev = Evaluator("walker2d", load_policy(policy_name, robot="walker2d"), attack="length", eps=eps)
    bodies = torch.tensor([[0.0] * len(deltas[0]), *deltas], dtype=torch.float64)
    seeds = (HELDOUT_SEED_BASE + torch.arange(episodes)).expand(len(bodies), -1)
    out = ev.evaluate(bodies, episodes, seeds=seeds)["return"].mean(-1).numpy()
    ev.close()
    return out


def first_time(records: list[dict], reductions: np.ndarray, threshold: float, cap_s: float) -> float | None:
    for r, red in zip(records, reductions, strict=True):
        if red >= threshold and r["time_s"] <= cap_s:
            return r["time_s"]
    return None


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="walker2d", help="shipped policy name or file (default: walker2d)")
    p.add_argument("--eps", type=float, default=0.05)
    p.add_argument("--repeats", type=int, default=2, help="runs per side, interleaved (default: 2)")
    p.add_argument("--ours-repeats", type=int, default=None, help="runs of our side (default: --repeats)")
    p.add_argument("--cap-minutes", type=float, default=45.0, help="time cap per run (default: 45)")
    p.add_argument("--threshold", type=float, default=90.0, help="reward reduction to reach, in percent")
    p.add_argument("--authors-episodes", type=int, default=50, help="M of the authors' side (default: 50)")
    p.add_argument("--heldout-episodes", type=int, default=100, help="episodes per body afterwards (default: 100)")
    p.add_argument("--json", default=None, help="write the measurements here")
    return p


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    cap = args.cap_minutes * 60
    runs = []
    ours_repeats = args.repeats if args.ours_repeats is None else args.ours_repeats
    order = []  # interleaved: ours, authors, ours, authors, ... (each side up to its count)
    for k in range(max(args.repeats, ours_repeats)):
        order += [("ours", k)] if k < ours_repeats else []
        order += [("authors", k)] if k < args.repeats else []
    for side, k in order:
        print(f"[{time.strftime('%H:%M:%S')}] {side}, repeat {k + 1}", file=sys.stderr, flush=True)
        if side == "authors":
            records = authors_side(args.policy, args.eps, args.authors_episodes, cap, seed=k)
        else:
            records = our_side(args.policy, args.eps, cap, seed=k)
        runs.append({"side": side, "repeat": k, "records": records})
        print(f"  {len(records)} generations in {records[-1]['time_s']:.0f} s", file=sys.stderr, flush=True)
    # untimed: every recorded body on the same held-out seeds
    deltas = [r["delta"] for run in runs for r in run["records"]]
    returns = heldout_returns(args.policy, args.eps, deltas, args.heldout_episodes)
    clean, rest = float(returns[0]), returns[1:]
    i = 0
    for run in runs:
        n = len(run["records"])
        run["heldout_return"] = rest[i : i + n].tolist()
        run["reduction_percent"] = (100 * (clean - rest[i : i + n]) / clean).tolist()
        run["time_to_threshold_s"] = first_time(run["records"], np.array(run["reduction_percent"]), args.threshold, cap)
        i += n
    summary = {"clean_heldout_return": clean, "threshold_percent": args.threshold, "cap_s": cap}
    print(
        f"\nWalker2d length eps {args.eps}, policy {args.policy}: clean {clean:.0f} on {args.heldout_episodes} held-out"
    )
    for side in ("authors", "ours"):
        times = [r["time_to_threshold_s"] for r in runs if r["side"] == side]
        reached = [t for t in times if t is not None]
        best = [max(r["reduction_percent"]) for r in runs if r["side"] == side]
        summary[side] = {"times_s": times, "best_reduction_percent": best}
        shown = ", ".join(f"{t:.0f} s" if t is not None else f"> {cap:.0f} s" for t in times)
        print(f"  {side:8s} time to {args.threshold:.0f}%: {shown}; best reductions {[round(b, 1) for b in best]}")
        summary[side]["median_s"] = statistics.median(reached) if len(reached) == len(times) else None
    a, o = summary["authors"]["median_s"], summary["ours"]["median_s"]
    if a is not None and o is not None:
        summary["ratio"] = a / o
        print(f"  ratio (median authors / median ours): {a / o:.1f}x")
    elif o is not None:
        summary["ratio_lower_bound"] = cap / o
        print(f"  ratio: > {cap / o:.1f}x (the authors' side did not reach the threshold within the cap)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"summary": summary, "runs": runs, "args": vars(args)}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
