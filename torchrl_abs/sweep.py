"""The paper's epsilon sweep: attacks at eps in {0, 0.01, 0.05, 0.1} x {length, thickness}.

    >>> from torchrl_abs.attack import AttackConfig, preflight
    >>> from torchrl_abs.sweep import run_sweep
    >>> rows = run_sweep(AttackConfig(robot="walker2d"), "runs/sweep-walker2d",  # doctest: +SKIP
    ...                  eps_values=[0, 0.05], attacks=["length"])

Its command line is ``recipes/sweep.py`` (:mod:`torchrl_abs.cli.sweep`).

Each (attack, eps > 0) is one :func:`~torchrl_abs.attack.run_attack` run in
OUT/<attack>-eps<eps>, a member of a :class:`~torchrl_abs.study.Study` (its rules): a finished
run (result.json) is reused only when its recorded settings equal the requested ones (otherwise
the sweep stops and names the difference), an interrupted one (state.pt) is resumed, a missing
one started; OUT/config.json holds the settings of the last call that finished. Any option of
``de_attack.py`` passes through (``--preset paper``, ``--pop-size 14``, ``--policy walker2d-v1``,
...). eps = 0 is the clean body, evaluated in every run on the same seeds. Writes OUT/sweep.csv,
OUT/sweep.png (average rewards with 95% CIs, paper Figs. 4, 6, 8), and, from the eps = 0.05 runs
(or the largest eps), OUT/walk.mp4 and filmstrip.png: clean, length attack and thickness attack
with the same policy and seed (paper Figs. 3c, 5c, 7c).
"""

from __future__ import annotations

import os

import numpy as np

from torchrl_abs.attack import AttackConfig
from torchrl_abs.policies import load_policy
from torchrl_abs.report import pyplot, save_figure, write_csv
from torchrl_abs.study import Study
from torchrl_abs.viz import FIRST_FRAME_STEP, check_rendering, filmstrip, record_episode, write_video

__all__ = ["SWEEP_KIND", "plot_sweep", "render_comparison", "run_sweep"]

SWEEP_KIND = "sweep"


def run_sweep(
    base: AttackConfig, out: str, *, eps_values, attacks, render: bool = True, render_steps: int = 300, progress=False
) -> list[dict]:
    """Run (or reuse, or resume) every attack of the sweep in ``out``; returns the rows of sweep.csv.

    ``base`` carries every setting but ``attack`` and ``eps`` (its ``render`` is ignored: the
    sweep renders one comparison of all attacks instead).
    """
    study = Study(out, SWEEP_KIND)  # a file, or under one: said first, before any attack is checked
    if any(not 0 <= e < 1 for e in eps_values):
        raise ValueError(f"eps values must be in [0, 1), got {list(eps_values)}")
    strengths = sorted({e for e in eps_values if e > 0})
    if not strengths:
        raise ValueError("eps: no value > 0 to attack")
    for a in dict.fromkeys(attacks):  # every attack checked (policy, memory, ...) before anything is written
        for e in strengths:
            study.add((a, e), base.replace(attack=a, eps=e, render=False), f"{a}-eps{e:g}")
    with study.open({"robot": base.robot, "eps": list(eps_values), "attacks": list(attacks)}):
        results = {key: study.run(key, progress=progress) for key in study.members}
        rows = _rows(results, eps_values, attacks)
        write_csv(os.path.join(out, "sweep.csv"), rows)
        plot_sweep(os.path.join(out, "sweep.png"), rows, attacks, sorted(set(eps_values)), base.robot)
        if render:
            render_comparison(out, base.robot, results, attacks, strengths, render_steps)
    return rows


def _rows(results: dict, eps_values, attacks) -> list[dict]:
    clean = next(iter(results.values()))["clean_reward"]
    rows = []
    for e in sorted(set(eps_values)):
        for attack in attacks:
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
    return rows


def plot_sweep(path, rows, attacks, eps_values, robot) -> None:
    plt = pyplot()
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
    save_figure(fig, path, dpi=120)
    plt.close(fig)


def render_comparison(out, robot, results, attacks, strengths, steps) -> None:
    check_rendering()
    eps = 0.05 if 0.05 in strengths else max(strengths)
    rows, labels, falls = [], [], []
    first = results[(attacks[0], eps)]
    policy = load_policy(first["policy"], robot=robot)
    every = 3
    bodies = [("nominal body", attacks[0], np.zeros(len(first["delta_best"])))]
    bodies += [(f"{a} attack", a, np.array(results[(a, eps)]["delta_best"])) for a in attacks]
    for name, attack, delta in bodies:
        frames, info = record_episode(robot, policy, delta, attack=attack, eps=eps, seed=0, steps=steps, every=every)
        rows.append(frames)
        labels.append(name)
        falls.append(info["fell_at"])
    key = {"fell_at": falls, "dt": info["dt"], "first_step": FIRST_FRAME_STEP, "legend_eps": eps}
    key["attack"] = attacks[0] if len(attacks) == 1 else "both"  # the key's words: lengths, thicknesses or both
    filmstrip(rows, labels, os.path.join(out, "filmstrip.png"), steps_per_frame=every, **key)
    stacked = [np.concatenate(frames, axis=0) for frames in zip(*rows, strict=True)]
    write_video(stacked, os.path.join(out, "walk.mp4"), fps=20)
