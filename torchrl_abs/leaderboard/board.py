"""The leaderboard as a library call: :func:`run_leaderboard` measures each entry of a manifest (its
robustness card and its diagnosis) and ranks them on one page.

    >>> from torchrl_abs.leaderboard import run_leaderboard
    >>> board = run_leaderboard("examples/leaderboard/manifest.yaml", "runs/board")  # doctest: +SKIP
    >>> [(e["name"], e["strongest"]["share_of_clean"]) for e in board.rows]          # doctest: +SKIP

The board's folder is a :class:`~torchrl_abs.study.Study` of kind ``"leaderboard"`` (its rules:
every check first, the lock, ``config.json`` of the last call that finished). Each entry works in
``<out>/entries/<slug>/``: ``protocol/`` is its robustness protocol
(:func:`~torchrl_abs.robustness.run_protocol`, the entry its one policy), ``diagnosis/`` its
diagnosis (:func:`~torchrl_abs.diagnosis.run_diagnosis`), and ``entry.json`` what the board reads
of both, a file of the study's keyed cache: reused, with nothing run, when it was measured with
the same entry, budget and files (the policy's and the robot's digests). A killed board resumes:
the finished entries are reused, the protocol and the diagnosis of the one that was running
resume their attacks. Each protocol's attack is also a member of the board's study, so that a
finished attack of other settings (a budget changed in the manifest) is refused, naming the
difference, before any entry runs.

Writes ``leaderboard.md``, ``leaderboard.html``, ``leaderboard.json`` and ``share.png``
(:mod:`.page`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shlex
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from torchrl_abs.attack import AttackConfig
from torchrl_abs.choices import LATENCY
from torchrl_abs.diagnosis import run_diagnosis
from torchrl_abs.io import atomic_write, portable, write_json
from torchrl_abs.leaderboard.manifest import (
    BoardEntry,
    BoardSettings,
    Manifest,
    load_manifest,
    manifest_of,
)
from torchrl_abs.leaderboard.page import felling, html_page, markdown_page, plot_share
from torchrl_abs.morphology.physics import MAX_LATENCY
from torchrl_abs.policies import load_policy
from torchrl_abs.robots import get_task, prepare_robot
from torchrl_abs.robots.contract import SHIPPED_CONTRACTS, load_contract, shipped_contract
from torchrl_abs.robustness import RobustnessConfig, run_protocol
from torchrl_abs.study import Study

__all__ = ["LEADERBOARD_KIND", "EntryPlan", "LeaderboardResult", "plan_leaderboard", "run_leaderboard"]

#: the kind recorded in the board's folder
LEADERBOARD_KIND = "leaderboard"
#: the folder of the entries under the board's
ENTRIES = "entries"


@dataclass(frozen=True)
class EntryPlan:
    """What the board will measure of one entry, every setting checked.

    Attributes:
        entry: the entry, its paths resolved.
        robot: the robot (a contract entry's: the contract's name).
        policy: the policy spec (a contract entry's: the contract's policy).
        asset_root: what ``--asset-root`` is for it (a clone, a shipped contract's folder, the
            contract file), or ``None``.
        config: the robustness protocol (resolved): the entry's slug its one policy.
        diagnosis: the keyword arguments of its :func:`~torchrl_abs.diagnosis.run_diagnosis`
            (``base`` the attack settings), or ``None``; ``note`` says why there is none.
        key: what ``entry.json`` is cached by.
    """

    entry: BoardEntry
    robot: str
    policy: str
    asset_root: str | None
    config: RobustnessConfig
    diagnosis: dict | None
    note: str | None
    key: dict

    @property
    def folder(self) -> str:
        """The entry's folder, relative to the board's."""
        return os.path.join(ENTRIES, self.entry.slug)

    def commands(self, out: str) -> dict[str, str]:
        """The entry's measures as the commands that make them alone: ``robustness`` and ``diagnose``
        (in the same folders as the board's, so a rerun of either reuses them)."""
        cfg, e = self.config, self.entry
        robot = ["--robot", self.robot] + (["--asset-root", _shown(self.asset_root)] if self.asset_root else [])
        if e.register:
            robot += ["--register", *e.register]
        if e.missing_meshes != "error":
            robot += ["--missing-meshes", e.missing_meshes]
        folder = os.path.join(out, self.folder)
        card = ["torchrl-abs", "robustness", "--policy", f"{e.slug}={_shown(self.policy)}", *robot]
        card += ["--attack", cfg.attack, "--eps", f"{cfg.eps[0]:g}", *_budget_flags(cfg)]
        card += ["--out", _shown(os.path.join(folder, "protocol"))]
        commands = {"robustness": shlex.join(card)}
        if self.diagnosis is not None:
            d, base = self.diagnosis, self.diagnosis["base"]
            diagnose = ["torchrl-abs", "diagnose", *robot, "--policy", _shown(self.policy)]
            diagnose += ["--families", *d["families"]]
            diagnose += ["--eps", *(f"{x:g}" for x in d["eps_values"]), "--latencies", *map(str, d["latencies"])]
            diagnose += [] if d["combined_eps"] is None else ["--combined-eps", f"{d['combined_eps']:g}"]
            diagnose += ["--fall-threshold", f"{d['fall_threshold']:g}"]
            for name in ("pop_size", "generations", "episodes", "repeats", "max_episode_steps", "seed", "strategy"):
                diagnose += ["--" + name.replace("_", "-"), str(getattr(base, name))]
            diagnose += ["--out", _shown(os.path.join(folder, "diagnosis"))]
            text = shlex.join(diagnose)
            if d["combined_eps"] is None and len(d["families"]) > 1:
                text += "  # the board leaves out its every-family attack (combined_eps: null)"
            commands["diagnose"] = text
        return commands


@dataclass
class LeaderboardResult:
    """What :func:`run_leaderboard` measured: ``summary`` is ``leaderboard.json`` (the settings and
    every entry's numbers, in rank order: ``entries``), ``out`` the board's folder."""

    summary: dict
    out: str

    @property
    def rows(self) -> list[dict]:
        """The entries, most robust first."""
        return self.summary["entries"]

    def page(self) -> str:
        """``leaderboard.md``."""
        return markdown_page(self.summary)


def plan_leaderboard(
    board, out: str | os.PathLike, *, budget=None, asset_roots: Mapping[str, str] | None = None
) -> list[EntryPlan]:
    """Every entry of ``board`` checked as :func:`run_leaderboard` checks it (the manifest, each
    robot, contract, policy and attack; ValueError naming the entry and the setting), nothing
    run and nothing written: what the board would measure."""
    return _prepare(board, out, budget, asset_roots)[2]


def run_leaderboard(
    board,
    out: str | os.PathLike,
    *,
    budget: BoardSettings | Mapping | None = None,
    asset_roots: Mapping[str, str] | None = None,
    progress: bool = False,
    progress_fn: Callable[[dict], None] | None = None,
    page_only: bool = False,
) -> LeaderboardResult:
    """Measure every entry of ``board`` and rank them; returns ``leaderboard.json``'s summary.

    Args:
        board: a manifest file (:func:`~torchrl_abs.leaderboard.load_manifest`), a
            :class:`~torchrl_abs.leaderboard.Manifest`, or :class:`~torchrl_abs.leaderboard.BoardEntry`
            objects.
        out: the board's folder (created; a later call reuses what it holds).
        budget: the board's settings (:class:`~torchrl_abs.leaderboard.BoardSettings` or a manifest's
            ``budget`` mapping); default: the manifest's own (entries: the defaults).
        asset_roots: a manifest file's roots, name -> folder (``--asset-root NAME=DIR``).
        progress: tqdm bars of the protocols and diagnoses.
        progress_fn: called as each entry's measures are made or read back: ``{"entry", "stage",
            "reused", ...}``; ``stage`` is ``"protocol"`` (each of its measures, with the
            protocol's own event: ``measure``, ``result``, ...), ``"diagnosis"`` (``result``: what
            ``diagnosis.json`` holds) or ``"entry"`` (``result``: ``entry.json``; ``reused``: nothing
            of the entry ran).
        page_only: measure nothing: the page of the entries measured so far (their ``entry.json``
            made with the same settings), the others named on it as not measured yet (a long board
            looked at while it is unfinished; the same call without it measures them).

    Everything is checked before anything is written (:func:`plan_leaderboard`).
    """
    study, manifest, plans = _prepare(board, out, budget, asset_roots)
    emit = progress_fn or (lambda event: None)
    pending = []
    if page_only:
        pending = [p.entry.name for p in plans if _finished(study, p) is None]
        plans = [p for p in plans if p.entry.name not in pending]
        if not plans:
            raise ValueError("page-only: no entry of the board is measured yet: run it without --page-only first")
    settings = {
        "manifest": manifest.path,
        "asset_roots": manifest.roots,
        "budget": dataclasses.asdict(manifest.settings),
        "entries": [p.entry.name for p in plans],
        **({"not_measured": pending} if page_only else {}),
    }
    with study.open(settings):
        measured = [_entry(study, plan, progress, emit) for plan in plans]
        summary = _summary(manifest, plans, measured, study.root)
        summary["not_measured"] = pending
        # as leaderboard.json holds it (paths portable, io.portable): a rerun's page is the same, byte for byte
        summary = json.loads(json.dumps(portable(summary)))
        write_json(study.path("leaderboard.json"), summary)
        plot_share(study.path("share.png"), summary)
        atomic_write(study.path("leaderboard.md"), markdown_page(summary))
        atomic_write(study.path("leaderboard.html"), html_page(summary, study.root))
    return LeaderboardResult(summary, study.root)


# ---------------------------------------------------------------------------------------------- checks
def _prepare(board, out, budget, asset_roots) -> tuple[Study, Manifest, list[EntryPlan]]:
    """The board's study (its folder checked first), its manifest and a checked plan per entry."""
    study = Study(out, LEADERBOARD_KIND)  # a file, or under one: said first
    manifest = _manifest(board, budget, asset_roots)
    s = manifest.settings
    if LATENCY in s.families and max(s.latencies, default=1) > MAX_LATENCY:
        raise ValueError(
            f"budget: latencies must be delays in [1, {MAX_LATENCY}] control steps, got {list(s.latencies)}"
        )
    plans = []
    for i, entry in enumerate(manifest.entries):
        try:
            plans.append(_plan(study, s, entry))
        except ValueError as e:
            raise ValueError(f"entries[{i}] ({entry.name}): {e}") from None
    return study, manifest, plans


def _manifest(board, budget, asset_roots) -> Manifest:
    """The checked manifest of what :func:`run_leaderboard` was given, with ``budget`` as its settings."""
    if isinstance(budget, Mapping):
        budget = BoardSettings.from_dict(budget)
    elif budget is not None and not isinstance(budget, BoardSettings):
        raise ValueError(f"budget must be BoardSettings or a manifest's budget mapping, got {type(budget).__name__}")
    if isinstance(board, str | os.PathLike):
        manifest = load_manifest(board, asset_roots)
    elif isinstance(board, Manifest):
        manifest = board
    elif isinstance(board, Iterable):
        manifest = manifest_of(board)
    else:
        raise ValueError(f"board must be a manifest file, a Manifest or BoardEntry objects, got {type(board).__name__}")
    if asset_roots and not isinstance(board, str | os.PathLike):
        raise ValueError("asset_roots are a manifest file's: a Manifest or entries hold their folders already")
    return manifest if budget is None else dataclasses.replace(manifest, settings=budget.checked())


def _contract(entry: BoardEntry) -> tuple[str, str, str]:
    """A contract entry's robot, policy and ``--asset-root`` (its files' folder, or the contract file)."""
    missing = None if entry.missing_meshes == "error" else entry.missing_meshes
    if entry.contract in SHIPPED_CONTRACTS:
        contract = load_contract(shipped_contract(entry.contract), root=entry.asset_root, missing_meshes=missing)
        return contract.name, contract.policy, entry.asset_root
    contract = load_contract(entry.contract, missing_meshes=missing)
    return contract.name, contract.policy, entry.contract


def _plan(study: Study, s: BoardSettings, entry: BoardEntry) -> EntryPlan:
    """One entry checked (robot, contract, policy, the protocol's attack as a member of the board's
    study: :func:`~torchrl_abs.attack.preflight`) and what it will run."""
    if entry.contract is not None:
        robot, policy, asset_root = _contract(entry)
    else:
        robot, policy, asset_root = entry.robot, entry.policy, entry.asset_root
    robot_settings = dict(register=entry.register, asset_root=asset_root, missing_meshes=entry.missing_meshes)
    cfg = s.robustness({entry.slug: policy}, robot=robot, attack=entry.attack, **robot_settings).resolved()
    registered = prepare_robot(robot, **robot_settings)  # as the protocol makes it available
    get_task(robot)  # the robot named first (every one, the closest name), before a policy is blamed
    attack = cfg.attack_config(policy, s.eps, robot=robot, asset_root=registered)
    member = os.path.join(ENTRIES, entry.slug, "protocol", entry.slug, f"{cfg.attack}-eps{s.eps:g}")
    checked = study.add(entry.slug, attack, member)
    diagnose = s.diagnose if entry.diagnose is None else entry.diagnose
    note = None if diagnose else "turned off"
    if diagnose:
        spec = getattr(load_policy(policy, robot=robot), "policy_spec", None)
        body = getattr(spec, "body_observation", None)
        if body is not None and any(f != body[0] for f in s.families):
            diagnose, note = False, f"the policy observes its body's {body[0]} deltas: no other attack applies"
    diagnosis = None
    if diagnose:  # the diagnose command's attack settings: AttackConfig's eps (latency's members are named by it)
        base = cfg.attack_config(policy, AttackConfig().eps, robot=robot, asset_root=asset_root)
        base = base.replace(**s.diagnosis_budget())  # its own, smaller budget where the manifest gives one
        diagnosis = {
            "base": base,
            "families": list(s.families),
            "eps_values": list(s.diagnosis_eps),
            "latencies": list(s.latencies),
            "combined_eps": s.combined_eps,
            "fall_threshold": s.fall_threshold,
        }
    key = {
        "entry": entry.recorded(),
        "budget": s.recorded(diagnose=diagnose),
        "policy_sha256": checked.policy_sha256,
        "robot_sha256": checked.robot_sha256,
    }
    return EntryPlan(entry, robot, policy, asset_root, cfg, diagnosis, note, key)


# ---------------------------------------------------------------------------------------------- measures
def _entry(study: Study, plan: EntryPlan, progress: bool, emit) -> dict:
    """``entry.json`` of one entry: reused when it was measured with the same key, else measured."""
    name = plan.entry.name

    def measure() -> dict:
        out = study.path(plan.folder, "protocol")

        def events(event: dict) -> None:
            emit({"entry": name, "stage": "protocol", **event})

        protocol = run_protocol(plan.config, out, progress=progress, progress_fn=events)
        data = _card_numbers(plan, protocol)
        data["diagnosis"] = None
        if plan.diagnosis is not None:
            report = run_diagnosis(out=study.path(plan.folder, "diagnosis"), progress=progress, **plan.diagnosis)
            emit({"entry": name, "stage": "diagnosis", "reused": False, "result": report})
            data["diagnosis"] = _diagnosis_numbers(report, os.path.join(plan.folder, "diagnosis"))
        return data

    data, reused = study.cached(os.path.join(plan.folder, "entry.json"), plan.key, measure)
    emit({"entry": name, "stage": "entry", "reused": reused, "result": data})
    return data


def _finished(study: Study, plan: EntryPlan) -> dict | None:
    """The entry's ``entry.json`` when it was measured with the plan's settings, else ``None`` (read only)."""
    path = study.path(plan.folder, "entry.json")
    if not os.path.isfile(path):
        return None
    with open(path) as f:
        data = json.load(f)
    return data if data.get("key") == portable(plan.key) else None


def _card_numbers(plan: EntryPlan, protocol) -> dict:
    """What the board reads of the entry's robustness card and its protocol row."""
    cfg, slug = plan.config, plan.entry.slug
    eps = cfg.eps[0]
    card = protocol.cards[slug, eps]
    row = next(r for r in protocol.rows if r["policy"] == slug and r["eps"] == eps)
    folder = os.path.join(plan.folder, "protocol", slug)
    cert = card["certificate"]
    return {
        "robot": card["robot"],
        "policy": card["file"],
        "sha256": card["sha256"],
        "robot_stand_ins": card["robot_stand_ins"],
        "attack": card["attack"],
        "eps": card["eps"],
        "clean": card["clean"],
        "random": {"return_mean": row["random"], "fall_rate": row["random_falls"]},
        "strongest": {k: card["strongest"][k] for k in ("source", "return_mean", "share_of_clean", "fall_rate")}
        | {"body": row["worst_body"], "delta_percent": card["strongest"]["delta_percent"]},
        "certificate": None
        if cert is None
        else {k: cert[k] for k in ("bodies", "episodes", "threshold", "keep_share_lower", "failures", "statement")},
        "card": os.path.join(folder, card["page"]),
        "picture": None if card["picture"] is None else os.path.join(folder, card["picture"]),
        "picture_note": card["picture_note"],
        "protocol": os.path.join(plan.folder, "protocol", "protocol.json"),
    }


def _diagnosis_numbers(report: dict, folder: str) -> dict:
    """What the board reads of the entry's ``diagnosis.json``."""
    fields = ("family", "unit", "felled_at", "at_most", "largest_tried", "fall_rate", "return_mean", "share_of_clean")
    combined = report["combined"]
    return {
        "file": os.path.join(folder, "diagnosis.json"),
        "fall_threshold": report["fall_threshold"],
        "clean": report["clean"],
        "rows": [{k: r[k] for k in fields} for r in report["rows"]],
        "combined": None
        if combined is None
        else {k: combined[k] for k in ("attack", "eps", "return_mean", "fall_rate", "share_of_clean")},
    }


def _rank_key(item) -> tuple:
    share = item[1]["strongest"]["share_of_clean"]
    return (-share if share == share else float("inf"), item[0].entry.name)  # NaN (a clean return of 0) last


def _summary(manifest: Manifest, plans: list[EntryPlan], measured: list[dict], root: str) -> dict:
    """``leaderboard.json``: the settings, and every entry's numbers in rank order."""
    ranked = sorted(zip(plans, measured, strict=True), key=_rank_key)
    entries = []
    for rank, (plan, data) in enumerate(ranked, 1):
        e = plan.entry
        numbers = {k: v for k, v in data.items() if k != "key"}
        entries.append(
            {
                "rank": rank,
                "name": e.name,
                "slug": e.slug,
                "trained": e.trained,
                "source": e.source,
                "license": e.license,
                "as_written": e.recorded(),
                **numbers,
                "diagnosis_note": plan.note,
                "felling": felling(numbers["diagnosis"]),
                "commands": plan.commands(root),
            }
        )
    first = plans[0].config
    return {
        "title": manifest.title,
        "manifest": manifest.path,
        "order": "the strongest body's share of the clean return, descending: most robust first",
        "attack": manifest.settings.attack,
        "eps": manifest.settings.eps,
        "budget": dataclasses.asdict(manifest.settings),
        "budget_resolved": {k: getattr(first, k) for k in _RESOLVED},
        "command": _board_command(manifest, root),
        "skipped": [list(s) for s in manifest.skipped],
        "entries": entries,
    }


#: the budget the page states (the protocol's resolved settings)
_RESOLVED = (
    "pop_size",
    "generations",
    "episodes",
    "repeats",
    "clean_episodes",
    "body_episodes",
    "vertex_episodes",
    "certify_bodies",
    "certify_episodes",
    "max_episode_steps",
)


def _shown(path: str) -> str:
    """A path (or a policy spec) as the page's commands write it: relative to the working folder
    where it lies under it, an absolute folder beside it (an asset root such as ../shared/...)
    relative to it, else as it is."""
    cwd = os.getcwd().rstrip(os.sep)
    if path == cwd:
        return "."
    if os.path.isabs(path) and os.path.isdir(path) and os.path.commonpath([path, cwd]) != os.sep:
        return os.path.relpath(path, cwd)
    return path.replace(cwd + os.sep, "")


def _budget_flags(cfg: RobustnessConfig) -> list[str]:
    """The robustness command's flags of the budget: ``--quick`` and every setting it does not set."""
    flags = ["--quick"] if cfg.quick else []
    preset = RobustnessConfig(quick=cfg.quick, policies={"p": "p"}).resolved()
    names = (*_RESOLVED, "vertex_top", "transfer_episodes", "certify_threshold", "strategy", "seed")
    for name in names:
        if getattr(cfg, name) != getattr(preset, name):
            flags += [
                "--" + name.replace("_", "-"),
                f"{getattr(cfg, name):g}" if isinstance(getattr(cfg, name), float) else str(getattr(cfg, name)),
            ]
    return flags + ([] if cfg.pictures else ["--no-pictures"])


def _board_command(manifest: Manifest, root: str) -> str:
    if manifest.path is None:
        return "# made in Python: run_leaderboard(entries, out) (torchrl_abs.leaderboard), no manifest"
    argv = ["torchrl-abs", "leaderboard", _shown(manifest.path), "--out", _shown(os.path.abspath(root))]
    for name, folder in sorted(manifest.roots.items()):
        argv += ["--asset-root", f"{name}={_shown(folder)}"]
    return shlex.join(argv + (["--skip-missing"] if manifest.skipped else []))
