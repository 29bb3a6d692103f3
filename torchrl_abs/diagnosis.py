"""Sim2sim diagnosis: which physical mismatch fells a policy first.

    >>> from torchrl_abs.attack import AttackConfig
    >>> from torchrl_abs.diagnosis import run_diagnosis
    >>> report = run_diagnosis(AttackConfig(robot="walker2d"), "runs/diagnose-walker2d",  # doctest: +SKIP
    ...                        families=["mass", "friction", "latency"], eps_values=[0.1, 0.2, 0.5])

Its command line is ``recipes/diagnose.py`` (:mod:`torchrl_abs.cli.diagnose`).

For each family alone, attacks at growing strength: eps in ``eps_values`` for a family of
relative changes, the longest delay K in ``latencies`` (control steps) for ``latency``, until
the strongest perturbation found makes the policy fall in at least ``fall_threshold`` of the
attack's held-out evaluation episodes (Eq. 9: R repeats of M episodes). That strength is the
family's row of the table: the smaller it is, the sooner that mismatch fells the policy. A family
that never reaches the threshold is reported as not felled up to the largest strength tried.
Then one attack of every family at once at ``combined_eps`` (with latency, its smallest K): the
strongest combination at a small common strength.

Each attack is a :func:`~torchrl_abs.attack.run_attack` run in ``OUT/<attack>-eps<eps>``, a member
of a :class:`~torchrl_abs.study.Study` (its rules, as the eps sweep's): reused when finished,
resumed when killed; ``OUT/config.json`` holds the settings of the last call that finished. Writes
``OUT/diagnosis.json``, ``OUT/table.md`` and ``OUT/diagnosis.png``.
"""

from __future__ import annotations

import os

import numpy as np

from torchrl_abs.attack import AttackConfig
from torchrl_abs.io import atomic_write, write_json
from torchrl_abs.morphology.physics import LATENCY, MAX_LATENCY, SHAPE_KINDS, parse_attack
from torchrl_abs.report import pyplot, save_figure
from torchrl_abs.study import Study

__all__ = ["DIAGNOSIS_KIND", "TRAINING_RANGES", "plot_diagnosis", "run_diagnosis"]

DIAGNOSIS_KIND = "diagnosis"

#: what a policy's training randomised, where its authors say so: robot -> family -> text
#: (legged_gym's ``domain_rand`` of Unitree's unitree_rl_gym configs for H1, H1-2 and G1:
#: ``friction_range = [0.1, 1.25]``, ``added_mass_range = [-1., 3.]`` on the base, ``push_robots``)
TRAINING_RANGES: dict[str, dict[str, str]] = {
    name: {
        "friction": "friction coefficient 0.1-1.25",
        "mass": "base mass -1 to +3 kg",
        "pushes": "random pushes of the base",
    }
    for name in ("h1", "h1-2", "g1")
}


