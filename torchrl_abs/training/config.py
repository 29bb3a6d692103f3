"""The training run's settings: :class:`PPOConfig`, grouped into the PPO update
(:class:`PPOSettings`), where episodes are collected (:class:`EnvSettings`) and the bodies of the
training worlds (:class:`MorphSettings`), with the presets and the checks of every field.

Each field has one flag on the command line (``--lr``, ``--num-worlds``, ``--morph-eps``): its
*flat name*, the name a config of an earlier release used for it. :meth:`PPOConfig.from_flat`
builds a config from flat names, :meth:`PPOConfig.from_dict` reads either layout (a run folder's
``config.json``, a checkpoint, a policy file), :meth:`PPOConfig.to_dict` writes the grouped one.

The module itself imports only the choice lists, the seeds and the file helpers: the command line
is built from these fields before anything heavy loads; the registry, the body-shape spaces
(MuJoCo) and the policy's limits (torch) are imported by the checks that need them.
"""

from __future__ import annotations

import dataclasses
import importlib
import logging
import math
from dataclasses import dataclass, field, fields
from typing import Any

from torchrl_abs.choices import ATTACKS, ENVS, INITS, MORPH_OPTIMIZERS, MORPHS
from torchrl_abs.io import read_attack_result
from torchrl_abs.seeds import TRAINING_MAX_SEED as MAX_SEED

__all__ = [
    "GROUPS",
    "HYPERPARAMETER_PRESETS",
    "PAPER_HYPERPARAMETERS",
    "AdaptConfig",
    "EnvSettings",
    "MorphSettings",
    "PPOConfig",
    "PPOSettings",
    "flat_fields",
    "preset_values",
    "read_archive_body",
]

log = logging.getLogger(__name__)


