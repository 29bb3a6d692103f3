"""The leaderboard's page: each entry's row as table cells (text and the number it sorts by), the
Markdown page (:func:`markdown_page`), one self-contained HTML file (:func:`html_page`: inline CSS,
a small inline script that sorts the table by the column clicked, the pictures embedded) and the
bar chart of the share of clean (:func:`plot_share`), all from ``leaderboard.json``'s summary.

:func:`read_cards` and :func:`certificate_text` are the pieces the examples' summaries of robustness
cards (``examples/contract_summary.py``, ``examples/unitree_summary.py``) share with the board.
"""

from __future__ import annotations

import base64
import glob
import html
import json
import math
import os

from torchrl_abs.choices import LATENCY
from torchrl_abs.io import load_attack_result
from torchrl_abs.report import pyplot, return_format, save_figure

__all__ = [
    "COLUMNS",
    "HONEST",
    "NUMERIC",
    "certificate_text",
    "entry_cells",
    "felling",
    "html_page",
    "markdown_page",
    "plot_share",
    "read_cards",
]

#: the table's columns, in order
COLUMNS = (
    "rank",
    "policy",
    "robot",
    "trained",
    "clean [95% CI], falls [95% CI]",
    "random bodies (falls)",
    "strongest body found (falls)",
    "share of clean",
    "certificate",
    "first-felling mismatch",
    "latency that fells",
    "source",
    "license",
)
#: the columns of numbers: their cells carry the number they sort by (``data-value`` in the HTML)
NUMERIC = (
    "rank",
    "clean [95% CI], falls [95% CI]",
    "random bodies (falls)",
    "strongest body found (falls)",
    "share of clean",
    "certificate",
    "first-felling mismatch",
    "latency that fells",
)
#: what the two bounds of the page say, in one line
HONEST = (
    "The strongest body found bounds the worst case within ε from above, at the stated budget (a larger "
    "search may find a weaker body); the certificate bounds the rest of the box: with 95% confidence, at "
    "least that share of uniform bodies in the box keeps {threshold:.0%} of the clean return."
)
#: the order of the rows, as the page says it
ORDER = "Ranked by the strongest body's share of the clean return, most robust first."


def read_cards(folders) -> list[dict]:
    """Every robustness card under ``folders`` (``card-<attack>-eps<eps>.json``, at any depth) with
    the attack run beside it: ``{"card", "result" (its result.json), "path"}`` in file order."""
    rows = []
    for folder in folders:
        for path in sorted(glob.glob(os.path.join(folder, "**", "card-*.json"), recursive=True)):
            with open(path) as f:
                card = json.load(f)
            attack_dir = os.path.join(os.path.dirname(path), f"{card['attack']}-eps{card['eps']:g}")
            rows.append({"card": card, "result": load_attack_result(attack_dir)[1], "path": path})
    return rows


def certificate_text(cert: dict | None) -> str:
    """A card's certificate in a table cell: ``≥ 97.9% (2 of 299 below)``, or ``—`` without one."""
    if not cert:
        return "—"
    return f"≥ {100 * cert['keep_share_lower']:.1f}% ({cert['failures']} of {cert['bodies']} below)"


def felling(diagnosis: dict | None) -> dict:
    """What the diagnosis says in two cells: the physical families that fell the policy at the
    smallest strength (``first``: ``{"families", "eps", "at_most"}``, or ``None`` with the largest
    strength tried, ``up_to``) and the delay that fells it (``latency``: ``{"steps", "at_most"}``,
    ``None`` with ``latency_up_to``); an empty dict without a diagnosis."""
    if diagnosis is None:
        return {}
    physical = [r for r in diagnosis["rows"] if r["family"] != LATENCY]
    felled = [r for r in physical if r["felled_at"] is not None]
    out = {"first": None, "up_to": max((r["largest_tried"] for r in physical), default=None)}
    if felled:
        eps = min(r["felled_at"] for r in felled)
        first = [r for r in felled if r["felled_at"] == eps]
        out["first"] = {
            "families": [r["family"] for r in first],
            "eps": eps,
            "at_most": any(r["at_most"] for r in first),
        }
    late = next((r for r in diagnosis["rows"] if r["family"] == LATENCY), None)
    if late is not None:
        hit = late["felled_at"] is not None
        out["latency"] = {"steps": late["felled_at"], "at_most": late["at_most"]} if hit else None
        out["latency_up_to"] = late["largest_tried"]
    return out


