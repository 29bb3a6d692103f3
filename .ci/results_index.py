"""Write the index of results/README.md: one table row per measured run folder (from its files).

python .ci/results_index.py          # rewrite the index between the markers
python .ci/results_index.py --check  # exit 1 if it is out of date (the test suite checks it)
"""

from __future__ import annotations

import json
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RESULTS = os.path.join(ROOT, "results")
BEGIN, END = "<!-- index: begin (python .ci/results_index.py) -->", "<!-- index: end -->"


def reproduced() -> dict[str, str]:
    """The folders the test suite reruns from their config.json: ``"fast"`` (the default test
    command) or ``"slow"`` (``pytest -m slow``), from results/reproduced.json (an entry is its tier,
    or a record of its tier and the CPU kernels it reproduces under)."""
    path = os.path.join(RESULTS, "reproduced.json")
    listed = _load(path) if os.path.isfile(path) else {}
    return {rel: entry["tier"] if isinstance(entry, dict) else entry for rel, entry in listed.items()}


def _code(rel: str, path: str) -> str:
    """Whether today's code reproduces the folder: tested, or which code made it."""
    tier = reproduced().get(rel)
    if tier:
        return "yes: rerun by the test suite" + (" (`-m slow`)" if tier == "slow" else "")
    marker = os.path.join(path, "run.json")
    if not os.path.isfile(marker):
        return "not expected: made before run folders recorded their code"
    made = _load(marker).get("created_by", {})
    commit = str(made.get("git_commit") or "?")[:7]
    return f"not expected: made by {commit}" + (" (dirty tree)" if made.get("git_dirty") else "")


def _load(path: str):
    with open(path) as f:
        return json.load(f)


def run_folders() -> list[str]:
    """Folders (relative to results/) holding an attack's result.json, an evaluation or a comparison."""
    found = []
    for dirpath, dirnames, filenames in os.walk(RESULTS):
        dirnames.sort()
        rel = os.path.relpath(dirpath, RESULTS)
        if rel == "leaderboard":  # the board's own page indexes its entries (their run folders are not kept)
            dirnames.clear()
            continue
        if "result.json" in filenames or "protocol.json" in filenames or "sweep.csv" in filenames:
            found.append(rel)
        for name in sorted(filenames):
            if name == "evaluate.json":
                found.append(os.path.join(rel, name))
    return sorted(found)


def _policy(label: str) -> str:
    """Policy files named by an absolute path on the machine that measured (a clone or a worktree
    of this repository) are shown by their path in the repository (training/..., examples/...)."""
    label = re.sub(r"(?<![\w.])/[^\s:?=]*?/(?=(?:training|results|examples)/)", "", label)
    # a third-party clone (the H1's unitree_rl_gym) is the user's own: its folder, not our machine's path
    return re.sub(r"(?<![\w.])/[^\s:?=]*?/(unitree_rl_gym)/", r"<\1>/", label)


def _num(x: float) -> str:
    """Returns of hundreds to the unit, small ones (the H1's metres) to three digits."""
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:.3g}"


def _change(reduction: float) -> str:
    return f"−{reduction:.1f}%" if reduction >= 0 else f"+{-reduction:.1f}%"


def row(rel: str) -> str:
    path = os.path.join(RESULTS, rel)
    link = f"[`{rel}`]({rel})"
    if rel.endswith("evaluate.json"):
        s = _load(path)
        return (
            f"| {link} | {_policy(s['policy'])} | evaluation | {s['episodes']} episodes "
            f"| return {_num(s['return_mean'])}, falls {100 * s['fall_rate']:.1f}% | - |"
        )
    if os.path.isfile(os.path.join(path, "sweep.csv")):
        return f"| {link} | (see its runs) | eps sweep | | `sweep.png` | - |"
    if os.path.isfile(os.path.join(path, "protocol.json")):
        s = _load(os.path.join(path, "protocol.json"))
        names = ", ".join(dict.fromkeys(r["policy"] for r in s["rows"]))
        cards = ", `<policy>/card-*.md`" if s.get("cards") else ""
        return (
            f"| {link} | {names} | robustness comparison | | `table.md`, `protocol.png`{cards} | {_code(rel, path)} |"
        )
    r = _load(os.path.join(path, "result.json"))
    b = r["budget"]
    budget = f"NP {b['pop_size']}, G {b['generations']}, {b['episodes']} episodes"
    if "stages" in b:  # the default search: the vertex stage first
        v = b["stages"].get("vertices")
        if v:
            budget = (
                f"{v['bodies']} vertices × {v['episodes_each']} + NP {b['pop_size']}, G {b['generations']}; "
                f"{b['episodes']} episodes"
            )
    provenance = _code(rel, path)
    what = f"{r['attack']} ε {r['eps']:g} ({b.get('strategy', 'paper')}, {r['optimizer']})"
    clean, attacked = r["clean_reward"]["mean"], r["attacked_reward"]["mean"]
    numbers = f"{_num(clean)} → {_num(attacked)} ({_change(r['reduction_percent'])})"
    return f"| {link} | {_policy(r['policy'])} | {what} | {budget} | {numbers} | {provenance} |"


def index() -> str:
    lines = [
        BEGIN,
        "| folder | policy | what | budget | clean → attacked | reproduced by today's code |",
        "|---|---|---|---|---|---|",
    ]
    lines += [row(rel) for rel in run_folders()]
    lines.append(END)
    return "\n".join(lines)


def updated(text: str) -> str:
    if BEGIN not in text or END not in text:
        raise SystemExit(f"results/README.md has no index markers ({BEGIN} ... {END})")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return head + index() + tail


if __name__ == "__main__":
    readme = os.path.join(RESULTS, "README.md")
    with open(readme) as f:
        text = f.read()
    new = updated(text)
    if "--check" in sys.argv:
        sys.exit(0 if new == text else 1)
    with open(readme, "w") as f:
        f.write(new)
