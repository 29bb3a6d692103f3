"""The robustness card of a policy at one ε: what is the worst body found, and how sure are we?

One markdown page, its JSON and one chart per (policy, attack, ε), written by
``recipes/robustness.py`` from what it measured:

- the clean return (full episodes on the nominal body, with the fall rate's interval);
- the strongest body measured against the policy: the lowest of every body it was evaluated on
  (the fresh attack's body, the reference policy's adversarial body, for the reference itself
  its own attack's body on other episodes, and the worst vertex of the box when the vertex check
  ran), with its per-part table; its return is an *upper bound* on the worst case within ε, and
  the page names only the measures that ran;
- the certificate over the box (:mod:`torchrl_abs.certificate`): the distribution of the return
  of uniform bodies and the exact bound on the share of the box that keeps the threshold;
- the transfer of the strongest body to the plain Gymnasium env (robots with a Gymnasium twin),
  and a picture of it beside the nominal body.
"""

from __future__ import annotations

import os

from torchrl_abs.io import atomic_write, portable, write_json
from torchrl_abs.report import pyplot, save_figure
from torchrl_abs.viz import check_rendering, compare_bodies

__all__ = ["body_picture", "card_markdown", "plot_card", "write_card"]


def body_picture(space, delta, path: str) -> tuple[str | None, str | None]:
    """``(path, None)``: the nominal body beside ``delta``, colour-coded (as an attack's body.png),
    written to ``path``; ``(None, why)`` and nothing written where MuJoCo cannot render offscreen."""

    try:
        check_rendering()
    except RuntimeError as e:
        return None, str(e)
    compare_bodies(space, delta, path, names=("nominal", f"strongest body, eps {space.eps:g}"))
    return path, None


def plot_card(path: str, card: dict) -> None:
    """The certificate's distribution of body returns, with the clean return, the threshold, the
    fresh attack, the reference's body, the worst vertex and the strongest body marked (those
    that ran)."""

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    cert = card.get("certificate")
    if cert:
        ax.hist(cert["returns"], bins=30, color="0.6", label=f"{cert['bodies']} uniform bodies (certificate)")
    marks = [
        ("clean", card["clean"]["return_mean"], "black", "-"),
        ("threshold", cert["threshold_return"] if cert else None, "black", ":"),
        ("fresh attack", card["search"]["return_mean"], "tab:red", "--"),
        ("reference's body", (card.get("reference") or {}).get("return_mean"), "tab:orange", "--"),
        ("worst vertex", (card.get("vertex") or {}).get("return_mean"), "tab:purple", "--"),
        ("strongest body", card["strongest"]["return_mean"], "tab:red", "-"),
    ]
    for label, x, colour, style in marks:
        if x is not None:
            ax.axvline(x, color=colour, ls=style, lw=1.5, label=f"{label} ({x:.4g})")
    ax.set_xlabel("mean episode return")
    ax.set_ylabel("bodies")
    ax.set_title(f"{card['policy']}: {card['robot']}, {card['attack']}, ε = {card['eps']:g}")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f}%"