def run_diagnosis(
    base: AttackConfig,
    out: str,
    *,
    families,
    eps_values=(0.05, 0.1, 0.2, 0.3, 0.5),
    latencies=(1, 2, 3, 5, 8),
    combined_eps: float | None = 0.05,
    fall_threshold: float = 0.5,
    progress: bool = False,
) -> dict:
    """Run (or reuse, or resume) the diagnosis of ``base.policy`` in ``out``; returns what
    ``diagnosis.json`` holds. ``base`` carries every setting but ``attack`` and ``eps``."""
    study = Study(out, DIAGNOSIS_KIND)  # a file, or under one: said first, before any attack is checked
    families = list(families)
    if not families:
        raise ValueError("families: name at least one")
    parse_attack(",".join(f"{LATENCY}=1" if f == LATENCY else f for f in families))  # ValueError naming a bad one
    eps_values = sorted(float(e) for e in eps_values)
    if not eps_values or any(not 0 < e < 1 for e in eps_values):
        raise ValueError(f"eps values must be in (0, 1), at least one, got {eps_values}")
    latencies = sorted(int(k) for k in latencies)
    if LATENCY in families and (not latencies or any(not 1 <= k <= MAX_LATENCY for k in latencies)):
        raise ValueError(f"latencies must be delays in [1, {MAX_LATENCY}] control steps, got {latencies}")
    if not 0 < fall_threshold <= 1:
        raise ValueError(f"fall_threshold must be in (0, 1], got {fall_threshold}")
    if combined_eps is not None and not 0 < combined_eps < 1:
        raise ValueError(f"combined_eps must be in (0, 1), got {combined_eps}")

    def steps_of(family):  # the strengths tried, in order: (attack name, eps, strength shown)
        if family == LATENCY:
            return [(f"{LATENCY}={k}", base.eps, k) for k in latencies]
        return [(family, e, e) for e in eps_values]

    ladders = {f: steps_of(f) for f in families}
    combined = None
    if combined_eps is not None and len(families) > 1:
        combined = ",".join(f"{LATENCY}={latencies[0]}" if f == LATENCY else f for f in _shape_first(families))
    # every attack that may run, checked (policy, memory, names, ...) before anything is written
    wanted = [(a, e) for f in families for a, e, _ in ladders[f]] + ([(combined, combined_eps)] if combined else [])
    for attack, eps in dict.fromkeys(wanted):
        study.add((attack, eps), base.replace(attack=attack, eps=eps, render=False), f"{attack}-eps{eps:g}")
    policy = study.config(wanted[0]).policy  # as resolved (the robot's shipped policy by default)
    settings = {
        "robot": base.robot,
        "policy": policy,
        "families": families,
        "eps": eps_values,
        "latencies": latencies,
        "combined_eps": combined_eps,
        "fall_threshold": fall_threshold,
    }
    with study.open(settings):  # a later call (more strengths, other families) reuses the attacks
        rows, clean = [], None
        for family in families:
            row, clean = _ladder(study, family, ladders[family], fall_threshold, clean, progress)
            row["trained_on"] = TRAINING_RANGES.get(base.robot, {}).get(family)
            rows.append(row)
        both = None if combined is None else _combined(study, (combined, combined_eps), clean, progress)
        report = {
            "robot": base.robot,
            "policy": policy,
            "fall_threshold": fall_threshold,
            "clean": clean,
            "rows": rows,
            "combined": both,
            "other_training_ranges": {
                k: v for k, v in TRAINING_RANGES.get(base.robot, {}).items() if k not in families
            },
        }
        write_json(os.path.join(out, "diagnosis.json"), report)
        atomic_write(os.path.join(out, "table.md"), markdown_table(report))
        plot_diagnosis(os.path.join(out, "diagnosis.png"), report)
    return report


def _ladder(study: Study, family: str, ladder, fall_threshold: float, clean, progress) -> tuple[dict, dict]:
    """One family's row: its strengths attacked in turn until one fells the policy; and the clean
    return (of the first attack run, when ``clean`` is None)."""
    tried = []
    for attack, eps, strength in ladder:
        result = study.run((attack, eps), progress=progress)
        clean = clean or result["clean_reward"]
        hit = result["attacked_reward"]
        tried.append(
            {
                "strength": strength,
                "attack": attack,
                "eps": eps,
                "return_mean": hit["mean"],
                "ci95": hit["ci95"],
                "fall_rate": hit["fall_rate"],
                "folder": os.path.relpath(study.folder_of((attack, eps)), study.root),
            }
        )
        if hit["fall_rate"] >= fall_threshold:
            break
    felled = tried[-1]["fall_rate"] >= fall_threshold
    row = {
        "family": family,
        "unit": "control steps" if family == LATENCY else "eps",
        "felled_at": tried[-1]["strength"] if felled else None,
        # felled at the first strength tried: the smallest that fells it may be below
        "at_most": felled and len(tried) == 1 and not (family == LATENCY and tried[0]["strength"] == 1),
        "largest_tried": tried[-1]["strength"],
        "fall_rate": tried[-1]["fall_rate"],
        "return_mean": tried[-1]["return_mean"],
        "share_of_clean": tried[-1]["return_mean"] / clean["mean"] if clean["mean"] else float("nan"),
        "trained_on": None,
        "tried": tried,
    }
    return row, clean


def _combined(study: Study, key: tuple[str, float], clean: dict, progress) -> dict:
    """The attack of every family at once: its return, falls and largest changes."""
    result = study.run(key, progress=progress)
    hit = result["attacked_reward"]
    return {
        "attack": key[0],
        "eps": key[1],
        "return_mean": hit["mean"],
        "ci95": hit["ci95"],
        "fall_rate": hit["fall_rate"],
        "share_of_clean": hit["mean"] / clean["mean"] if clean["mean"] else float("nan"),
        "folder": os.path.relpath(study.folder_of(key), study.root),
        "strongest": sorted(
            (r for r in result.get("parameters") or [] if r["delta_percent"] is not None),
            key=lambda r: -abs(r["delta_percent"]),
        )[:5],
    }


