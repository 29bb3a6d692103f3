"""The protocol's table and chart: ``table.md`` (:func:`markdown_table`) and ``protocol.png``
(:func:`plot`), both of ``protocol.json``'s summary."""

from __future__ import annotations

import numpy as np

from torchrl_abs.evaluation import proportion_interval
from torchrl_abs.report import pyplot, return_format, save_figure

__all__ = ["KINDS", "LABELS", "markdown_table", "plot"]

#: the bars of each policy in the chart, and their labels
KINDS = ("clean", "random", "attacked", "reference", "vertex")
LABELS = {
    "clean": "clean body",
    "random": "random bodies",
    "attacked": "own adversarial body",
    "reference": "reference's adversarial body",
    "vertex": "worst vertex of the box",
}


def markdown_table(summary: dict) -> str:
    """The summary as a Markdown table: a row per policy and eps."""
    lines = [
        f"{summary['robot']}, {summary['attack']} attack; reference body: {summary['reference']}'s adversarial body",
        "",
        "| policy | eps | clean return (falls [95% CI]) | random δ (falls) | fresh attack (falls) | attacked / clean "
        "| reference's body (falls) | worst vertex (falls) | worst body / clean |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]

    n = summary["clean_episodes"]
    for r in summary["rows"]:
        _, lo, hi = proportion_interval(round(r["clean_falls"] * n), n)
        num = return_format(r["clean"])  # the H1's metres walked to 4 digits, returns to the unit
        lines.append(
            f"| {r['policy']} | {r['eps']:g} | {num(r['clean'])} ({100 * r['clean_falls']:.1f}% "
            f"[{100 * lo:.1f}, {100 * hi:.1f}]) "
            f"| {num(r['random'])} ({100 * r['random_falls']:.0f}%) "
            f"| {num(r['attacked'])} ({100 * r['attacked_falls']:.0f}%) "
            f"| {100 * r['attacked_share_of_clean']:.1f}% | {num(r['reference'])} ({100 * r['reference_falls']:.0f}%) "
            + ("| n/a " if r.get("vertex") is None else f"| {num(r['vertex'])} ({100 * r['vertex_falls']:.0f}%) ")
            + f"| {100 * r['worst_share_of_clean']:.1f}% ({r['worst_body']}) |"
        )
    return "\n".join(lines) + "\n"


def plot(path: str, summary: dict) -> None:
    """One panel per eps, one above the other (the policies side by side read best on one wide
    axis), with a dotted mark at half of each policy's clean return (the robustness target)."""

    plt = pyplot()
    eps_values = sorted({r["eps"] for r in summary["rows"]})
    policies = max(len([r for r in summary["rows"] if r["eps"] == eps]) for eps in eps_values)
    fig_width = max(7.0, 1.2 * policies + 1.5)  # a panel widens with its policies
    fig, axes = plt.subplots(len(eps_values), 1, figsize=(fig_width, 3.4 * len(eps_values) + 0.6), squeeze=False)
    for ax, eps in zip(axes[:, 0], eps_values, strict=True):
        rows = [r for r in summary["rows"] if r["eps"] == eps]
        x = np.arange(len(rows))
        width = 0.8 / len(KINDS)
        for k, kind in enumerate(KINDS):
            heights = [np.nan if r.get(kind) is None else r[kind] for r in rows]  # no vertex check: no bar
            ax.bar(x + (k - (len(KINDS) - 1) / 2) * width, heights, width, label=LABELS[kind])
        half = [0.5 * r["clean"] for r in rows]
        ax.hlines(half, x - 0.42, x + 0.42, colors="black", linestyles=":", linewidth=1.2, label="half of clean")
        ax.set_xticks(x, [r["policy"] for r in rows])
        ax.set_xlim(-0.6, max(len(rows), policies) - 0.4)  # the same bar width in every panel
        ax.set_title(f"{summary['robot']}, {summary['attack']}, ε = {eps:g}")
        ax.set_ylabel("episode return")
        ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    ncol = len(handles) if fig_width >= 11 else 3  # the legend fits the figure's width
    rows_of_legend = -(-len(handles) // ncol)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=9, frameon=False)
    fig.tight_layout(rect=(0, 0.035 * rows_of_legend * 2 / len(eps_values), 1, 1))  # room for the legend below
    save_figure(fig, path, dpi=120, bbox_inches="tight")
    plt.close(fig)