@dataclass
class PPOSettings:
    """The PPO update and the networks it trains."""

    total_frames: int = field(
        default=20_000_000,
        metadata={
            "help": "environment steps to train for: whole batches of num_worlds * rollout_steps (at least one; "
            "rounded down to a multiple of the batch)"
        },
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


@dataclass
class EnvSettings:
    """Where training episodes are collected, and how long they are."""

    kind: str = field(
        default="batched",
        metadata={
            "flag": "env",
            "help": "where training episodes are collected: 'batched' (MultiBodyEnv, num_worlds worlds in one "
            "process), 'serial' (TorchRL GymEnv workers of the robot's Gymnasium v5 task in this process: one "
            "GymEnv with num_worlds 1, else a SerialEnv) or 'parallel' (TorchRL ParallelEnv of num_worlds GymEnv "
            "workers); 'gym', the name before 0.2, is 'serial' with one world",
        },
    )
    num_worlds: int = field(
        default=128, metadata={"help": "parallel worlds (batched), workers (parallel); ignored by 'gym'"}
    )
    max_episode_steps: int = field(default=1000, metadata={"help": "episode length (Gymnasium's TimeLimit)"})
    threads: int = field(
        default=0, metadata={"help": "physics threads, and torch threads during the update (0: all CPUs)"}
    )


@dataclass
class MorphSettings:
    """The bodies of the training worlds (robust training, :mod:`torchrl_abs.robust`) and what the
    policy observes of them."""

    mode: str = field(
        default="none",
        metadata={
            "flag": "morph",
            "help": "bodies of the training worlds: 'none' (the nominal body), 'uniform' (a new delta uniform in "
            "the eps box at every reset) or 'adversarial' (uniform, and a share of resets from an archive of "
            "bodies found by attacking the current policy every morph_every iterations)",
        },
    )
    attack: str = field(
        default="length",
        metadata={"flag": "morph_attack", "help": "what the training deltas scale: length, thickness or both"},
    )
    eps: float = field(
        default=0.05, metadata={"flag": "morph_eps", "help": "bound of the training deltas, ||delta||_inf, in (0, 1)"}
    )
    vertices: float = field(
        default=0.0,
        metadata={
            "flag": "morph_vertices",
            "help": "uniform or adversarial: share of the box draws put on a random vertex of the box (every part "
            "at +-morph_eps), where attacks find their bodies; the rest are uniform in the box",
        },
    )
    share: float = field(
        default=0.5,
        metadata={"flag": "morph_share", "help": "adversarial: share of resets that draw their body from the archive"},
    )
    every: int = field(
        default=100,
        metadata={"flag": "morph_every", "help": "adversarial: attack the current policy every N iterations"},
    )
    archive: int = field(
        default=16, metadata={"flag": "morph_archive", "help": "adversarial: bodies kept (the most recent attacks')"}
    )
    optimizer: str = field(
        default="de",
        metadata={
            "flag": "morph_optimizer",
            "help": "adversarial: the attack's optimiser, de or cmaes; or vertices: every vertex of the box "
            "(each part at +-morph_eps, 2^D of them, D <= 12) runs morph_episodes episodes and the morph_top "
            "worst join the archive",
        },
    )
    top: int = field(
        default=1,
        metadata={
            "flag": "morph_top",
            "help": "adversarial: bodies each attack adds to the archive (more than 1: morph_optimizer vertices)",
        },
    )
    init: str = field(
        default="uniform",
        metadata={
            "flag": "morph_init",
            "help": "adversarial: DE's initial population of each attack, uniform or vertices (parts at +-eps)",
        },
    )
    pop_size: int = field(
        default=8, metadata={"flag": "morph_pop_size", "help": "adversarial: the attack's population (NP)"}
    )
    generations: int = field(
        default=3, metadata={"flag": "morph_generations", "help": "adversarial: the attack's generations"}
    )
    episodes: int = field(
        default=8, metadata={"flag": "morph_episodes", "help": "adversarial: the attack's episodes per fitness (M)"}
    )
    seed: int = field(
        default=0,
        metadata={
            "flag": "morph_seed",
            "help": "adversarial: each attack starts from the k archived bodies that cost the most when found "
            "(DE's initial population; 0: a random one)",
        },
    )
    mirror: bool = field(
        default=False,
        metadata={
            "flag": "morph_mirror",
            "help": "adversarial: each attack's body (and each --morph-init-body) joins the archive with its mirror "
            "image (right and left parts swapped; both count against morph_archive), so that training meets both "
            "sides of an asymmetry",
        },
    )
    init_bodies: tuple = field(
        default=(),
        metadata={
            "flag": "morph_init_bodies",
            "help": "adversarial: bodies the archive starts with, e.g. ones found by earlier attacks on this or "
            "another policy; each {'delta': [...], 'fitness': attacked return, 'source': file}; on the command "
            "line attack result.json files or run folders of the same robot and attack (--morph-init-body)",
        },
    )
    observe_body: bool = field(
        default=False,
        metadata={
            "help": "the policy observes its body: delta / morph_eps appended to the observation (with morph "
            "uniform or adversarial; a deployed robot does not know its manufacturing error, hence off)"
        },
    )


def _space(robot: str, attack: str, eps: float):
    """The robot's body-shape space (:class:`~torchrl_abs.morphology.BodyShapeSpace`), imported by
    the checks that need it (MuJoCo), not by the parser."""
    return importlib.import_module("torchrl_abs.morphology").BodyShapeSpace(robot, attack, eps)


#: the groups of :class:`PPOConfig`: attribute -> settings class
GROUPS: dict[str, type] = {"ppo": PPOSettings, "env": EnvSettings, "morph": MorphSettings}


def flat_fields() -> dict[str, tuple[str | None, dataclasses.Field]]:
    """Every field of a training config by its flat name (its flag): ``(group or None, field)``."""
    out: dict[str, tuple[str | None, dataclasses.Field]] = {}
    for f in fields(PPOConfig):
        if f.name in GROUPS:
            for sub in fields(GROUPS[f.name]):
                out[sub.metadata.get("flag", sub.name)] = (f.name, sub)
        else:
            out[f.name] = (None, f)
    return out


@dataclass
class PPOConfig:
    """A training run's settings (each field's ``help`` is its CLI help)."""

    robot: str = field(
        default="walker2d", metadata={"help": "robot to train: a registered robot with a task (see torchrl_abs.robots)"}
    )
    register: tuple[str, ...] = field(
        default=(),
        metadata={"help": "modules that register robots, recorded in the run and its policy file (--register)"},
    )
    preset: str = field(default="tuned", metadata={"help": "'tuned' (fast, per robot) or 'paper' (SMC 2022 values)"})
    seed: int = field(default=0, metadata={"help": "seed of torch, numpy and the env"})
    logger: str = field(default="csv", metadata={"help": "csv | tensorboard | wandb"})
    eval_every: int = field(default=20, metadata={"help": "evaluate every N iterations"})
    eval_episodes: int = field(default=16, metadata={"help": "episodes per periodic evaluation"})
    checkpoint_every: int = field(default=10, metadata={"help": "checkpoint every N iterations"})
    final_eval_episodes: int = field(default=50, metadata={"help": "episodes of the final evaluation"})
    init_from: str | None = field(
        default=None,
        metadata={
            "help": "start from the weights of another training run of the same robot and network: its run folder "
            "(actor, critic, observation normaliser and return scale are loaded; optimiser, schedules and "
            "frame count start fresh), e.g. to fine-tune a policy with --morph adversarial"
        },
    )
    ppo: PPOSettings = field(default_factory=PPOSettings, metadata={"help": "the PPO update"})
    env: EnvSettings = field(default_factory=EnvSettings, metadata={"help": "where episodes are collected"})
    morph: MorphSettings = field(default_factory=MorphSettings, metadata={"help": "the training bodies"})

    # ------------------------------------------------------------------ flat names
    @classmethod
    def from_flat(cls, **values) -> PPOConfig:
        """A config from flat names (``lr=1e-4, num_worlds=8, morph_eps=0.1``), unchecked."""
        table = flat_fields()
        top: dict[str, Any] = {}
        groups: dict[str, dict[str, Any]] = {name: {} for name in GROUPS}
        for name, value in values.items():
            if name not in table:
                raise ValueError(f"PPOConfig has no setting {name!r} (one of {sorted(table)})")
            group, f = table[name]
            (groups[group] if group else top)[f.name] = value
        return cls(**top, **{name: GROUPS[name](**v) for name, v in groups.items()})

    @classmethod
    def from_dict(cls, data: dict) -> PPOConfig:
        """The config of a ``to_dict`` dict, or of a flat one (a run or policy file of an earlier
        release), unchecked; tuples restored from their JSON lists."""
        data = dict(data)
        nested = {name: data.pop(name) for name in GROUPS if isinstance(data.get(name), dict)}
        flat = dict(data)
        for name, sub in nested.items():
            for f in fields(GROUPS[name]):
                if f.name in sub:
                    flat[f.metadata.get("flag", f.name)] = sub[f.name]
        for name in ("hidden", "register"):
            if name in flat and flat[name] is not None:
                flat[name] = tuple(flat[name])
        if "morph_init_bodies" in flat:
            flat["morph_init_bodies"] = tuple(flat["morph_init_bodies"])
        return cls.from_flat(**flat)

    def to_dict(self) -> dict:
        """JSON-ready, grouped (lists for tuples)."""
        d = dataclasses.asdict(self)
        d["register"] = list(self.register)
        d["ppo"]["hidden"] = list(self.ppo.hidden)
        d["morph"]["init_bodies"] = [dict(b, delta=list(b["delta"])) for b in self.morph.init_bodies]
        return d

    def flat(self) -> dict:
        """Every setting by its flat name."""
        return {name: self.get(name) for name in flat_fields()}

    def get(self, name: str):
        """A setting by its flat name (``"morph_eps"``)."""
        group, f = flat_fields()[name]
        return getattr(getattr(self, group) if group else self, f.name)

    def set(self, name: str, value) -> None:
        """Change a setting by its flat name (unchecked: call :meth:`validate`)."""
        group, f = flat_fields()[name]
        setattr(getattr(self, group) if group else self, f.name, value)

    # ------------------------------------------------------------------ derived
    @property
    def env_rows(self) -> int:
        """Environments collected side by side (the leading dim of a collected batch)."""
        return self.env.num_worlds

    @property
    def frames_per_batch(self) -> int:
        return self.env_rows * self.ppo.rollout_steps

    @property
    def iterations(self) -> int:
        return max(1, self.ppo.total_frames // self.frames_per_batch)

    def log_std_bound(self, iteration: int) -> float | None:
        """The cap on the policy's log std at ``iteration`` (``None``: no cap)."""
        p = self.ppo
        if p.final_log_std is None:
            return None
        frac = min(1.0, iteration / self.iterations)
        return p.init_log_std + (p.final_log_std - p.init_log_std) * frac

    def validate(self) -> PPOConfig:
        if isinstance(self.register, str) or not all(isinstance(m, str) for m in self.register):
            raise ValueError(f"register must be module names, got {self.register!r}")
        self.register = tuple(self.register)
        robots = importlib.import_module("torchrl_abs.robots")  # MuJoCo: imported by the checks, not the parser
        robots.get_task(self.robot)  # ValueError: the robots with a task, the provided ones, the closest
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise ValueError(f"seed must be an integer in [0, {MAX_SEED}], got {self.seed!r}")
        if self.preset not in HYPERPARAMETER_PRESETS:
            raise ValueError(f"preset must be one of {list(HYPERPARAMETER_PRESETS)}, got {self.preset!r}")
        if self.env.kind == "gym":  # the name of one GymEnv before 0.2 (it ignored num_worlds)
            self.env.kind, self.env.num_worlds = "serial", 1
        if self.env.kind not in ENVS:
            raise ValueError(f"env must be one of {list(ENVS)}, got {self.env.kind!r}")
        if self.env.kind != "batched" and robots.get_robot(self.robot).gym_id is None:
            raise ValueError(
                f"env {self.env.kind!r} needs a Gymnasium task: robot {self.robot!r} trains with env 'batched'"
            )
        names = ("total_frames", "num_worlds", "rollout_steps", "epochs", "minibatch_size", "max_episode_steps")
        names += ("eval_every", "eval_episodes", "checkpoint_every", "final_eval_episodes")
        for name in names:
            if self.get(name) < 1:
                raise ValueError(f"{name} must be >= 1, got {self.get(name)}")
        if self.ppo.minibatch_size > self.frames_per_batch:
            raise ValueError(
                f"minibatch_size ({self.ppo.minibatch_size}) must be <= the frames per batch, "
                f"num_worlds * rollout_steps ({self.frames_per_batch})"
            )
        self._round_total_frames()
        if not 0 < self.ppo.lr < 1:
            raise ValueError(f"lr must be in (0, 1), got {self.ppo.lr}")
        if not (0 < self.ppo.gamma <= 1 and 0 <= self.ppo.gae_lambda <= 1):
            raise ValueError("gamma must be in (0, 1] and gae_lambda in [0, 1]")
        if self.logger not in ("csv", "tensorboard", "wandb"):
            raise ValueError(f"logger must be one of ['csv', 'tensorboard', 'wandb'], got {self.logger!r}")
        lo, hi = importlib.import_module("torchrl_abs.policies.actor").LOG_STD_RANGE
        if self.ppo.final_log_std is not None and not lo <= self.ppo.final_log_std <= hi:
            raise ValueError(
                f"final_log_std must be in [{lo:g}, {hi:g}] (the policy's log std range), got {self.ppo.final_log_std}"
            )
        if not self.ppo.hidden or any(
            isinstance(h, bool) or not isinstance(h, int) or not 1 <= h <= 4096 for h in self.ppo.hidden
        ):
            raise ValueError(f"hidden must be layer widths in [1, 4096], got {list(self.ppo.hidden)}")
        if self.env.threads < 0:
            raise ValueError(f"threads must be >= 0 (0: all CPUs), got {self.env.threads}")
        if self.ppo.activation not in ("tanh", "relu", "elu"):
            raise ValueError(f"activation must be one of ['tanh', 'relu', 'elu'], got {self.ppo.activation!r}")
        if self.init_from is not None and (not isinstance(self.init_from, str) or not self.init_from.strip()):
            raise ValueError(f"init_from must be a training run folder, got {self.init_from!r}")
        self._validate_morph()
        return self

    def _round_total_frames(self) -> None:
        """A run collects whole batches: a budget under one batch is refused, one between two
        multiples of the batch is rounded down to the lower (said on the ``torchrl_abs`` logger;
        the config then records the frames the run trains, as its results do). TorchRL's collector
        would round up instead, and collect frames beyond the budget."""
        frames, batch = self.ppo.total_frames, self.frames_per_batch
        if isinstance(frames, bool) or not isinstance(frames, int):
            raise ValueError(f"total_frames must be an integer, got {frames!r}")
        if frames < batch:
            raise ValueError(
                f"total_frames ({frames}) is less than one batch: frames_per_batch = num_worlds * rollout_steps "
                f"= {self.env.num_worlds} * {self.ppo.rollout_steps} = {batch}; give total_frames >= {batch} "
                "or a smaller num_worlds / rollout_steps"
            )
        whole = frames // batch * batch
        if whole != frames:
            log.info(
                "total_frames %d is not a multiple of frames_per_batch %d (num_worlds * rollout_steps): "
                "the run trains %d frames, %d whole batches (total_frames rounded down to %d)",
                frames,
                batch,
                whole,
                whole // batch,
                whole,
            )
            self.ppo.total_frames = whole

    def _validate_morph(self) -> None:
        if self.morph.mode not in MORPHS:
            raise ValueError(f"morph must be one of {list(MORPHS)}, got {self.morph.mode!r}")
        if self.morph.attack not in ATTACKS:
            raise ValueError(f"morph_attack must be one of {list(ATTACKS)}, got {self.morph.attack!r}")

        def real(v) -> bool:
            return not isinstance(v, bool) and isinstance(v, int | float)

        if not real(self.morph.eps) or not 0 < self.morph.eps < 1:
            raise ValueError(f"morph_eps must be in (0, 1), got {self.morph.eps!r}")
        if not real(self.morph.vertices) or not 0 <= self.morph.vertices <= 1:
            raise ValueError(f"morph_vertices must be in [0, 1], got {self.morph.vertices!r}")
        if self.morph.vertices and self.morph.mode == "none":
            raise ValueError(
                "morph_vertices: with morph 'none' every body is the nominal one: use morph uniform or adversarial"
            )
        if not real(self.morph.share) or not 0 <= self.morph.share <= 1:
            raise ValueError(f"morph_share must be in [0, 1], got {self.morph.share!r}")
        if self.morph.optimizer not in MORPH_OPTIMIZERS:
            raise ValueError(f"morph_optimizer must be one of {list(MORPH_OPTIMIZERS)}, got {self.morph.optimizer!r}")
        if self.morph.init not in INITS:
            raise ValueError(f"morph_init must be one of {list(INITS)}, got {self.morph.init!r}")
        if self.morph.init != "uniform" and self.morph.optimizer != "de":
            raise ValueError(f"morph_init {self.morph.init!r} sets DE's initial population: use morph_optimizer 'de'")
        for name, lo in (("morph_every", 1), ("morph_archive", 1), ("morph_pop_size", 4), ("morph_generations", 1)):
            v = self.get(name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo:
                raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
        if isinstance(self.morph.episodes, bool) or not isinstance(self.morph.episodes, int) or self.morph.episodes < 1:
            raise ValueError(f"morph_episodes must be an integer >= 1, got {self.morph.episodes!r}")
        top = self.morph.top
        if isinstance(top, bool) or not isinstance(top, int) or top < 1:
            raise ValueError(f"morph_top must be an integer >= 1, got {top!r}")
        if top > 1 and self.morph.optimizer != "vertices":
            raise ValueError(
                f"morph_top {top}: de and cmaes add their best body only (1); morph_optimizer 'vertices' adds the "
                "morph_top worst vertices"
            )
        if self.morph.optimizer == "vertices":
            dim = _space(self.robot, self.morph.attack, self.morph.eps).dim
            most = importlib.import_module("torchrl_abs.attack.vertices").MAX_VERTICES
            if 2**dim > most:
                raise ValueError(
                    f"morph_optimizer 'vertices': the {self.morph.attack} box of {self.robot!r} has 2^{dim} vertices, "
                    f"more than {most}: use de or cmaes"
                )
            if top > 2**dim:
                raise ValueError(f"morph_top must be at most the box's 2^{dim} = {2**dim} vertices, got {top}")
        k = self.morph.seed
        if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= self.morph.pop_size:
            raise ValueError(f"morph_seed must be an integer in [0, morph_pop_size {self.morph.pop_size}], got {k!r}")
        if k and self.morph.optimizer != "de":
            raise ValueError(
                f"morph_seed seeds DE's initial population: use morph_optimizer 'de', not {self.morph.optimizer!r}"
            )
        self._validate_init_bodies()
        if not isinstance(self.morph.mirror, bool):
            raise ValueError(f"morph_mirror must be true or false, got {self.morph.mirror!r}")
        if self.morph.mirror:
            if self.morph.mode != "adversarial":
                raise ValueError(f"morph_mirror mirrors the archive of morph 'adversarial', not {self.morph.mode!r}")

            names = _space(self.robot, self.morph.attack, self.morph.eps).names
            if not importlib.import_module("torchrl_abs.morphology.diagnostics").paired_parts(names):
                raise ValueError(f"morph_mirror: robot {self.robot!r} has no right/left pairs of parts ({names})")
        if not isinstance(self.morph.observe_body, bool):
            raise ValueError(f"observe_body must be true or false, got {self.morph.observe_body!r}")
        if self.morph.observe_body and self.morph.mode == "none":
            raise ValueError(
                "observe_body: with morph 'none' every body is the nominal one: use morph uniform or adversarial"
            )
        if self.morph.mode != "none" and self.env.kind != "batched":
            raise ValueError(
                f"morph {self.morph.mode!r} gives every training world its own body: it needs env 'batched'"
            )

    def _validate_init_bodies(self) -> None:
        bodies = self.morph.init_bodies
        if not isinstance(bodies, list | tuple):
            raise ValueError(f"morph_init_bodies must be a list of bodies, got {bodies!r}")
        if not bodies:
            return
        if self.morph.mode != "adversarial":
            raise ValueError(f"morph_init_bodies start the archive of morph 'adversarial', not {self.morph.mode!r}")
        if len(bodies) > self.morph.archive:
            raise ValueError(f"morph_init_bodies: {len(bodies)} bodies do not fit morph_archive {self.morph.archive}")

        dim = _space(self.robot, self.morph.attack, self.morph.eps).dim
        for i, body in enumerate(bodies):
            ok = isinstance(body, dict) and isinstance(body.get("delta"), list | tuple)
            delta = [float(x) for x in body["delta"]] if ok else []
            fitness = body.get("fitness") if ok else None
            if len(delta) != dim or not all(math.isfinite(x) for x in delta):
                raise ValueError(
                    f"morph_init_bodies: body {i} must have {dim} finite {self.morph.attack} deltas, got {body!r}"
                )
            if isinstance(fitness, bool) or not isinstance(fitness, int | float) or not math.isfinite(fitness):
                raise ValueError(f"morph_init_bodies: body {i} needs a finite fitness (attacked return), got {body!r}")
            if max(abs(x) for x in delta) > self.morph.eps * (1 + 1e-9):
                raise ValueError(
                    f"morph_init_bodies: body {i} ({body.get('source', '?')}) lies outside the morph_eps box "
                    f"(max |delta| {max(abs(x) for x in delta):g} > {self.morph.eps:g})"
                )


def read_archive_body(path: str, robot: str, attack: str) -> dict:
    """An archive entry from an attack's ``result.json`` (or its run folder): its ``delta_best`` and
    attacked return, checked to be a ``attack`` attack on ``robot``; ValueError naming the file
    otherwise. (The return is the one measured on the attacked policy, which may be another one:
    it only orders the archive's bodies for ``morph_seed``.)"""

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
#: PPO hyperparameters by name (``--preset``), per robot
HYPERPARAMETER_PRESETS: dict[str, dict[str, dict]] = {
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
    return dict(HYPERPARAMETER_PRESETS[preset].get(robot, {}))


#: what a run's config.json records besides its settings: taken from the teacher
_DERIVED = ("robot", "attack", "eps")


def _s(default, help: str, *, factory: bool = False):
    if factory:
        return field(default_factory=lambda: default, metadata={"help": help})
    return field(default=default, metadata={"help": help})


@dataclass
class AdaptConfig:
    """Settings of an adaptation run (``recipes/adapt_train.py``: one flag each; the run is
    :func:`torchrl_abs.training.adaptation.train_adaptive`)."""

    teacher: str = _s("walker2d-robust", "the policy that observes its body (a policy file or shipped name)")
    history: int = _s(128, "H: control steps of observations and actions the estimator reads (at least 40)")
    channels: int = _s(32, "width of the estimator's embedding and temporal convolutions")
    estimate_every: int = _s(
        4, "control steps between two estimates (RMA runs its estimator at a tenth of the policy's rate)"
    )
    iterations: int = _s(30, "rounds of collect, fit, archive")
    bodies: int = _s(64, "bodies drawn per iteration")
    episodes: int = _s(4, "episodes of each body per iteration")
    num_worlds: int = _s(256, "worlds simulated at once")
    max_episode_steps: int = _s(1000, "episode length")
    keep: float = _s(0.25, "share of the running worlds' steps kept for the data set, in (0, 1]")
    buffer: int = _s(200_000, "steps held in the data set (the most recent; H x (obs + act) float16 each)")
    epochs: int = _s(1, "passes over the data set per iteration")
    batch_size: int = _s(512, "minibatch of the estimator's fit")
    lr: float = _s(1e-3, "Adam learning rate of the estimator")
    action_weight: float = _s(
        0.0, "weight of the action loss: the student's mean action against the teacher's on the true body"
    )
    head_lr: float = _s(
        0.0, "learning rate of the policy head acting on the estimate (a copy of the teacher's; 0: frozen, pure RMA)"
    )
    oracle_iterations: int = _s(2, "first iterations acting on the true body (the teacher's own gait)")
    vertices: float = _s(0.5, "share of the box draws at a random vertex of the box")
    share: float = _s(0.25, "share of the bodies drawn from the archive of the worst bodies found")
    archive: int = _s(32, "bodies the archive holds (the most recent)")
    top: int = _s(4, "bodies with the lowest return per iteration that join the archive")
    mirror: bool = _s(True, "each archived body joins with its mirror image (right and left swapped)")
    init_bodies: tuple[str, ...] = _s(
        (), "attack results (result.json or run folders) the archive starts with", factory=True
    )
    eval_every: int = _s(5, "iterations between vertex checks (0: only the final one)")
    vertex_episodes: int = _s(2, "episodes per vertex in a vertex check (0: none)")
    final_episodes: int = _s(50, "episodes on the nominal body in the final evaluation")
    seed: int = _s(0, "seed of the bodies, the episodes and the estimator's initial weights")
    threads: int = _s(0, "torch threads (0: torch's default)")

    def validate(self) -> AdaptConfig:
        """Check every setting (ValueError naming it and its allowed values); returns self."""
        ints = {
            "history": (importlib.import_module("torchrl_abs.policies.adaptive").min_history(), 1000),
            "channels": (1, 1024),
            "estimate_every": (1, 1000),
            "iterations": (1, 100_000),
            "bodies": (1, 100_000),
            "episodes": (1, 10_000),
            "num_worlds": (1, 65_536),
            "max_episode_steps": (1, 1_000_000),
            "buffer": (1, 100_000_000),
            "epochs": (0, 1000),
            "batch_size": (1, 1_000_000),
            "oracle_iterations": (0, 100_000),
            "archive": (1, 100_000),
            "top": (0, 100_000),
            "eval_every": (0, 100_000),
            "vertex_episodes": (0, 10_000),
            "final_episodes": (1, 100_000),
            "seed": (0, 2**31 - 1),
            "threads": (0, 1024),
        }
        for name, (lo, hi) in ints.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ValueError(f"{name} must be an int in [{lo}, {hi}], got {v!r}")
        for name in ("keep", "vertices", "share"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= float(v) <= 1.0:
                raise ValueError(f"{name} must be a number in [0, 1], got {v!r}")
        if not 0.0 < float(self.keep):
            raise ValueError(f"keep must be in (0, 1], got {self.keep!r}")
        if isinstance(self.lr, bool) or not isinstance(self.lr, int | float) or not 0.0 < float(self.lr) < 1.0:
            raise ValueError(f"lr must be a number in (0, 1), got {self.lr!r}")
        for name in ("action_weight", "head_lr"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= float(v) < 1e6:
                raise ValueError(f"{name} must be a number >= 0, got {v!r}")
        if float(self.head_lr) >= 1.0:
            raise ValueError(f"head_lr must be a number in [0, 1), got {self.head_lr!r}")
        if not isinstance(self.teacher, str) or not self.teacher:
            raise ValueError(f"teacher must be a policy file or shipped policy name, got {self.teacher!r}")
        if not isinstance(self.mirror, bool):
            raise ValueError(f"mirror must be true or false, got {self.mirror!r}")
        self.init_bodies = tuple(self.init_bodies)
        return self

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    @classmethod
    def from_dict(cls, d: dict) -> AdaptConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        d = {k: v for k, v in d.items() if k not in _DERIVED}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown adaptation settings {unknown}; known: {sorted(names)}")
        d = dict(d)
        if "init_bodies" in d:
            d["init_bodies"] = tuple(d["init_bodies"])
        return cls(**d)
