"""The six deploy-contract robots under the same attack: one table and one chart from their cards.

Reads every ``card-<attack>-eps<eps>.json`` under the given folders (``torchrl-abs robustness
--contract ...`` run folders) and the attack run beside each card, exports each strongest body as a
standalone MJCF (``torchrl_abs.morphology.export.export_run``) and walks it once, noiseless, in the
plain loop transcribed from the policy's upstream deploy script (``tests/third_party_loops.py``),
as a user would check it in their own simulator:

    python examples/contract_summary.py --third-party /path/to/third_party --cards results/contract-cards \\
        --markdown results/contract-cards/summary.md --chart docs/img/contract-summary.png

``--third-party``: the folder laid out as the third-party README's (``unitree_rl_lab_g1/``,
``unitree_rl_mjlab_g1/``, ``mujoco_playground/<robot>/``).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import tempfile

from torchrl_abs.leaderboard.page import certificate_text, read_cards
from torchrl_abs.morphology.export import export_run
from torchrl_abs.report import pyplot, save_figure

#: contract -> (the loop of tests/third_party_loops.py, its folder under the third-party root)
LOOPS = {
    "unitree-rl-lab-g1": "unitree_rl_lab_g1",
    "unitree-rl-mjlab-g1": "unitree_rl_mjlab_g1",
    "playground-g1": "mujoco_playground_g1",
    "playground-go1": "mujoco_playground_go1",
    "playground-t1": "mujoco_playground_t1",
    "playground-berkeley-humanoid": "mujoco_playground_berkeley_humanoid",
}


def _loops():
    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "tests", "third_party_loops.py")
    spec = importlib.util.spec_from_file_location("third_party_loops", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["third_party_loops"] = module
    spec.loader.exec_module(module)
    return module


def collect(folders: list[str]) -> list[dict]:
    """One row per card: the card, its attack's result.json and the card's path
    (:func:`torchrl_abs.leaderboard.read_cards`), in the order of :data:`LOOPS`."""
    order = list(LOOPS)
    rows = read_cards(folders)
    return sorted(rows, key=lambda r: order.index(r["card"]["robot"]) if r["card"]["robot"] in order else 99)


def plain_walk(row: dict, third_party: str) -> dict:
    """The card's strongest body exported and walked 20 s, noiseless, in the upstream-style loop."""
    loops = _loops()
    name = LOOPS[row["card"]["robot"]]
    folder = os.path.join(third_party, loops.FOLDERS[name])
    with tempfile.TemporaryDirectory() as tmp:
        xml = os.path.join(tmp, "strongest.xml")
        export_run(row["path"], xml)
        kwargs = {"qvel_writeback": False} if name == "mujoco_playground_t1" else {}
        walk = loops.LOOPS[name](folder, 20.0, xml=xml, **kwargs)
    z0 = walk["qpos0"][2]
    low = [k for k, q in enumerate(walk["qpos"]) if q[2] < 0.58 * z0]
    fell = None if not low else (low[0] + 1) * walk["control_dt"]
    return {"distance_m": float(walk["distance"]), "fell_at_s": fell}


def markdown(rows: list[dict]) -> str:
    lines = [
        "| contract | clean (m) | random δ (m) | strongest body (m, falls) | share of clean | the body (%) "
        "| upstream's loop on it | certificate: box keeping half of clean | card time |",
        "|---|---:|---:|---:|---:|---|---:|---:|---:|",
    ]
    for row in rows:
        c, r = row["card"], row["result"]
        s, cert = c["strongest"], c.get("certificate") or {}
        body = ", ".join(f"{k} {v:+.1f}" for k, v in s["delta_percent"].items())
        plain = row.get("plain")
        if plain is None:
            walk = "—"
        elif plain["fell_at_s"] is None:
            walk = f"{plain['distance_m']:.2f} m, no fall"
        else:
            walk = f"{plain['distance_m']:.2f} m, falls at {plain['fell_at_s']:.2f} s"
        keep = certificate_text(cert)
        minutes = row.get("minutes")
        lines.append(
            f"| `{c['robot']}` | {c['clean']['return_mean']:.2f} | {r['random_reward']['mean']:.2f} "
            f"| **{s['return_mean']:.2f}** ({100 * s['fall_rate']:.0f}%) | **{100 * s['share_of_clean']:.1f}%** "
            f"| {body} | {walk} | {keep} | {'—' if minutes is None else f'{minutes:.1f} min'} |"
        )
    return "\n".join(lines) + "\n"


def chart(rows: list[dict], path: str) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    names = [r["card"]["robot"] for r in rows]
    worst = [100 * r["card"]["strongest"]["share_of_clean"] for r in rows]
    rand = [100 * r["result"]["random_reward"]["mean"] / r["card"]["clean"]["return_mean"] for r in rows]
    x = range(len(rows))
    ax.bar([i - 0.2 for i in x], rand, 0.4, color="0.7", label="random δ")
    ax.bar([i + 0.2 for i in x], worst, 0.4, color="tab:red", label="strongest body found")
    ax.axhline(50, color="0.4", lw=0.8, ls=":")
    ax.set_xticks(list(x))
    ax.set_xticklabels(names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("distance in 20 s, % of clean")
    eps = sorted({r["card"]["eps"] for r in rows})
    ax.set_title(f"Six deployed policies, legs' lengths within ε = {', '.join(f'{e:g}' for e in eps)}", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cards", nargs="+", default=["results/contract-cards"], help="robustness run folders")
    p.add_argument("--third-party", default=os.environ.get("TORCHRL_ABS_THIRD_PARTY"), help="the robots' files")
    p.add_argument("--times", default=None, help="a file of 'NAME rc=0 SECONDS s' lines: each card's wall time")
    p.add_argument("--no-plain-loop", action="store_true", help="skip the plain-loop walks")
    p.add_argument("--markdown", default=None, help="write the table here (default: print it)")
    p.add_argument("--chart", default=None, help="write the chart here (PNG)")
    args = p.parse_args(argv)
    rows = collect(args.cards)
    if not rows:
        raise SystemExit(f"no robustness cards under {args.cards}")
    if args.times:
        with open(args.times) as f:
            seconds = {line.split()[0]: float(line.split()[2]) for line in f if line.strip()}
        for row in rows:
            if row["card"]["robot"] in seconds:
                row["minutes"] = seconds[row["card"]["robot"]] / 60
    if not args.no_plain_loop:
        if not args.third_party:
            raise SystemExit("--third-party: the folder of the robots' files (or --no-plain-loop)")
        for row in rows:
            row["plain"] = plain_walk(row, args.third_party)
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
