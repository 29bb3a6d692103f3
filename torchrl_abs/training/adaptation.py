"""Training the body estimator of an adaptive policy (Rapid Motor Adaptation's phase 2, with DAgger).

The teacher, a policy trained with its body in its observation (``ppo_train --observe-body
true``), stays frozen. Each iteration:

1. draws ``bodies`` bodies (:class:`~torchrl_abs.robust.BodySampler`: uniform in the ε-box, a
   share at its vertices, a share from an archive of the bodies the student did worst on, plus
   any ``init_bodies``, e.g. the strongest bodies a robustness card found) and runs ``episodes``
   episodes of each in the batched env, the policy acting on the estimator's guess of its body
   (on the true body in the first ``oracle_iterations``, so that the first data holds the
   teacher's gait);
2. keeps a share ``keep`` of the steps: each step's history and its true ``delta / eps``;
3. fits on the most recent ``buffer`` steps: the estimator to the true body (squared error of the
   estimate) and, with ``action_weight``, the policy acting on the estimate to the teacher acting
   on the true body (squared error of the mean actions; the acting policy is a copy of the
   teacher, fine-tuned at ``head_lr``: DAgger's student, which learns to act well on its own
   imperfect estimates, on the states it visits itself);
4. adds the ``top`` bodies with the lowest return to the archive (with their mirror images).

Every ``eval_every`` iterations and at the end, the vertex check: every vertex of the box,
``vertex_episodes`` episodes each, on common seeds (its worst vertex is the number to watch).
Every episode of a run, training, vertex checks and the final evaluation alike, lasts at most
``max_episode_steps`` steps (``results.json`` records it).
The run folder is like a PPO run's: ``config.json``, ``checkpoint.pt`` (every iteration and on
Ctrl-C: the estimator, its optimiser, the sampler and archive; the data set is not kept, so a
resumed run collects afresh), ``history.csv``, ``curve.png``, ``policy.pt`` and ``results.json``.
"""

from __future__ import annotations

import copy
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from tqdm.auto import tqdm

from torchrl_abs.checkpoint import ResumableRun, ResumePoint, StopRequest
from torchrl_abs.evaluation import Evaluator
from torchrl_abs.evaluation.base import proportion_interval, require_memory
from torchrl_abs.io import write_json
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.morphology.diagnostics import paired_parts
from torchrl_abs.policies import load_policy
from torchrl_abs.policies.adapters import PolicyAdapter
from torchrl_abs.policies.adaptive import AdaptiveAdapter, AdaptivePolicy, save_adaptive
from torchrl_abs.report import pyplot, save_figure, write_csv
from torchrl_abs.robust import BodyArchive, BodySampler, sweep_vertices
from torchrl_abs.training.config import AdaptConfig, read_archive_body

__all__ = ["ADAPT_RUN_KIND", "AdaptConfig", "AdaptResult", "train_adaptive"]

#: the kind recorded in an adaptation run folder
ADAPT_RUN_KIND = "adapt"


@dataclass
class AdaptResult:
    """What :func:`train_adaptive` returns."""

    policy: AdaptivePolicy
    config: AdaptConfig
    metrics: dict
    history: list[dict]
    policy_path: str | None = None


