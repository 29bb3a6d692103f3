"""The attack as a library call: search, held-out selection, final evaluation, run folder.

    >>> from torchrl_abs.attack import AttackConfig, run_attack
    >>> result = run_attack(AttackConfig(robot="walker2d", eps=0.05), out="runs/my-attack")  # doctest: +SKIP
    >>> result.reduction_percent, result.delta_best_percent                                 # doctest: +SKIP

Algorithm 1 of Azakami et al. (SMC 2022): every generation's candidates x M episodes run as one
batch on the batched env; the fitness is the mean return. After the search the ``select_top``
best distinct bodies are re-evaluated on held-out seeds (:mod:`.selection`), and the winner is
evaluated against the clean body and random bodies of the same eps (Eq. 9: R repeats of
M-episode means on fresh seeds). With ``out`` the run folder holds config.json, state.pt (a
checkpoint after every generation: ``resume=True`` continues a killed run to the identical
result), history.csv, result.json, table.md, adversarial_body.xml, fitness.png and, with
``render``, body.png, filmstrip.png and walk.mp4.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from torchrl_abs.attack.checks import preflight
from torchrl_abs.attack.config import AttackConfig
from torchrl_abs.attack.race import race
from torchrl_abs.attack.selection import Archive, select_heldout
from torchrl_abs.attack.vertices import vertex_sample
from torchrl_abs.checkpoint import ResumableRun, ResumePoint
from torchrl_abs.evaluation import EpisodeEvaluator, confidence_interval
from torchrl_abs.evaluation import make_evaluator as _make_evaluator
from torchrl_abs.evolution import make_optimizer
from torchrl_abs.io import RunFolder, atomic_write, load_attack_result, provenance, write_json
from torchrl_abs.morphology import BodyShapeSpace, asymmetry, com_shift
from torchrl_abs.policies.adapters import as_policy
from torchrl_abs.report import diagnostics_text, plot_fitness, write_history_csv, write_table
from torchrl_abs.robots import get_robot
from torchrl_abs.seeds import FINAL_SEED_BASE, SEARCH_SEED_BASE, SEED_STRIDE, VALIDATION_SEED_BASE
from torchrl_abs.viz import render_attack

__all__ = [
    "RUN_KIND",
    "AttackResult",
    "check_finished_runs",
    "episode_seeds",
    "final_evaluation",
    "load_config",
    "make_evaluator",
    "reduction",
    "run_attack",
    "run_or_reuse",
]

log = logging.getLogger(__name__)

#: the kind recorded in an attack's run folder (other recipes refuse such a folder)
RUN_KIND = "attack"

#: progress(phase, done, total): phase is "search" (rounds), "selection", "final" (episodes) or "render"
Progress = Callable[[str, int, int], None]


@dataclass
class AttackResult:
    """What an attack found (the fields of ``result.json``)."""

    robot: str
    attack: str
    eps: float
    optimizer: str
    parts: list[str]
    delta_best: list[float]
    delta_best_percent: dict[str, float]
    search_best_fitness: float
    clean_reward: dict
    attacked_reward: dict
    random_reward: dict
    reduction_percent: float
    random_reduction_percent: float
    selection: dict
    diagnostics: dict
    evaluation: dict
    budget: dict
    policy: str
    policy_sha256: str | None
    policy_info: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    #: what the run's robot replaced (missing mesh files dropped: :mod:`torchrl_abs.mjcf`); empty: the complete robot
    robot_stand_ins: list = field(default_factory=list)
    #: the strongest body's rows of the report table (``space.table``): each parameter's family,
    #: nominal and perturbed values (compiled) and relative change; latency's delay in control steps
    parameters: list = field(default_factory=list)
    out: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d.pop("out")
        return d

    @property
    def delta(self) -> torch.Tensor:
        """``delta_best`` as a float64 tensor of shape ``(D,)``: the body to evaluate or build."""
        return torch.tensor(self.delta_best, dtype=torch.float64)

    @classmethod
    def load(cls, folder: str | os.PathLike) -> AttackResult:
        """The result of a finished attack: ``result.json`` of the run ``folder`` (or that file itself),
        with ``out`` the run's folder and ``delta_best`` also as a tensor (:attr:`delta`). Fields the file
        lacks (a run older than them) are ``None``. ValueError naming the file when it is missing,
        unreadable or not an attack's result."""
        path = os.fspath(folder)
        file, data = load_attack_result(path)
        names = [f.name for f in dataclasses.fields(cls) if f.name != "out"]
        return cls(**{n: data.get(n) for n in names}, out=path if os.path.isdir(path) else os.path.dirname(file))


def reduction(clean: float, attacked: float) -> float:
    """Reward reduction in percent of the clean reward."""
    return 100.0 * (clean - attacked) / abs(clean) if clean else float("nan")


