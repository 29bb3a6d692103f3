"""The same ε on the Unitree humanoids: one table and one chart from their robustness cards.

Reads every ``card-<attack>-eps<eps>.json`` under the given folders (``recipes/robustness.py`` run
folders), the attack run beside each card (its random-δ evaluation and its timings), and attack
run folders without a card (``--attacks``: their body, no certificate), and runs each strongest
body once in a plain MuJoCo loop written as upstream's deploy script
(``examples/unitree_deploy_loop.py``). Writes a markdown table and a chart:

    python examples/unitree_summary.py --asset-root ~/unitree_rl_gym --cards results/unitree-cards \\
        --attacks results/h1/length-eps0.02-corners results/h1/length-eps0.1-corners \\
        --markdown results/unitree-cards/summary.md --chart docs/img/unitree-summary.png
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys

from torchrl_abs.io import load_attack_result
from torchrl_abs.leaderboard.page import certificate_text, read_cards
from torchrl_abs.report import pyplot, save_figure


def _deploy_module():
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "unitree_deploy_loop.py")
    spec = importlib.util.spec_from_file_location("unitree_deploy_loop", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def collect(folders: list[str]) -> list[dict]:
    """One row per card: the card, its attack's result.json and the card's path
    (:func:`torchrl_abs.leaderboard.read_cards`)."""
    return read_cards(folders)


def collect_attacks(folders: list[str]) -> list[dict]:
    """One row per attack run folder without a card (``de_attack.py``): its body and rewards, no
    certificate. Shaped as a card's row, the strongest body being the attack's."""
    rows = []
    for folder in folders:
        r = load_attack_result(folder)[1]
        clean, attacked = r["clean_reward"], r["attacked_reward"]
        card = {
            "robot": r["robot"],
            "robot_stand_ins": r.get("robot_stand_ins") or [],
            "attack": r["attack"],
            "eps": r["eps"],
            "clean": {"return_mean": clean["mean"]},
            "strongest": {
                "return_mean": attacked["mean"],
                "share_of_clean": attacked["mean"] / clean["mean"],
                "fall_rate": attacked["fall_rate"],
                "delta": r["delta_best"],
                "delta_percent": r["delta_best_percent"],
            },
            "certificate": None,
        }
        rows.append({"card": card, "result": r, "path": os.path.join(folder, "result.json")})
    return rows


def _sort(rows: list[dict]) -> list[dict]:
    order = {"h1": 0, "h1-2": 1, "g1": 2}
    return sorted(rows, key=lambda r: (r["card"]["attack"], order.get(r["card"]["robot"], 9), r["card"]["eps"]))


def plain_walks(rows: list[dict], asset_root: str) -> None:
    """Each card's strongest body in upstream's loop: ``row["plain"]`` = distance (m), fall time (s)."""
    deploy = _deploy_module()
    for row in rows:
        argv = ["--asset-root", asset_root, "--result", row["path"]]
        row["plain"] = deploy.main(argv)


def markdown(rows: list[dict]) -> str:
    lines = [
        "| robot | attack, ε | clean (m) | random δ (m) | strongest body (m, falls) | share of clean "
        "| the body (left thigh, left shin, right thigh, right shin, %) | upstream's loop on it "
        "| certificate: box keeping half of clean | attack time |",
        "|---|---|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for row in rows:
        c, r = row["card"], row["result"]
        s, cert = c["strongest"], c.get("certificate") or {}
        body = ", ".join(f"{v:+.1f}" for v in s["delta_percent"].values())
        plain = row.get("plain")
        if plain is None:
            walk = "—"
        elif plain["fell_at_s"] is None:
            walk = f"{plain['distance_m']:.2f} m, no fall"
        else:
            walk = f"{plain['distance_m']:.2f} m, falls at {plain['fell_at_s']:.2f} s"
        keep = certificate_text(cert)
        minutes = (r["budget"]["seconds"] + r["selection"]["seconds"] + r["evaluation"]["seconds"]) / 60
        stand_in = " (stand-in)" if c.get("robot_stand_ins") else ""
        lines.append(
            f"| `{c['robot']}`{stand_in} | {c['attack']}, {c['eps']:g} | {c['clean']['return_mean']:.2f} "
            f"| {r['random_reward']['mean']:.2f} | **{s['return_mean']:.2f}** ({100 * s['fall_rate']:.0f}%) "
            f"| **{100 * s['share_of_clean']:.1f}%** | {body} | {walk} | {keep} | {minutes:.1f} min |"
        )
    return "\n".join(lines) + "\n"


def chart(rows: list[dict], path: str) -> None:
    plt = pyplot()

    attacks = sorted({r["card"]["attack"] for r in rows})
    fig, axes = plt.subplots(1, len(attacks), figsize=(5.2 * len(attacks), 3.8), squeeze=False, sharey=True)
    colors = {"h1": "tab:blue", "h1-2": "tab:green", "g1": "tab:red"}
    for ax, attack in zip(axes[0], attacks, strict=True):
        for robot in ("h1", "h1-2", "g1"):
            mine = [r for r in rows if r["card"]["attack"] == attack and r["card"]["robot"] == robot]
            if not mine:
                continue
            eps = [r["card"]["eps"] for r in mine]
            clean = [r["card"]["clean"]["return_mean"] for r in mine]
            worst = [100 * r["card"]["strongest"]["share_of_clean"] for r in mine]
            rand = [100 * r["result"]["random_reward"]["mean"] / c for r, c in zip(mine, clean, strict=True)]
            ax.plot(eps, worst, "o-", color=colors[robot], label=f"{robot}: strongest body found")
            ax.plot(eps, rand, "s--", color=colors[robot], alpha=0.55, label=f"{robot}: random δ")
        ax.axhline(50, color="0.6", lw=0.8, ls=":")
        ax.set_title(f"{attack} attack")
        ax.set_xlabel("ε (largest relative change of a link)")
        ax.set_xticks(sorted({r["card"]["eps"] for r in rows}))
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("distance walked in 20 s, % of clean")
    axes[0][0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Unitree's pretrained walking policies on their worst body within ε", fontsize=11)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cards", nargs="+", default=["results/unitree-cards"], help="robustness.py run folders")
    p.add_argument("--attacks", nargs="*", default=[], help="de_attack.py run folders of rows without a card")
    p.add_argument("--asset-root", default=os.environ.get("UNITREE_RL_GYM"), help="a unitree_rl_gym clone")
    p.add_argument("--no-plain-loop", action="store_true", help="skip the plain-loop walks")
    p.add_argument("--markdown", default=None, help="write the table here (default: print it)")
    p.add_argument("--chart", default=None, help="write the chart here (PNG)")
    args = p.parse_args(argv)
    rows = _sort(collect(args.cards) + collect_attacks(args.attacks))
    if not rows:
        raise SystemExit(f"no robustness cards under {args.cards}")
    if not args.no_plain_loop:
        if not args.asset_root:
            raise SystemExit("--asset-root: the unitree_rl_gym clone the cards were made with (or --no-plain-loop)")
        plain_walks(rows, args.asset_root)
    text = markdown(rows)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    if args.chart:
        chart(rows, args.chart)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