def card_markdown(card: dict) -> str:
    """The card's page (what :func:`write_card` writes as ``card-<attack>-eps<eps>.md``)."""
    c, s = card["clean"], card["strongest"]
    lo, hi = c["fall_ci95"]
    lines = [
        f"# Robustness card: {card['policy']} ({card['robot']}, {card['attack']}, ε = {card['eps']:g})",
        "",
        f"Policy: `{portable(card['file'])}`" + (f" (sha256 {card['sha256'][:12]}…)" if card.get("sha256") else ""),
        "",
        *(
            f"**Not the complete robot**: mesh file `{s['file']}` is missing; the {s['geoms_dropped']} geoms of "
            f"{', '.join(s['bodies'])} that use it were dropped (a stand-in: that body's contacts and picture).\n"
            for s in card.get("robot_stand_ins") or []
        ),
        "| measure | return | share of clean | falls |",
        "|---|---:|---:|---:|",
        f"| clean body ({c['episodes']} episodes) | {c['return_mean']:.4g} | 100% "
        f"| {_pct(c['fall_rate'])} [{100 * lo:.1f}, {100 * hi:.1f}] |",
    ]
    a = card["search"]
    lines.append(
        f"| fresh attack ({a['strategy']}, {a['episodes']} search episodes) | {a['return_mean']:.4g} "
        f"| {_pct(a['return_mean'] / c['return_mean'])} | {_pct(a['fall_rate'])} |"
    )
    measured = ["the fresh attack's body"]  # what ran, for the sentence under the table
    if card.get("reference"):
        r = card["reference"]
        episodes = f"{r['episodes']} episodes" if r.get("episodes") else "other episodes"
        if r.get("own"):  # the reference policy: its reference body is its own attack's
            label = f"the fresh attack's body again ({episodes})"
            more = f"{r['episodes']} more episodes" if r.get("episodes") else "more episodes"
            measured = [f"the fresh attack's body, in the attack's evaluation and on {more}"]
        else:
            owner = f"{r['policy']}'s" if r.get("policy") else "the reference's"
            label = f"the reference's adversarial body ({owner}, {episodes})"
            measured.append(f"{owner} adversarial body")
        lines.append(
            f"| {label} | {r['return_mean']:.4g} | {_pct(r['return_mean'] / c['return_mean'])} "
            f"| {_pct(r['fall_rate'])} |"
        )
    if card.get("vertex"):
        v = card["vertex"]
        lines.append(
            f"| worst vertex of {v['vertices']} | {v['return_mean']:.4g} | {_pct(v['return_mean'] / c['return_mean'])} "
            f"| {_pct(v['fall_rate'])} |"
        )
        measured.append(f"the worst of the box's {v['vertices']} vertices")
    found = ", ".join(measured[:-1]) + f" and {measured[-1]}" if len(measured) > 1 else measured[0]
    lines += [
        f"| **strongest body** ({s['source']}) | **{s['return_mean']:.4g}** | **{_pct(s['share_of_clean'])}** "
        f"| {_pct(s['fall_rate'])} |",
        "",
        f"The worst body within ε = {card['eps']:g} returns at most {s['return_mean']:.4g} "
        f"({_pct(s['share_of_clean'])} of clean): an upper bound on the worst case, the lowest of {found}"
        + ("" if card.get("vertex") else "; no vertex check ran")
        + ".",
        "",
    ]
    cert = card.get("certificate")
    if cert:
        q = cert["quantiles"]
        lines += [
            "## Certificate over the box",
            "",
            cert["statement"],
            "",
            f"- bodies: {cert['bodies']} uniform in the box, {cert['episodes']} episodes each (held-out seeds)",
            f"- return over the box: min {q['q00']:.4g}, 1% {q['q01']:.4g}, 5% {q['q05']:.4g}, 10% {q['q10']:.4g}, "
            f"25% {q['q25']:.4g}, median {q['q50']:.4g}",
            f"- below {100 * cert['threshold']:.0f}% of clean: {cert['failures']} of {cert['bodies']} "
            f"(at least {_pct(cert['keep_share_lower'])} of the box keeps it, "
            f"{100 * cert['confidence']:.0f}% confidence)",
            f"- falling in more than half of their episodes: {cert['falling_bodies']} of {cert['bodies']}",
            f"- the lowest of them (min above) is not a candidate for the strongest body: it is chosen by the same "
            f"{cert['episodes']} episode{'' if cert['episodes'] == 1 else 's'} per body that measure it, so its "
            "return is biased low",
            "",
        ]
    t = card.get("transfer")
    if t:
        lines += [
            "## The strongest body in plain Gymnasium",
            "",
            f"`{t['gym_id']}` with the body's MJCF, {t['episodes']} episodes each: "
            f"nominal {t['clean']['return_mean']:.4g} "
            f"(falls {_pct(t['clean']['fall_rate'])}), strongest body {t['body']['return_mean']:.4g} "
            f"(falls {_pct(t['body']['fall_rate'])}): {_pct(t['share_of_clean'])} of clean.",
            "",
        ]
    lines += ["## The strongest body", "", s["table"].split("\n", 2)[2].strip(), ""]
    if card.get("picture"):
        lines += [f"![nominal and strongest body]({os.path.basename(card['picture'])})", ""]
    elif card.get("picture_note"):
        lines += [f"No picture: {card['picture_note']}.", ""]
    alt = "certificate and the bodies found" if cert else "the bodies found"
    lines += [f"![{alt}]({os.path.basename(card['chart'])})", ""]
    return "\n".join(lines)


def write_card(folder: str, card: dict) -> dict:
    """Write ``card-<attack>-eps<eps>.{md,json,png}`` into ``folder``; returns the card with the
    names of its files (``page``, ``chart``, ``picture``: beside it in ``folder``)."""
    stem = f"card-{card['attack']}-eps{card['eps']:g}"
    picture = card.get("picture")
    # the files it names are beside it: the folder can move
    card = {**card, "chart": stem + ".png", "page": stem + ".md", "picture": picture and os.path.basename(picture)}
    plot_card(os.path.join(folder, card["chart"]), card)
    atomic_write(os.path.join(folder, card["page"]), card_markdown(card))
    write_json(os.path.join(folder, stem + ".json"), card)
    return card