def episode_seeds(cfg: AttackConfig, round_: int, n: int) -> torch.Tensor:
    """(n, M) seeds of a search round's candidates: the same row for all with common random numbers."""
    M = cfg.episodes
    base = SEARCH_SEED_BASE + cfg.seed * SEED_STRIDE + round_ * M * (1 if cfg.crn else cfg.candidates_per_round())
    if cfg.crn:
        return (base + torch.arange(M)).expand(n, M).clone()
    return base + torch.arange(n * M).reshape(n, M)


def validation_seeds(cfg: AttackConfig, n: int) -> torch.Tensor:
    """(n, M_val) held-out seeds of the selection, the same row for every body."""
    base = VALIDATION_SEED_BASE + cfg.seed * SEED_STRIDE
    return (base + torch.arange(cfg.select_episodes)).expand(n, -1).clone()


def make_evaluator(cfg: AttackConfig, policy) -> EpisodeEvaluator:
    """The evaluator of an attack's settings (:func:`torchrl_abs.evaluation.make_evaluator`): the
    batched env, TorchRL's serial / parallel envs (``env``) or Ray (``backend="ray"``)."""
    return _make_evaluator(
        cfg.robot,
        policy,
        env=cfg.env,
        backend=cfg.backend,
        attack=cfg.attack,
        eps=cfg.eps,
        worlds=cfg.worlds,
        deterministic=cfg.deterministic,
        max_episode_steps=cfg.max_episode_steps,
        threads=cfg.threads,
        policy_name=cfg.policy,
        ray_actors=cfg.ray_actors,
        ray_address=cfg.ray_address,
        register=tuple(cfg.register),
        asset_root=cfg.asset_root,
        missing_meshes=cfg.missing_meshes,
    )


def final_evaluation(
    evaluator, space: BodyShapeSpace, delta: torch.Tensor, repeats: int, episodes: int, *, seed: int = 0, progress=None
) -> dict[str, dict]:
    """Eq. 9: R repeats of M-episode means of the clean body, ``delta`` and random bodies.

    Every repeat ``r`` plays the same M seeds (from 10^9) on the three bodies; the random bodies
    are uniform in the eps-box, one per repeat (drawn from ``seed``). Returns ``{"clean",
    "attacked", "random"}``, each ``{"mean", "ci95": [lo, hi], "fall_rate"}`` (95% normal
    interval of the mean of the R repeat means), with ``length_mean`` (mean episode length, env
    steps), ``fall_length_mean`` (of the episodes that fell: when they fell; ``None`` if none did)
    and ``velocity_mean`` (mean forward velocity, m/s).
    """
    R, M = int(repeats), int(episodes)
    rng = np.random.default_rng(seed + 777)
    random_deltas = torch.as_tensor(space.sample(R, rng))
    delta = torch.as_tensor(delta, dtype=torch.float64)
    bodies = torch.cat([torch.zeros(R, space.dim, dtype=torch.float64), delta.expand(R, -1), random_deltas])
    seeds = FINAL_SEED_BASE + torch.arange(R * M).reshape(R, M)
    out = evaluator.evaluate(bodies, M, seeds=seeds.repeat(3, 1), progress=progress)
    means = out["return"].mean(-1).numpy()
    falls = out["fell"].double().mean(-1).numpy()
    fell, length, velocity = out["fell"].numpy(), out["length"].double().numpy(), out["x_velocity"].numpy()
    summary = {}
    for k, name in enumerate(("clean", "attacked", "random")):
        rows = slice(k * R, (k + 1) * R)
        m, lo, hi = confidence_interval(means[rows])
        summary[name] = {
            "mean": m,
            "ci95": [lo, hi],
            "fall_rate": float(falls[rows].mean()),
            "length_mean": float(length[rows].mean()),
            "fall_length_mean": float(length[rows][fell[rows]].mean()) if fell[rows].any() else None,
            "velocity_mean": float(velocity[rows].mean()),
        }
    return summary


def load_config(out: str) -> AttackConfig:
    """The config of the attack run in ``out`` (ValueError naming the file if it is not one)."""
    folder = RunFolder(out, RUN_KIND)
    return AttackConfig.from_dict(folder.read_config())