class _Collecting(PolicyAdapter):
    """The adaptive policy in the evaluator, keeping a share of the running worlds' steps: their
    histories (float16: normalised values within +-10) and true ``delta / eps``."""

    def __init__(self, adapter: AdaptiveAdapter, eps: float, keep: float, generator: torch.Generator):
        self.adapter = adapter
        self.robot, self.obs_dim, self.act_dim = adapter.robot, adapter.obs_dim, adapter.act_dim
        self.noise, self.batch_invariant = adapter.noise, False
        self.eps, self.keep, self.generator = float(eps), float(keep), generator
        self.env = None
        self.oracle = False
        self.histories: list[torch.Tensor] = []
        self.targets: list[torch.Tensor] = []
        self.observations: list[torch.Tensor] = []

    def reset(self, worlds, num_worlds):
        self.adapter.reset(worlds, num_worlds)

    def actions(self, observation, base_noise):
        env = self.env
        z = torch.as_tensor(env.delta / self.eps, dtype=torch.float32)
        self.adapter.oracle = z if self.oracle else None
        action = self.adapter.actions(observation, base_noise)
        running = torch.as_tensor(env.running)
        take = running & (torch.rand(len(running), generator=self.generator) < self.keep)
        if take.any():
            self.histories.append(self.adapter.last_history[take].to(torch.float16))
            self.targets.append(z[take])
            self.observations.append(observation[take].to(torch.float32))
        return action

    def take(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(histories, true delta / eps, raw observations) of the steps kept since the last take."""
        if not self.histories:
            return torch.zeros(0), torch.zeros(0), torch.zeros(0)
        out = torch.cat(self.histories), torch.cat(self.targets), torch.cat(self.observations)
        self.histories, self.targets, self.observations = [], [], []
        return out


def train_adaptive(
    cfg: AdaptConfig,
    out: str | None = None,
    *,
    resume: bool = False,
    iterations: int | None = None,
    progress: bool = False,
    progress_fn: Callable[[dict], None] | None = None,
) -> AdaptResult:
    """Train the estimator of an adaptive policy for the teacher ``cfg.teacher``; see the module
    docstring. With ``out`` the run has its folder: ``resume`` continues it with its recorded
    settings, ``iterations`` (the one a resumed run may change) lengthens it. ValueError naming a
    bad setting before anything is written. The torch thread count is restored when it returns."""
    if iterations is not None and not resume:
        raise ValueError("iterations: set the length of a new run in its config; this argument lengthens a resumed one")
    threads_before = torch.get_num_threads()
    try:
        run = ResumableRun(out, ADAPT_RUN_KIND, "checkpoint.pt")
        setup = None if resume else _setup(cfg)  # before anything is written
        with run.open(resume=resume, config=None if resume else _recorded(cfg, setup)) as point:
            changes = []
            if point is not None:
                cfg = _resumed_config(point, iterations)
                setup = _setup(cfg)
                run.record_config(_recorded(cfg, setup))
                changes = point.changes
            if cfg.threads:
                torch.set_num_threads(cfg.threads)
            adaptation = _Adaptation(cfg, setup, changes)
            if point is not None and point.state is not None:
                adaptation.restore(point.state)
            adaptation.iterate(run, progress, progress_fn)
            return adaptation.finish(run)
    finally:
        torch.set_num_threads(threads_before)


def _setup(cfg: AdaptConfig) -> tuple:
    """The checked config's teacher, its body space and the initial archive bodies."""
    cfg.validate()
    teacher = load_policy(cfg.teacher)
    spec = getattr(teacher, "policy_spec", None)
    if spec is None or getattr(spec, "body_observation", None) is None or not hasattr(teacher, "body_dim"):
        raise ValueError(
            f"teacher {cfg.teacher!r} does not observe its body: train one with ppo_train --observe-body true"
        )
    attack, eps = spec.body_observation
    space = BodyShapeSpace(teacher.robot, attack, eps)
    # the data set: H x (observation + action) float16 per step, twice while a round's steps join it
    step_dim = spec.obs_dim - teacher.body_dim + spec.act_dim
    require_memory(
        2 * cfg.buffer * cfg.history * step_dim * 2,
        f"buffer: {cfg.buffer} steps of {cfg.history} x {step_dim} float16 histories",
        ": use a smaller --buffer (or --history)",
    )
    init_bodies = [read_archive_body(p, teacher.robot, attack) for p in cfg.init_bodies]
    for body in init_bodies:
        if max(abs(x) for x in body["delta"]) > eps * (1 + 1e-9):
            raise ValueError(f"init_bodies: the body of {body['source']} lies outside the teacher's eps {eps:g} box")
    return teacher, space, init_bodies


def _recorded(cfg: AdaptConfig, setup: tuple) -> dict:
    """``config.json`` of a run: its settings and what it takes from its teacher (robot, attack, eps)."""
    teacher = setup[0]
    attack, eps = teacher.policy_spec.body_observation
    return {**cfg.to_dict(), "robot": teacher.robot, "attack": attack, "eps": eps}


def _resumed_config(point: ResumePoint, iterations: int | None) -> AdaptConfig:
    """The settings a resumed run continues with: its checkpoint's (config.json's when it stopped before
    its first checkpoint), lengthened to ``iterations`` (the change recorded in ``point.changes``)."""
    cfg = AdaptConfig.from_dict(point.config)
    if point.state is not None:
        cfg = AdaptConfig.from_dict(point.state["config"])
    if iterations is not None and iterations != cfg.iterations:
        done = point.state["iteration"] if point.state is not None else 0
        if iterations < done:
            raise ValueError(f"iterations: the run has done {done} already, it cannot stop at {iterations}")
        point.change("iterations", cfg.iterations, iterations, done)
        cfg.iterations = iterations
    return cfg


class _Adaptation:
    """One adaptation run: the student (the estimator and the acting network), the teacher it imitates,
    the body sampler and its archive, the data set; the steps of :func:`train_adaptive` as methods."""

    def __init__(self, cfg: AdaptConfig, setup: tuple, changes: list):
        teacher, self.space, init_bodies = setup
        self.cfg, self.changes, self.robot = cfg, changes, teacher.robot
        self.attack, self.eps = teacher.policy_spec.body_observation
        self.teacher_sha256 = getattr(teacher, "sha256", None)
        torch.manual_seed(cfg.seed)
        self.policy = AdaptivePolicy(
            teacher, history=cfg.history, channels=cfg.channels, estimate_every=cfg.estimate_every
        )
        self.reference = copy.deepcopy(teacher)  # the teacher as trained: what the student imitates
        self.policy.requires_grad_(False)
        self.policy.estimator.requires_grad_(True)
        head = list(_head(self.policy.teacher).parameters())
        groups = [{"params": list(self.policy.estimator.parameters()), "lr": cfg.lr}]
        if cfg.head_lr > 0:
            for p in head:
                p.requires_grad_(True)
            groups.append({"params": head, "lr": cfg.head_lr})
        self.optimizer = torch.optim.Adam(groups)
        names = list(self.space.names)
        self.archive = BodyArchive(cfg.archive, mirror_names=names if cfg.mirror and paired_parts(names) else None)
        for body in init_bodies:
            self.archive.add(body["delta"], fitness=body["fitness"], iteration=0)
        self.sampler = BodySampler(
            self.space.dim, self.eps, share=cfg.share, archive=self.archive, seed=cfg.seed, vertices=cfg.vertices
        )
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.history: list[dict] = []
        self.start = 0

    def restore(self, state: dict) -> None:
        """Continue from a checkpoint (the data set is not kept: a resumed run collects afresh)."""
        self.policy.estimator.load_state_dict(state["estimator"])
        if "actor" in state:  # the acting network, when it is trained (head_lr > 0)
            self.policy.teacher.load_state_dict(state["actor"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.sampler.load_state_dict(state["sampler"])
        self.generator.set_state(state["generator"])
        torch.set_rng_state(state["torch_rng"])
        self.history, self.start = list(state["history"]), int(state["iteration"])

    def checkpoint(self, run: ResumableRun, iteration: int) -> None:
        """``checkpoint.pt`` and the history after ``iteration`` (nothing without a folder)."""
        if run.folder is None:
            return
        run.save(
            {
                "config": self.cfg.to_dict(),
                "iteration": iteration,
                "estimator": self.policy.estimator.state_dict(),
                "actor": self.policy.teacher.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "sampler": self.sampler.state_dict(),
                "generator": self.generator.get_state(),
                "torch_rng": torch.get_rng_state(),
                "history": self.history,
                "changes": self.changes,
            }
        )
        write_adapt_history(run.root, self.history)

    def iterate(self, run: ResumableRun, progress: bool, progress_fn: Callable[[dict], None] | None) -> None:
        """The iterations from where the run stands to ``cfg.iterations``, each checkpointed; on Ctrl-C
        the one running finishes, is checkpointed, and ``KeyboardInterrupt`` is raised."""
        cfg = self.cfg
        collector = _Collecting(AdaptiveAdapter(self.policy, rowwise=False), self.eps, cfg.keep, self.generator)
        evaluator = Evaluator(
            self.robot,
            collector,
            attack=self.attack,
            eps=self.eps,
            num_worlds=cfg.num_worlds,
            max_episode_steps=cfg.max_episode_steps,
        )
        collector.env = evaluator.env
        self.data = (
            torch.zeros(0, cfg.history, self.policy.step_dim, dtype=torch.float16),
            torch.zeros(0, self.space.dim),
            torch.zeros(0, self.policy.obs_dim),
        )
        bar = tqdm(total=cfg.iterations, initial=self.start, desc="adapt", unit="it", disable=not progress)
        with StopRequest() as stop:
            for it in range(self.start, cfg.iterations):
                row = self._iteration(it, collector, evaluator)
                self.history.append(row)
                self.checkpoint(run, it + 1)
                bar.update(1)
                bar.set_postfix(ret=f"{row['return_mean']:.0f}", rmse=f"{row['estimate_rmse_fresh']:.3f}")
                if progress_fn is not None:
                    progress_fn(row)
                if stop.requested:
                    bar.close()
                    evaluator.close()
                    raise KeyboardInterrupt
        bar.close()
        evaluator.close()

    def _iteration(self, it: int, collector: _Collecting, evaluator) -> dict:
        """One round: draw bodies, run their episodes, keep a share of the steps, fit, archive the
        worst bodies; its history row (with a vertex check every ``eval_every`` iterations)."""
        cfg, policy = self.cfg, self.policy
        t0 = time.perf_counter()
        deltas = torch.as_tensor(self.sampler.sample(cfg.bodies))
        base = cfg.seed * 1_000_003 + it * cfg.bodies * cfg.episodes
        seeds = base + torch.arange(cfg.bodies * cfg.episodes).reshape(cfg.bodies, cfg.episodes)
        collector.oracle = it < cfg.oracle_iterations
        res = evaluator.evaluate(deltas, cfg.episodes, seeds=seeds)
        h, z, o = collector.take()
        fresh = _rmse(policy, h, z)
        fresh_action = _action_rmse(policy, self.reference, h, z, o)
        if len(z):
            self.data = tuple(
                torch.cat([old, new])[-cfg.buffer :] for old, new in zip(self.data, (h, z, o), strict=True)
            )
        loss = _fit(policy, self.reference, self.optimizer, self.data, cfg, self.generator)
        body_return = res["return"].mean(-1)
        for i in torch.argsort(body_return)[: cfg.top].tolist():
            self.archive.add(deltas[i].tolist(), fitness=float(body_return[i]), iteration=it + 1)
        row = {
            "iteration": it + 1,
            "acted_on": "true body" if collector.oracle else "estimate",
            "return_mean": float(res["return"].mean()),
            "fall_rate": float(res["fell"].float().mean()),
            "worst_body_return": float(body_return.min()),
            "estimate_rmse_fresh": fresh,
            "action_rmse_fresh": fresh_action,
            "train_mse": loss["z"],
            "train_action_mse": loss["action"],
            "samples": len(self.data[1]),
            "archive_size": len(self.archive),
            "time_s": time.perf_counter() - t0,
        }
        if cfg.eval_every and cfg.vertex_episodes and ((it + 1) % cfg.eval_every == 0):
            row.update(_vertex_check(policy, self.robot, self.attack, self.eps, cfg, seed=10**9 + it))
        return row

    def finish(self, run: ResumableRun) -> AdaptResult:
        """The final evaluation: the nominal body (stochastic policy, as the attack evaluates) and the
        vertex check; with a folder, ``policy.pt``, ``results.json`` and the history."""
        cfg, policy = self.cfg, self.policy
        policy.eval()
        policy.requires_grad_(False)
        final = Evaluator(
            self.robot,
            policy,
            attack=self.attack,
            eps=self.eps,
            num_worlds=min(cfg.num_worlds, cfg.final_episodes),
            max_episode_steps=cfg.max_episode_steps,  # the run's episodes, as in training and the vertex checks
        )
        seeds = (2**31 - 1 - torch.arange(cfg.final_episodes)).reshape(1, -1)
        clean = final.evaluate(torch.zeros(1, self.space.dim), cfg.final_episodes, seeds=seeds)
        final.close()
        falls = int(clean["fell"].sum())
        metrics = {
            "return_mean": float(clean["return"].mean()),
            "return_std": float(clean["return"].std()),
            "fall_rate": falls / cfg.final_episodes,
            "fall_rate_ci95": list(proportion_interval(falls, cfg.final_episodes)[1:]),
            "episodes": cfg.final_episodes,
            "length_mean": float(clean["length"].float().mean()),
            "max_episode_steps": cfg.max_episode_steps,  # of every episode above and in the vertex checks
            "iterations": cfg.iterations,
            "teacher": cfg.teacher,
            "teacher_sha256": self.teacher_sha256,
            "history": cfg.history,
            "wall_time_s": sum(r["time_s"] for r in self.history),
            "changes": self.changes,
        }
        if cfg.vertex_episodes:
            metrics.update(_vertex_check(policy, self.robot, self.attack, self.eps, cfg, seed=2 * 10**9))
        result = AdaptResult(policy=policy, config=cfg, metrics=metrics, history=self.history)
        if run.folder is not None:
            result.policy_path = run.folder.path("policy.pt")
            config = {**cfg.to_dict(), "robot": self.robot, "attack": self.attack, "eps": self.eps}
            save_adaptive(result.policy_path, policy, config=config, results=metrics)
            write_json(run.folder.path("results.json"), metrics)
            write_adapt_history(run.root, self.history)
        return result


@torch.no_grad()
def _rmse(policy: AdaptivePolicy, h: torch.Tensor, z: torch.Tensor) -> float:
    """Root mean squared error of the estimate on data it has not been fitted on (NaN for none)."""
    if len(z) == 0:
        return float("nan")
    est = torch.cat([policy.estimate(h[i : i + 4096].float(), rowwise=False) for i in range(0, len(h), 4096)])
    return float((est - z).square().mean().sqrt())


def _head(actor) -> torch.nn.Module:
    """The MLP of a project actor (inside its Gaussian head): what acts on the observation and estimate."""
    return actor.module[0].module[1].net


def _mean_action(actor, observation: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """The pre-squash mean action of ``actor`` on raw observations followed by ``z`` (``delta / eps``)."""
    loc, _ = actor.module[0].module(torch.cat([observation, z], dim=-1))
    return loc


@torch.no_grad()
def _action_rmse(policy: AdaptivePolicy, reference, h, z, o) -> float:
    """How far the student's mean action (its head, on its estimate) is from the teacher's on the true
    body, on data it has not been fitted on (NaN for none)."""
    if len(z) == 0:
        return float("nan")
    total = 0.0
    for i in range(0, len(h), 4096):
        est = policy.estimate(h[i : i + 4096].float(), rowwise=False)
        mine = _mean_action(policy.teacher, o[i : i + 4096], est)
        total += float((mine - _mean_action(reference, o[i : i + 4096], z[i : i + 4096])).square().sum())
    return math.sqrt(total / (len(h) * policy.act_dim))


def _fit(policy, reference, optimizer, data, cfg: AdaptConfig, generator) -> dict:
    """``cfg.epochs`` passes of minibatch Adam over the data set: the estimate's squared error, plus
    ``action_weight`` times the squared error of the student's mean action (its head on its
    estimate) against the teacher's on the true body. The last pass's mean losses."""
    data_h, data_z, data_o = data
    n = len(data_z)
    if n == 0 or cfg.epochs == 0:
        return {"z": float("nan"), "action": float("nan")}
    policy.estimator.train()
    last = {"z": float("nan"), "action": float("nan")}
    act = cfg.action_weight > 0
    for _ in range(cfg.epochs):
        order = torch.randperm(n, generator=generator)
        total_z = total_a = 0.0
        for i in range(0, n, cfg.batch_size):
            idx = order[i : i + cfg.batch_size]
            o, z = data_o[idx], data_z[idx]
            with torch.enable_grad():
                est = policy.estimate(data_h[idx].float(), rowwise=False)
                loss_z = (est - z).square().mean()
                loss = loss_z
                if act:
                    with torch.no_grad():
                        target = _mean_action(reference, o, z)
                    loss_a = (_mean_action(policy.teacher, o, est) - target).square().mean()
                    loss = loss + cfg.action_weight * loss_a
                    total_a += float(loss_a.detach()) * len(idx)
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
            total_z += float(loss_z.detach()) * len(idx)
        last = {"z": total_z / n, "action": total_a / n if act else float("nan")}
    policy.estimator.eval()
    return last


def _vertex_check(policy, robot, attack, eps, cfg: AdaptConfig, seed: int) -> dict:
    """Every vertex of the box on common seeds, and the nominal body on the same seeds."""
    adapter = AdaptiveAdapter(policy, rowwise=False)
    with Evaluator(
        robot, adapter, attack=attack, eps=eps, num_worlds=cfg.num_worlds, max_episode_steps=cfg.max_episode_steps
    ) as ev:
        signs, returns = sweep_vertices(ev, eps, cfg.vertex_episodes, seed=seed)
        seeds = (seed + torch.arange(cfg.vertex_episodes * 4)).reshape(1, -1)
        clean = ev.evaluate(torch.zeros(1, signs.shape[1]), cfg.vertex_episodes * 4, seeds=seeds)
    worst = int(np.argmin(returns))
    clean_mean = float(clean["return"].mean())
    return {
        "vertex_worst_return": float(returns[worst]),
        "vertex_worst_signs": [int(s) for s in signs[worst]],
        "vertex_mean_return": float(np.mean(returns)),
        "vertex_clean_return": clean_mean,
        "vertex_worst_share": float(returns[worst]) / clean_mean if clean_mean > 0 else math.nan,
    }


def write_adapt_history(out: str, history: list[dict]) -> None:
    """``history.csv`` and ``curve.png`` (returns of the rollouts and vertex checks, the estimate's error)."""
    keys = sorted({k for row in history for k in row if not isinstance(row[k], list)})
    write_csv(os.path.join(out, "history.csv"), [{k: row[k] for k in keys if k in row} for row in history], keys)
    if not history:
        return
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    it = [r["iteration"] for r in history]
    ax.plot(it, [r["return_mean"] for r in history], "o-", label="rollouts (all bodies)")
    ax.plot(it, [r["worst_body_return"] for r in history], "x-", alpha=0.6, label="rollouts: worst body")
    checks = [
        (r["iteration"], r["vertex_clean_return"], r["vertex_worst_return"])
        for r in history
        if "vertex_worst_return" in r
    ]
    if checks:
        ci, cc, cw = zip(*checks, strict=True)
        ax.plot(ci, cc, "s--", label="vertex check: nominal body")
        ax.plot(ci, cw, "s-", label="vertex check: worst vertex")
    ax.set_xlabel("iteration")
    ax.set_ylabel("episode return")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    bx.plot(it, [r["estimate_rmse_fresh"] for r in history], "o-", label="on fresh rollouts")
    if any(r.get("action_rmse_fresh") == r.get("action_rmse_fresh") for r in history):
        cx = bx.twinx()
        cx.plot(it, [r.get("action_rmse_fresh", math.nan) for r in history], "^-", color="C3", alpha=0.7)
        cx.set_ylabel("RMSE of the mean action against the teacher's (fresh rollouts)", color="C3", fontsize=8)
    bx.plot(
        it,
        [math.sqrt(r["train_mse"]) if r["train_mse"] == r["train_mse"] else math.nan for r in history],
        ".-",
        label="fit (data set)",
    )
    bx.set_xlabel("iteration")
    bx.set_ylabel("RMSE of the body estimate (units of ε)")
    bx.grid(alpha=0.3)
    bx.legend(fontsize=8)
    fig.suptitle(os.path.basename(os.path.abspath(out)))
    fig.tight_layout()
    save_figure(fig, os.path.join(out, "curve.png"), dpi=110)
    plt.close(fig)
