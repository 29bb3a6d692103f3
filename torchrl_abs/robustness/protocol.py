"""The robustness protocol as a library call: :func:`run_protocol` compares policies under attack,
writes a robustness card per policy and eps (:mod:`torchrl_abs.card`), ``table.md``,
``protocol.json`` and ``protocol.png``, and returns them as a :class:`ProtocolResult`.

    >>> from torchrl_abs.robustness import RobustnessConfig, run_protocol
    >>> config = RobustnessConfig(policies={"vanilla": "walker2d", "robust": "walker2d-robust"}, quick=True)
    >>> result = run_protocol(config, "runs/robustness", progress=True)           # doctest: +SKIP
    >>> result.cards["robust", 0.05]["strongest"]["share_of_clean"]              # doctest: +SKIP

The folder is a :class:`~torchrl_abs.study.Study` (its rules: every check first, the lock, finished
attacks reused, every measure a file of its keyed cache, ``config.json`` of the last call that
finished): ``<out>/<name>/<attack>-eps<eps>`` is each policy's attack, the JSON files beside it its
measures (:mod:`.measures`). Rows of an earlier call in the folder with the same settings stay in
``protocol.json`` and the table (a policy added at one eps does not drop the others).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from torchrl_abs.card import body_picture, card_markdown, write_card
from torchrl_abs.evaluation import proportion_interval
from torchrl_abs.io import atomic_write, portable, write_json
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.morphology.physics import perturbation_space
from torchrl_abs.policies import load_policy
from torchrl_abs.report import write_table
from torchrl_abs.robots import get_task, prepare_robot
from torchrl_abs.robustness.config import RUN_KIND, RobustnessConfig
from torchrl_abs.robustness.measures import Measure, certificate, evaluation, transfer, worst_vertex
from torchrl_abs.robustness.table import markdown_table, plot
from torchrl_abs.study import Study

__all__ = ["MERGE_MATCH", "ProtocolResult", "run_protocol"]

#: what an earlier protocol.json must share with this run for its rows to stay in the table
MERGE_MATCH = (
    "robot",
    "attack",
    "reference",
    "budget",
    "clean_episodes",
    "body_episodes",
    "vertex_episodes",
    "vertex_top",
    "strategy",
    "certify_bodies",
    "certify_episodes",
    "certify_threshold",
    "transfer_episodes",
)


@dataclass
class ProtocolResult:
    """What :func:`run_protocol` measured.

    Attributes:
        summary: what ``protocol.json`` holds: the settings, a row per policy and eps (``rows``, with
            the earlier rows kept, ``kept_rows``) and the cards' pages (``cards``).
        cards: each policy's robustness card at each eps, ``cards[name, eps]`` (what
            ``<out>/<name>/card-<attack>-eps<eps>.json`` holds).
        out: the protocol's folder (``None``: it ran in a temporary one, removed since).
    """

    summary: dict
    cards: dict[tuple[str, float], dict]
    out: str | None = None

    @property
    def rows(self) -> list[dict]:
        return self.summary["rows"]

    def table(self) -> str:
        """``table.md``: a row per policy and eps."""
        return markdown_table(self.summary)

    def page(self, policy: str, eps: float) -> str:
        """The card of ``policy`` at ``eps`` as its Markdown page."""
        return card_markdown(self.cards[policy, eps])


def run_protocol(
    config: RobustnessConfig,
    out: str | os.PathLike | None = None,
    *,
    progress: bool = False,
    progress_fn: Callable[[dict], None] | None = None,
) -> ProtocolResult:
    """Compare ``config.policies`` under attack; returns the summary and the cards (:class:`ProtocolResult`).

    Args:
        config: the settings (resolved and checked here, with every attack, before anything is
            written: a ``ValueError`` names a bad one).
        out: the protocol's folder (created; a later call reuses what it holds). ``None``: the
            protocol runs in a temporary folder, removed when it returns (the result holds every
            number; the cards' charts and pictures are gone).
        progress: tqdm bars of the attacks and measures.
        progress_fn: called with each measure as it is made or read back, ``{"measure", "policy",
            "eps", "result", "reused"}``; ``measure`` is ``"attack"`` (``result``: its
            ``result.json``), ``"clean"`` or ``"reference"`` (an evaluation summary, as ``evaluate.py``
            writes it), ``"vertex"``, ``"certificate"``, ``"transfer"`` or ``"card"``.
    """
    if out is None:
        with tempfile.TemporaryDirectory(prefix="robustness-") as tmp:
            result = _run(config, os.path.join(tmp, "protocol"), progress, progress_fn)
        result.out = None
        return result
    return _run(config, os.fspath(out), progress, progress_fn)


def _run(config: RobustnessConfig, out: str, progress: bool, progress_fn) -> ProtocolResult:
    study = Study(out, RUN_KIND)  # a file, or under one: said first
    cfg = config.resolved()
    robot, asset_root = _robot(cfg)
    for eps in cfg.eps:  # every attack checked (policy, memory, ...) before anything is written
        for name, policy in cfg.policies.items():
            attack = cfg.attack_config(policy, eps, robot=robot, asset_root=asset_root)
            study.add((name, eps), attack, os.path.join(name, f"{cfg.attack}-eps{eps:g}"))
    m = Measure(cfg, robot, study, progress, progress_fn)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the policies on one thread (the physics has the cores), as evaluate.py runs them
    try:
        settings = {"policies": dict(cfg.policies), "attack": cfg.attack, "eps": list(cfg.eps), "robot": robot}
        if asset_root is not None:  # where the robot's files were (recorded portably, as each attack records it)
            settings["asset_root"] = asset_root
        with study.open(settings):
            rows, cards = [], {}
            for eps in cfg.eps:
                attacks = {name: _attack(m, name, eps) for name in cfg.policies}
                for name, policy in cfg.policies.items():
                    row, cards[name, eps] = _measure(m, name, policy, eps, attacks)
                    rows.append(row)
            summary = _summary(cfg, robot, rows, cards.values())
            summary["rows"], summary["kept_rows"] = _merge_earlier_rows(out, summary, cfg.policies)
            write_json(os.path.join(out, "protocol.json"), summary)
            atomic_write(os.path.join(out, "table.md"), markdown_table(summary))
            plot(os.path.join(out, "protocol.png"), summary)
    finally:
        torch.set_num_threads(threads)
    return ProtocolResult(summary, cards, out)


def _robot(cfg: RobustnessConfig) -> tuple[str, str | None]:
    """The robot of every policy (one for all), registered; and its asset folder as provided."""
    given = cfg.robot
    if cfg.asset_root is not None and given is None:
        raise ValueError("asset-root: name the robot it holds with --robot")
    if cfg.missing_meshes != "error" and given is None:
        raise ValueError("missing-meshes: name the robot it applies to with --robot")
    asset_root = prepare_robot(
        given, register=cfg.register, asset_root=cfg.asset_root, missing_meshes=cfg.missing_meshes
    )
    if given is not None:  # the robot named first (every one, the closest name), before a policy is blamed
        get_task(given)
    robots = {name: load_policy(p, robot=given).robot or given for name, p in cfg.policies.items()}
    if None in robots.values():
        raise ValueError(f"robot: a policy does not say which robot it is for ({robots}): pass --robot")
    if len(set(robots.values())) != 1:
        raise ValueError(f"policy: all policies must be for one robot, got {robots}")
    return next(iter(robots.values())), asset_root


def _attack(m: Measure, name: str, eps: float) -> dict:
    """The fresh attack on policy ``name`` at ``eps`` (its ``result.json``), run or reused."""
    reused = m.study.finished((name, eps))
    result = m.study.run((name, eps), progress=m.progress)
    if m.emit is not None:
        m.emit({"measure": "attack", "policy": name, "eps": eps, "result": result, "reused": reused})
    return result


def _measure(m: Measure, name: str, policy: str, eps: float, attacks: dict) -> tuple[dict, dict]:
    """Every measure of one policy at one eps: its row of the table and its card."""
    cfg, reference = m.config, m.config.reference
    tag = f"{cfg.attack}-eps{eps:g}"
    clean = evaluation(m, "clean", name, policy, eps, "clean.json", cfg.clean_episodes)
    ref_body = m.study.folder_of((reference, eps))
    on_ref = evaluation(m, "reference", name, policy, eps, f"reference-body-{tag}.json", cfg.body_episodes, ref_body)
    vertex = worst_vertex(m, name, policy, eps)
    a = attacks[name]
    # the strongest body measured against this policy, the lowest of every body it was evaluated
    # on: its own attack's, the reference's (a small search can miss a body that another found;
    # for the reference itself, its own body again on the body episodes) or the worst vertex; ties
    # go to the attack
    bodies = {"own": a["attacked_reward"]["mean"], "reference": on_ref["return_mean"]}
    deltas = {"own": a["delta_best"], "reference": attacks[reference]["delta_best"]}
    if vertex is not None:
        bodies["vertex"] = vertex["return_mean"]
        deltas["vertex"] = vertex["delta"]
    worst = min(bodies, key=bodies.get)
    cert = certificate(m, name, policy, eps, clean["return_mean"])
    moved = transfer(m, name, policy, eps, deltas[worst])
    row = _row(name, policy, eps, clean, a, on_ref, vertex, cert, moved, (worst, bodies[worst], deltas[worst]))
    measured = {"clean": clean, "attack": a, "reference": on_ref, "vertex": vertex, "certificate": cert}
    card = _card(m, name, policy, eps, {**measured, "transfer": moved}, row)
    if m.emit is not None:
        m.emit({"measure": "card", "policy": name, "eps": eps, "result": card, "reused": False})
    return row, card


def _row(name, policy, eps, clean, a, on_ref, vertex, cert, moved, worst) -> dict:
    """The row of policy ``name`` at ``eps`` in protocol.json and the table; ``worst``: the
    strongest body's ``(source, return, delta)``."""
    worst_body, worst_return, worst_delta = worst
    return {
        "policy": name,
        "file": policy,
        "eps": eps,
        "clean": clean["return_mean"],
        "clean_ci95": clean["return_ci95"],
        "clean_falls": clean["fall_rate"],
        "random": a["random_reward"]["mean"],
        "random_falls": a["random_reward"]["fall_rate"],
        "attacked": a["attacked_reward"]["mean"],
        "attacked_ci95": a["attacked_reward"]["ci95"],
        "attacked_falls": a["attacked_reward"]["fall_rate"],
        "attacked_share_of_clean": a["attacked_reward"]["mean"] / clean["return_mean"],
        "reference": on_ref["return_mean"],
        "reference_falls": on_ref["fall_rate"],
        "vertex": None if vertex is None else vertex["return_mean"],
        "vertex_ci95": None if vertex is None else vertex["return_ci95"],
        "vertex_falls": None if vertex is None else vertex["fall_rate"],
        "vertex_signs": None if vertex is None else vertex["signs"],
        "worst": worst_return,
        "worst_body": worst_body,
        "worst_delta": [float(x) for x in worst_delta],
        "worst_share_of_clean": worst_return / clean["return_mean"],
        "certificate_keep_lower": None if cert is None else cert["keep_share_lower"],
        "certificate_failures": None if cert is None else cert["failures"],
        "certificate_median": None if cert is None else cert["quantiles"]["q50"],
        "transfer_share_of_clean": None if moved is None else moved["share_of_clean"],
    }


def _card(m: Measure, name: str, policy: str, eps: float, measured: dict, row: dict) -> dict:
    """Write the policy's robustness card (:mod:`torchrl_abs.card`) for this eps from what was
    ``measured`` (by measure): every body it was evaluated on, and the lowest of them as its
    strongest body (``row["worst_body"]``)."""
    cfg = m.config
    clean, a, on_ref, vertex = (measured[k] for k in ("clean", "attack", "reference", "vertex"))
    cert, moved = measured["certificate"], measured["transfer"]
    space = perturbation_space(m.robot, cfg.attack, eps)
    folder = m.study.path(name)
    delta = np.asarray(row["worst_delta"])
    n = clean["episodes"]
    _, lo, hi = proportion_interval(round(clean["fall_rate"] * n), n)
    own = name == cfg.reference  # the reference's body is this policy's own attack's body
    falls = {"own": a["attacked_reward"]["fall_rate"], "reference": on_ref["fall_rate"]}
    if vertex is not None:
        falls["vertex"] = vertex["fall_rate"]
    source = {
        "own": "the fresh attack's body",
        "reference": "the fresh attack's body, on other episodes" if own else "the reference's body",
        "vertex": "the worst vertex",
    }
    picture, why = _picture(cfg, space, delta, os.path.join(folder, f"card-{cfg.attack}-eps{eps:g}-body.png"))
    card = {
        "policy": name,
        "file": policy,
        "sha256": a.get("policy_sha256"),
        "robot": m.robot,
        "robot_stand_ins": a.get("robot_stand_ins") or [],
        "attack": cfg.attack,
        "eps": eps,
        "clean": {
            "return_mean": clean["return_mean"],
            "return_ci95": clean["return_ci95"],
            "fall_rate": clean["fall_rate"],
            "fall_ci95": [lo, hi],
            "episodes": n,
        },
        "search": {
            "return_mean": a["attacked_reward"]["mean"],
            "return_ci95": a["attacked_reward"]["ci95"],
            "fall_rate": a["attacked_reward"]["fall_rate"],
            "strategy": a["budget"].get("strategy", "paper"),
            "episodes": a["budget"]["episodes"],
            "delta": a["delta_best"],
        },
        "reference": {
            "return_mean": on_ref["return_mean"],
            "fall_rate": on_ref["fall_rate"],
            "episodes": on_ref["episodes"],
            "policy": cfg.reference,
            "own": own,
        },
        "vertex": None if vertex is None else {k: vertex[k] for k in _VERTEX_FIELDS},
        "strongest": {
            "source": source[row["worst_body"]],
            "return_mean": row["worst"],
            "share_of_clean": row["worst_share_of_clean"],
            "fall_rate": falls[row["worst_body"]],
            "delta": row["worst_delta"],
            "delta_percent": {
                r["part"]: round(r["delta_percent"], 3) for r in space.table(delta) if r["delta_percent"] is not None
            },
            "table": write_table(None, space.table(delta), title="strongest body"),
        },
        "certificate": None if cert is None else {k: v for k, v in cert.items() if k != "key"},
        "transfer": None if moved is None else {k: v for k, v in moved.items() if k != "key"},
        "picture": picture,
        "picture_note": why,
    }
    return write_card(folder, card)


#: what the card shows of the vertex check
_VERTEX_FIELDS = ("return_mean", "return_ci95", "fall_rate", "vertices", "signs")


def _picture(cfg: RobustnessConfig, space, delta, path: str) -> tuple[str | None, str | None]:
    """The card's picture of the strongest body beside the nominal one, or why there is none."""
    if not isinstance(space, BodyShapeSpace):  # the picture colours parts by their change of shape
        return None, f"pictures show body shapes: attack {cfg.attack!r} changes more than a shape"
    if not cfg.pictures:
        return None, "turned off (--no-pictures)"
    return body_picture(space, delta, path)


def _summary(cfg: RobustnessConfig, robot: str, rows: list[dict], cards) -> dict:
    """protocol.json of this call's rows (before the earlier rows are merged in)."""
    return {
        "robot": robot,
        "attack": cfg.attack,
        "reference": cfg.reference,
        "budget": {k: getattr(cfg, k) for k in ("pop_size", "generations", "episodes", "repeats")},
        "clean_episodes": cfg.clean_episodes,
        "body_episodes": cfg.body_episodes,
        "vertex_episodes": cfg.vertex_episodes,
        "vertex_top": cfg.vertex_top,
        "strategy": cfg.strategy,
        "certify_bodies": cfg.certify_bodies,
        "certify_episodes": cfg.certify_episodes,
        "certify_threshold": cfg.certify_threshold,
        "transfer_episodes": cfg.transfer_episodes,
        "rows": rows,
        "cards": [f"{c['policy']}/{c['page']}" for c in cards],
    }


def _merge_earlier_rows(out: str, summary: dict, policies: dict) -> tuple[list, list]:
    """This run's rows, and those of the folder's earlier ``protocol.json`` for the (policy, eps)
    pairs not requested now, when it ran with the same settings (:data:`MERGE_MATCH`) and the
    policy name still means the same file: a policy added at one eps does not drop the other
    eps from the table. Rows are ordered by eps, then policy (this run's order first)."""
    path = os.path.join(out, "protocol.json")
    rows = list(summary["rows"])
    kept = []
    if os.path.isfile(path):
        with open(path) as f:
            earlier = json.load(f)
        if all(earlier.get(k) == portable(summary[k]) for k in MERGE_MATCH):  # recorded portably (io.portable)
            done = {(r["policy"], r["eps"]) for r in rows}
            for r in earlier["rows"]:
                if (r["policy"], r["eps"]) not in done and portable(policies.get(r["policy"], r["file"])) == r["file"]:
                    rows.append(r)
                    kept.append([r["policy"], r["eps"]])
    order = list(policies) + [r["policy"] for r in rows if r["policy"] not in policies]
    rows.sort(key=lambda r: (r["eps"], order.index(r["policy"])))
    return rows, kept
