"""Time to a 90% reward reduction: the authors' method against ``run_attack``, side by side.

    python benchmarks/attack_speed.py                       # Walker2d length, eps 0.05, 2 repeats each
    python benchmarks/attack_speed.py --repeats 3 --ours-repeats 5 --json benchmarks/results/attack_speed.json

Both sides attack the same policy (the shipped Walker2d unless ``--policy``), robot and eps:

  authors   the paper's code as it ran, without its per-step rendering: scipy's
            ``differential_evolution`` (``strategy="best1bin"``, its default mutation and
            recombination, ``popsize=2`` so that NP = 2 x 7 = 14), each fitness the mean return
            of M = 50 serial episodes of the stochastic policy in one Gymnasium ``Walker2d-v5``
            built from the candidate's MJCF file, one process.
  ours      :func:`torchrl_abs.attack.run_attack` with the quick settings (NP 8, M 8, common
            random numbers, the batched env on all cores), DE's initial population at random
            vertices of the box (``init=vertices``, its best measured setting), and as many
            generations as the cap allows (``--ours-pop-size`` / ``--ours-episodes`` change
            NP and M, ``--ours-set init=uniform`` starts from Algorithm 1's uniform population).

Each side records its best body with a timestamp at every generation, the initial population
included (scipy's callback skips that one, so the authors' side records it from the fitness
calls: scipy's population best is the lowest value evaluated so far). Every recorded body is
evaluated on the same held-out seeds with the batched env while that side's clock is stopped
(that evaluation is not timed), and a side's time is that of its first generation whose body
reaches the threshold (a reward reduction of 90% against the clean body on those seeds); the
run then stops. "> cap" if it never does within ``--cap-minutes``. The repeats are interleaved
(ours, authors, ours, authors, ...; ``--ours-repeats`` may give our side more) because the
machine is noisy; the script prints each side's times, the medians, their ratio and the ratios
over all pairs of runs. Run it from a checkout that does not change while it runs (it imports
the package lazily).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
import types as pytypes
import typing

import gymnasium
import numpy as np
import torch
from tensordict import TensorDict

from torchrl_abs import BodyShapeSpace
from torchrl_abs.attack import AttackConfig, run_attack
from torchrl_abs.evaluation import Evaluator
from torchrl_abs.io import write_json
from torchrl_abs.policies import load_policy

HELDOUT_SEED_BASE = 5_000_000_000  # disjoint from every seed stream of the attack


class _Stop(Exception):
    """Raised inside a side's search when it reached the threshold or the cap."""


class Probe:
    """Held-out reward reduction of a body (cached), and a clock that stops while it is measured."""

    def __init__(self, policy_name: str, eps: float, episodes: int, threshold: float, cap_s: float):
        self.evaluator = Evaluator("walker2d", load_policy(policy_name, robot="walker2d"), attack="length", eps=eps)
        self.episodes, self.threshold, self.cap_s = episodes, threshold, cap_s
        self.returns: dict[tuple, float] = {}
        self.dim = self.evaluator.space.dim
        self.clean = self.heldout_return([0.0] * self.dim)

    def heldout_return(self, delta) -> float:
        key = tuple(float(x) for x in delta)
        if key not in self.returns:
            seeds = (HELDOUT_SEED_BASE + torch.arange(self.episodes))[None]
            body = torch.tensor([key], dtype=torch.float64)
            self.returns[key] = float(self.evaluator.evaluate(body, self.episodes, seeds=seeds)["return"].mean())
        return self.returns[key]

    def reduction(self, delta) -> float:
        return 100.0 * (self.clean - self.heldout_return(delta)) / self.clean

    # ---- one run's clock
    def start(self) -> None:
        self.t0, self.paused, self.records = time.perf_counter(), 0.0, []

    def record(self, generation: int, delta) -> None:
        """Log the best body at the end of a generation; raise _Stop when done."""
        now = time.perf_counter() - self.t0 - self.paused
        t = time.perf_counter()
        red = self.reduction(delta)  # untimed
        self.paused += time.perf_counter() - t
        self.records.append({"time_s": now, "generation": generation, "delta": list(delta), "reduction_percent": red})
        if red >= self.threshold or now > self.cap_s:
            raise _Stop