def _steps(k) -> str:
    return f"{k:g} step" if k == 1 else f"{k:g} steps"


def _diagnosis_cells(entry: dict) -> list[tuple[str, float | str | None]]:
    """The two diagnosis cells: text and sort value (``inf``: not felled up to the ladder's top)."""
    found = entry.get("felling") or {}
    if not found:
        why = entry.get("diagnosis_note") or "not run"
        return [(f"— ({why})", None), ("—", None)]
    first = found["first"]
    if first is None:
        cells = [(f"none up to ε {found['up_to']:g}", math.inf)]
    else:
        at = "≤ " if first["at_most"] else ""
        cells = [(f"{', '.join(first['families'])} at ε {at}{first['eps']:g}", first["eps"])]
    if "latency" not in found:
        return [*cells, ("— (not in the families)", None)]
    late = found["latency"]
    if late is None:
        return [*cells, (f"not up to {_steps(found['latency_up_to'])}", math.inf)]
    return [*cells, (("≤ " if late["at_most"] else "") + _steps(late["steps"]), late["steps"])]


def entry_cells(entry: dict) -> list[tuple[str, float | str | None]]:
    """One entry of the summary as the table's cells (:data:`COLUMNS`): ``(text, sort value)``, the
    value a number for the numeric columns (``None`` where there is none)."""
    c, r, s = entry["clean"], entry["random"], entry["strongest"]
    num = return_format(c["return_mean"])  # distances in metres to 4 digits, returns to the unit
    lo, hi = c["return_ci95"]
    flo, fhi = c["fall_ci95"]
    clean = (
        f"{num(c['return_mean'])} [{num(lo)}, {num(hi)}], falls {100 * c['fall_rate']:.1f}% "
        f"[{100 * flo:.1f}, {100 * fhi:.1f}]"
    )
    cert = entry["certificate"]
    cells = [
        (str(entry["rank"]), entry["rank"]),
        (entry["name"], None),
        (entry["robot"], None),
        (entry.get("trained") or "—", None),
        (clean, c["return_mean"]),
        (f"{num(r['return_mean'])} ({100 * r['fall_rate']:.0f}%)", r["return_mean"]),
        (f"{num(s['return_mean'])} ({100 * s['fall_rate']:.0f}%, {s['source']})", s["return_mean"]),
        (f"{100 * s['share_of_clean']:.1f}%", s["share_of_clean"]),
        (certificate_text(cert), None if not cert else cert["keep_share_lower"]),
        *_diagnosis_cells(entry),
        (entry.get("source") or "—", None),
        (entry.get("license") or "—", None),
    ]
    return cells


def _budget_line(summary: dict) -> str:
    b, d = summary["budget_resolved"], summary["budget"]
    line = (
        f"Each entry: the {summary['attack']} attack within ε = {summary['eps']:g} (an entry's own attack where "
        f"it names one) at NP {b['pop_size']}, G {b['generations']}, M {b['episodes']}, R {b['repeats']}; "
        f"{b['clean_episodes']} clean episodes, {b['body_episodes']} on each body, "
        f"{b['certify_bodies']} certificate bodies of {b['certify_episodes']} episode(s); "
        f"{b['max_episode_steps']}-step episodes."
    )
    if d["diagnose"]:
        late = f", latency {', '.join(_steps(k) for k in d['latencies'])}" if LATENCY in d["families"] else ""
        line += (
            f" The diagnosis: {', '.join(f for f in d['families'] if f != LATENCY)} at ε "
            f"{', '.join(f'{e:g}' for e in d['diagnosis_eps'])}{late}, each until {d['fall_threshold']:.0%} of "
            f"the held-out episodes fall, {_diagnosis_budget(d, b)}."
        )
    return line


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def markdown_page(summary: dict) -> str:
    """``leaderboard.md``: the ranked table, the chart, and every command that made the board."""
    lines = [f"# {summary['title']}", "", HONEST.format(threshold=summary["budget"]["certify_threshold"]), ""]
    lines += [ORDER + " " + _budget_line(summary), ""]
    lines += [
        "| " + " | ".join(COLUMNS) + " |",
        "|" + "|".join("---:" if c in NUMERIC[:6] else "---" for c in COLUMNS) + "|",
    ]
    for entry in summary["entries"]:
        cells = [_md(text) for text, _ in entry_cells(entry)]
        cells[1] = f"[{cells[1]}]({entry['card']})"
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "![share of clean per entry](share.png)", ""]
    lines += _notes(summary, lambda text: text)
    lines += [
        "## How it was made",
        "",
        "The board, from the folder it was made in:",
        "",
        "```bash",
        summary["command"],
        "```",
        "",
        "Each entry alone (the same folders: a rerun reuses them):",
        "",
    ]
    for entry in summary["entries"]:
        lines += [f"{entry['name']}:", "", "```bash", *entry["commands"].values(), "```", ""]
    return "\n".join(lines)


