"""A training run in its folder: :func:`train` (the library call), :func:`train_ppo` (what
``ppo_train.py`` runs), resuming, ``--init-from`` and the training curve.

    >>> from torchrl_abs.training import PPOConfig, train
    >>> result = train(PPOConfig(robot="walker2d"), "runs/walker2d")  # doctest: +SKIP
    >>> result.policy_path  # doctest: +SKIP
    'runs/walker2d/policy.pt'
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from torchrl_abs.checkpoint import ResumableRun, ResumePoint, load_checkpoint
from torchrl_abs.io import RunFolder, write_json
from torchrl_abs.policies import save_policy
from torchrl_abs.report import pyplot, save_figure, write_csv
from torchrl_abs.training.config import PPOConfig
from torchrl_abs.training.envs import make_logger
from torchrl_abs.training.loop import DEFAULT, TrainResult, run_training

__all__ = ["INIT_MATCH", "RESUMABLE", "RUN_KIND", "load_init_state", "train", "train_ppo", "write_history"]

#: the kind recorded in a training run folder (other recipes refuse such a folder)
RUN_KIND = "ppo"
#: what ``--resume`` may change (the rest comes from the checkpoint): the length of the run
#: (the learning-rate and log-std schedules follow it) and the log-std cap.
RESUMABLE = ("total_frames", "final_log_std")


def train(
    cfg: PPOConfig,
    out: str | None = None,
    *,
    resume: bool = False,
    overrides: dict | None = None,
    sampler=DEFAULT,
    adversary=DEFAULT,
    progress_fn: Callable[[dict], None] | None = None,
    progress: bool = False,
) -> TrainResult:
    """Train a policy; returns it with its metrics (:class:`~torchrl_abs.training.loop.TrainResult`).

    Without ``out`` nothing is written: the policy lives in the result only. With ``out`` the run
    has its folder: ``config.json``, ``checkpoint.pt`` (every ``checkpoint_every`` iterations and
    on Ctrl-C), ``history.csv``, ``curve.png``, TorchRL logs and ``policy.pt`` (``result.policy_path``);
    ``resume`` continues a run there, ``overrides`` changes the settings of :data:`RESUMABLE`
    (each change is recorded). ``sampler``, ``adversary``, ``progress_fn``: as for
    :func:`~torchrl_abs.training.loop.run_training`. ValueError naming a bad setting, before
    anything is written.
    """
    run = ResumableRun(out, RUN_KIND, "checkpoint.pt")
    init, state, changes = None, None, []
    if not resume:  # a resumed run has the settings of its checkpoint (or config.json)
        cfg = cfg.validate()
        init = load_init_state(cfg, out)  # before anything is written
    with run.open(resume=resume, config=None if resume else cfg.to_dict()) as point:
        if point is not None:
            cfg, state = _resumed_config(point, overrides), point.state
            changes = point.changes
            run.record_config(cfg.to_dict())
            init = load_init_state(cfg, out) if state is None else None
        if out is None:
            return run_training(
                cfg, init=init, sampler=sampler, adversary=adversary, progress_fn=progress_fn, progress=progress
            )

        def checkpoint(payload: dict) -> None:
            run.save(payload)
            write_history(out, payload["history"])

        result = run_training(
            cfg,
            state=state,
            changes=changes,
            init=init,
            sampler=sampler,
            adversary=adversary,
            checkpoint_fn=checkpoint,
            logger=make_logger(cfg, out),
            progress_fn=progress_fn,
            progress=progress,
        )
        result.policy_path = os.path.join(out, "policy.pt")
        save_policy(
            result.policy_path, result.actor, result.spec, robot=cfg.robot, config=cfg.to_dict(), results=result.metrics
        )
        write_json(os.path.join(out, "results.json"), result.metrics)
        write_history(out, result.history, result.metrics)  # the curve with its final evaluation
        return result


def _resumed_config(point: ResumePoint, overrides: dict | None) -> PPOConfig:
    """The settings a resumed run continues with: its checkpoint's (config.json's when it stopped before
    its first checkpoint), with ``overrides`` of :data:`RESUMABLE` applied, validated; each change is
    recorded in ``point.changes`` as validated (``total_frames`` in whole batches)."""
    if point.state is None:  # stopped before its first checkpoint: start it again
        cfg = PPOConfig.from_dict(point.config).validate()
    else:
        cfg = PPOConfig.from_dict(point.state["config"])
    before = {}
    for name, new in (overrides or {}).items():  # the settings a resumed run may change; each is recorded
        if name not in RESUMABLE:
            raise ValueError(f"resume may change only {list(RESUMABLE)}, not {name!r}")
        if new is not None and new != cfg.get(name):
            before[name] = cfg.get(name)
            cfg.set(name, new)
    cfg.validate()
    iteration = point.state["iteration"] if point.state is not None else 0
    for name, old in before.items():
        if cfg.get(name) != old:
            point.change(name, old, cfg.get(name), iteration)
    return cfg


def train_ppo(
    cfg: PPOConfig,
    out: str,
    *,
    resume: bool = False,
    overrides: dict | None = None,
    progress: bool = False,
) -> dict:
    """:func:`train` in the run folder ``out``; returns the final evaluation results with
    ``policy_path`` and ``robot`` (what ``ppo_train.py`` prints)."""
    result = train(cfg, out, resume=resume, overrides=overrides, progress=progress)
    return {**result.metrics, "policy_path": result.policy_path, "robot": result.config.robot}


#: the settings a run started with --init-from must share with the run it starts from (the
#: network and what it observes; a run that observes its body may start from one that does not,
#: see :func:`widen_inputs`)
INIT_MATCH = ("robot", "hidden", "activation", "observe_body")


def load_init_state(cfg: PPOConfig, out: str | None) -> dict | None:
    """The checkpoint of ``cfg.init_from`` (``None`` without one), checked against ``cfg``: the same
    robot, network and observation, else ValueError naming the setting. A run that observes its
    body may start from one that does not (``"widen"``: :func:`widen_inputs`), not the reverse."""
    if cfg.init_from is None:
        return None
    src = cfg.init_from
    if os.path.basename(src) == "checkpoint.pt":
        src = os.path.dirname(src) or "."
    if out is not None and os.path.abspath(src) == os.path.abspath(out):
        raise ValueError(f"init_from {cfg.init_from} is this run's own folder: continue a run with --resume")
    if not os.path.isdir(src):
        raise ValueError(f"init_from {cfg.init_from} is not a training run folder (no such folder)")
    folder = RunFolder(src, RUN_KIND)
    if folder.recorded_kind() != RUN_KIND:
        raise ValueError(f"init_from {cfg.init_from} is not a training run folder (no ppo run.json)")
    try:
        state = load_checkpoint(folder, "checkpoint.pt")
    except ValueError as e:
        raise ValueError(f"init_from: {e}") from None

    def listed(config: PPOConfig) -> dict:  # as config.json shows them
        return {k: list(v) if isinstance(v, tuple) else v for k, v in config.flat().items()}

    theirs, mine = listed(PPOConfig.from_dict(state["config"])), listed(cfg)
    names = list(INIT_MATCH)
    widen = cfg.morph.observe_body and not theirs.get("observe_body", False)  # a blind run gets body inputs
    if widen:
        names.remove("observe_body")
    elif cfg.morph.observe_body:  # the body observation's layout and scale
        names += ["morph_attack", "morph_eps"]
    for name in names:
        if theirs.get(name) != mine[name]:
            raise ValueError(
                f"init_from {cfg.init_from} was trained with {name} {theirs.get(name)!r}; this run has "
                f"{mine[name]!r}: a run starts only from one with the same {', '.join(names)}"
            )
    return {
        "state": state,
        "info": {
            "path": cfg.init_from,
            "iteration": state["iteration"],
            "frames": state["frames"],
            "morph": theirs.get("morph", "none"),
        },
        "widen": widen,
    }


def write_history(out: str, history: list[dict], final: dict | None = None) -> None:
    """``history.csv`` and ``curve.png``: the training episodes' returns, the periodic evaluations
    and, given the run's results (``final``), its final evaluation, marked apart: the number the
    command line prints and ``results.json`` holds (the periodic ones run fewer episodes)."""
    write_csv(os.path.join(out, "history.csv"), history, sorted({k for row in history for k in row}))
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4))
    train = [(r["frames"], r["train/episode_return"]) for r in history if "train/episode_return" in r]
    evals = [(r["frames"], r["eval/return_mean"], r["eval/return_std"]) for r in history if "eval/return_mean" in r]
    if train:
        ax.plot(*zip(*train, strict=True), label="training episodes (mean return)", alpha=0.7)
    if evals:
        f_, m_, s_ = (np.array(v) for v in zip(*evals, strict=True))
        each = next((f" of {r['eval/episodes']} episodes" for r in reversed(history) if "eval/episodes" in r), "")
        ax.errorbar(f_, m_, yerr=s_, fmt="o-", capsize=3, label=f"periodic evaluations{each} (stochastic policy)")
    if final is not None:
        ax.errorbar(
            [final["frames"]],
            [final["return_mean"]],
            yerr=[final["return_std"]],
            fmt="*",
            markersize=14,
            color="C3",
            capsize=3,
            label=f"final evaluation, {final['episodes']} episodes: {final['return_mean']:.0f} (results.json)",
        )
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(os.path.basename(os.path.abspath(out)))
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save_figure(fig, os.path.join(out, "curve.png"), dpi=120)
    plt.close(fig)
