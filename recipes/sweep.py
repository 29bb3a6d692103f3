"""The paper's epsilon sweep: attacks at eps in {0, 0.01, 0.05, 0.1} x {length, thickness}.

    python recipes/sweep.py --robot walker2d                     # quick attacks, out: runs/sweep-walker2d
    python recipes/sweep.py --robot walker2d --preset paper --out runs/sweep-w

Each (attack, eps > 0) is one run of recipes/de_attack.py in OUT/<attack>-eps<eps>: a finished
run (result.json) is reused, an interrupted one (state.pt) resumed, a missing one started.
eps = 0 is the clean body, evaluated in every run on the same seeds. Writes OUT/sweep.csv,
OUT/sweep.png (average rewards with 95% CIs, paper Figs. 4, 6, 8), and, from the eps = 0.05
runs (or the largest eps), OUT/walk.mp4, walk.gif and filmstrip.png: clean, length attack and
thickness attack with the same policy and seed (paper Figs. 3c, 5c, 7c).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering; must precede importing mujoco

import argparse
import csv
import importlib.util
import json
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def _attack_recipe():
    spec = importlib.util.spec_from_file_location("de_attack", os.path.join(HERE, "de_attack.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", default="walker2d")
    p.add_argument("--eps", type=float, nargs="+", default=[0.0, 0.01, 0.05, 0.1], help="attack strengths")
    p.add_argument("--attacks", nargs="+", default=["length", "thickness"], help="attack kinds")
    p.add_argument("--out", default=None, help="sweep folder (default: runs/sweep-<robot>)")
    p.add_argument("--no-render", action="store_true", help="skip pictures and animations")
    p.add_argument("--render-steps", type=int, default=300)
    return p


def run_sweep(argv: list[str] | None = None) -> int:
    parser = make_parser()
    args, passthrough = parser.parse_known_args(argv)
    out = args.out or os.path.join("runs", f"sweep-{args.robot}")
    if any(e < 0 or e >= 1 for e in args.eps):
        print(f"error: eps values must be in [0, 1), got {args.eps}", file=sys.stderr)
        return 2
    recipe = _attack_recipe()
    os.makedirs(out, exist_ok=True)
    rows, results = [], {}
    strengths = sorted({e for e in args.eps if e > 0})
    for attack in args.attacks:
        for eps in strengths:
            run = os.path.join(out, f"{attack}-eps{eps:g}")
            if os.path.isfile(os.path.join(run, "result.json")):
                with open(os.path.join(run, "config.json")) as f:
                    try:  # a finished run is reused only while its policy file is unchanged
                        recipe.check_same_policy(json.load(f))
                    except ValueError as e:
                        print(f"error: {run}: {e}", file=sys.stderr)
                        return 2
                print(f"reusing {run}")
            elif os.path.isfile(os.path.join(run, "state.pt")):
                print(f"resuming {run}")
                if recipe.main(["--resume", run]) != 0:
                    return 1
            else:
                argv_run = ["--robot", args.robot, "--attack", attack, "--eps", str(eps), "--out", run]
                argv_run += ["--no-render", *passthrough]
                if recipe.main(argv_run) != 0:
                    return 1
            with open(os.path.join(run, "result.json")) as f:
                results[(attack, eps)] = json.load(f)
    if not results:
        print("error: no eps > 0 to attack", file=sys.stderr)
        return 2
    clean = next(iter(results.values()))["clean_reward"]
    for e in sorted(set(args.eps)):
        for attack in args.attacks:
            r = clean if e == 0 else results[(attack, e)]["attacked_reward"]
            rows.append(
                {
                    "attack": attack,
                    "eps": e,
                    "reward_mean": r["mean"],
                    "ci95_lo": r["ci95"][0],
                    "ci95_hi": r["ci95"][1],
                    "fall_rate": r["fall_rate"],
                    "reduction_percent": 0.0 if e == 0 else results[(attack, e)]["reduction_percent"],
                    "random_reward_mean": clean["mean"] if e == 0 else results[(attack, e)]["random_reward"]["mean"],
                }
            )
    with open(os.path.join(out, "sweep.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    plot_sweep(os.path.join(out, "sweep.png"), rows, args.attacks, sorted(set(args.eps)), args.robot)
    if not args.no_render:
        render_comparison(out, args, results, strengths)
    print(f"sweep of {args.robot}: {len(results)} attacks -> {out}/sweep.csv, sweep.png")
    return 0


def plot_sweep(path, rows, attacks, eps_values, robot) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    width = 0.8 / len(attacks)
    x = np.arange(len(eps_values))
    for k, attack in enumerate(attacks):
        sel = [next(r for r in rows if r["attack"] == attack and r["eps"] == e) for e in eps_values]
        mean = np.array([r["reward_mean"] for r in sel])
        err = np.array([[r["reward_mean"] - r["ci95_lo"] for r in sel], [r["ci95_hi"] - r["reward_mean"] for r in sel]])
        ax.bar(x + (k - (len(attacks) - 1) / 2) * width, mean, width, yerr=err, capsize=3, label=attack)
    ax.set_xticks(x, [f"{e:g}" for e in eps_values])
    ax.set_xlabel("attack strength eps")
    ax.set_ylabel("average reward (mean of M-episode means)")
    ax.set_title(f"{robot}: adversarial body shapes")
    ax.grid(axis="y", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def render_comparison(out, args, results, strengths) -> None:
    from torchrl_abs.policies import load_policy
    from torchrl_abs.viz import check_rendering, filmstrip, record_episode, write_video

    check_rendering()
    eps = 0.05 if 0.05 in strengths else max(strengths)
    rows, labels = [], []
    first = results[(args.attacks[0], eps)]
    policy = load_policy(first["policy"], robot=args.robot)
    every = 3
    for name, attack, delta in [("clean", args.attacks[0], np.zeros(len(first["delta_best"])))] + [
        (f"{a} attack", a, np.array(results[(a, eps)]["delta_best"])) for a in args.attacks
    ]:
        frames, info = record_episode(
            args.robot, policy, delta, attack=attack, eps=eps, seed=0, steps=args.render_steps, every=every
        )
        rows.append(frames)
        labels.append(name + (f" (falls at {info['fell_at']})" if info["fell_at"] else ""))
    filmstrip(rows, labels, os.path.join(out, "filmstrip.png"), steps_per_frame=every)
    stacked = [np.concatenate(frames, axis=0) for frames in zip(*rows, strict=True)]
    write_video(stacked, os.path.join(out, "walk.mp4"), fps=20)
    write_video(stacked[::2], os.path.join(out, "walk.gif"), fps=10)


if __name__ == "__main__":
    sys.exit(run_sweep())
