"""Adversarial body-shape search (Azakami et al., SMC 2022, Algorithm 1) against a fixed policy.

    python recipes/de_attack.py                                   # quick attack on the shipped Walker2d policy
    python recipes/de_attack.py --robot walker2d --attack length --eps 0.05 --preset paper --out runs/w-len
    python recipes/de_attack.py --resume runs/w-len              # continue a killed run
    python recipes/de_attack.py --optimizer cmaes --out runs/w-cma   # baselines: random | cmaes

Searches delta with b_adv = (1 + delta) * b, ||delta||_inf <= eps, minimising the mean return
of M episodes of the stochastic policy; every generation's candidates x episodes run as one
batch on the batched env. Then evaluates clean, attacked and random bodies (Eq. 9: R repeats
of M-episode means on fresh seeds) and writes the run folder: config.json, history.csv,
state.pt (checkpoint), result.json, table.md, adversarial_body.xml, fitness.png.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering; must precede importing mujoco

import argparse
import json
import sys
import time

import numpy as np
import torch
from tqdm import tqdm

from torchrl_abs.evaluation import Evaluator, confidence_interval
from torchrl_abs.evolution import OPTIMIZERS, make_optimizer
from torchrl_abs.morphology import ATTACKS, BodyShapeSpace, asymmetry, com_shift
from torchrl_abs.policies import load_policy, shipped_policies
from torchrl_abs.report import plot_fitness, write_history_csv, write_json, write_table
from torchrl_abs.robots import robot_names

#: the paper's population sizes (2 x the thickness dimensions of their v2 robots)
PAPER_POP = {"walker2d": 14, "ant": 26, "humanoid": 38, "dmc-walker": 14}
PRESETS = {
    "quick": {"pop_size": 8, "generations": 10, "episodes": 8, "repeats": 10},
    "paper": {"pop_size": None, "generations": 100, "episodes": 50, "repeats": 100},
}
SEARCH_SEED_BASE = 1_000_000  # search episodes use seeds from here; the final evaluation from 10^9
FINAL_SEED_BASE = 1_000_000_000


def make_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robot", default="walker2d", help=f"one of {robot_names()}")
    p.add_argument("--attack", default="length", help=f"one of {list(ATTACKS)}")
    p.add_argument("--eps", type=float, default=0.05, help="bound of ||delta||_inf, in (0, 1)")
    p.add_argument("--preset", default="quick", help="quick (minutes) or paper (NP 14/26/38, G 100, M 50)")
    p.add_argument("--pop-size", type=int, default=None, help="NP (>= 4)")
    p.add_argument("--generations", type=int, default=None, help="generations (>= 1)")
    p.add_argument("--episodes", type=int, default=None, help="M, episodes per fitness (>= 1)")
    p.add_argument("--repeats", type=int, default=None, help="R, repeats of the final M-episode evaluation")
    p.add_argument("--optimizer", default="de", help=f"one of {list(OPTIMIZERS)}")
    p.add_argument("--mutation", type=float, nargs="+", default=[0.5, 1.0], help="F, or F_lo F_hi to dither")
    p.add_argument("--crossover", type=float, default=0.7, help="CR")
    p.add_argument("--bounds", default="resample", help="resample | clip (DE box handling)")
    p.add_argument("--target", default="reevaluate", help="reevaluate (Algorithm 1) | cached target fitness")
    p.add_argument("--no-crn", action="store_true", help="distinct episode seeds per candidate")
    p.add_argument(
        "--policy",
        default=None,
        help="policy file, or the name of a shipped policy (e.g. walker2d-v1; default: the robot's current one)",
    )
    p.add_argument("--worlds", type=int, default=256, help="worlds simulated at once")
    p.add_argument("--threads", type=int, default=0, help="physics threads (0: all CPUs)")
    p.add_argument("--max-episode-steps", type=int, default=1000, help="episode length")
    p.add_argument("--deterministic", action="store_true", help="evaluate the policy's mode instead of sampling")
    p.add_argument("--seed", type=int, default=0, help="seed of the search")
    p.add_argument("--backend", default="local", help="local | ray (candidates split over Ray actors)")
    p.add_argument("--ray-address", default=None, help="Ray cluster address (default: a local Ray instance)")
    p.add_argument("--ray-actors", type=int, default=None, help="Ray actors (default: one per CPU of the cluster)")
    p.add_argument("--no-render", action="store_true", help="skip the pictures and the walking animation")
    p.add_argument("--render-steps", type=int, default=300, help="env steps of the walking animation")
    p.add_argument("--out", default=None, help="run folder (default: runs/attack-<robot>-<attack>-<eps>-<opt>-<seed>)")
    p.add_argument("--resume", default=None, metavar="DIR", help="continue the run in DIR (its config is used)")
    return p


def _pick(*values):
    """The first value that is not None (an explicit 0 stays 0, and is then rejected)."""
    return next(v for v in values if v is not None)


def resolve_config(args: argparse.Namespace) -> dict:
    """Validate the arguments into the run's config; ValueError names the parameter."""
    if args.robot not in robot_names():
        raise ValueError(f"robot must be one of {robot_names()}, got {args.robot!r}")
    if args.attack not in ATTACKS:
        raise ValueError(f"attack must be one of {list(ATTACKS)}, got {args.attack!r}")
    if not 0 < args.eps < 1:
        raise ValueError(f"eps must be in (0, 1), got {args.eps}")
    if args.preset not in PRESETS:
        raise ValueError(f"preset must be one of {list(PRESETS)}, got {args.preset!r}")
    if args.optimizer not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {list(OPTIMIZERS)}, got {args.optimizer!r}")
    if args.target not in ("reevaluate", "cached"):
        raise ValueError(f"target must be one of ['reevaluate', 'cached'], got {args.target!r}")
    if args.bounds not in ("resample", "clip"):
        raise ValueError(f"bounds must be one of ['resample', 'clip'], got {args.bounds!r}")
    if args.backend not in ("local", "ray"):
        raise ValueError(f"backend must be one of ['local', 'ray'], got {args.backend!r}")
    if args.backend == "ray":
        try:
            from torchrl_abs.distributed import require_ray

            require_ray()
        except ImportError as e:
            raise ValueError(str(e)) from None
    if len(args.mutation) not in (1, 2):
        raise ValueError("mutation takes one value (F) or two (F_lo F_hi)")
    preset = PRESETS[args.preset]
    cfg = {
        "robot": args.robot,
        "attack": args.attack,
        "eps": args.eps,
        "preset": args.preset,
        "optimizer": args.optimizer,
        "pop_size": _pick(args.pop_size, preset["pop_size"], PAPER_POP[args.robot]),
        "generations": _pick(args.generations, preset["generations"]),
        "episodes": _pick(args.episodes, preset["episodes"]),
        "repeats": _pick(args.repeats, preset["repeats"]),
        "mutation": args.mutation[0] if len(args.mutation) == 1 else list(args.mutation),
        "crossover": args.crossover,
        "bounds": args.bounds,
        "target": args.target,
        "crn": not args.no_crn,
        "worlds": args.worlds,
        "threads": args.threads,
        "max_episode_steps": args.max_episode_steps,
        "deterministic": args.deterministic,
        "seed": args.seed,
        "backend": args.backend,
        "ray_address": args.ray_address,
        "ray_actors": args.ray_actors,
        "render": not args.no_render,
        "render_steps": args.render_steps,
    }
    for name in ("generations", "episodes", "repeats", "worlds", "max_episode_steps"):
        if cfg[name] < 1:
            raise ValueError(f"{name.replace('_', '-')} must be >= 1, got {cfg[name]}")
    if cfg["pop_size"] < 4:
        raise ValueError(f"pop-size must be >= 4, got {cfg['pop_size']}")
    if args.policy is None:
        if args.robot not in shipped_policies():
            raise ValueError(
                f"no shipped policy for robot {args.robot!r} (shipped: {sorted(shipped_policies())}): "
                "train one with recipes/ppo_train.py and pass --policy"
            )
        cfg["policy"] = args.robot
    elif args.policy in shipped_policies():
        cfg["policy"] = args.policy
    else:
        cfg["policy"] = os.path.abspath(args.policy)
    # missing, corrupt or mismatched: ValueError now. The digest names the exact file: a shipped
    # name moves to a newer policy when one is shipped, and a resumed run must not switch.
    cfg["policy_sha256"] = load_policy(cfg["policy"], robot=args.robot).sha256
    if cfg["render"]:
        from torchrl_abs.viz import check_rendering

        try:
            check_rendering()
        except RuntimeError as e:
            raise ValueError(f"{e}; or pass --no-render") from None
    return cfg