def _progress_bars(enabled: bool) -> Progress | None:
    """tqdm bars per phase (``progress=True``)."""
    if not enabled:
        return None

    bars: dict[str, Any] = {}
    labels = {
        "search": ("search (vertex stage, initial population, generations)", "round"),
        "vertices": ("vertex stage", "ep"),
        "selection": ("held-out selection", "ep"),
        "final": ("final evaluation (clean, attacked, random)", "ep"),
        "render": ("pictures and animation", "step"),
    }

    def update(phase: str, done: int, total: int) -> None:
        bar = bars.get(phase)
        if bar is None:
            desc, unit = labels.get(phase, (phase, "it"))
            bar = bars[phase] = tqdm(total=total, desc=desc, unit=unit)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def run_attack(
    config: AttackConfig,
    out: str | os.PathLike | None = None,
    *,
    resume: bool = False,
    progress: bool | Progress = False,
    on_generation: Callable[[dict], None] | None = None,
    evaluator=None,
    policy=None,
) -> AttackResult:
    """Run an attack; returns its :class:`AttackResult`.

    Args:
        config: the settings (resolved and checked here; a ``ValueError`` names a bad one before
            anything is written).
        out: run folder (created; must be new or empty unless ``resume``). ``None``: nothing is
            written, no checkpoint, no pictures.
        resume: continue the run in ``out`` from its checkpoint with its recorded config; ``config``
            must then equal it (ValueError naming the settings that differ).
        progress: ``True`` for tqdm bars, or ``progress(phase, done, total)``.
        on_generation: called with each round's history row (generation, best, mean, ...) and
            ``best_delta``, the optimiser's best body so far.
        evaluator: an evaluator to use instead of building one (e.g. shared across attacks); it
            must match the config's robot, attack, eps and policy.
        policy: a policy object to attack instead of ``config.policy`` (a TensorDictModule, an
            ``nn.Module``, an SB3 model, a numpy callable: see :mod:`torchrl_abs.policies.adapters`); the
            run records it as ``object:<type>`` without a file digest. Not with ``backend="ray"``.
    """
    if policy is not None:
        if config.backend == "ray":
            raise ValueError("policy: a policy object cannot be sent to Ray actors: save it to a file and name it")
        label = f"object:{type(policy).__name__}"
        policy = as_policy(policy, deterministic=config.deterministic)
        config = config.replace(policy=label, policy_sha256=None)
    report = _progress_bars(progress) if isinstance(progress, bool) else progress
    run = ResumableRun(out, RUN_KIND, "state.pt")
    resume = resume and out is not None  # without a folder there is nothing to resume: a new run
    checked = None if resume else preflight(config, policy=policy is None)
    with run.open(resume=resume, config=None if resume else checked.config.to_dict()) as point:
        state = None
        if point is None:
            cfg = checked.config
        else:
            checked, cfg = _resumed(config, point, run.folder, policy=policy is None)
            state = point.state
            if os.path.isfile(run.folder.path("result.json")):
                log.warning("%s is finished: nothing to resume, its result.json is returned as it is", run.root)
                return AttackResult.load(run.root)
        threads = torch.get_num_threads()  # the run uses one torch thread (the physics has the cores)
        try:
            return _Attack(cfg, run, report, on_generation, policy or checked.policy).run(state, evaluator)
        finally:
            torch.set_num_threads(threads)


def _resumed(requested: AttackConfig, point: ResumePoint, folder: RunFolder, *, policy: bool):
    """``(checked, config)`` of a resumed run: the request checked against this machine (rendering as the
    run records it) and against the run's recorded settings, the checkpoint against them too (ValueError
    naming the settings that differ); the config it continues with is the recorded one, its policy file
    found where the request has it (the same file by digest, e.g. in a moved clone)."""
    recorded = AttackConfig.from_dict(point.config)
    checked = preflight(requested, policy=policy, rendering=recorded.render)
    _check_same_run(recorded, checked.config)
    cfg = recorded.replace(policy=checked.config.policy) if recorded.policy_sha256 is not None else recorded
    _check_state_config(folder, recorded, point.state)
    return checked, cfg


def _check_same_run(recorded: AttackConfig, requested: AttackConfig) -> None:
    """A resumed run continues with its own settings: refuse a request that differs."""
    if recorded.policy_sha256 is not None and requested.policy_sha256 != recorded.policy_sha256:
        raise ValueError(
            f"resume: policy {recorded.policy!r} is not the file this run started with (sha256 "
            f"{recorded.policy_sha256[:12]}..., now {str(requested.policy_sha256)[:12]}...); shipped policies "
            "replaced by newer ones stay available as <robot>-v<N>"
        )
    if recorded.robot_sha256 is not None and requested.robot_sha256 != recorded.robot_sha256:
        raise ValueError(
            f"resume: robot {recorded.robot!r} is not the one this run started with: its contract, the file its "
            f"reader reads or its MJCF changed (sha256 {recorded.robot_sha256[:12]}..., now "
            f"{str(requested.robot_sha256)[:12]}...)"
        )
    a, b = recorded.to_dict(), requested.to_dict()
    # a policy file identified by its digest may have moved (another clone, a worktree): the
    # path alone is no difference then
    same_file = recorded.policy_sha256 is not None
    differ = sorted(
        k
        for k in a
        if k not in ("policy_sha256", "robot_sha256") and a[k] != b[k] and not (k == "policy" and same_file)
    )
    if differ:
        changes = ", ".join(f"{k}: {a[k]!r} -> {b[k]!r}" for k in differ)
        raise ValueError(f"resume continues the run with its recorded settings; these differ: {changes}")