def _notes(summary: dict, wrap) -> list[str]:
    """The entries left out and the diagnoses not run, as list lines (``wrap``: how a name is set)."""
    lines = []
    if summary["skipped"]:
        lines += ["Not on the board (their files' folder was not given):", ""]
        lines += [f"- {wrap(name)}: {why}" for name, why in summary["skipped"]] + [""]
    if summary.get("not_measured"):
        lines += ["Not measured yet (the board's command measures them, every entry above reused):", ""]
        lines += [f"- {wrap(name)}" for name in summary["not_measured"]] + [""]
    stand_ins = [e for e in summary["entries"] if e.get("robot_stand_ins")]
    if stand_ins:
        lines += ["Run with a stand-in for missing files (their cards say what it changes):", ""]
        lines += [f"- {wrap(e['name'])}: {', '.join(map(str, e['robot_stand_ins']))}" for e in stand_ins] + [""]
    return lines


_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #222; }
table.board { border-collapse: collapse; font-size: 0.85em; }
table.board th, table.board td { border: 1px solid #ccc; padding: 0.3em 0.5em; vertical-align: top; }
table.board th { background: #f0f0f0; cursor: pointer; user-select: none; }
table.board th[aria-sort="ascending"]::after { content: " ▲"; }
table.board th[aria-sort="descending"]::after { content: " ▼"; }
table.board td.num { text-align: right; white-space: nowrap; }
table.board img { max-width: 480px; }
p.note { background: #fff8e0; padding: 0.5em; border-left: 4px solid #e0b000; }
pre { background: #f6f6f6; padding: 0.6em; overflow-x: auto; }
"""

#: sorts the table by the column clicked: by data-value where a cell has one (numbers), else by its text
_SCRIPT = """
document.querySelectorAll("table.board").forEach(function (table) {
  var heads = table.tHead.rows[0].cells;
  Array.prototype.forEach.call(heads, function (th, col) {
    th.addEventListener("click", function () {
      var up = th.getAttribute("aria-sort") !== "ascending";
      Array.prototype.forEach.call(heads, function (h) { h.removeAttribute("aria-sort"); });
      th.setAttribute("aria-sort", up ? "ascending" : "descending");
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      function key(row) {
        var cell = row.cells[col], v = cell.getAttribute("data-value");
        return v === null || v === "" ? null : parseFloat(v);
      }
      rows.sort(function (a, b) {
        var x = key(a), y = key(b), s = up ? 1 : -1;
        if (x === null && y === null) { return s * a.cells[col].textContent.localeCompare(b.cells[col].textContent); }
        if (x === null) { return 1; }
        if (y === null) { return -1; }
        return x < y ? -s : x > y ? s : 0;
      });
      rows.forEach(function (row) { body.appendChild(row); });
    });
  });
});
"""


def _data_uri(path: str) -> str:
    with open(path, "rb") as f:
        return "data:image/png;base64," + base64.b64encode(f.read()).decode("ascii")


def _value(value) -> str:
    """A sort value as the attribute holds it (``Infinity`` for not felled: parseFloat reads it)."""
    if value is None:
        return ""
    return "Infinity" if math.isinf(value) else repr(float(value))


def html_page(summary: dict, root: str) -> str:
    """``leaderboard.html``: one file that opens offline (no reference outside it: its CSS and the
    sorting script inline, the chart and each strongest body's picture embedded as ``data:``
    URIs, read from the board's folder ``root``)."""
    esc = html.escape
    head = "".join(f'<th scope="col" title="sort by this column">{esc(c)}</th>' for c in (*COLUMNS, "strongest body"))
    rows = []
    for entry in summary["entries"]:
        cells = []
        for column, (text, value) in zip(COLUMNS, entry_cells(entry), strict=True):
            if column in NUMERIC:
                cells.append(f'<td class="num" data-value="{_value(value)}">{esc(text)}</td>')
            elif column == "policy":
                cells.append(f'<td id="{esc(entry["slug"])}">{esc(text)}</td>')
            else:
                cells.append(f"<td>{esc(text)}</td>")
        picture = entry.get("picture")
        if picture and os.path.isfile(os.path.join(root, picture)):
            alt = f"the strongest body found against {entry['name']} beside the nominal one"
            uri = _data_uri(os.path.join(root, picture))
            body = f'<details><summary>picture</summary><img alt="{esc(alt)}" src="{uri}"></details>'
        else:
            body = esc(entry.get("picture_note") or "—")
        rows.append("<tr>" + "".join(cells) + f"<td>{body}</td></tr>")
    notes = _notes(summary, str)
    commands = [summary["command"]] + [
        f"# {e['name']}\n" + "\n".join(e["commands"].values()) for e in summary["entries"]
    ]
    chart = os.path.join(root, "share.png")
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{esc(summary['title'])}</title><style>{_CSS}</style></head><body>",
        f"<h1>{esc(summary['title'])}</h1>",
        f'<p class="note">{esc(HONEST.format(threshold=summary["budget"]["certify_threshold"]))}</p>',
        f"<p>{esc(ORDER)} Click a column's header to sort by it. {esc(_budget_line(summary))}</p>",
        f'<table class="board"><thead><tr>{head}</tr></thead><tbody>',
        *rows,
        "</tbody></table>",
    ]
    if os.path.isfile(chart):
        parts.append(f'<p><img alt="share of clean per entry" src="{_data_uri(chart)}"></p>')
    for line in notes:  # a heading line, then its list
        if line.startswith("- "):
            parts.append(f"<ul><li>{esc(line[2:])}</li></ul>")
        elif line:
            parts.append(f"<p>{esc(line)}</p>")
    parts += ["<h2>How it was made</h2>", f"<pre>{esc(chr(10).join(commands))}</pre>", f"<script>{_SCRIPT}</script>"]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def plot_share(path: str, summary: dict) -> None:
    """``share.png``: each entry's strongest body as a share of its clean return, in rank order,
    coloured by where it was trained, with a dotted mark at half of clean."""
    plt = pyplot()
    entries = summary["entries"]
    colours = {"here": "tab:blue", "elsewhere": "tab:orange"}
    fig, ax = plt.subplots(figsize=(8.0, 0.42 * len(entries) + 1.4))
    y = list(range(len(entries)))[::-1]  # rank 1 on top
    shares = [100 * e["strongest"]["share_of_clean"] for e in entries]
    ax.barh(y, shares, color=[colours.get(e.get("trained"), "0.6") for e in entries])
    for yi, share in zip(y, shares, strict=True):
        ax.text(max(share, 0.0) + 1, yi, f"{share:.1f}%", va="center", fontsize=8)
    ax.axvline(50, color="0.3", lw=0.8, ls=":")
    ax.set_yticks(y, [e["name"] + ("" if e["attack"] == summary["attack"] else f" ({e['attack']})") for e in entries])
    ax.set_xlim(min(0.0, min(shares) - 5), max(110.0, max(shares) + 12))
    ax.set_xlabel("strongest body found, % of the clean return")
    ax.set_title(f"{summary['title']}: {summary['attack']} attack, ε = {summary['eps']:g}", fontsize=10, loc="left")
    shown = {e.get("trained") for e in entries}
    kinds = [(k, c) for k, c in colours.items() if k in shown] + ([("not said", "0.6")] if shown - set(colours) else [])
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for _, c in kinds]
    labels = [f"trained {k}" if k in colours else f"trained: {k}" for k, _ in kinds]
    ax.legend(handles, labels, fontsize=8, loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=3, frameon=False)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=110, bbox_inches="tight")  # the legend above the axes, beside the title
    plt.close(fig)


def _diagnosis_budget(d: dict, b: dict) -> str:
    """The diagnosis's attack budget in words: the card's, or its own (``diagnosis_*``)."""
    own = {k: d.get(f"diagnosis_{k}") for k in ("pop_size", "generations", "episodes", "repeats")}
    if all(v is None for v in own.values()):
        return "at the same attack budget"
    np_, g, m, r = (b[k] if own[k] is None else own[k] for k in ("pop_size", "generations", "episodes", "repeats"))
    return f"its attacks at NP {np_}, G {g}, M {m}, R {r}"