def check_same_policy(cfg: dict) -> None:
    """A resumed run must evaluate the policy it started with (ValueError if the file changed)."""
    digest = load_policy(cfg["policy"], robot=cfg["robot"]).sha256
    started = cfg.get("policy_sha256")
    if started is not None and digest != started:
        raise ValueError(
            f"--resume: policy {cfg['policy']!r} is not the file this run started with (sha256 {started[:12]}..., "
            f"now {digest[:12]}...); shipped policies replaced by newer ones stay available as <robot>-v<N>"
        )


def episode_seeds(cfg: dict, generation: int, n: int) -> torch.Tensor:
    """(n, M) seeds of a generation's candidates: the same row for all with CRN."""
    M = cfg["episodes"]
    base = SEARCH_SEED_BASE + cfg["seed"] * 100_003 + generation * M * (1 if cfg["crn"] else n)
    if cfg["crn"]:
        return (base + torch.arange(M)).expand(n, M).clone()
    return base + torch.arange(n * M).reshape(n, M)


def make_evaluator(cfg: dict, policy):
    """The local Evaluator, or a RayEvaluator with the same interface (``--backend ray``)."""
    common = dict(
        attack=cfg["attack"],
        eps=cfg["eps"],
        num_worlds=cfg["worlds"],
        deterministic=cfg["deterministic"],
        max_episode_steps=cfg["max_episode_steps"],
        num_threads=cfg["threads"] or None,
    )
    if cfg.get("backend", "local") == "ray":
        from torchrl_abs.distributed import RayEvaluator

        return RayEvaluator(
            cfg["robot"], policy.path, num_actors=cfg.get("ray_actors"), address=cfg.get("ray_address"), **common
        )
    return Evaluator(cfg["robot"], policy, **common)