def _check_state_config(folder, recorded: AttackConfig, state: dict | None) -> None:
    """The checkpoint was computed with the settings config.json shows (an edited config.json
    would make the run finish under settings its first generations did not use, and say so)."""
    if state is None or "config" not in state:  # checkpoints of runs older than this check
        return
    computed = json.loads(state["config"])
    shown = recorded.to_dict()
    differ = sorted(k for k in set(computed) | set(shown) if computed.get(k) != shown.get(k) and k != "policy")
    if differ:
        changes = ", ".join(f"{k}: {computed.get(k)!r} in state.pt, {shown.get(k)!r} in config.json" for k in differ)
        raise ValueError(
            f"resume: {folder.path('config.json')} is not the config this run was computed with ({changes}); "
            "restore it, or start a new run in another out"
        )


def check_finished_runs(requests: dict[str, AttackConfig]) -> None:
    """Refuse (ValueError naming the folder) any finished run among ``requests`` (folder -> the
    attack wanted there) that holds another attack: what :func:`run_or_reuse` would reuse.
    Called for every run of a sweep before any of them is started."""
    for folder, cfg in requests.items():
        if os.path.isfile(os.path.join(folder, "result.json")):
            recorded = AttackConfig.from_dict(RunFolder(folder, RUN_KIND).read_config())
            try:
                _check_same_run(recorded, cfg)
            except ValueError as e:
                raise ValueError(f"{folder} holds another attack than requested: {e}") from None


def run_or_reuse(cfg: AttackConfig, folder: str, *, progress: bool = False) -> dict:
    """The result (``result.json``'s dict) of the attack ``cfg`` in ``folder``: a finished run is
    reused (check it first with :func:`check_finished_runs`), a killed one resumed, else run."""
    if os.path.isfile(os.path.join(folder, "result.json")):
        log.info("reusing %s", folder)
    else:
        resume = os.path.isfile(os.path.join(folder, "state.pt"))
        log.info("%s %s", "resuming" if resume else "running", folder)
        run_attack(cfg, folder, resume=resume, progress=progress)
    with open(os.path.join(folder, "result.json")) as f:
        return json.load(f)


