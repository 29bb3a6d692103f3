"""The policy's share of an evaluation step: ONNX policies against the batched env's physics, side by side.

    python benchmarks/onnx_policy.py --worlds 256 --steps 300 --repeats 5 --json benchmarks/results/onnx_policy.json

The shipped Walker2d actor (its deterministic action) is exported twice with ``torch.onnx.export``:
once with a fixed batch of 1 (as deploy exports often are) and once with a dynamic batch. Each step
of a closed loop of ``MultiBodyEnv("walker2d")`` with ``--worlds`` worlds on distinct bodies (random
length perturbations at eps = 0.05, finished episodes restarted) times, on that step's observations:

  physics        env.step_and_maybe_reset: the worlds' physics, observations, rewards and resets
  rows           the batch-1 model, one session.run per world (onnx:PATH?batch=rows)
  graph          the batch-1 model with its batch dimension made dynamic in memory, one call
                 (onnx:PATH, what the adapter does by default for a batch-1 model)
  dynamic        the model exported with a dynamic batch, one call
  torch_actor    the project's own actor, row by row (ActorAdapter), for reference

and the actions of ``graph`` drive the loop. The paths alternate within every step and the run is
repeated ``--repeats`` times; the medians over repeats of each path's mean time per step are
reported, with its ratio to the physics step. ``rows`` and ``graph`` must give the same actions (to
float rounding, checked).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time

import torch

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.io import atomic_write
from torchrl_abs.policies import load_policy
from torchrl_abs.policies.adapters import ActorAdapter
from torchrl_abs.policies.onnx_policy import export_onnx, load_onnx

PATHS = ("rows", "graph", "dynamic", "torch_actor")


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--worlds", type=int, default=256, help="worlds of the batched env (default: 256)")
    p.add_argument("--steps", type=int, default=300, help="closed-loop steps per repeat (default: 300)")
    p.add_argument("--repeats", type=int, default=5, help="repeats of the loop (default: 5)")
    p.add_argument("--threads", type=int, default=None, help="the env's physics threads (default: all cores)")
    p.add_argument("--json", default=None, help="also write the figures to this file")
    return p


def run_loop(env, policies: dict, steps: int) -> tuple[dict[str, float], float]:
    """Mean seconds per step of the physics and each policy path, and the largest difference
    between the ``rows`` and ``graph`` actions."""
    spent = dict.fromkeys(("physics", *policies), 0.0)
    B = int(env.batch_size[0])
    zero = torch.zeros(B, env.nu)
    td = env.reset(env.reset_with_delta(env.space.sample(B, 0)))
    worst = 0.0
    for _ in range(steps):
        obs = td["observation"]
        out = {}
        for name, policy in policies.items():
            t0 = time.perf_counter()
            out[name] = policy.actions(obs, zero)
            spent[name] += time.perf_counter() - t0
        worst = max(worst, float((out["rows"] - out["graph"]).abs().max()))
        td["action"] = out["graph"]
        t0 = time.perf_counter()
        _, td = env.step_and_maybe_reset(td)
        spent["physics"] += time.perf_counter() - t0
    return {k: v / steps for k, v in spent.items()}, worst


def main(argv: list[str] | None = None) -> int:
    p = make_parser()
    args = p.parse_args(argv)
    for flag in ("worlds", "steps", "repeats"):
        if getattr(args, flag) < 1:
            p.error(f"--{flag} must be >= 1, got {getattr(args, flag)}")
    torch.set_num_threads(1)
    load = os.getloadavg()[0]
    actor = load_policy("walker2d", deterministic=True)
    folder = tempfile.mkdtemp()
    fixed = export_onnx(actor, os.path.join(folder, "walker2d-batch1.onnx"), fixed_batch=True)
    dynamic = export_onnx(actor, os.path.join(folder, "walker2d-dynamic.onnx"))
    policies = {
        "rows": load_onnx(fixed, batch="rows"),
        "graph": load_onnx(fixed),
        "dynamic": load_onnx(dynamic),
        "torch_actor": ActorAdapter(actor, deterministic=True),
    }
    assert policies["graph"].mode == "graph" and policies["dynamic"].mode == "batch", "unexpected batch modes"
    env = MultiBodyEnv("walker2d", num_worlds=args.worlds, eps=0.05, seed=0, num_threads=args.threads)
    runs, worst = [], 0.0
    try:
        run_loop(env, policies, 10)  # warm up
        for _ in range(args.repeats):
            times, diff = run_loop(env, policies, args.steps)
            runs.append(times)
            worst = max(worst, diff)
    finally:
        env.close()
    if worst > 1e-5:
        raise SystemExit(f"the batch-dynamic graph's actions differ from the per-world calls by {worst:.3g}")
    median = {k: statistics.median(r[k] for r in runs) for k in ("physics", *PATHS)}
    ratio = {k: [r[k] / r["physics"] for r in runs] for k in PATHS}
    print(
        f"walker2d, {args.worlds} worlds, {args.steps} steps x {args.repeats} repeats, load average {load:.1f} "
        f"on {os.cpu_count()} CPUs before the run (medians; ratio = policy time / physics step, range over repeats)"
    )
    print(f"  {'path':<12} {'ms / step':>10} {'x physics':>10}   range")
    print(f"  {'physics':<12} {median['physics'] * 1e3:>10.3f} {1.0:>10.3f}")
    for k in PATHS:
        r = ratio[k]
        print(f"  {k:<12} {median[k] * 1e3:>10.3f} {statistics.median(r):>10.3f}   {min(r):.3f}-{max(r):.3f}")
    print(f"  rows / graph: {median['rows'] / median['graph']:.1f}x; largest action difference {worst:.2g}")
    if args.json:
        record = {
            "robot": "walker2d",
            "worlds": args.worlds,
            "steps": args.steps,
            "repeats": args.repeats,
            "cpus": os.cpu_count(),
            "load_average_before": round(load, 2),  # the machine is shared: what else ran
            "ms_per_step": {k: round(v * 1e3, 4) for k, v in median.items()},
            "ratio_to_physics": {k: round(statistics.median(v), 4) for k, v in ratio.items()},
            "ratio_range": {k: [round(min(v), 4), round(max(v), 4)] for k, v in ratio.items()},
            "rows_over_graph": round(median["rows"] / median["graph"], 2),
            "max_action_difference": worst,
        }
        atomic_write(args.json, json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