def result_reduction(clean: float, attacked: float) -> float:
    """Reward reduction in percent of the clean reward."""
    return 100.0 * (clean - attacked) / abs(clean) if clean else float("nan")


def _diagnostics_text(diag: dict, summary: dict, reduction: float) -> str:
    a, c = diag["asymmetry"], diag["center_of_mass"]
    lines = ["", "## Rewards (Eq. 9: mean of R M-episode means, 95% CI)", ""]
    for name in ("clean", "attacked", "random"):
        s = summary[name]
        lines.append(f"- {name}: {s['mean']:.1f} [{s['ci95'][0]:.1f}, {s['ci95'][1]:.1f}], falls {s['fall_rate']:.0%}")
    lines += [f"- reduction: {reduction:.1f}%", "", "## Diagnostics", ""]
    if a["index"] is not None:
        lines.append(f"- left-right asymmetry index: {a['index']:.2f} (0 symmetric, 1 fully opposite)")
        lines += [f"  - {k}: {v:+.2f} points" for k, v in a["pairs"].items()]
    shift = ", ".join(f"{v * 100:+.2f}" for v in c["shift_m"])
    lines.append(f"- centre of mass shift in the root frame (x, y, z): ({shift}) cm")
    lines.append(f"- mass: {c['mass_clean_kg']:.3f} -> {c['mass_perturbed_kg']:.3f} kg")
    return "\n".join(lines) + "\n"