def _unit(row: dict) -> str:
    if row["unit"] != "control steps":
        return ""
    return " step" if (row["felled_at"] or row["largest_tried"]) == 1 else " steps"


def _short(policy: str) -> str:
    """A policy file's spec as its last folder and name (``torchscript:.../h1/motion.pt``); a
    registered name as it is. diagnosis.json keeps the whole spec."""
    kind, sep, path = policy.rpartition(":")
    parts = path.replace(os.sep, "/").split("/")
    return policy if len(parts) <= 2 else f"{kind}{sep}.../{'/'.join(parts[-2:])}"


def _felled_text(row: dict, unit: str) -> str:
    """``0.1``, ``≤ 0.05`` (felled at the first strength tried), ``not up to 0.5``."""
    if row["felled_at"] is None:
        return f"not felled up to {row['largest_tried']:g}{unit}"
    return f"{'≤ ' if row.get('at_most') else ''}{row['felled_at']:g}{unit}"


def _shape_first(families: list[str]) -> list[str]:
    return [f for f in families if f in SHAPE_KINDS] + [f for f in families if f not in SHAPE_KINDS]


def markdown_table(report: dict) -> str:
    """The diagnosis as a Markdown table: per family, the strength that fells the policy."""
    pct = 100 * report["fall_threshold"]
    clean = report["clean"]
    lines = [
        f"# Which mismatch fells `{_short(report['policy'])}` on {report['robot']} first",
        "",
        f"Clean: {clean['mean']:.1f} [{clean['ci95'][0]:.1f}, {clean['ci95'][1]:.1f}], "
        f"falls {100 * clean['fall_rate']:.0f}%.",
        "",
        f"| family | fells ≥ {pct:.0f}% of episodes at | falls there | return there (share of clean) "
        "| training randomised |",
        "|---|---:|---:|---:|---|",
    ]
    for r in report["rows"]:
        unit = _unit(r)
        at = _felled_text(r, unit)
        lines.append(
            f"| {r['family']} | {at} | {100 * r['fall_rate']:.0f}% | {r['return_mean']:.1f} "
            f"({100 * r['share_of_clean']:.1f}%) | {r['trained_on'] or '—'} |"
        )
    c = report["combined"]
    if c is not None:
        lines += [
            "",
            f"All families at once (`{c['attack']}`, eps {c['eps']:g}): return {c['return_mean']:.1f} "
            f"({100 * c['share_of_clean']:.1f}% of clean), falls {100 * c['fall_rate']:.0f}%.",
        ]
        if c["strongest"]:
            lines.append(
                "Its largest changes: "
                + ", ".join(f"{r['part']} {r['delta_percent']:+.1f}%" for r in c["strongest"])
                + "."
            )
    if report["other_training_ranges"]:
        lines += ["", "Also randomised in training: " + "; ".join(report["other_training_ranges"].values()) + "."]
    return "\n".join(lines) + "\n"


def plot_diagnosis(path: str, report: dict) -> None:
    """Per family, the return on the strongest perturbation at the last strength tried (share of
    clean), red where it fells the policy, and the fall rate at each strength tried."""
    plt = pyplot()
    rows = report["rows"]
    fig, ax = plt.subplots(figsize=(10, 0.55 * len(rows) + 1.6))
    y = np.arange(len(rows))[::-1]
    for yi, r in zip(y, rows, strict=True):
        shares = [t["return_mean"] / report["clean"]["mean"] for t in r["tried"]]
        ax.barh(yi, 100 * shares[-1], color="tab:red" if r["felled_at"] is not None else "tab:green", alpha=0.8)
        text = ("felled at " if r["felled_at"] is not None else "") + _felled_text(r, _unit(r))
        ladder = ", ".join(f"{t['strength']:g}: {100 * t['fall_rate']:.0f}%" for t in r["tried"])
        ax.text(max(100 * shares[-1], 0.0) + 1, yi, f"{text} (falls {ladder})", va="center", fontsize=8)
    ax.set_yticks(y, [r["family"] for r in rows])
    lowest = min(100 * r["tried"][-1]["return_mean"] / report["clean"]["mean"] for r in rows)
    ax.set_xlim(min(0.0, lowest - 5), 200)  # room for the text; a return may be negative
    ax.set_xlabel("return on the strongest perturbation found, % of clean")
    ax.set_title(f"{report['robot']}: which mismatch fells the policy {_short(report['policy'])} first", fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)
