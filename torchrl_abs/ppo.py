"""PPO pieces on TorchRL: the typed config with its presets, return scaling, evaluation.

The training loop itself lives in ``recipes/ppo_train.py`` and reads top to bottom.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass, field, fields

import torch

from torchrl_abs.evolution.de import INITS
from torchrl_abs.robots import get_robot, simulated_robots

__all__ = ["PRESETS", "PPOConfig", "ReturnScaler", "config_from_args", "make_parser", "preset_values"]

ENVS = ("batched", "gym", "parallel")
MORPH_OPTIMIZERS = ("de", "cmaes", "vertices")
#: seeds of training runs (the evaluation episodes use seed + 10000 and seed + 20000 + i)
MAX_SEED = 2**31 - 1 - 30_000


@dataclass
class PPOConfig:
    """PPO hyperparameters (each field's ``help`` is its CLI help)."""

    robot: str = field(
        default="walker2d", metadata={"help": "robot to train: a registered robot with a task (see torchrl_abs.robots)"}
    )
    register: tuple[str, ...] = field(
        default=(),
        metadata={"help": "modules that register robots, recorded in the run and its policy file (--register)"},
    )
    preset: str = field(default="tuned", metadata={"help": "'tuned' (fast, per robot) or 'paper' (SMC 2022 values)"})
    env: str = field(
        default="batched",
        metadata={
            "help": "where training episodes are collected: 'batched' (MultiBodyEnv, num_worlds worlds in one "
            "process), 'gym' (one TorchRL GymEnv of the robot's Gymnasium v5 task) or 'parallel' (TorchRL "
            "ParallelEnv of num_worlds GymEnv workers)"
        },
    )
    total_frames: int = field(default=20_000_000, metadata={"help": "environment steps to train for"})
    num_worlds: int = field(
        default=128, metadata={"help": "parallel worlds (batched), workers (parallel); ignored by 'gym'"}
    )
    rollout_steps: int = field(default=128, metadata={"help": "steps per world per collection (horizon)"})
    epochs: int = field(default=5, metadata={"help": "passes over each collected batch"})
    minibatch_size: int = field(default=4096, metadata={"help": "frames per gradient step"})
    lr: float = field(default=3e-4, metadata={"help": "Adam learning rate (annealed linearly to 0)"})
    anneal_lr: bool = field(default=True, metadata={"help": "anneal the learning rate linearly to 0"})
    gamma: float = field(default=0.99, metadata={"help": "discount"})
    gae_lambda: float = field(default=0.95, metadata={"help": "GAE lambda"})
    clip_epsilon: float = field(default=0.2, metadata={"help": "PPO clip range"})
    entropy_coef: float = field(default=0.0, metadata={"help": "entropy bonus coefficient"})
    critic_coef: float = field(default=0.5, metadata={"help": "value loss coefficient"})
    max_grad_norm: float = field(default=0.5, metadata={"help": "gradient clipping norm"})
    hidden: tuple[int, ...] = field(default=(64, 64), metadata={"help": "hidden layer sizes"})
    activation: str = field(default="tanh", metadata={"help": "activation of the hidden layers"})
    init_log_std: float = field(default=-0.5, metadata={"help": "initial log std of the Gaussian"})
    final_log_std: float | None = field(
        default=None,
        metadata={
            "help": "cap the policy's log std by a bound annealed linearly from init_log_std to this value "
            "over training (a projection after each gradient step); fewer falls of the stochastic policy; "
            "none: no cap, the log std is learned freely"
        },
    )
    scale_rewards: bool = field(default=True, metadata={"help": "divide rewards by the running std of returns"})
    eval_every: int = field(default=20, metadata={"help": "evaluate every N iterations"})
    eval_episodes: int = field(default=16, metadata={"help": "episodes per periodic evaluation"})
    checkpoint_every: int = field(default=10, metadata={"help": "checkpoint every N iterations"})
    final_eval_episodes: int = field(default=50, metadata={"help": "episodes of the final evaluation"})
    max_episode_steps: int = field(default=1000, metadata={"help": "episode length (Gymnasium's TimeLimit)"})
    seed: int = field(default=0, metadata={"help": "seed of torch, numpy and the env"})
    threads: int = field(
        default=0, metadata={"help": "physics threads, and torch threads during the update (0: all CPUs)"}
    )
    logger: str = field(default="csv", metadata={"help": "csv | tensorboard | wandb"})
    init_from: str | None = field(
        default=None,
        metadata={
            "help": "start from the weights of another training run of the same robot and network: its run folder "
            "(actor, critic, observation normaliser and return scale are loaded; optimiser, schedules and "
            "frame count start fresh), e.g. to fine-tune a policy with --morph adversarial"
        },
    )
    # ---- robust training over body shapes (torchrl_abs.robust)
    morph: str = field(
        default="none",
        metadata={
            "help": "bodies of the training worlds: 'none' (the nominal body), 'uniform' (a new delta uniform in "
            "the eps box at every reset) or 'adversarial' (uniform, and a share of resets from an archive of "
            "bodies found by attacking the current policy every morph_every iterations)"
        },
    )
    morph_attack: str = field(
        default="length", metadata={"help": "what the training deltas scale: length, thickness or both"}
    )
    morph_eps: float = field(default=0.05, metadata={"help": "bound of the training deltas, ||delta||_inf, in (0, 1)"})
    morph_vertices: float = field(
        default=0.0,
        metadata={
            "help": "uniform or adversarial: share of the box draws put on a random vertex of the box (every part "
            "at +-morph_eps), where attacks find their bodies; the rest are uniform in the box"
        },
    )
    morph_share: float = field(
        default=0.5, metadata={"help": "adversarial: share of resets that draw their body from the archive"}
    )
    morph_every: int = field(
        default=100, metadata={"help": "adversarial: attack the current policy every N iterations"}
    )
    morph_archive: int = field(default=16, metadata={"help": "adversarial: bodies kept (the most recent attacks')"})
    morph_optimizer: str = field(
        default="de",
        metadata={
            "help": "adversarial: the attack's optimiser, de or cmaes; or vertices: every vertex of the box "
            "(each part at +-morph_eps, 2^D of them, D <= 12) runs morph_episodes episodes and the morph_top "
            "worst join the archive"
        },
    )
    morph_top: int = field(
        default=1,
        metadata={
            "help": "adversarial: bodies each attack adds to the archive (more than 1: morph_optimizer vertices)"
        },
    )
    morph_init: str = field(
        default="uniform",
        metadata={"help": "adversarial: DE's initial population of each attack, uniform or vertices (parts at +-eps)"},
    )
    morph_pop_size: int = field(default=8, metadata={"help": "adversarial: the attack's population (NP)"})
    morph_generations: int = field(default=3, metadata={"help": "adversarial: the attack's generations"})
    morph_episodes: int = field(default=8, metadata={"help": "adversarial: the attack's episodes per fitness (M)"})
    morph_seed: int = field(
        default=0,
        metadata={
            "help": "adversarial: each attack starts from the k archived bodies that cost the most when found "
            "(DE's initial population; 0: a random one)"
        },
    )
    morph_mirror: bool = field(
        default=False,
        metadata={
            "help": "adversarial: each attack's body (and each --morph-init-body) joins the archive with its mirror "
            "image (right and left parts swapped; both count against morph_archive), so that training meets both "
            "sides of an asymmetry"
        },
    )
    morph_init_bodies: tuple = field(
        default=(),
        metadata={
            "help": "adversarial: bodies the archive starts with, e.g. ones found by earlier attacks on this or "
            "another policy; each {'delta': [...], 'fitness': attacked return, 'source': file}; on the command "
            "line attack result.json files or run folders of the same robot and attack (--morph-init-body)"
        },
    )
    observe_body: bool = field(
        default=False,
        metadata={
            "help": "the policy observes its body: delta / morph_eps appended to the observation (with morph "
            "uniform or adversarial; a deployed robot does not know its manufacturing error, hence off)"
        },
    )

    @property
    def env_rows(self) -> int:
        """Environments collected side by side (the leading dim of a collected batch)."""
        return 1 if self.env == "gym" else self.num_worlds

    @property
    def frames_per_batch(self) -> int:
        return self.env_rows * self.rollout_steps

    @property
    def iterations(self) -> int:
        return max(1, self.total_frames // self.frames_per_batch)

    def log_std_bound(self, iteration: int) -> float | None:
        """The cap on the policy's log std at ``iteration`` (``None``: no cap)."""
        if self.final_log_std is None:
            return None
        frac = min(1.0, iteration / self.iterations)
        return self.init_log_std + (self.final_log_std - self.init_log_std) * frac

    def validate(self) -> PPOConfig:
        if isinstance(self.register, str) or not all(isinstance(m, str) for m in self.register):
            raise ValueError(f"register must be module names, got {self.register!r}")
        self.register = tuple(self.register)
        if self.robot not in simulated_robots():
            raise ValueError(f"robot must be one of {simulated_robots()}, got {self.robot!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed must be an integer in [0, {MAX_SEED}], got {self.seed!r}")
        if self.preset not in PRESETS:
            raise ValueError(f"preset must be one of {list(PRESETS)}, got {self.preset!r}")
        if self.env not in ENVS:
            raise ValueError(f"env must be one of {list(ENVS)}, got {self.env!r}")
        if self.env != "batched" and get_robot(self.robot).gym_id is None:
            raise ValueError(f"env {self.env!r} needs a Gymnasium task: robot {self.robot!r} trains with env 'batched'")
        names = ("total_frames", "num_worlds", "rollout_steps", "epochs", "minibatch_size", "max_episode_steps")
        names += ("eval_every", "eval_episodes", "checkpoint_every", "final_eval_episodes")
        for name in names:
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.minibatch_size > self.frames_per_batch:
            raise ValueError(
                f"minibatch_size ({self.minibatch_size}) must be <= the frames per batch, "
                f"{'1' if self.env == 'gym' else 'num_worlds'} * rollout_steps ({self.frames_per_batch})"
            )
        if not 0 < self.lr < 1:
            raise ValueError(f"lr must be in (0, 1), got {self.lr}")
        if not (0 < self.gamma <= 1 and 0 <= self.gae_lambda <= 1):
            raise ValueError("gamma must be in (0, 1] and gae_lambda in [0, 1]")
        if self.logger not in ("csv", "tensorboard", "wandb"):
            raise ValueError(f"logger must be one of ['csv', 'tensorboard', 'wandb'], got {self.logger!r}")
        if self.final_log_std is not None and not -5.0 <= self.final_log_std <= 2.0:
            raise ValueError(f"final_log_std must be in [-5, 2] (the policy's log std range), got {self.final_log_std}")
        if not self.hidden or any(
            isinstance(h, bool) or not isinstance(h, int) or not 1 <= h <= 4096 for h in self.hidden
        ):
            raise ValueError(f"hidden must be layer widths in [1, 4096], got {list(self.hidden)}")
        if self.threads < 0:
            raise ValueError(f"threads must be >= 0 (0: all CPUs), got {self.threads}")
        if self.activation not in ("tanh", "relu", "elu"):
            raise ValueError(f"activation must be one of ['tanh', 'relu', 'elu'], got {self.activation!r}")
        if self.init_from is not None and (not isinstance(self.init_from, str) or not self.init_from.strip()):
            raise ValueError(f"init_from must be a training run folder, got {self.init_from!r}")
        self._validate_morph()
        return self

    def _validate_morph(self) -> None:
        from torchrl_abs.morphology import ATTACKS
        from torchrl_abs.robust import MORPHS

        if self.morph not in MORPHS:
            raise ValueError(f"morph must be one of {list(MORPHS)}, got {self.morph!r}")
        if self.morph_attack not in ATTACKS:
            raise ValueError(f"morph_attack must be one of {list(ATTACKS)}, got {self.morph_attack!r}")

        def real(v) -> bool:
            return not isinstance(v, bool) and isinstance(v, int | float)

        if not real(self.morph_eps) or not 0 < self.morph_eps < 1:
            raise ValueError(f"morph_eps must be in (0, 1), got {self.morph_eps!r}")
        if not real(self.morph_vertices) or not 0 <= self.morph_vertices <= 1:
            raise ValueError(f"morph_vertices must be in [0, 1], got {self.morph_vertices!r}")
        if self.morph_vertices and self.morph == "none":
            raise ValueError(
                "morph_vertices: with morph 'none' every body is the nominal one: use morph uniform or adversarial"
            )
        if not real(self.morph_share) or not 0 <= self.morph_share <= 1:
            raise ValueError(f"morph_share must be in [0, 1], got {self.morph_share!r}")
        if self.morph_optimizer not in MORPH_OPTIMIZERS:
            raise ValueError(f"morph_optimizer must be one of {list(MORPH_OPTIMIZERS)}, got {self.morph_optimizer!r}")
        if self.morph_init not in INITS:
            raise ValueError(f"morph_init must be one of {list(INITS)}, got {self.morph_init!r}")
        if self.morph_init != "uniform" and self.morph_optimizer != "de":
            raise ValueError(f"morph_init {self.morph_init!r} sets DE's initial population: use morph_optimizer 'de'")
        for name, lo in (("morph_every", 1), ("morph_archive", 1), ("morph_pop_size", 4), ("morph_generations", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
        if isinstance(self.morph_episodes, bool) or not isinstance(self.morph_episodes, int) or self.morph_episodes < 1:
            raise ValueError(f"morph_episodes must be an integer >= 1, got {self.morph_episodes!r}")
        top = self.morph_top
        if isinstance(top, bool) or not isinstance(top, int) or top < 1:
            raise ValueError(f"morph_top must be an integer >= 1, got {top!r}")
        if top > 1 and self.morph_optimizer != "vertices":
            raise ValueError(
                f"morph_top {top}: de and cmaes add their best body only (1); morph_optimizer 'vertices' adds the "
                "morph_top worst vertices"
            )
        if self.morph_optimizer == "vertices":
            from torchrl_abs.morphology import BodyShapeSpace
            from torchrl_abs.robust import MAX_VERTICES

            dim = BodyShapeSpace(self.robot, self.morph_attack, self.morph_eps).dim
            if 2**dim > MAX_VERTICES:
                raise ValueError(
                    f"morph_optimizer 'vertices': the {self.morph_attack} box of {self.robot!r} has 2^{dim} vertices, "
                    f"more than {MAX_VERTICES}: use de or cmaes"
                )
            if top > 2**dim:
                raise ValueError(f"morph_top must be at most the box's 2^{dim} = {2**dim} vertices, got {top}")
        k = self.morph_seed
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= self.morph_pop_size:
            raise ValueError(f"morph_seed must be an integer in [0, morph_pop_size {self.morph_pop_size}], got {k!r}")
        if k and self.morph_optimizer != "de":
            raise ValueError(
                f"morph_seed seeds DE's initial population: use morph_optimizer 'de', not {self.morph_optimizer!r}"
            )
        self._validate_init_bodies()
        if not isinstance(self.morph_mirror, bool):
            raise ValueError(f"morph_mirror must be true or false, got {self.morph_mirror!r}")
        if self.morph_mirror:
            if self.morph != "adversarial":
                raise ValueError(f"morph_mirror mirrors the archive of morph 'adversarial', not {self.morph!r}")
            from torchrl_abs.morphology import BodyShapeSpace
            from torchrl_abs.morphology.diagnostics import paired_parts

            names = BodyShapeSpace(self.robot, self.morph_attack, self.morph_eps).names
            if not paired_parts(names):
                raise ValueError(f"morph_mirror: robot {self.robot!r} has no right/left pairs of parts ({names})")
        if not isinstance(self.observe_body, bool):
            raise ValueError(f"observe_body must be true or false, got {self.observe_body!r}")
        if self.observe_body and self.morph == "none":
            raise ValueError(
                "observe_body: with morph 'none' every body is the nominal one: use morph uniform or adversarial"
            )
        if self.morph != "none" and self.env != "batched":
            raise ValueError(f"morph {self.morph!r} gives every training world its own body: it needs env 'batched'")

    def _validate_init_bodies(self) -> None:
        import math

        bodies = self.morph_init_bodies
        if not isinstance(bodies, list | tuple):
            raise ValueError(f"morph_init_bodies must be a list of bodies, got {bodies!r}")
        if not bodies:
            return
        if self.morph != "adversarial":
            raise ValueError(f"morph_init_bodies start the archive of morph 'adversarial', not {self.morph!r}")
        if len(bodies) > self.morph_archive:
            raise ValueError(f"morph_init_bodies: {len(bodies)} bodies do not fit morph_archive {self.morph_archive}")
        from torchrl_abs.morphology import BodyShapeSpace

        dim = BodyShapeSpace(self.robot, self.morph_attack, self.morph_eps).dim
        for i, body in enumerate(bodies):
            ok = isinstance(body, dict) and isinstance(body.get("delta"), list | tuple)
            delta = [float(x) for x in body["delta"]] if ok else []
            fitness = body.get("fitness") if ok else None
            if len(delta) != dim or not all(math.isfinite(x) for x in delta):
                raise ValueError(
                    f"morph_init_bodies: body {i} must have {dim} finite {self.morph_attack} deltas, got {body!r}"
                )
            if isinstance(fitness, bool) or not isinstance(fitness, int | float) or not math.isfinite(fitness):
                raise ValueError(f"morph_init_bodies: body {i} needs a finite fitness (attacked return), got {body!r}")
            if max(abs(x) for x in delta) > self.morph_eps * (1 + 1e-9):
                raise ValueError(
                    f"morph_init_bodies: body {i} ({body.get('source', '?')}) lies outside the morph_eps box "
                    f"(max |delta| {max(abs(x) for x in delta):g} > {self.morph_eps:g})"
                )


def read_archive_body(path: str, robot: str, attack: str) -> dict:
    """An archive entry from an attack's ``result.json`` (or its run folder): its ``delta_best`` and
    attacked return, checked to be a ``attack`` attack on ``robot``; ValueError naming the file
    otherwise. (The return is the one measured on the attacked policy, which may be another one:
    it only orders the archive's bodies for ``morph_seed``.)"""
    from torchrl_abs.io import read_attack_result

    def take(result: dict) -> dict:
        return {"delta": [float(x) for x in result["delta_best"]], "fitness": float(result["attacked_reward"]["mean"])}

    file, body = read_attack_result(path, robot, attack, "morph-init-body", take, hint=" (--robot, --morph-attack)")
    return {**body, "source": file}


#: per-preset overrides of the defaults: "paper", the SMC 2022 hyperparameters (lr 3e-5,
#: 10 epochs, clip 0.1, minibatch 256, horizon 2048), the same for every robot; "tuned",
#: large-batch settings that use the batched env well on a few cores, per robot (a robot
#: not listed, e.g. one a user registered, trains with the defaults).
PAPER_HYPERPARAMETERS: dict = {
    "lr": 3e-5,
    "epochs": 10,
    "clip_epsilon": 0.1,
    "minibatch_size": 256,
    "num_worlds": 1,
    "rollout_steps": 2048,
    "anneal_lr": False,
}
PRESETS: dict[str, dict[str, dict]] = {
    "paper": {},  # PAPER_HYPERPARAMETERS for every robot
    "tuned": {
        "walker2d": {},
        "ant": {"total_frames": 15_000_000},
        "humanoid": {
            "total_frames": 15_000_000,
            "hidden": (256, 256),
            "lr": 1e-4,
            "final_log_std": -2.0,
        },
        "hopper": {"total_frames": 10_000_000, "final_log_std": -2.0},
        "dmc-walker": {"total_frames": 10_000_000, "final_log_std": -2.0},
    },
}


def preset_values(preset: str, robot: str) -> dict:
    """The overrides of ``preset`` for ``robot`` (a copy)."""
    if preset == "paper":
        return dict(PAPER_HYPERPARAMETERS)
    return dict(PRESETS[preset].get(robot, {}))


def _default_text(f) -> str:
    """The effective default of a field: the dataclass value and every preset that overrides it."""
    value = f.default if f.default is not dataclasses.MISSING else f.default_factory()

    def show(v) -> str:
        if isinstance(v, tuple):
            return " ".join(map(str, v)) or "none"
        if isinstance(v, bool):
            return str(v).lower()
        return "none (off)" if v is None else str(v)

    shown = show(value)
    overrides = [f"{robot}: {show(v[f.name])}" for robot, v in PRESETS["tuned"].items() if f.name in v]
    text = f"default: {shown}"
    if overrides:
        text += f"; tuned preset: {', '.join(str(o) for o in overrides)}"
    if f.name in PAPER_HYPERPARAMETERS:
        text += f"; paper preset: {show(PAPER_HYPERPARAMETERS[f.name])}"
    return f"({text})"


_CHOICES = {
    "preset": tuple(PRESETS),
    "env": ENVS,
    "logger": ("csv", "tensorboard", "wandb"),
    "morph": ("none", "uniform", "adversarial"),
    "morph_attack": ("length", "thickness", "both"),
    "morph_optimizer": MORPH_OPTIMIZERS,
    "morph_init": INITS,
    "activation": ("tanh", "relu", "elu"),
}


def make_parser() -> argparse.ArgumentParser:
    """The training command line; every option's help shows its effective default, presets included."""
    parser = argparse.ArgumentParser(
        prog="ppo_train.py",
        description="Train a PPO walker with TorchRL on the batched multi-body env.",
    )
    for f in fields(PPOConfig):
        if f.name == "register":  # its own flag below, beside --out
            continue
        flag = "--" + f.name.replace("_", "-")
        text = f"{f.metadata['help']} {_default_text(f)}"
        if f.type in ("bool", bool):
            parser.add_argument(flag, type=_bool, default=None, metavar="{true,false}", help=text)
        elif f.name == "hidden":
            parser.add_argument(flag, type=int, nargs="+", default=None, help=text)
        elif f.name == "final_log_std":
            parser.add_argument(flag, type=float, default=None, help=text)
        elif f.name == "init_from":
            parser.add_argument(flag, type=str, default=None, metavar="RUN", help=text)
        elif f.name == "morph_init_bodies":
            parser.add_argument(
                "--morph-init-body", dest=f.name, type=str, nargs="+", default=None, metavar="RESULT", help=text
            )
        else:
            kind = {"int": int, "float": float, "str": str}[f.type if isinstance(f.type, str) else f.type.__name__]
            extra = {"choices": _CHOICES[f.name]} if f.name in _CHOICES else {}
            parser.add_argument(flag, type=kind, default=None, help=text, **extra)
    parser.add_argument(
        "--register", nargs="+", default=None, metavar="MODULE", help="modules that register robots (default: none)"
    )
    parser.add_argument("--out", type=str, default=None, help="run folder (default: runs/ppo-<robot>-<seed>)")
    parser.add_argument(
        "--resume", action="store_true", help="continue the run in --out from its last checkpoint (default: a new run)"
    )
    return parser


def _bool(text: str) -> bool:
    if text.lower() in ("1", "true", "yes"):
        return True
    if text.lower() in ("0", "false", "no"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")


def config_from_args(args: argparse.Namespace) -> PPOConfig:
    """Defaults, then the preset's overrides for the robot, then explicit CLI values."""
    robot = args.robot or PPOConfig.robot
    preset = args.preset or PPOConfig.preset
    if preset not in PRESETS:
        raise ValueError(f"preset must be one of {list(PRESETS)}, got {preset!r}")
    if robot not in simulated_robots():
        raise ValueError(f"robot must be one of {simulated_robots()}, got {robot!r}")
    values = preset_values(preset, robot)
    for f in fields(PPOConfig):
        v = getattr(args, f.name, None)
        if v is not None:
            values[f.name] = tuple(v) if f.name in ("hidden", "register") else v
    if values.get("morph_init_bodies"):
        attack = values.get("morph_attack", PPOConfig.morph_attack)
        values["morph_init_bodies"] = tuple(read_archive_body(p, robot, attack) for p in values["morph_init_bodies"])
    values.update(robot=robot, preset=preset)
    return PPOConfig(**values).validate()


def config_to_dict(cfg: PPOConfig) -> dict:
    d = dataclasses.asdict(cfg)
    d["hidden"] = list(cfg.hidden)
    d["morph_init_bodies"] = [dict(b, delta=list(b["delta"])) for b in cfg.morph_init_bodies]
    return d


class ReturnScaler:
    """Divide rewards by the running std of the discounted return (as Gymnasium's NormalizeReward).

    State is plain tensors so that it checkpoints with the run.
    """

    def __init__(self, num_worlds: int, gamma: float):
        self.gamma = gamma
        self.ret = torch.zeros(num_worlds, dtype=torch.float64)
        self.mean = torch.zeros((), dtype=torch.float64)
        self.var = torch.ones((), dtype=torch.float64)
        self.count = torch.tensor(1e-4, dtype=torch.float64)

    def __call__(self, reward: torch.Tensor, done: torch.Tensor) -> torch.Tensor:
        """reward, done: (B, T) -> scaled reward (B, T)."""
        r, d = reward.to(torch.float64), done.to(torch.float64)
        rets = torch.empty_like(r)
        for t in range(r.shape[1]):
            self.ret = self.ret * self.gamma + r[:, t]
            rets[:, t] = self.ret
            self.ret = self.ret * (1 - d[:, t])
        n, m, v = rets.numel(), rets.mean(), rets.var(unbiased=False)
        total = self.count + n
        delta = m - self.mean
        self.mean = self.mean + delta * n / total
        self.var = (self.var * self.count + v * n + delta**2 * self.count * n / total) / total
        self.count = total
        return (r / torch.sqrt(self.var + 1e-8)).to(reward.dtype)

    def state_dict(self) -> dict:
        return {"ret": self.ret, "mean": self.mean, "var": self.var, "count": self.count}

    def load_state_dict(self, state: dict) -> None:
        self.ret, self.mean, self.var, self.count = state["ret"], state["mean"], state["var"], state["count"]
