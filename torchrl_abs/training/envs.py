"""The envs a training run collects from and evaluates on, and its TorchRL logger."""

from __future__ import annotations

import contextlib
import functools
import os
import signal
import threading

from torchrl.envs import EnvBase, EnvCreator, GymEnv, ParallelEnv, SerialEnv, TransformedEnv
from torchrl.record.loggers import CSVLogger, TensorboardLogger, WandbLogger

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.envs.worlds import route_mujoco_warnings
from torchrl_abs.evaluation.gym import deaf_to_ctrl_c
from torchrl_abs.robots import get_robot
from torchrl_abs.robust import BodyRandomization, BodySampler
from torchrl_abs.training.config import PPOConfig

__all__ = ["body_settings", "make_logger", "make_train_env"]


def make_train_env(cfg: PPOConfig, episode: dict, sampler: BodySampler | None = None) -> EnvBase:
    """The env training episodes are collected from (``--env``); ``episode``: the batched env's
    ``num_threads`` and ``max_episode_steps``, as for the evaluation env. With ``sampler``
    (``--morph uniform|adversarial``) every reset world gets a body drawn by it."""
    e = cfg.env
    if e.kind == "batched":
        if sampler is None:
            return MultiBodyEnv(cfg.robot, num_worlds=e.num_worlds, seed=cfg.seed, **episode)
        base = MultiBodyEnv(cfg.robot, num_worlds=e.num_worlds, seed=cfg.seed, **body_settings(cfg), **episode)
        return TransformedEnv(base, BodyRandomization(sampler))
    make = functools.partial(_make_gym_env, get_robot(cfg.robot).gym_id, e.max_episode_steps)
    if e.kind == "serial":
        env = make() if e.num_worlds == 1 else SerialEnv(e.num_worlds, make)
    else:
        env = ParallelEnv(e.num_worlds, EnvCreator(make))
        with _ctrl_c_ignored():  # the workers start deaf to Ctrl-C, before they import anything
            env.start()
    env.set_seed(cfg.seed)
    return env


@contextlib.contextmanager
def _ctrl_c_ignored():
    """SIGINT ignored while worker processes are spawned and import torch: a spawned interpreter
    keeps an ignored SIGINT ignored (Python installs its ``KeyboardInterrupt`` handler only over the
    default one), so a Ctrl-C then does not print a worker's traceback; the worker stays deaf to it
    (:func:`_make_gym_env`), the main process stops it. A Ctrl-C in those seconds is ignored: press
    it again once training has started. In the main thread only (where signal handlers are set)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def body_settings(cfg: PPOConfig) -> dict:
    """The batched env's body-shape settings of a run: its morph space, and the body observation."""
    m = cfg.morph
    if m.mode == "none":
        return {}
    return {"attack": m.attack, "eps": m.eps, "body_obs_scale": m.eps if m.observe_body else None}


def _make_gym_env(gym_id: str, max_episode_steps: int) -> GymEnv:
    """A GymEnv; in a ParallelEnv worker, first make the worker deaf to Ctrl-C: a terminal's
    SIGINT reaches the whole process group, and the main process stops the workers itself
    after its checkpoint (a worker killed by it would take the iteration down with it)."""
    deaf_to_ctrl_c()
    route_mujoco_warnings()  # not into a MUJOCO_LOG.TXT in the working directory
    return GymEnv(gym_id, max_episode_steps=max_episode_steps)


def make_logger(cfg: PPOConfig, out: str):
    """The TorchRL logger of ``--logger``, writing under ``out/logs``."""
    folder = os.path.join(out, "logs")
    if cfg.logger == "csv":
        return CSVLogger(exp_name="ppo", log_dir=folder)
    if cfg.logger == "tensorboard":
        return TensorboardLogger(exp_name="ppo", log_dir=folder)
    return WandbLogger(exp_name=f"ppo-{cfg.robot}", project="torchrl-abs", log_dir=folder)
