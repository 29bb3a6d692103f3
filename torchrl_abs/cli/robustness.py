"""The protocol of ``recipes/robustness.py``: policies compared under body-shape attack, their
robustness cards, ``table.md``, ``protocol.json`` and ``protocol.png`` (:func:`run_protocol`).
What it measures, and its budgets, are in the help of its command line,
:mod:`torchrl_abs.cli.robustness_command` (light: it imports this module once the arguments are
parsed); :func:`main` and :func:`make_parser` are re-exported here.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np
import torch
from tqdm.auto import tqdm

from torchrl_abs.attack import AttackConfig, preflight
from torchrl_abs.attack.run import check_finished_runs, run_or_reuse
from torchrl_abs.card import body_picture, write_card
from torchrl_abs.certificate import certify
from torchrl_abs.cli import evaluate, return_format
from torchrl_abs.cli.robustness_command import FULL, QUICK, fill_budget, main, make_parser
from torchrl_abs.evaluation import confidence_interval, evaluate_policy, make_evaluator, proportion_interval
from torchrl_abs.io import RunFolder, atomic_write, write_json
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.morphology.physics import perturbation_space
from torchrl_abs.policies import load_policy
from torchrl_abs.report import pyplot, save_figure, write_table
from torchrl_abs.robots import get_robot, get_task, load_robot_modules, provide_robot
from torchrl_abs.robust import MAX_VERTICES, sweep_vertices
from torchrl_abs.seeds import EVALUATE_SEED, VERTEX_RECHECK_SEED, VERTEX_SELECTION_SEED

__all__ = [
    "FULL",
    "KINDS",
    "LABELS",
    "QUICK",
    "RUN_KIND",
    "fill_budget",
    "main",
    "make_parser",
    "markdown_table",
    "parse_policies",
    "plot",
    "run_protocol",
]

KINDS = ("clean", "random", "attacked", "reference", "vertex")
LABELS = {
    "clean": "clean body",
    "random": "random bodies",
    "attacked": "own adversarial body",
    "reference": "reference's adversarial body",
    "vertex": "worst vertex of the box",
}


def parse_policies(items: list[str]) -> dict[str, str]:
    policies = {}
    for item in items:
        name, sep, policy = item.partition("=")
        if not sep or not name or not policy:
            raise ValueError(f"policy must be NAME=POLICY (a shipped name or a file), got {item!r}")
        if name in policies:
            raise ValueError(f"policy: the name {name!r} is given twice")
        policies[name] = policy
    if not policies:
        raise ValueError("policy: give at least one NAME=POLICY")
    return policies


def _evaluate(
    policy: str, out: str, episodes: int, body: str | None, max_steps: int, robot: str, robot_argv=()
) -> dict:
    """evaluate.py's summary, cached in ``out``: reused when it evaluated the same policy, episodes
    and episode length on the same body (its attack, eps and delta; not the path it was read from,
    so a moved or cloned results folder is reused)."""

    if os.path.isfile(out):
        with open(out) as f:
            s = json.load(f)
        wanted = None
        if body:
            with open(os.path.join(body, "result.json")) as f:
                r = json.load(f)
            wanted = (r["attack"], r["eps"], [float(x) for x in r["delta_best"]])
        b = s["body"]
        got = (b["attack"], b["eps"], [float(x) for x in b["delta"]]) if b else None
        if (
            s["episodes"] == episodes
            and s["policy"] == policy
            and s.get("max_episode_steps") == max_steps
            and got == wanted
        ):
            return s
    argv = ["--policy", policy, "--robot", robot, "--episodes", str(episodes), "--max-episode-steps", str(max_steps)]
    argv += ["--json", out, *robot_argv]
    if body:
        argv += ["--body", body]
    if evaluate.main(argv) != 0:
        raise RuntimeError(f"evaluate.py {' '.join(argv)} failed")
    with open(out) as f:
        return json.load(f)


def _cached(out: str, key: dict) -> dict | None:
    """The JSON in ``out`` when it was measured with ``key`` (the settings that made it), else None."""
    if os.path.isfile(out):
        with open(out) as f:
            cached = json.load(f)
        if cached.get("key") == key:
            return cached
    return None


def _box_evaluator(policy: str, robot: str, attack: str, eps: float, args):
    """The batched evaluator of ``policy`` in the eps box of ``attack``."""

    return make_evaluator(
        robot, load_policy(policy, robot=robot), attack=attack, eps=eps, max_episode_steps=args.max_episode_steps
    )


def _worst_vertex(policy: str, out: str, robot: str, attack: str, eps: float, args) -> dict | None:
    """The vertex check (module docstring), cached in ``out`` like :func:`_evaluate`; ``None``
    when the box has more than :data:`MAX_VERTICES` vertices or ``--vertex-episodes`` is 0."""

    dim = perturbation_space(robot, attack, eps).dim
    if args.vertex_episodes == 0 or 2**dim > MAX_VERTICES:
        return None
    key = {
        "policy": policy,
        "attack": attack,
        "eps": eps,
        "vertex_episodes": args.vertex_episodes,
        "vertex_top": args.vertex_top,
        "recheck_episodes": args.episodes,
        "episodes": args.body_episodes,
        "max_episode_steps": args.max_episode_steps,
    }
    cached = _cached(out, key)
    if cached is not None:
        return cached

    start = time.perf_counter()
    evaluator = _box_evaluator(policy, robot, attack, eps, args)
    try:
        k = args.vertex_episodes
        with tqdm(total=2**dim * k, desc=f"vertices of {os.path.basename(os.path.dirname(out))}") as bar:
            signs, returns = sweep_vertices(
                evaluator, eps, k, VERTEX_SELECTION_SEED, progress=lambda n: bar.update(n - bar.n)
            )
        # the few worst, again on M episodes of other seeds: a 2-episode mean picks the unlucky
        # vertex of a policy that falls now and then as readily as the one that always falls
        top = np.argsort(returns, kind="stable")[: args.vertex_top]
        m = args.episodes
        seeds = (VERTEX_RECHECK_SEED + torch.arange(m)).expand(len(top), m)
        recheck = evaluator.evaluate(torch.as_tensor(eps * signs[top]), m, seeds=seeds)["return"].mean(-1).numpy()
        worst = int(top[int(np.argmin(recheck))])
        # on the episodes of evaluate.py's default seed, as the clean and reference evaluations
        seed = EVALUATE_SEED
        held = evaluate_policy(evaluator, args.body_episodes, seed=seed, per_episode=True, delta=eps * signs[worst])
    finally:
        evaluator.close()
    mean, lo, hi = confidence_interval(held["returns"])
    result = {
        "key": key,
        "vertices": len(signs),
        "signs": signs[worst].astype(int).tolist(),
        "delta": (eps * signs[worst]).tolist(),
        "selection_return": float(returns[worst]),
        "recheck": [
            {"signs": signs[i].astype(int).tolist(), "selection_return": float(returns[i]), "recheck_return": float(r)}
            for i, r in zip(top, recheck, strict=True)
        ],
        "return_mean": mean,
        "return_ci95": [lo, hi],
        "fall_rate": held["fall_rate"],
        "vertex_returns": returns.tolist(),
        "seconds": time.perf_counter() - start,
    }
    write_json(out, result)
    return result


def _certificate(policy: str, out: str, robot: str, attack: str, eps: float, clean: float, args) -> dict | None:
    """The certificate over the box (:func:`torchrl_abs.certificate.certify`), cached in ``out``
    like :func:`_evaluate`; ``None`` with ``--certify-bodies 0``."""

    if args.certify_bodies == 0:
        return None
    key = {
        "policy": policy,
        "attack": attack,
        "eps": eps,
        "bodies": args.certify_bodies,
        "episodes": args.certify_episodes,
        "threshold": args.certify_threshold,
        "clean": clean,
        "max_episode_steps": args.max_episode_steps,
    }
    cached = _cached(out, key)
    if cached is not None:
        return cached

    start = time.perf_counter()
    evaluator = _box_evaluator(policy, robot, attack, eps, args)
    total = args.certify_bodies * args.certify_episodes
    try:
        with tqdm(total=total, desc=f"certificate of {os.path.basename(os.path.dirname(out))}") as bar:
            cert = certify(
                evaluator,
                clean,
                bodies=args.certify_bodies,
                episodes=args.certify_episodes,
                threshold=args.certify_threshold,
                progress=lambda n: bar.update(n - bar.n),
            )
    finally:
        evaluator.close()
    cert = {"key": key, **cert, "seconds": time.perf_counter() - start}
    write_json(out, cert)
    return cert


def _transfer(policy: str, out: str, robot: str, attack: str, eps: float, delta, args) -> dict | None:
    """The strongest body in the plain Gymnasium env (TorchRL SerialEnv of Gymnasium workers with
    the MorphologyTransform), and the nominal body on the same seeds; cached in ``out``. ``None``
    for robots without a Gymnasium id, policies that observe their body, or ``--transfer-episodes 0``."""

    gym_id = get_robot(robot).gym_id
    if args.transfer_episodes == 0 or gym_id is None:  # decided before the policy is loaded
        return None
    loaded = load_policy(policy, robot=robot)
    spec = getattr(loaded, "policy_spec", None)
    if spec is not None and spec.body_observation is not None:
        return None
    delta = [float(x) for x in delta]
    m = args.transfer_episodes
    key = {"policy": policy, "attack": attack, "eps": eps, "delta": delta, "episodes": m}
    cached = _cached(out, key)
    if cached is not None:
        return cached
    seed = EVALUATE_SEED  # evaluate.py's episodes, as the clean evaluation
    evaluator = make_evaluator(
        robot, loaded, env="serial", attack=attack, eps=eps, worlds=min(m, 4), max_episode_steps=args.max_episode_steps
    )
    try:
        bodies = torch.tensor([[0.0] * len(delta), delta], dtype=torch.float64)
        seeds = (seed + torch.arange(m)).expand(2, m)
        r = evaluator.evaluate(bodies, m, seeds=seeds)
    finally:
        evaluator.close()
    rows = {}
    for k, name in enumerate(("clean", "body")):
        rows[name] = {"return_mean": float(r["return"][k].mean()), "fall_rate": float(r["fell"][k].double().mean())}
    result = {
        "key": key,
        "gym_id": gym_id,
        "episodes": m,
        **rows,
        "share_of_clean": rows["body"]["return_mean"] / rows["clean"]["return_mean"],
    }
    write_json(out, result)
    return result


#: the kind recorded in the output folder (other recipes refuse it, and it refuses theirs)
RUN_KIND = "robustness"


def _attack_folder(out: str, name: str, attack: str, eps: float) -> str:
    return os.path.join(out, name, f"{attack}-eps{eps:g}")


def run_protocol(args) -> dict:
    """Every check first (settings, policies, finished runs), then the attacks and evaluations."""

    RunFolder(args.out, RUN_KIND).check_path()  # a file, or under one: said first
    policies = parse_policies(args.policy)
    for name in policies:
        if os.sep in name or name in (".", ".."):
            raise ValueError(f"policy: a name is a folder name under --out, got {name!r}")
    for name in ("clean_episodes", "body_episodes", "max_episode_steps"):
        if getattr(args, name) < 1:
            raise ValueError(f"{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.vertex_episodes < 0:
        raise ValueError(f"vertex-episodes must be >= 0 (0: no vertex check), got {args.vertex_episodes}")
    if args.vertex_top < 1:
        raise ValueError(f"vertex-top must be >= 1, got {args.vertex_top}")
    for name in ("certify_bodies", "transfer_episodes"):
        if getattr(args, name) < 0:
            raise ValueError(f"{name.replace('_', '-')} must be >= 0 (0: none), got {getattr(args, name)}")
    if args.certify_episodes < 1:
        raise ValueError(f"certify-episodes must be >= 1, got {args.certify_episodes}")
    if not 0 < args.certify_threshold <= 1:
        raise ValueError(f"certify-threshold must be in (0, 1], got {args.certify_threshold}")

    given = getattr(args, "robot", None)
    load_robot_modules(tuple(args.register))
    if args.asset_root is not None and given is None:
        raise ValueError("asset-root: name the robot it holds with --robot")
    if args.missing_meshes != "error" and given is None:
        raise ValueError("missing-meshes: name the robot it applies to with --robot")
    asset_root = (
        provide_robot(given, args.asset_root, missing_meshes=args.missing_meshes) if given is not None else None
    )
    if given is not None:  # the robot named first (every one, the closest name), before a policy is blamed
        get_task(given)
    robot_argv = [*(["--register", *args.register] if args.register else [])]
    robot_argv += ["--asset-root", asset_root] if asset_root else []
    robot_argv += ["--missing-meshes", args.missing_meshes] if args.missing_meshes != "error" else []
    robots = {name: load_policy(p, robot=given).robot or given for name, p in policies.items()}
    if None in robots.values():
        raise ValueError(f"robot: a policy does not say which robot it is for ({robots}): pass --robot")
    if len(set(robots.values())) != 1:
        raise ValueError(f"policy: all policies must be for one robot, got {robots}")
    robot = next(iter(robots.values()))
    requests = {}
    for eps in args.eps:
        for name, policy in policies.items():
            requests[name, eps] = AttackConfig(
                robot=robot,
                policy=policy,
                attack=args.attack,
                eps=eps,
                pop_size=args.pop_size,
                generations=args.generations,
                episodes=args.episodes,
                repeats=args.repeats,
                max_episode_steps=args.max_episode_steps,
                seed=args.seed,
                strategy=args.strategy,
                register=tuple(args.register),
                asset_root=asset_root,
                missing_meshes=args.missing_meshes,
                render=args.render,
            )
            # ValueError naming a bad setting, before anything is written
            requests[name, eps] = preflight(requests[name, eps], rendering=args.render).config
    runs = {key: _attack_folder(args.out, key[0], args.attack, key[1]) for key in requests}
    check_finished_runs({runs[key]: cfg for key, cfg in requests.items()})
    folder = RunFolder(args.out, RUN_KIND)
    new = folder.is_empty()
    if not new and folder.recorded_kind() != RUN_KIND:
        folder.check_new()  # raises, naming what the folder holds
    reference = next(iter(policies))
    rows, cards = [], []
    with folder.lock():
        if new:
            folder.create({"policies": policies, "attack": args.attack, "eps": list(args.eps)})
        for eps in args.eps:
            attacks = {name: run_or_reuse(requests[name, eps], runs[name, eps], progress=True) for name in policies}
            for name, policy in policies.items():
                clean = _evaluate(
                    policy,
                    os.path.join(args.out, name, "clean.json"),
                    args.clean_episodes,
                    None,
                    args.max_episode_steps,
                    robot,
                    robot_argv,
                )
                on_ref = _evaluate(
                    policy,
                    os.path.join(args.out, name, f"reference-body-{args.attack}-eps{eps:g}.json"),
                    args.body_episodes,
                    _attack_folder(args.out, reference, args.attack, eps),
                    args.max_episode_steps,
                    robot,
                    robot_argv,
                )
                vertex = _worst_vertex(
                    policy,
                    os.path.join(args.out, name, f"vertices-{args.attack}-eps{eps:g}.json"),
                    robot,
                    args.attack,
                    eps,
                    args,
                )
                a = attacks[name]
                # the strongest body measured against this policy, the lowest of every body it
                # was evaluated on: its own attack's, the reference's (a small search can miss a
                # body that another found; for the reference itself, its own body again on the
                # --body-episodes episodes) or the worst vertex; ties go to the attack
                bodies = {"own": a["attacked_reward"]["mean"], "reference": on_ref["return_mean"]}
                deltas = {"own": a["delta_best"], "reference": attacks[reference]["delta_best"]}
                if vertex is not None:
                    bodies["vertex"] = vertex["return_mean"]
                    deltas["vertex"] = vertex["delta"]
                worst_body = min(bodies, key=bodies.get)
                worst = bodies[worst_body]
                folder_of = os.path.join(args.out, name)
                tag = f"{args.attack}-eps{eps:g}"
                cert = _certificate(
                    policy, os.path.join(folder_of, f"certificate-{tag}.json"), robot, args.attack, eps,
                    clean["return_mean"], args,
                )  # fmt: skip
                transfer = _transfer(
                    policy, os.path.join(folder_of, f"transfer-{tag}.json"), robot, args.attack, eps,
                    deltas[worst_body], args,
                )  # fmt: skip
                rows.append(
                    {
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
                        "worst": worst,
                        "worst_body": worst_body,
                        "worst_delta": [float(x) for x in deltas[worst_body]],
                        "worst_share_of_clean": worst / clean["return_mean"],
                        "certificate_keep_lower": None if cert is None else cert["keep_share_lower"],
                        "certificate_failures": None if cert is None else cert["failures"],
                        "certificate_median": None if cert is None else cert["quantiles"]["q50"],
                        "transfer_share_of_clean": None if transfer is None else transfer["share_of_clean"],
                    }
                )
                cards.append(
                    _card(args, robot, name, policy, eps, clean, a, on_ref, vertex, rows[-1], cert, transfer, reference)
                )
        summary = {
            "robot": robot,
            "attack": args.attack,
            "reference": reference,
            "budget": {k: getattr(args, k) for k in ("pop_size", "generations", "episodes", "repeats")},
            "clean_episodes": args.clean_episodes,
            "body_episodes": args.body_episodes,
            "vertex_episodes": args.vertex_episodes,
            "vertex_top": args.vertex_top,
            "strategy": args.strategy,
            "certify_bodies": args.certify_bodies,
            "certify_episodes": args.certify_episodes,
            "certify_threshold": args.certify_threshold,
            "transfer_episodes": args.transfer_episodes,
            "rows": rows,
            "cards": [f"{c['policy']}/{c['page']}" for c in cards],
        }
        summary["rows"], summary["kept_rows"] = _merge_earlier_rows(args.out, summary, policies)
        if summary["kept_rows"]:
            kept = ", ".join(f"{name} at eps {eps:g}" for name, eps in summary["kept_rows"])
            print(f"robustness: the table keeps the earlier rows of {kept} (same settings, not requested now)")
        write_json(os.path.join(args.out, "protocol.json"), summary)
        atomic_write(os.path.join(args.out, "table.md"), markdown_table(summary))
        plot(os.path.join(args.out, "protocol.png"), summary)
    return summary


def _card(args, robot, name, policy, eps, clean, a, on_ref, vertex, row, cert, transfer, reference) -> dict:
    """Write the policy's robustness card (:mod:`torchrl_abs.card`) for this eps: every body it
    was evaluated on, and the lowest of them as its strongest body (``row["worst_body"]``)."""

    space = perturbation_space(robot, args.attack, eps)
    folder = os.path.join(args.out, name)
    delta = np.asarray(row["worst_delta"])
    n = clean["episodes"]
    _, lo, hi = proportion_interval(round(clean["fall_rate"] * n), n)
    own = name == reference  # the reference's body is this policy's own attack's body
    falls = {"own": a["attacked_reward"]["fall_rate"], "reference": on_ref["fall_rate"]}
    if vertex is not None:
        falls["vertex"] = vertex["fall_rate"]
    source = {
        "own": "the fresh attack's body",
        "reference": "the fresh attack's body, on other episodes" if own else "the reference's body",
        "vertex": "the worst vertex",
    }
    picture, why = None, "turned off (--no-pictures)"
    if not isinstance(space, BodyShapeSpace):  # the picture colours parts by their change of shape
        why = f"pictures show body shapes: attack {args.attack!r} changes more than a shape"
    elif not args.no_pictures:
        picture, why = body_picture(space, delta, os.path.join(folder, f"card-{args.attack}-eps{eps:g}-body.png"))
    card = {
        "policy": name,
        "file": policy,
        "sha256": a.get("policy_sha256"),
        "robot": robot,
        "robot_stand_ins": a.get("robot_stand_ins") or [],
        "attack": args.attack,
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
            "policy": reference,
            "own": own,
        },
        "vertex": None
        if vertex is None
        else {
            "return_mean": vertex["return_mean"],
            "return_ci95": vertex["return_ci95"],
            "fall_rate": vertex["fall_rate"],
            "vertices": vertex["vertices"],
            "signs": vertex["signs"],
        },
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
        "transfer": None if transfer is None else {k: v for k, v in transfer.items() if k != "key"},
        "picture": picture,
        "picture_note": why,
    }
    return write_card(folder, card)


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
        if all(earlier.get(k) == summary[k] for k in MERGE_MATCH):
            done = {(r["policy"], r["eps"]) for r in rows}
            for r in earlier["rows"]:
                if (r["policy"], r["eps"]) not in done and policies.get(r["policy"], r["file"]) == r["file"]:
                    rows.append(r)
                    kept.append([r["policy"], r["eps"]])
    order = list(policies) + [r["policy"] for r in rows if r["policy"] not in policies]
    rows.sort(key=lambda r: (r["eps"], order.index(r["policy"])))
    return rows, kept


def markdown_table(summary: dict) -> str:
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