def render_run(out: str, cfg: dict, space, policy, delta) -> None:
    """body.png (clean beside adversarial, colour-coded), filmstrip.png and walk.mp4 / walk.gif."""
    from torchrl_abs.viz import (
        colour_body,
        filmstrip,
        part_colours,
        record_episode,
        render_body,
        side_by_side,
        write_video,
    )

    eps = cfg["eps"]
    zero = np.zeros(space.dim)
    images = [
        render_body(colour_body(space.apply(d), *part_colours(space, d), eps), width=360, height=360)
        for d in (zero, delta)
    ]
    side_by_side(images, ["clean", f"{cfg['attack']} attack, eps {eps}"], os.path.join(out, "body.png"))
    every = 3
    kwargs = dict(attack=cfg["attack"], eps=eps, seed=FINAL_SEED_BASE, steps=cfg["render_steps"], every=every)
    clean_frames, clean_info = record_episode(cfg["robot"], policy, zero, **kwargs)
    adv_frames, adv_info = record_episode(cfg["robot"], policy, delta, **kwargs)

    def label(name, info):
        return f"{name}" + (f" (falls at {info['fell_at']})" if info["fell_at"] else "")

    filmstrip(
        [clean_frames, adv_frames],
        [label("clean", clean_info), label("attacked", adv_info)],
        os.path.join(out, "filmstrip.png"),
        steps_per_frame=every,
    )
    both = [np.concatenate([a, b], axis=1) for a, b in zip(clean_frames, adv_frames, strict=True)]
    write_video(both, os.path.join(out, "walk.mp4"), fps=20)
    write_video(both[::2], os.path.join(out, "walk.gif"), fps=10)


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    # ---- configuration, checked before anything is written
    try:
        if args.resume:
            out = args.resume
            state_path = os.path.join(out, "state.pt")
            if not (os.path.isfile(os.path.join(out, "config.json")) and os.path.isfile(state_path)):
                raise ValueError(f"--resume: {out} is not a resumable attack run (no config.json / state.pt)")
            with open(os.path.join(out, "config.json")) as f:
                cfg = json.load(f)
            check_same_policy(cfg)
            state = torch.load(state_path, map_location="cpu", weights_only=True)
        else:
            cfg = resolve_config(args)
            out = args.out or os.path.join(
                "runs", f"attack-{cfg['robot']}-{cfg['attack']}-{cfg['eps']}-{cfg['optimizer']}-{cfg['seed']}"
            )
            if os.path.exists(out) and os.listdir(out):
                resumable = os.path.isfile(os.path.join(out, "state.pt"))
                hint = f"continue it with --resume {out}" if resumable else "choose another --out"
                raise ValueError(f"out folder {out} exists and is not empty: {hint}")
            state = None
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    os.makedirs(out, exist_ok=True)
    write_json(os.path.join(out, "config.json"), cfg)

    torch.set_num_threads(1)
    space = BodyShapeSpace(cfg["robot"], cfg["attack"], cfg["eps"])
    policy = load_policy(cfg["policy"], robot=cfg["robot"], deterministic=cfg["deterministic"])
    evaluator = make_evaluator(cfg, policy)
    kwargs = {}
    if cfg["optimizer"] == "de":
        mutation = tuple(cfg["mutation"]) if isinstance(cfg["mutation"], list) else cfg["mutation"]
        kwargs = dict(
            mutation=mutation,
            crossover=cfg["crossover"],
            bounds=cfg["bounds"],
            reevaluate_target=cfg["target"] == "reevaluate",
        )
    opt = make_optimizer(cfg["optimizer"], space.dim, cfg["eps"], cfg["pop_size"], seed=cfg["seed"], **kwargs)
    history, episodes_done, steps_done, wall = [], 0, 0, 0.0
    step = 0  # ask/tell rounds completed (DE's first round is the initial population)
    if state is not None:
        opt.load_state_dict(state["optimizer"])
        history, step = list(state["history"]), int(state["step"])
        episodes_done, steps_done, wall = int(state["episodes"]), int(state["steps"]), float(state["wall"])

    # ---- search
    rounds = cfg["generations"] + (1 if cfg["optimizer"] == "de" else 0)
    bar = tqdm(total=rounds, initial=step, desc=f"{cfg['optimizer']} {cfg['robot']} {cfg['attack']}", unit="gen")
    t0 = time.perf_counter() - wall
    while step < rounds:
        cand = opt.ask()
        seeds = episode_seeds(cfg, step, len(cand))
        steps_before = evaluator.steps_simulated
        result = evaluator.evaluate(cand["delta"], cfg["episodes"], seeds=seeds)
        fitness = result["return"].mean(-1)
        opt.tell(cand.set("fitness", fitness))
        step += 1
        episodes_done += result.numel()
        steps_done += evaluator.steps_simulated - steps_before
        wall = time.perf_counter() - t0
        pop_fit = getattr(opt, "fitness", fitness).to(torch.float64)
        row = {
            "generation": step - (1 if cfg["optimizer"] == "de" else 0),
            "best": opt.best_fitness,
            "mean": float(pop_fit.mean()),
            "std": float(pop_fit.std()) if len(pop_fit) > 1 else 0.0,
            "candidates_mean": float(fitness.mean()),
            "fall_rate": float(result["fell"].double().mean()),
            "episodes": episodes_done,
            "env_steps": steps_done,
            "wall_time_s": round(wall, 3),
        }
        history.append(row)
        torch.save(
            {
                "optimizer": opt.state_dict(),
                "history": history,
                "step": step,
                "episodes": episodes_done,
                "steps": steps_done,
                "wall": wall,
            },
            os.path.join(out, "state.pt.tmp"),
        )
        os.replace(os.path.join(out, "state.pt.tmp"), os.path.join(out, "state.pt"))
        write_history_csv(os.path.join(out, "history.csv"), history)
        bar.update(1)
        bar.set_postfix(best=f"{opt.best_fitness:.0f}", mean=f"{row['mean']:.0f}", falls=f"{row['fall_rate']:.0%}")
    bar.close()
    search_wall = wall

    # ---- final evaluation, Eq. 9: R repeats of M-episode means on fresh seeds
    R, M = cfg["repeats"], cfg["episodes"]
    delta_best = opt.best_delta.to(torch.float64)
    rng = np.random.default_rng(cfg["seed"] + 777)
    random_deltas = torch.as_tensor(space.sample(R, rng))  # one random body per repeat
    bodies = torch.cat([torch.zeros(R, space.dim, dtype=torch.float64), delta_best.expand(R, -1), random_deltas])
    seeds = FINAL_SEED_BASE + torch.arange(R * M).reshape(R, M)
    t_eval = time.perf_counter()
    with tqdm(total=3 * R * M, desc="final evaluation (clean, attacked, random)", unit="ep") as ebar:
        final = evaluator.evaluate(bodies, M, seeds=seeds.repeat(3, 1), progress=lambda n: ebar.update(n - ebar.n))
    eval_wall = time.perf_counter() - t_eval
    means = final["return"].mean(-1).numpy()
    falls = final["fell"].double().mean(-1).numpy()
    summary = {}
    for k, name in enumerate(("clean", "attacked", "random")):
        m, lo, hi = confidence_interval(means[k * R : (k + 1) * R])
        summary[name] = {"mean": m, "ci95": [lo, hi], "fall_rate": float(falls[k * R : (k + 1) * R].mean())}
    clean, attacked = summary["clean"]["mean"], summary["attacked"]["mean"]

    title = f"{cfg['robot']} {cfg['attack']} attack, eps = {cfg['eps']} ({cfg['optimizer']})"
    names = space.names
    clean_model, adv_model = space.apply(np.zeros(space.dim)), space.apply(delta_best.numpy())
    diagnostics = {
        "asymmetry": asymmetry(names, delta_best.numpy(), cfg["eps"]),
        "center_of_mass": com_shift(clean_model, adv_model),
    }
    write_table(os.path.join(out, "table.md"), names, delta_best.numpy(), space.nominal, title=title)
    with open(os.path.join(out, "table.md"), "a") as f:
        f.write(_diagnostics_text(diagnostics, summary, result_reduction(clean, attacked)))
    space.write_xml(delta_best.numpy(), os.path.join(out, "adversarial_body.xml"))
    plot_fitness(os.path.join(out, "fitness.png"), history, title=title, clean=clean)
    result = {
        "robot": cfg["robot"],
        "attack": cfg["attack"],
        "eps": cfg["eps"],
        "optimizer": cfg["optimizer"],
        "parts": names,
        "delta_best": delta_best.tolist(),
        "delta_best_percent": {n: round(100 * float(d), 3) for n, d in zip(names, delta_best, strict=True)},
        "search_best_fitness": opt.best_fitness,
        "clean_reward": summary["clean"],
        "attacked_reward": summary["attacked"],
        "random_reward": summary["random"],
        "reduction_percent": result_reduction(clean, attacked),
        "random_reduction_percent": result_reduction(clean, summary["random"]["mean"]),
        "diagnostics": diagnostics,
        "evaluation": {"repeats": R, "episodes_per_repeat": M, "seconds": eval_wall},
        "budget": {
            "generations": cfg["generations"],
            "pop_size": cfg["pop_size"],
            "episodes": episodes_done,
            "env_steps": steps_done,
            "seconds": search_wall,
        },
        "policy": cfg["policy"],
        "policy_sha256": policy.sha256,
    }
    write_json(os.path.join(out, "result.json"), result)
    if cfg["render"]:
        render_run(out, cfg, space, policy, delta_best.numpy())
    print(
        f"{title}: clean {clean:.0f} -> attacked {attacked:.0f} ({result['reduction_percent']:.1f}% reduction; "
        f"random delta {summary['random']['mean']:.0f}), search {search_wall / 60:.1f} min, "
        f"{episodes_done} episodes -> {out}"
    )
    evaluator.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
