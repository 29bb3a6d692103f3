"""Tables, JSON and plots for an attack's run folder."""

from __future__ import annotations

import csv
import json
import os

import numpy as np

__all__ = ["plot_fitness", "write_history_csv", "write_json", "write_table"]


def write_json(path: str, payload: dict) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(payload, f, indent=2)
    os.replace(tmp, path)


def write_history_csv(path: str, history: list[dict]) -> None:
    if not history:
        return
    keys = list(history[0].keys())
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(history)


def write_table(path: str, names: list[str], delta: np.ndarray, nominal: np.ndarray, *, title: str) -> str:
    """Per-part perturbation in percent, like the paper's Tables I-III (Markdown)."""
    lines = [f"# {title}", "", "| body part | nominal | perturbed | delta (%) |", "|---|---:|---:|---:|"]
    for name, d, b in zip(names, np.asarray(delta), np.asarray(nominal), strict=True):
        lines.append(f"| {name} | {b:.4f} | {b * (1 + d):.4f} | {100 * d:+.2f} |")
    text = "\n".join(lines) + "\n"
    with open(path, "w") as f:
        f.write(text)
    return text


def plot_fitness(path: str, history: list[dict], *, title: str, clean: float | None = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = [h["generation"] for h in history]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(g, [h["best"] for h in history], "o-", label="best so far (G_min)")
    mean = np.array([h["mean"] for h in history])
    std = np.array([h["std"] for h in history])
    ax.plot(g, mean, label="population mean")
    ax.fill_between(g, mean - std, mean + std, alpha=0.2, label="population ± std")
    if clean is not None:
        ax.axhline(clean, color="k", ls="--", lw=1, label="clean body")
    ax.set_xlabel("generation")
    ax.set_ylabel("mean return of M episodes (fitness)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
