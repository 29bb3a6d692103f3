"""Tables, CSV, JSON and plots for run folders (every file written atomically)."""

from __future__ import annotations

import csv
import io
from collections.abc import Callable

import numpy as np
from PIL import Image

from torchrl_abs.io import atomic_write, write_json

__all__ = [
    "diagnostics_text",
    "fitness_figure",
    "plot_fitness",
    "pyplot",
    "return_format",
    "save_figure",
    "write_csv",
    "write_history_csv",
    "write_json",
    "write_table",
]


def return_format(reference: float) -> Callable[[float], str]:
    """How returns of the size of ``reference`` are written in tables and printed: hundreds or more
    to the unit, small ones (the H1's metres walked) to 4 significant digits."""
    return (lambda x: f"{x:.0f}") if abs(reference) >= 100 else (lambda x: f"{x:.4g}")


def pyplot():
    """matplotlib's pyplot on the file-only Agg backend (no display needed): the one plotting setup."""
    import matplotlib  # noqa: PLC0415 (plotting: the Agg backend is chosen before pyplot is imported)

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415 (plotting, after the backend)

    return plt


def save_figure(fig, path: str, *, dpi: int, photo: bool = False, **savefig_kw) -> str:
    """``fig`` as a 256-colour palette PNG at ``path``, written whole or not at all.

    Plots have few colours, so the palette loses nothing visible and the file is about a third of
    matplotlib's RGBA PNG (run folders stay small enough to keep in a repository). ``photo``:
    rendered frames (bodies, filmstrips), dithered so their shading keeps its gradients.
    """
    raw = io.BytesIO()
    fig.savefig(raw, format="png", dpi=dpi, **savefig_kw)
    raw.seek(0)
    rgb = Image.open(raw).convert("RGB")
    dither = Image.Dither.FLOYDSTEINBERG if photo else Image.Dither.NONE
    palette = rgb.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=dither)
    out = io.BytesIO()
    palette.save(out, format="PNG", optimize=True)
    return atomic_write(path, out.getvalue())


def write_csv(path: str, rows: list[dict], fieldnames: list[str] | None = None) -> None:
    """Rows of dicts as CSV (columns: ``fieldnames`` or the union of the rows' keys, in order)."""
    if fieldnames is None:
        fieldnames = list(dict.fromkeys(k for row in rows for k in row))
    buffer = io.StringIO(newline="")
    w = csv.DictWriter(buffer, fieldnames=fieldnames)
    w.writeheader()
    w.writerows(rows)
    atomic_write(path, buffer.getvalue())


def write_history_csv(path: str, history: list[dict]) -> None:
    if history:
        write_csv(path, history, list(history[0].keys()))


def write_table(path: str | None, rows: list[dict], *, title: str) -> str:
    """Per-parameter perturbation, like the paper's Tables I-III (Markdown), from a space's
    ``table(delta)`` rows; a column of families when the rows name them, a latency row's perturbed
    value in control steps. ``path=None``: text only."""
    family = any("family" in r for r in rows)
    head = (
        "| family | parameter | nominal | perturbed | delta (%) |"
        if family
        else "| body part | nominal | perturbed | delta (%) |"
    )
    lines = [f"# {title}", "", head, "|---|---|---:|---:|---:|" if family else "|---|---:|---:|---:|"]
    for r in rows:
        if r["delta_percent"] is None:  # latency: a delay, not a relative change
            cells = [r["part"], "0 steps", f"{r['perturbed']:.0f} step{'' if r['perturbed'] == 1 else 's'}", "—"]
        else:
            cells = [
                r["part"],
                f"{r['nominal']:.4g}" if family else f"{r['nominal']:.4f}",
                f"{r['perturbed']:.4g}" if family else f"{r['perturbed']:.4f}",
                f"{r['delta_percent']:+.2f}",
            ]
        lines.append("| " + " | ".join([r.get("family", ""), *cells] if family else cells) + " |")
    text = "\n".join(lines) + "\n"
    if path is not None:
        atomic_write(path, text)
    return text


def diagnostics_text(diag: dict, summary: dict, reduction: float, selection: dict | None = None) -> str:
    """The rewards, the held-out selection and the body diagnostics of an attack (Markdown)."""
    a, c = diag["asymmetry"], diag["center_of_mass"]
    lines = ["", "## Rewards (Eq. 9: mean of R M-episode means, 95% CI)", ""]
    for name in ("clean", "attacked", "random"):
        s = summary[name]
        lines.append(f"- {name}: {s['mean']:.1f} [{s['ci95'][0]:.1f}, {s['ci95'][1]:.1f}], falls {s['fall_rate']:.0%}")
    lines.append(f"- reduction: {reduction:.1f}%")
    if selection and selection.get("method") == "heldout":
        lines += [
            "",
            "## Held-out selection",
            "",
            f"- {selection['top']} best distinct bodies of the search re-evaluated on {selection['episodes']} "
            "held-out episodes each",
            f"- chosen: search fitness {selection['chosen_search_fitness']:.1f}, "
            f"held-out {selection['chosen_heldout_fitness']:.1f}",
        ]
        if selection.get("search_winner_heldout_fitness") is not None:
            lines.append(
                f"- the search's own best: search fitness {selection['candidates'][0]['search_fitness']:.1f}, "
                f"held-out {selection['search_winner_heldout_fitness']:.1f}"
            )
    lines += ["", "## Diagnostics", ""]
    if a["index"] is not None:
        lines.append(f"- left-right asymmetry index: {a['index']:.2f} (0 symmetric, 1 fully opposite)")
        lines += [f"  - {k}: {v:+.2f} points" for k, v in a["pairs"].items()]
    shift = ", ".join(f"{v * 100:+.2f}" for v in c["shift_m"])
    lines.append(f"- centre of mass shift in the root frame (x, y, z): ({shift}) cm")
    lines.append(f"- mass: {c['mass_clean_kg']:.3f} -> {c['mass_perturbed_kg']:.3f} kg")
    return "\n".join(lines) + "\n"