def authors_side(probe: Probe, policy_name: str, eps: float, episodes: int, seed: int) -> list[dict]:
    """scipy DE over serial Gymnasium episodes; returns [{time_s, generation, delta, ...}] per generation."""
    from scipy.optimize import differential_evolution  # noqa: PLC0415 (the peer: scipy, a dev extra)

    space = BodyShapeSpace("walker2d", "length", eps)
    policy = load_policy(policy_name, robot="walker2d")  # samples its actions, as the paper's PPO did
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    folder = tempfile.mkdtemp(prefix="authors-")
    xml = os.path.join(folder, "walker.xml")
    best = {"fitness": float("inf"), "delta": None, "calls": 0}
    pop_size = 2 * space.dim  # scipy's NP = popsize x D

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
        value = total / episodes  # the mean return, which DE minimises
        # scipy's population best is the lowest value evaluated so far (a member is only ever
        # replaced by a lower one): after every NP-th evaluation it is the generation's best
        if value < best["fitness"]:
            best["fitness"], best["delta"] = value, np.asarray(delta).tolist()
        best["calls"] += 1
        if best["calls"] % pop_size == 0:
            probe.record(best["calls"] // pop_size - 1, best["delta"])
        return value

    probe.start()
    try:
        differential_evolution(
            fitness,
            bounds=[(-eps, eps)] * space.dim,
            strategy="best1bin",
            popsize=2,  # NP = popsize x D = 14
            maxiter=10_000,  # the threshold or the cap ends it
            polish=False,
            seed=seed,
            init="latinhypercube",
        )
    except _Stop:
        pass
    return probe.records


def our_side(
    probe: Probe, policy_name: str, eps: float, seed: int, pop_size: int, episodes: int, overrides: dict | None = None
) -> list[dict]:

    cfg = AttackConfig(robot="walker2d", policy=policy_name, attack="length", eps=eps, seed=seed, render=False)
    # Algorithm 1 against Algorithm 1 (the paper's code); --ours-set strategy=corners for the default
    cfg = cfg.replace(strategy="paper")
    # only the search counts: no selection, and the threshold or the cap ends it
    cfg = cfg.replace(pop_size=pop_size, episodes=episodes, generations=2_000, select_top=0, repeats=1)
    cfg = cfg.replace(**(overrides or {}))
    probe.start()
    try:
        run_attack(cfg, on_generation=lambda row: probe.record(row["generation"], row["best_delta"]))
    except _Stop:
        pass
    return probe.records


def parse_overrides(items: list[str]) -> dict:
    """``["init=vertices", "crossover=0.9"]`` -> AttackConfig fields, each value in its field's type,
    checked by ``AttackConfig.resolved`` before anything is timed (SystemExit names the setting)."""

    types = {}
    for name, hint in typing.get_type_hints(AttackConfig).items():  # int | None -> int
        kinds = (
            [k for k in typing.get_args(hint) if k is not type(None)] if isinstance(hint, pytypes.UnionType) else [hint]
        )
        types[name] = kinds[0] if len(kinds) == 1 else object
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.replace("-", "_")
        if not sep or key not in types:
            raise SystemExit(f"--ours-set: expected KEY=VALUE with KEY an AttackConfig field, got {item!r}")
        if key in ("pop_size", "episodes", "generations", "select_top", "repeats"):
            raise SystemExit(f"--ours-set: {key} is set by its own flag or by the benchmark")
        kind = types[key]
        if kind is bool:
            if value.lower() not in ("true", "false"):
                raise SystemExit(f"--ours-set: {key} must be true or false, got {value!r}")
            out[key] = value.lower() == "true"
        elif kind in (int, float):
            try:
                out[key] = kind(value)
            except ValueError:
                raise SystemExit(f"--ours-set: {key} must be {kind.__name__}, got {value!r}") from None
        elif kind is str:
            out[key] = value
        else:
            raise SystemExit(f"--ours-set: {key} ({kind.__name__}) cannot be set from the command line")
    try:  # the values themselves (e.g. init=vertex): refused before any side runs
        AttackConfig(robot="walker2d", attack="length", render=False, **out).resolved()
    except ValueError as e:
        raise SystemExit(f"--ours-set: {e}") from None
    return out


def median_time(times: list[float | None]) -> float | None:
    """Median with "> cap" counted as infinitely long; None when that median is itself "> cap"."""
    m = statistics.median([math.inf if t is None else t for t in times])
    return None if math.isinf(m) else m


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", default="walker2d", help="shipped policy name or file (default: walker2d)")
    p.add_argument("--eps", type=float, default=0.05)
    p.add_argument("--repeats", type=int, default=2, help="runs per side, interleaved (default: 2)")
    p.add_argument("--ours-repeats", type=int, default=None, help="runs of our side (default: --repeats)")
    p.add_argument("--cap-minutes", type=float, default=30.0, help="time cap per run (default: 30)")
    p.add_argument("--threshold", type=float, default=90.0, help="reward reduction to reach, in percent")
    p.add_argument("--authors-episodes", type=int, default=50, help="M of the authors' side (default: 50)")
    p.add_argument("--ours-pop-size", type=int, default=8, help="NP of our side (default: 8, the quick preset)")
    p.add_argument("--ours-episodes", type=int, default=8, help="M of our side (default: 8, the quick preset)")
    p.add_argument(
        "--ours-set",
        nargs="+",
        default=["init=vertices"],
        metavar="KEY=VALUE",
        help="other AttackConfig settings of our side, e.g. init=uniform target=cached (default: init=vertices)",
    )
    p.add_argument("--heldout-episodes", type=int, default=100, help="held-out episodes per body (default: 100)")
    p.add_argument("--json", default=None, help="write the measurements here")
    return p


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    overrides = parse_overrides(args.ours_set)
    cap = args.cap_minutes * 60
    probe = Probe(args.policy, args.eps, args.heldout_episodes, args.threshold, cap)
    print(f"clean body: {probe.clean:.0f} on {args.heldout_episodes} held-out episodes", file=sys.stderr)
    runs = []
    ours_repeats = args.repeats if args.ours_repeats is None else args.ours_repeats
    order = []  # interleaved: ours, authors, ours, authors, ... (each side up to its count)
    for k in range(max(args.repeats, ours_repeats)):
        order += [("ours", k)] if k < ours_repeats else []
        order += [("authors", k)] if k < args.repeats else []
    for side, k in order:
        print(f"[{time.strftime('%H:%M:%S')}] {side}, repeat {k + 1}", file=sys.stderr, flush=True)
        if side == "authors":
            records = authors_side(probe, args.policy, args.eps, args.authors_episodes, seed=k)
        else:
            records = our_side(probe, args.policy, args.eps, k, args.ours_pop_size, args.ours_episodes, overrides)
        last = records[-1]
        reached = last["reduction_percent"] >= args.threshold and last["time_s"] <= cap
        runs.append(
            {"side": side, "repeat": k, "records": records, "time_to_threshold_s": last["time_s"] if reached else None}
        )
        print(
            f"  {len(records)} generations, {last['time_s']:.0f} s, best {last['reduction_percent']:.1f}%",
            file=sys.stderr,
            flush=True,
        )
    summary = {"clean_heldout_return": probe.clean, "threshold_percent": args.threshold, "cap_s": cap}
    print(
        f"\nWalker2d length eps {args.eps}, policy {args.policy}: "
        f"clean {probe.clean:.0f} on {args.heldout_episodes} held-out"
    )
    for side in ("authors", "ours"):
        mine = [r for r in runs if r["side"] == side]
        times = [r["time_to_threshold_s"] for r in mine]
        summary[side] = {
            "times_s": times,
            "generations": [r["records"][-1]["generation"] for r in mine],
            "best_reduction_percent": [max(x["reduction_percent"] for x in r["records"]) for r in mine],
            "median_s": median_time(times),
        }
        shown = ", ".join(f"{t:.0f} s" if t is not None else f"> {cap:.0f} s" for t in times)
        print(f"  {side:8s} time to {args.threshold:.0f}%: {shown}; at generation {summary[side]['generations']}")
    a, o = summary["authors"]["median_s"], summary["ours"]["median_s"]
    if a is not None and o is not None:
        summary["ratio"] = a / o
        print(f"  ratio (median authors / median ours): {a / o:.1f}x")
    elif o is not None:
        summary["ratio_lower_bound"] = cap / o
        print(f"  ratio: > {cap / o:.1f}x (the authors' side did not reach the threshold within the cap)")
    # the spread: every authors/ours pair of runs that both reached the threshold
    reached = {side: [t for t in summary[side]["times_s"] if t is not None] for side in ("authors", "ours")}
    pairs = [a / o for a in reached["authors"] for o in reached["ours"]]
    if pairs:
        summary["pair_ratios"] = {"min": min(pairs), "median": statistics.median(pairs), "max": max(pairs)}
        r = summary["pair_ratios"]
        print(f"  ratios over all pairs of runs: {r['min']:.1f}x to {r['max']:.1f}x (median {r['median']:.1f}x)")
    if args.json:
        write_json(args.json, {"summary": summary, "runs": runs, "args": vars(args)})
    probe.evaluator.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
