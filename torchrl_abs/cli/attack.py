"""Command line of the attack (``recipes/de_attack.py``): one flag per :class:`AttackConfig` field.

    python recipes/de_attack.py                                   # quick attack on the shipped Walker2d policy
    python recipes/de_attack.py --robot walker2d --attack length --eps 0.05 --preset paper --out runs/w-len
    python recipes/de_attack.py --resume runs/w-len              # continue a killed run
    python recipes/de_attack.py --optimizer cmaes --out runs/w-cma   # baselines: random | cmaes

Searches delta with b_adv = (1 + delta) * b, ||delta||_inf <= eps, minimising the mean return
of M episodes of the stochastic policy; every generation's candidates x episodes run as one
batch on the batched env. Then re-evaluates the best bodies on held-out seeds, evaluates the
winner against the clean body and random bodies (Eq. 9: R repeats of M-episode means on fresh
seeds) and writes the run folder: config.json, history.csv, state.pt (checkpoint),
result.json, table.md, adversarial_body.xml, fitness.png, body.png, filmstrip.png, walk.mp4.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from dataclasses import MISSING, fields

from torchrl_abs.attack.config import BUDGET_PRESETS, AttackConfig
from torchrl_abs.choices import BACKENDS, BOUNDS, ENVS, INITS, MISSING_MESHES, OPTIMIZERS, STRATEGIES, TARGETS
from torchrl_abs.cli import add_config_flags, add_contract_argument, guarded, parse, return_format
from torchrl_abs.io import read_attack_result

__all__ = ["config_from_args", "main", "make_parser", "passthrough_config"]

#: flags whose default the preset decides, and what it is
_PRESET_DEFAULTS = {
    name: ", ".join(
        f"{p}: {v[name] if v[name] is not None else 'the paper NP of the robot'}" for p, v in BUDGET_PRESETS.items()
    )
    for name in ("pop_size", "generations", "episodes", "repeats")
}
_CHOICES = {
    "preset": tuple(BUDGET_PRESETS),
    "optimizer": OPTIMIZERS,
    "strategy": STRATEGIES,
    "bounds": BOUNDS,
    "init": INITS,
    "target": TARGETS,
    "backend": BACKENDS,
    "env": ENVS,
    "missing_meshes": MISSING_MESHES,
}
#: booleans whose flag turns a default-on setting off
_NEGATED = {"crn": "--no-crn", "render": "--no-render"}
_INTERNAL = ("policy_sha256", "robot_sha256")
#: settings whose flag is not one typed value
_SPECIAL = {
    "init_bodies": {
        "flag": "--init-body",
        "type": str,
        "nargs": "+",
        "metavar": "RESULT",
        "help": "start DE from these bodies too: result.json files (or run folders) of attacks of the same "
        "robot and attack, whose delta_best joins the initial population (default: none)",
    },
    "register": {"type": str, "nargs": "+", "metavar": "MODULE"},
    "mutation": {"type": float, "nargs": "+", "metavar": "F"},
}
#: what the help says of a default that is not the dataclass value
_SHOWN = {"deterministic": "(default: sample)", "register": "(default: none)", "mutation": "(default: 0.5 1.0)"}
#: settings whose help already says what happens without them
_HELP_ONLY = ("select_top", "select_episodes", "policy", "ray_address", "asset_root", "ray_actors", "vertex_episodes")


def _default_text(name: str, f) -> str:
    if name in _NEGATED:
        return "(default: on)"
    if name in _SHOWN:
        return _SHOWN[name]
    if name in _PRESET_DEFAULTS:
        return f"(default from --preset: {_PRESET_DEFAULTS[name]})"
    if name in _HELP_ONLY:
        return ""
    return f"(default: {f.default if f.default is not MISSING else None})"


def make_parser() -> argparse.ArgumentParser:
    """The attack's parser; every option's help shows its effective default."""
    p = argparse.ArgumentParser(
        prog="de_attack.py",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        argument_default=argparse.SUPPRESS,  # only what was given reaches the config
    )
    add_config_flags(
        p,
        [(f.name, f) for f in fields(AttackConfig)],
        default_text=_default_text,
        choices=_CHOICES,
        special=_SPECIAL,
        negated=_NEGATED,
        skip=_INTERNAL,
    )
    add_contract_argument(p)
    p.add_argument(
        "--out", type=str, help="run folder (default: runs/attack-<robot>-<attack>-<eps>-<optimizer>-<seed>)"
    )
    p.add_argument(
        "--from-config",
        type=str,
        metavar="CONFIG",
        help="start from the settings of an earlier run (its config.json or run folder), then apply the flags "
        "given; e.g. rerun a folder with --strategy corners (default: the defaults above)",
    )
    p.add_argument(
        "--resume",
        type=str,
        metavar="DIR",
        help="continue the run in DIR with its recorded settings (default: a new run)",
    )
    return p


def passthrough_config(argv: list[str], robot: str, owner: str) -> AttackConfig:
    """The attack settings a sweep-like command passes on to each of its attacks (``argv``: the
    flags it does not know itself), for ``robot``; ``owner`` names the command in the error."""
    args = make_parser().parse_args(argv)
    if any(k in vars(args) for k in ("out", "resume", "attack", "eps", "robot")):
        raise ValueError(f"--out, --resume, --attack, --eps and --robot are {owner}'s own options")
    return config_from_args(args).replace(robot=robot)


def config_from_args(args: argparse.Namespace) -> AttackConfig:
    """The (unresolved) config of the given flags; the rest keeps the dataclass defaults."""
    values = {k: v for k, v in vars(args).items() if k not in ("out", "resume", "from_config")}
    if "mutation" in values:
        values["mutation"] = tuple(values["mutation"])
    if "register" in values:
        values["register"] = tuple(values["register"])
    from_config = getattr(args, "from_config", None)
    base = read_config(from_config, asset_root=values.get("asset_root")) if from_config else None
    if "init_bodies" in values:
        defaults = base or AttackConfig()
        robot, attack = values.get("robot", defaults.robot), values.get("attack", defaults.attack)
        values["init_bodies"] = tuple(read_body(path, robot, attack) for path in values["init_bodies"])
    if base is not None:
        if "init_bodies" not in vars(args):
            values["init_bodies"] = base.init_bodies
        if values.get("strategy", base.strategy) != base.strategy and "vertex_episodes" not in values:
            # the new strategy's own default; a run recorded before the race keeps the flat vertex stage
            # (the results page's reruns give their numbers), --vertex-race halving races its vertices
            values["vertex_episodes"] = None
        return base.replace(policy_sha256=None, robot_sha256=None, **values)
    return AttackConfig(**values)


def read_config(path: str, *, asset_root: str | None = None) -> AttackConfig:
    """An earlier attack's config (its ``config.json`` or its run folder), with the robot's files at
    ``asset_root`` when given (:meth:`AttackConfig.from_dict`); ValueError naming the file."""

    file = os.path.join(path, "config.json") if os.path.isdir(path) else path
    try:
        with open(file) as f:
            data = json.load(f)
        return AttackConfig.from_dict(data, asset_root=asset_root)
    except (OSError, json.JSONDecodeError, TypeError, ValueError) as e:
        raise ValueError(f"from-config: {file} is not an attack's config.json ({e})") from None


def read_body(path: str, robot: str, attack: str) -> tuple[float, ...]:
    """The adversarial body (``delta_best``) of an attack's ``result.json`` (or its run folder),
    checked to be of ``robot`` and ``attack``; ValueError naming the file otherwise."""

    _, delta = read_attack_result(path, robot, attack, "init-body", lambda r: [float(x) for x in r["delta_best"]])
    return tuple(delta)


def default_out(cfg: AttackConfig) -> str:
    return os.path.join("runs", f"attack-{cfg.robot}-{cfg.attack}-{cfg.eps}-{cfg.optimizer}-{cfg.seed}")


def main(argv: list[str] | None = None) -> int:
    args = parse(make_parser(), argv)
    if isinstance(args, int):
        return args
    given = sorted(k for k in vars(args) if k != "resume")
    where = {"out": getattr(args, "resume", None) or getattr(args, "out", None)}

    def work() -> int:
        if not getattr(args, "resume", None):
            config_from_args(args).check_settings()  # a bad value is refused before anything heavy loads
        run = importlib.import_module("torchrl_abs.attack.run")  # the search: TorchRL, MuJoCo
        if getattr(args, "resume", None):
            if given:
                flags = ", ".join("--" + k.replace("_", "-") for k in given)
                raise ValueError(
                    f"--resume continues the run with its recorded settings and takes no other option (got {flags}); "
                    "start a new run with another --out to change them"
                )
            cfg, resume = run.load_config(args.resume), True
            if os.path.isfile(os.path.join(args.resume, "result.json")):
                print(f"{args.resume} is finished: nothing to resume, nothing changed", file=sys.stderr)
        else:
            cfg, resume = config_from_args(args), False  # run_attack checks it (preflight) before writing
            where["out"] = getattr(args, "out", None) or default_out(cfg)
        out = where["out"]
        result = run.run_attack(cfg, out, resume=resume, progress=True)
        title = f"{result.robot} {result.attack} attack, eps = {result.eps} ({result.optimizer})"
        num = return_format(result.clean_reward["mean"])
        print(
            f"{title}: clean {num(result.clean_reward['mean'])} -> attacked {num(result.attacked_reward['mean'])} "
            f"({result.reduction_percent:.1f}% reduction; random delta {num(result.random_reward['mean'])}), "
            f"search {result.budget['seconds'] / 60:.1f} min, {result.budget['episodes']} episodes -> {out}"
        )
        return 0

    def interrupted() -> str:
        # from any folder: the package's own entry point and the folder's full path
        out = where["out"]
        return f"continue with  python -m torchrl_abs attack --resume {os.path.abspath(out)}" if out else ""

    return guarded(work, interrupted=interrupted)
