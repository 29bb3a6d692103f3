"""Command line of adaptation (``recipes/adapt_train.py``): a policy blind to its body, from a
teacher that observes it, one flag per :class:`~torchrl_abs.training.config.AdaptConfig` setting.

    python recipes/adapt_train.py --teacher walker2d-robust --out runs/walker2d-adaptive
    python recipes/adapt_train.py --out runs/walker2d-adaptive --resume     # continue a killed run
    python recipes/adapt_train.py --out runs/walker2d-adaptive --resume --iterations 60   # or lengthen it

The run folder gets config.json, checkpoint.pt (every iteration), history.csv, curve.png and at
the end policy.pt, which ``torchrl_abs.load_policy(path)`` loads and every recipe runs
(``--policy runs/walker2d-adaptive/policy.pt``). A thin command line over
:func:`torchrl_abs.training.adaptation.train_adaptive`.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import os

from torchrl_abs.cli import add_config_flags, guarded, parse, resume_hint
from torchrl_abs.training.config import AdaptConfig

__all__ = ["config_from_args", "main", "make_parser"]


def _default_text(name: str, f: dataclasses.Field) -> str:
    value = f.default if f.default is not dataclasses.MISSING else f.default_factory()
    if isinstance(value, tuple):
        value = " ".join(map(str, value)) or "none"
    elif isinstance(value, bool):
        value = str(value).lower()
    return f"(default: {value})"


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="adapt_train.py",
        description="Train a policy blind to its body: a body estimator from the policy's own history, "
        "for a teacher that observes its body (Rapid Motor Adaptation, phase 2).",
    )
    fields = [(f.name, f) for f in dataclasses.fields(AdaptConfig)]
    add_config_flags(
        parser,
        fields,
        default_text=_default_text,
        special={
            "init_bodies": {"flag": "--init-body", "type": str, "nargs": "+", "metavar": "RESULT"},
        },
        bools="value",
    )
    parser.add_argument("--out", type=str, default=None, help="run folder (default: runs/adapt-<teacher>-<seed>)")
    parser.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint (default: a new run)"
    )
    return parser


def config_from_args(args: argparse.Namespace) -> AdaptConfig:
    values = {}
    for f in dataclasses.fields(AdaptConfig):
        v = getattr(args, f.name, None)
        if v is not None:
            values[f.name] = tuple(v) if f.name == "init_bodies" else v
    return AdaptConfig(**values).validate()


def main(argv: list[str] | None = None) -> int:
    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args
    where = {"out": args.out}

    def work() -> int:
        if args.resume:
            if not args.out:
                raise ValueError("--resume continues the run in --out: give --out")
            given = sorted(
                k for k, v in vars(args).items() if v is not None and k not in ("out", "resume", "iterations")
            )
            if given:
                flags = ", ".join("--" + k.replace("_", "-") for k in given)
                raise ValueError(
                    f"--resume continues the run with its recorded settings; it may change only --iterations, "
                    f"not {flags}"
                )
            cfg = AdaptConfig()
        else:
            cfg = config_from_args(args)
        name = os.path.basename(cfg.teacher).removesuffix(".pt")
        out = where["out"] = args.out or os.path.join("runs", f"adapt-{name}-{cfg.seed}")
        more = args.iterations if args.resume else None
        adaptation = importlib.import_module("torchrl_abs.training.adaptation")  # torch, TorchRL, MuJoCo
        r = adaptation.train_adaptive(cfg, out, resume=args.resume, iterations=more, progress=True)
        m = r.metrics
        worst = (
            f", worst vertex {m['vertex_worst_return']:.0f} ({m['vertex_worst_share']:.0%} of the nominal body)"
            if "vertex_worst_return" in m
            else ""
        )
        print(
            f"{r.policy.robot}: return {m['return_mean']:.0f} ± {m['return_std']:.0f} over {m['episodes']} episodes "
            f"of at most {m['max_episode_steps']} steps, "
            f"fall rate {m['fall_rate']:.0%}{worst}, {m['wall_time_s'] / 60:.1f} min -> {r.policy_path}"
        )
        return 0

    return guarded(work, interrupted=lambda: resume_hint(where["out"], "adapt"))
