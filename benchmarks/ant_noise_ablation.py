"""What makes the shipped Ant robust to body changes that fell ``ant-v1``: action noise or muted inputs?

    python benchmarks/ant_noise_ablation.py --body results/ant-v1/length-eps0.05-heldout/result.json

The shipped ``ant`` is ``ant-v1``'s network with two changes: its log std projected onto a cap
(-3.0) and its normaliser muting the observation features that were constant in training
(Ant-v5's contact forces). This evaluates the four combinations (noise as ``ant-v1`` / capped,
muting off / on), plus each policy's mean action, on the clean body and on an adversarial body
(by default the one the held-out attack on ``ant-v1`` found), on the same seeds, and prints
return, fall rate (Wilson 95% interval) and the reduction against each variant's clean body.
"""

from __future__ import annotations

import argparse
import json
import sys

import torch

from torchrl_abs.evaluation import Evaluator, proportion_interval
from torchrl_abs.io import load_attack_result
from torchrl_abs.policies import actor_log_std, actor_normalizer, load_policy

SEED_BASE = 6_000_000_000  # disjoint from the attack's seed streams


def variant(noise: str, mute: bool, deterministic: bool = False):
    policy = load_policy("ant-v1", robot="ant", deterministic=deterministic)
    if noise == "capped":
        cap = load_policy("ant", robot="ant")
        with torch.no_grad():
            actor_log_std(policy).copy_(actor_log_std(cap))
    actor_normalizer(policy).mute_constant = mute
    return policy


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--body", required=True, help="result.json of an Ant length attack (its delta_best)")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--json", default=None)
    return p


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    result = load_attack_result(args.body)[1]
    delta = torch.tensor(result["delta_best"], dtype=torch.float64)
    eps = result["eps"]
    same_net = all(
        torch.equal(a, b)
        for (ka, a), (kb, b) in zip(
            load_policy("ant-v1").state_dict().items(), load_policy("ant").state_dict().items(), strict=True
        )
        if "log_std" not in ka and "log_std" not in kb
    )
    print(f"ant and ant-v1 share every weight but the log std: {same_net}")
    log_v1 = actor_log_std(load_policy("ant-v1")).detach()
    log_cap = actor_log_std(load_policy("ant")).detach()
    print(
        f"log std: ant-v1 mean {log_v1.mean():.2f} (range {log_v1.min():.2f}..{log_v1.max():.2f}), "
        f"ant {log_cap.mean():.2f}"
    )
    rows = []
    seeds = (SEED_BASE + torch.arange(args.episodes)).expand(2, -1)
    bodies = torch.stack([torch.zeros_like(delta), delta])
    cases = [(n, m, False) for n in ("ant-v1", "capped") for m in (False, True)] + [("mean action", True, True)]
    for noise, mute, det in cases:
        policy = variant("capped" if noise == "capped" else "ant-v1", mute, deterministic=det)
        ev = Evaluator("ant", policy, attack=result["attack"], eps=eps, deterministic=det)
        out = ev.evaluate(bodies, args.episodes, seeds=seeds)
        ev.close()
        ret, fell = out["return"].mean(-1), out["fell"].sum(-1)
        row = {"noise": noise, "mute_constant": mute, "deterministic": det}
        for k, name in enumerate(("clean", "attacked")):
            rate, lo, hi = proportion_interval(int(fell[k]), args.episodes)
            row[name] = {"return": float(ret[k]), "fall_rate": rate, "fall_ci95": [lo, hi]}
        row["reduction_percent"] = 100 * (row["clean"]["return"] - row["attacked"]["return"]) / row["clean"]["return"]
        rows.append(row)
        print(
            f"noise {noise:11s} mute {mute!s:5s}: clean {row['clean']['return']:6.0f} "
            f"(falls {row['clean']['fall_rate']:.0%}), attacked {row['attacked']['return']:6.0f} "
            f"(falls {row['attacked']['fall_rate']:.0%} [{row['attacked']['fall_ci95'][0]:.0%}, "
            f"{row['attacked']['fall_ci95'][1]:.0%}]), reduction {row['reduction_percent']:.1f}%",
            flush=True,
        )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {"body": args.body, "episodes": args.episodes, "same_network": same_net, "rows": rows}, f, indent=2
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