def fitness_figure(
    history: list[dict],
    *,
    title: str,
    clean: float | None = None,
    generations: int | None = None,
    vertices: tuple | None = None,
):
    """The figure of :func:`plot_fitness` (open: the caller saves and closes it).

    The x axis is the search's rounds: the vertex stage (``stage == "vertices"``, its row's
    ``generation`` is -1) is labelled "vertex stage", round 0 is DE's initial population, then
    the optimiser's generations. ``generations``: the G of the episode budget (the config's);
    ``vertices``: ``(bodies, episodes each)`` of the vertex stage, or ``(bodies, (episodes of each
    round, ...), survivors)`` of a race. With them the title says how the budget was spent, e.g.
    "vertex stage (128 bodies x 5 episodes) + initial population + 6 generations: the episode
    budget of 10 generations of Algorithm 1".
    """
    from matplotlib.ticker import FixedLocator, FuncFormatter  # noqa: PLC0415 (plotting, after pyplot)

    plt = pyplot()
    g = [h["generation"] for h in history]
    vertex_stage = any(h.get("stage") == "vertices" for h in history)
    fig, ax = plt.subplots(figsize=(7, 4.3))
    ax.plot(g, [h["best"] for h in history], "o-", label="best so far (G_min)")
    mean = np.array([h["mean"] for h in history])
    std = np.array([h["std"] for h in history])
    ax.plot(g, mean, label="population mean (vertex stage: all its bodies)" if vertex_stage else "population mean")
    ax.fill_between(g, mean - std, mean + std, alpha=0.2, label="population ± std")
    if vertex_stage:
        ax.axvspan(-1.5, -0.5, color="tab:purple", alpha=0.08, lw=0)
    if clean is not None:
        ax.axhline(clean, color="k", ls="--", lw=1, label="clean body")
        lo, hi = ax.get_ylim()  # keep the reference line inside the axes, not on their edge
        top = max(hi, clean)
        ax.set_ylim(min(lo, 0.0), top + 0.08 * (top - min(lo, 0.0)))
    searched = sorted({int(x) for x, h in zip(g, history, strict=True) if h.get("stage") != "vertices"})
    ticks = searched if len(searched) <= 16 else [int(t) for t in np.linspace(searched[0], searched[-1], 11).round()]
    ax.xaxis.set_major_locator(FixedLocator(([-1] if vertex_stage else []) + ticks))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _pos: "vertex\nstage" if round(x) == -1 else f"{x:.0f}"))
    initial = any(h["generation"] == 0 and h.get("stage") != "vertices" for h in history)
    ax.set_xlabel("generation" + (" (0: DE's initial population)" if initial else ""))
    ax.set_ylabel("mean return of M episodes (fitness)")
    ran = sum(1 for h in history if h.get("stage") != "vertices" and h["generation"] >= 1)
    note = None
    if vertex_stage or (generations is not None and ran != generations):
        parts = []
        if vertex_stage:
            if vertices and isinstance(vertices[1], tuple | list):  # a race: the episodes of each round
                rounds = "+".join(map(str, vertices[1]))
                size = f" ({_n(vertices[0], 'body')}, halved to {vertices[2]}: {rounds} episodes)"
                parts.append("vertex race" + size)
            else:
                size = f" ({_n(vertices[0], 'body')} x {_n(vertices[1], 'episode')})" if vertices else ""
                parts.append("vertex stage" + size)
        if initial:
            parts.append("initial population")
        parts.append(_n(ran, "generation"))
        note = " + ".join(parts)
        if generations is not None and ran != generations:
            note += f":\nthe episode budget of {_n(generations, 'generation')} of Algorithm 1"
    ax.set_title(title if note is None else f"{title}\n{note}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _n(count: int, word: str) -> str:
    """``1 body``, ``2 bodies``, ``3 generations``."""
    if count == 1:
        return f"1 {word}"
    return f"{count} {word[:-1] + 'ies' if word.endswith('y') else word + 's'}"


def plot_fitness(
    path: str,
    history: list[dict],
    *,
    title: str,
    clean: float | None = None,
    generations: int | None = None,
    vertices: tuple | None = None,
) -> None:
    """fitness.png of an attack: the best fitness so far and the population per round of the
    search, with the clean return (:func:`fitness_figure` says what the axis and title show)."""
    plt = pyplot()
    fig = fitness_figure(history, title=title, clean=clean, generations=generations, vertices=vertices)
    save_figure(fig, path, dpi=120)
    plt.close(fig)