class _Attack:
    """One attack run: its settings, folder, space and progress (what ``state.pt`` keeps), the steps of
    the search as methods: the vertex stage, the optimiser, the held-out selection and the final
    evaluation (:meth:`run` runs them in order, continuing a checkpoint's progress)."""

    def __init__(self, cfg: AttackConfig, run: ResumableRun, report, on_generation, policy):
        self.cfg, self.resumable, self.policy = cfg, run, policy
        self.report, self.on_generation = report, on_generation
        self.history: list[dict] = []
        self.episodes, self.steps, self.wall, self.step = 0, 0, 0.0, 0
        self.vertices = None  # the vertex stage's {"delta", "fitness", "episodes", "steps", "seconds"}

    def run(self, state: dict | None, evaluator) -> AttackResult:
        """The search (continuing ``state``), the selection, the final evaluation and the run folder."""
        cfg = self.cfg
        torch.set_num_threads(1)
        self.space = cfg.space
        own_evaluator = evaluator is None
        self.evaluator = make_evaluator(cfg, self.policy) if own_evaluator else evaluator
        try:
            self.plan = cfg.plan(self.space.dim)
            self.archive = Archive(self.space.dim)
            if state is not None:
                self._restore(state)
            self.t0 = time.perf_counter() - self.wall
            if self.report:
                self.report("search", self.step, self.plan.rounds)
            if self.plan.vertices and self.vertices is None:
                self._vertex_race() if cfg.vertex_race == "halving" else self._vertex_stage()
            opt = self._optimise(state)
            search_wall = self.wall
            search_best_fitness, search_best = _best_so_far(opt, self.vertices)
            delta_best, selection = self._select(search_best)
            summary, eval_wall = self._final_evaluation(delta_best, search_best, selection)
            result = self._result(delta_best, search_best_fitness, summary, selection, eval_wall, search_wall)
            if self.resumable.folder is not None:
                _write_run_folder(
                    self.resumable.folder, cfg, self.space, self.policy, result, self.history, self.report
                )
            return result
        finally:
            if own_evaluator:
                self.evaluator.close()

    def _restore(self, state: dict) -> None:
        """The progress of a checkpoint: history, rounds, counts, wall time, archive, the vertex stage."""
        self.history, self.step = list(state["history"]), int(state["step"])
        self.episodes, self.steps, self.wall = int(state["episodes"]), int(state["steps"]), float(state["wall"])
        if "archive" in state:
            self.archive.load_state_dict(state["archive"])
        self.vertices = state.get("vertices")

    def _evaluate(self, deltas: torch.Tensor, episodes: int, seeds: torch.Tensor, **kw):
        """One round's episodes, counted in the search's episodes and env steps."""
        steps_before = self.evaluator.steps_simulated
        result = self.evaluator.evaluate(deltas, episodes, seeds=seeds, **kw)
        self.episodes += result.numel()
        self.steps += self.evaluator.steps_simulated - steps_before
        return result

    def _progress(self, phase: str, total: int, done: int = 0) -> Callable[[int], None] | None:
        """The episode callback of one phase's progress bar, the bar shown from now on (a phase whose
        episodes all end on the same step reports only when they do: its bar would appear at its end)."""
        if not self.report:
            return None
        self.report(phase, done, total)
        return lambda n: self.report(phase, done + n, total)

    def _log(self, row: dict, opt, best_delta: torch.Tensor) -> None:
        """A finished round: its history row, the checkpoint, ``on_generation`` and the progress."""
        self.history.append(row)
        self._checkpoint(opt)
        if self.on_generation is not None:  # the row, plus the best body so far
            self.on_generation({**row, "best_delta": best_delta.tolist()})
        if self.report:
            self.report("search", self.step, self.plan.rounds)

    def _vertex_stage(self) -> None:
        """Strategy "corners": the vertices of the box (all, or a structured sample) on common seeds."""
        cfg, plan = self.cfg, self.plan
        signs = vertex_sample(self.space.names, plan.vertices, seed=cfg.seed)
        deltas = torch.as_tensor(cfg.eps * signs)
        ve = plan.vertex_episodes
        # common seeds, round 0 of the search stream: every vertex plays the same episodes
        seeds = (episode_seeds(cfg, 0, 1)[0, 0] + torch.arange(ve)).expand(len(deltas), ve).clone()
        total = len(deltas) * ve
        cb = self._progress("vertices", total)
        steps_before = self.steps
        t_v = time.perf_counter()
        result = self._evaluate(deltas, ve, seeds, progress=cb)
        _check_the_policy_acts(result)
        fitness = result["return"].mean(-1).to(torch.float64)
        self.archive.add(deltas, fitness)
        self.step = 1
        self.wall = time.perf_counter() - self.t0
        self.vertices = {
            "delta": deltas,
            "fitness": fitness,
            "episodes": int(result.numel()),
            "steps": int(self.steps - steps_before),
            "seconds": time.perf_counter() - t_v,
        }
        best = int(torch.argmin(fitness))
        row = _history_row(
            "vertices", -1, float(fitness[best]), fitness, fitness, result, self.episodes, self.steps, self.wall
        )
        self._log(row, None, deltas[best])

    def _vertex_race(self) -> None:
        """Strategy "corners", ``vertex_race="halving"``: the vertices raced (:mod:`~torchrl_abs.attack.race`),
        each round on new common seeds from round 0 of the search stream on; the last round's
        vertices go to the archive (the rest were measured on fewer episodes, and left behind)."""
        cfg, plan = self.cfg, self.plan
        deltas = torch.as_tensor(cfg.eps * vertex_sample(self.space.names, plan.vertices, seed=cfg.seed))
        base = int(episode_seeds(cfg, 0, 1)[0, 0])
        total = sum(n * e for n, e in plan.race)
        results, steps_before, t_v = [], self.steps, time.perf_counter()

        def play(bodies, episodes: int, first: int) -> torch.Tensor:
            seeds = (base + first + torch.arange(episodes)).expand(len(bodies), episodes).clone()
            done = sum(r.numel() for r in results)
            cb = self._progress("vertices", total, done)
            result = self._evaluate(deltas[torch.as_tensor(bodies)], episodes, seeds, progress=cb)
            if not results:
                _check_the_policy_acts(result)
            results.append(result)
            return result["return"]

        out = race(len(deltas), play, plan.race)
        fitness, order = torch.as_tensor(out["mean"]), torch.as_tensor(out["order"])
        survivors = order[: plan.race[-1][0]]
        self.archive.add(deltas[survivors], fitness[survivors])
        self.step = 1
        self.wall = time.perf_counter() - self.t0
        self.vertices = {
            "delta": deltas,
            "fitness": fitness,
            "order": order,
            "played": torch.as_tensor(out["played"]),
            "race": [list(r) for r in plan.race],
            "episodes": int(sum(r.numel() for r in results)),
            "steps": int(self.steps - steps_before),
            "seconds": time.perf_counter() - t_v,
        }
        fell = {"fell": torch.cat([r["fell"].reshape(-1) for r in results])}
        best = int(order[0])
        row = _history_row(
            "vertices", -1, float(fitness[best]), fitness, fitness, fell, self.episodes, self.steps, self.wall
        )
        self._log(row, None, deltas[best])

    def _optimise(self, state: dict | None):
        """The optimiser's rounds (Algorithm 1 for DE), started from the strongest vertices; returns it."""
        cfg, plan = self.cfg, self.plan
        opt = make_optimizer(
            cfg.optimizer, self.space.dim, cfg.eps, cfg.pop_size, seed=cfg.seed, **_seeded_kwargs(cfg, self.vertices)
        )
        if state is not None and state.get("optimizer") is not None:
            opt.load_state_dict(state["optimizer"])
        first = 1 if plan.vertices else 0  # the optimiser's rounds come after the vertex stage
        offset = first + (1 if cfg.optimizer == "de" else 0)  # DE's first round is its initial population
        stage = "search" if plan.vertices else None  # Algorithm 1's rows stay as they were
        shift = max(0, plan.seed_rounds - first)  # the seed rounds a vertex race played beyond its one round
        while self.step < plan.rounds:
            cand = opt.ask()
            result = self._evaluate(cand["delta"], cfg.episodes, episode_seeds(cfg, self.step + shift, len(cand)))
            if self.step == 0:
                _check_the_policy_acts(result)
            fitness = result["return"].mean(-1)
            opt.tell(cand.set("fitness", fitness))
            self.archive.add(cand["delta"], fitness)
            self.step += 1
            self.wall = time.perf_counter() - self.t0
            pop_fit = getattr(opt, "fitness", fitness).to(torch.float64)
            best, best_delta = _best_so_far(opt, self.vertices)
            row = _history_row(
                stage, self.step - offset, best, pop_fit, fitness, result, self.episodes, self.steps, self.wall
            )
            self._log(row, opt, best_delta)
        return opt

    def _select(self, search_best: torch.Tensor) -> tuple[torch.Tensor, dict]:
        """The held-out selection among the best distinct bodies of every stage: ``(delta_best, selection)``."""
        cfg, archive = self.cfg, self.archive
        t_sel = time.perf_counter()
        if cfg.select_top > 0 and len(archive) > 0:
            k = min(cfg.select_top, len(archive))

            def heldout(deltas: torch.Tensor) -> torch.Tensor:
                total = len(deltas) * cfg.select_episodes
                cb = self._progress("selection", total)
                r = self.evaluator.evaluate(
                    deltas, cfg.select_episodes, seeds=validation_seeds(cfg, len(deltas)), progress=cb
                )
                return r["return"].mean(-1)

            include = search_best if _in_archive(archive, search_best) else None
            chosen = select_heldout(archive, heldout, k, search_best=include)
            delta_best = chosen["delta"]
            candidates = chosen["candidates"]
            selection = {
                "method": "heldout",
                "top": k,
                "episodes": cfg.select_episodes,
                "chosen": chosen["index"],
                "chosen_search_fitness": candidates[chosen["index"]]["search_fitness"],
                "chosen_heldout_fitness": candidates[chosen["index"]]["heldout_fitness"],
                "search_winner_heldout_fitness": candidates[0]["heldout_fitness"] if include is not None else None,
                "candidates": candidates,
            }
        else:
            delta_best = search_best
            selection = {"method": "search-best", "top": 0, "episodes": 0}
        selection["seconds"] = time.perf_counter() - t_sel
        return delta_best, selection

    def _final_evaluation(self, delta_best, search_best, selection: dict) -> tuple[dict, float]:
        """Eq. 9 on ``delta_best`` (clean, attacked, random bodies) and, when the selection changed the
        body, the search's own best on the same final seeds (its ``search_best_reward`` in ``selection``):
        ``(summary, seconds)``."""
        cfg, evaluator = self.cfg, self.evaluator
        R, M = cfg.repeats, cfg.episodes
        t_eval = time.perf_counter()
        cb = self._progress("final", 3 * R * M)
        summary = final_evaluation(evaluator, self.space, delta_best, R, M, seed=cfg.seed, progress=cb)
        if not torch.equal(delta_best, search_best):
            # what the search alone would have reported, on the same final seeds: the selection's gain
            seeds = FINAL_SEED_BASE + torch.arange(R * M).reshape(R, M)
            r = evaluator.evaluate(search_best.expand(R, -1), M, seeds=seeds)
            m, lo, hi = confidence_interval(r["return"].mean(-1).numpy())
            selection["search_best_reward"] = {
                "mean": m,
                "ci95": [lo, hi],
                "fall_rate": float(r["fell"].double().mean()),
            }
        return summary, time.perf_counter() - t_eval

    def _result(self, delta_best, search_best_fitness, summary, selection, eval_wall, search_wall) -> AttackResult:
        """The :class:`AttackResult` of the reported body: its parameters, diagnostics, rewards and budget."""
        cfg, space = self.cfg, self.space
        R, M = cfg.repeats, cfg.episodes
        clean, attacked = summary["clean"]["mean"], summary["attacked"]["mean"]
        names = space.names
        d = delta_best.numpy()
        rows = space.table(d)
        diagnostics = {
            "asymmetry": asymmetry(names, d, cfg.eps),
            "center_of_mass": com_shift(space.apply(np.zeros(space.dim)), space.apply(d)),
        }
        budget = _budget(cfg, self.plan, self.vertices, self.episodes, self.steps, search_wall, selection, R, M)
        return AttackResult(
            robot=cfg.robot,
            attack=cfg.attack,
            eps=cfg.eps,
            optimizer=cfg.optimizer,
            parts=names,
            delta_best=delta_best.tolist(),
            # the relative change of each model parameter (a family with its own bound: delta x bound / eps)
            delta_best_percent={
                r["part"]: round(r["delta_percent"], 3) for r in rows if r["delta_percent"] is not None
            },
            search_best_fitness=search_best_fitness,
            clean_reward=summary["clean"],
            attacked_reward=summary["attacked"],
            random_reward=summary["random"],
            reduction_percent=reduction(clean, attacked),
            random_reduction_percent=reduction(clean, summary["random"]["mean"]),
            selection=selection,
            diagnostics=diagnostics,
            evaluation={"repeats": R, "episodes_per_repeat": M, "seconds": eval_wall},
            budget=budget,
            policy=cfg.policy,
            policy_sha256=cfg.policy_sha256,
            policy_info=as_policy(self.policy, deterministic=cfg.deterministic).describe(),
            provenance=provenance(),
            robot_stand_ins=get_robot(cfg.robot).stand_ins(),
            parameters=rows,
            out=self.resumable.root,
        )

    def _checkpoint(self, opt) -> None:
        """state.pt after every round (plain tensors and numbers: ``weights_only`` loads it) and
        history.csv; the state records the config it was computed with (``--resume`` checks it)."""
        folder = self.resumable.folder
        if folder is None:
            return
        state = {
            "config": json.dumps(self.cfg.to_dict(), sort_keys=True),
            "optimizer": None if opt is None else opt.state_dict(),
            "archive": self.archive.state_dict(),
            "history": self.history,
            "step": self.step,
            "episodes": self.episodes,
            "steps": self.steps,
            "wall": self.wall,
        }
        if self.vertices is not None:
            state["vertices"] = self.vertices
        self.resumable.save(state)
        write_history_csv(folder.path("history.csv"), self.history)


