"""Command line of training (``recipes/ppo_train.py``): one flag per :class:`PPOConfig` setting.

    python recipes/ppo_train.py --robot walker2d                # tuned preset (about 45 min here)
    python recipes/ppo_train.py --robot ant --preset paper      # the paper's hyperparameters
    python recipes/ppo_train.py --robot walker2d --out runs/w --resume   # continue a killed run
    python recipes/ppo_train.py --robot walker2d --env parallel --num-worlds 8   # TorchRL ParallelEnv

The run folder gets: config.json, checkpoint.pt (every --checkpoint-every iterations),
history.csv and curve.png (training and evaluation returns), TorchRL logger output under
logs/, and at the end policy.pt: one file that ``torchrl_abs.load_policy(path)`` loads.
A thin command line over :func:`torchrl_abs.training.train`.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import os

from torchrl_abs.choices import ATTACKS, ENVS, INITS, MORPH_OPTIMIZERS, MORPHS
from torchrl_abs.cli import add_config_flags, guarded, parse, resume_hint
from torchrl_abs.training.config import (
    HYPERPARAMETER_PRESETS,
    PAPER_HYPERPARAMETERS,
    PPOConfig,
    flat_fields,
    preset_values,
    read_archive_body,
)

__all__ = ["config_from_args", "main", "make_parser"]

_CHOICES = {
    "preset": tuple(HYPERPARAMETER_PRESETS),
    "env": ENVS,
    "logger": ("csv", "tensorboard", "wandb"),
    "morph": MORPHS,
    "morph_attack": ATTACKS,
    "morph_optimizer": MORPH_OPTIMIZERS,
    "morph_init": INITS,
    "activation": ("tanh", "relu", "elu"),
}
_SPECIAL = {
    "hidden": {"type": int, "nargs": "+"},
    "final_log_std": {"type": float},
    "init_from": {"type": str, "metavar": "RUN"},
    "morph_init_bodies": {"flag": "--morph-init-body", "type": str, "nargs": "+", "metavar": "RESULT"},
}


def _show(v) -> str:
    if isinstance(v, tuple):
        return " ".join(map(str, v)) or "none"
    if isinstance(v, bool):
        return str(v).lower()
    return "none (off)" if v is None else str(v)


def _default_text(name: str, f: dataclasses.Field) -> str:
    """The effective default of a setting: the dataclass value and every preset that overrides it."""
    value = f.default if f.default is not dataclasses.MISSING else f.default_factory()
    tuned = HYPERPARAMETER_PRESETS["tuned"].items()
    overrides = [f"{robot}: {_show(v[name])}" for robot, v in tuned if name in v]
    text = f"default: {_show(value)}"
    if overrides:
        text += f"; tuned preset: {', '.join(str(o) for o in overrides)}"
    if name in PAPER_HYPERPARAMETERS:
        text += f"; paper preset: {_show(PAPER_HYPERPARAMETERS[name])}"
    return f"({text})"


def make_parser() -> argparse.ArgumentParser:
    """The training command line; every option's help shows its effective default, presets included."""
    parser = argparse.ArgumentParser(
        prog="ppo_train.py", description="Train a PPO walker with TorchRL on the batched multi-body env."
    )
    settings = [(name, f) for name, (_, f) in flat_fields().items()]
    add_config_flags(
        parser,
        settings,
        default_text=_default_text,
        choices=_CHOICES,
        special=_SPECIAL,
        bools="value",
        skip=("register",),  # its own flag below, beside --out
    )
    parser.add_argument(
        "--register", nargs="+", default=None, metavar="MODULE", help="modules that register robots (default: none)"
    )
    parser.add_argument("--out", type=str, default=None, help="run folder (default: runs/ppo-<robot>-<seed>)")
    parser.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint (default: a new run)"
    )
    return parser


def config_from_args(args: argparse.Namespace) -> PPOConfig:
    """Defaults, then the preset's overrides for the robot, then explicit CLI values."""
    robot = args.robot or PPOConfig.robot
    preset = args.preset or PPOConfig.preset
    if preset not in HYPERPARAMETER_PRESETS:
        raise ValueError(f"preset must be one of {list(HYPERPARAMETER_PRESETS)}, got {preset!r}")
    # ValueError: the robots with a task, the provided ones, the closest name (MuJoCo: after the parse)
    importlib.import_module("torchrl_abs.robots").get_task(robot)
    values = preset_values(preset, robot)
    for name in flat_fields():
        v = getattr(args, name, None)
        if v is not None:
            values[name] = tuple(v) if name in ("hidden", "register") else v
    if values.get("morph_init_bodies"):
        attack = values.get("morph_attack", PPOConfig().morph.attack)
        values["morph_init_bodies"] = tuple(read_archive_body(p, robot, attack) for p in values["morph_init_bodies"])
    values.update(robot=robot, preset=preset)
    return PPOConfig.from_flat(**values).validate()


def main(argv: list[str] | None = None) -> int:
    """The command line: parse, check, train (exit 2 on a bad setting, 130 on Ctrl-C)."""

    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args
    where = {"out": args.out}

    def work() -> int:
        robots = importlib.import_module("torchrl_abs.robots")  # MuJoCo
        robots.load_robot_modules(getattr(args, "register", None) or ())
        # a bad value is refused before torch and TorchRL load; a resumed run's settings are its recorded ones
        checked = None if args.resume else config_from_args(args).validate()
        run = importlib.import_module("torchrl_abs.training.run")  # TorchRL, torch
        if args.resume and args.out and os.path.isfile(os.path.join(args.out, "config.json")):
            with open(os.path.join(args.out, "config.json")) as f:  # the modules the run was started with
                recorded = json.load(f)
            robots.load_robot_modules(tuple(recorded.get("register", ())) if isinstance(recorded, dict) else ())
        if args.resume:
            others = sorted(
                k
                for k, v in vars(args).items()
                if v is not None and k not in ("out", "resume", "register", *run.RESUMABLE)
            )
            if others:
                flags = ", ".join("--" + k.replace("_", "-") for k in others)
                raise ValueError(
                    f"--resume continues the run with its recorded settings; it may change only "
                    f"{', '.join('--' + k.replace('_', '-') for k in run.RESUMABLE)}, not {flags}"
                )
        # a resumed run's settings are its recorded ones, and the resumable ones given apply to
        # those (overrides below), not to the defaults: nothing to check here
        cfg = PPOConfig() if args.resume else checked
        out = where["out"] = args.out or os.path.join("runs", f"ppo-{cfg.robot}-{cfg.seed}")
        overrides = {name: getattr(args, name) for name in run.RESUMABLE if getattr(args, name, None) is not None}
        r = run.train_ppo(cfg, out, resume=args.resume, overrides=overrides, progress=True)
        print(
            f"{r['robot']}: final evaluation, return {r['return_mean']:.0f} ± {r['return_std']:.0f} "
            f"over {r['episodes']} episodes of at most {r['max_episode_steps']} steps, "
            f"velocity {r['velocity_mean']:.2f} m/s, "
            f"fall rate {r['fall_rate']:.0%}, {r['frames']} frames in {r['wall_time_s'] / 60:.1f} min -> "
            f"{r['policy_path']}"
        )
        return 0

    return guarded(work, interrupted=lambda: resume_hint(where["out"], "train"))