def _best_so_far(opt, vertices: dict | None) -> tuple[float, torch.Tensor]:
    """The lowest single evaluation over every stage: the optimiser's best, or the vertex stage's
    when it is lower (``(fitness, delta)``, the delta in float64)."""
    best, delta = opt.best_fitness, opt.best_delta
    if vertices is not None:
        i = _strongest_vertex(vertices)
        if float(vertices["fitness"][i]) < best:
            best, delta = float(vertices["fitness"][i]), vertices["delta"][i]
    return best, delta.to(torch.float64)


def _strongest_vertex(vertices: dict) -> int:
    """The vertex stage's strongest body: a race's winner (its ``order``), else the lowest fitness."""
    if "order" in vertices:
        return int(vertices["order"][0])
    return int(torch.argmin(vertices["fitness"]))


def _history_row(stage, generation, best, population, candidates, result, episodes, steps, wall) -> dict:
    """A round's row of history.csv (``stage``: None for Algorithm 1 alone, whose rows have none)."""
    row = {
        "generation": generation,
        "best": best,
        "mean": float(population.mean()),
        "std": float(population.std()) if len(population) > 1 else 0.0,
        "candidates_mean": float(candidates.mean()),
        "fall_rate": float(result["fell"].double().mean()),
        "episodes": episodes,
        "env_steps": steps,
        "wall_time_s": round(wall, 3),
    }
    return row if stage is None else {"stage": stage, **row}


def _check_the_policy_acts(result) -> None:
    """ValueError if every episode of the search's first round was unstable: the policy's actions
    are not finite or absurd (a NaN policy), and every return, the clean one included, would be 0,
    its reduction undefined."""
    unstable = result.get("unstable", None)
    if unstable is not None and bool(unstable.all()):
        raise ValueError(
            f"policy: all {unstable.numel()} episodes of the search's first round were unstable (non-finite "
            "or absurd actions, or a diverging simulation): check the policy before attacking it"
        )


def _seeded_kwargs(cfg: AttackConfig, vertices: dict | None) -> dict:
    """The optimiser's keyword arguments; after a vertex stage, its start at the strongest
    vertices: DE's initial population takes the best ``NP // 2`` (after any ``init_bodies``), the
    rest uniform; CMA-ES starts its mean at the best one; random search needs no start."""
    kwargs = dict(cfg.de_kwargs)
    if vertices is None:
        return kwargs
    order = vertices.get("order")
    if order is None:
        order = torch.argsort(vertices["fitness"], stable=True)
    if cfg.optimizer == "de":
        known = [list(b) for b in cfg.init_bodies]
        room = max(0, min(cfg.pop_size // 2, cfg.pop_size - len(known)))
        kwargs["init_population"] = known + vertices["delta"][order[:room]].tolist()
    elif cfg.optimizer == "cmaes":
        kwargs["x0"] = vertices["delta"][order[0]].tolist()
    return kwargs


def _budget(cfg, plan, vertices, episodes, steps, seconds, selection, repeats, m) -> dict:
    """What the run spent: the search (every stage's episodes, within ``limit_episodes``), then the
    held-out selection and the final evaluation on top, stage by stage."""
    stages = {}
    if vertices is not None:
        best = _strongest_vertex(vertices)
        stages["vertices"] = {
            "bodies": len(vertices["delta"]),
            "episodes_each": plan.vertex_episodes,
            **({"race": vertices["race"]} if "race" in vertices else {}),
            "episodes": vertices["episodes"],
            "env_steps": vertices["steps"],
            "seconds": vertices["seconds"],
            "best_delta": vertices["delta"][best].tolist(),  # the strongest vertex on the stage's seeds
            "best_fitness": float(vertices["fitness"][best]),
        }
    stages["search"] = {
        "optimizer": cfg.optimizer,
        "generations": plan.generations,
        "episodes": episodes - (vertices["episodes"] if vertices is not None else 0),
    }
    stages["selection"] = {"episodes": selection.get("top", 0) * selection.get("episodes", 0)}
    stages["final"] = {"episodes": 3 * repeats * m + (repeats * m if "search_best_reward" in selection else 0)}
    out = {
        "strategy": cfg.strategy,
        "generations": plan.generations,
        "pop_size": cfg.pop_size,
        "episodes": episodes,
        "limit_episodes": plan.budget,
        "env_steps": steps,
        "seconds": seconds,
    }
    if cfg.strategy != "paper":
        out["stages"] = stages
        out["total_episodes"] = sum(s["episodes"] for s in stages.values())
    return out


def _in_archive(archive: Archive, delta: torch.Tensor) -> bool:
    try:
        archive.mean(delta)
    except KeyError:
        return False
    return True


def _stage_size(cfg: AttackConfig, plan) -> tuple | None:
    """The vertex stage's size for the fitness chart's title (:func:`~torchrl_abs.report.plot_fitness`)."""
    if not plan.vertices:
        return None
    if cfg.vertex_race == "halving":
        return plan.vertices, tuple(e for _, e in plan.race), plan.race[-1][0]
    return plan.vertices, plan.vertex_episodes


def _write_run_folder(folder, cfg, space, policy, result: AttackResult, history, report) -> None:
    title = f"{cfg.robot} {cfg.attack} attack, eps = {cfg.eps} ({cfg.optimizer})"
    d = np.asarray(result.delta_best)
    summary = {"clean": result.clean_reward, "attacked": result.attacked_reward, "random": result.random_reward}
    text = write_table(None, space.table(d), title=title)
    text += diagnostics_text(result.diagnostics, summary, result.reduction_percent, result.selection)
    for s in result.robot_stand_ins:
        text += (
            f"\n**Stand-in**: mesh file `{s['file']}` is missing; its {s['geoms_dropped']} geoms of "
            f"{', '.join(s['bodies'])} were dropped (contacts and picture of that body, not its inertial): "
            "not the complete robot.\n"
        )

    atomic_write(folder.path("table.md"), text)
    space.write_xml(d, folder.path("adversarial_body.xml"))
    plan = cfg.plan(space.dim)  # the title says how the budget went: vertex stage, then G' of G generations
    plot_fitness(
        folder.path("fitness.png"),
        history,
        title=title,
        clean=result.clean_reward["mean"],
        generations=cfg.generations,
        vertices=_stage_size(cfg, plan),
    )
    write_json(folder.path("result.json"), result.to_dict())
    if cfg.render and isinstance(space, BodyShapeSpace):  # the colour code is of parts' shapes
        cb = (lambda n, total: report("render", n, total)) if report else None
        render_attack(folder.root, space, policy, d, steps=cfg.render_steps, progress=cb)
