"""The attack's settings: one typed config, its presets, and every check in one place.

    >>> from torchrl_abs.attack import AttackConfig
    >>> cfg = AttackConfig(robot="walker2d", attack="length", eps=0.05).resolved()
    >>> cfg.pop_size, cfg.generations, cfg.episodes, cfg.repeats
    (8, 10, 8, 10)

``resolved()`` fills what the preset decides (population, generations, episodes, repeats,
the held-out selection), checks every value and the seed streams, and returns a new config
whose every field is concrete: the one written to ``config.json`` and used by the run. It reads
nothing but the robot registry: :func:`~torchrl_abs.attack.preflight` adds the checks against
this machine (robot modules and files, memory, Ray, the policy file and its digest, OpenGL).

The module itself imports only the choice lists and the seeds: every command line is built from
these fields before anything heavy loads (``--help`` in about a second); the registry and the
perturbation spaces (MuJoCo) are imported by the checks that need them.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
from dataclasses import dataclass, field, fields
from typing import Any

from torchrl_abs.attack.race import race_schedule
from torchrl_abs.choices import (
    ATTACK_HELP,
    BACKENDS,
    BOUNDS,
    ENVS,
    INITS,
    MISSING_MESHES,
    OPTIMIZERS,
    RACES,
    STRATEGIES,
    TARGETS,
)
from torchrl_abs.io import expand_paths
from torchrl_abs.seeds import ATTACK_MAX_SEED as MAX_SEED
from torchrl_abs.seeds import FINAL_SEED_BASE, SEARCH_SEED_BASE, SEED_STRIDE, VALIDATION_SEED_BASE

__all__ = ["BUDGET_PRESETS", "MAX_SEED", "AttackConfig"]

#: what a preset sets (None: the robot's paper population, see ``Robot.paper_pop_size``)
#: the attack's search budgets by name (``--preset``): NP, G, M and R
BUDGET_PRESETS: dict[str, dict[str, int | None]] = {
    "quick": {"pop_size": 8, "generations": 10, "episodes": 8, "repeats": 10},
    "paper": {"pop_size": None, "generations": 100, "episodes": 50, "repeats": 100},
}


#: where a config keeps its perturbation space (:attr:`AttackConfig.space`), and the fields it is built from
_SPACE = "_space"
_SPACE_FROM = ("robot", "attack", "eps", "register", "asset_root", "missing_meshes", "robot_sha256")


def _help(text: str) -> dict:
    return {"help": text}


def _robots():
    """:mod:`torchrl_abs.robots`, imported by the checks (it loads MuJoCo; the parsers do not)."""
    return importlib.import_module("torchrl_abs.robots")


def _physics():
    """:mod:`torchrl_abs.morphology.physics`: the perturbation spaces, imported by the checks."""
    return importlib.import_module("torchrl_abs.morphology.physics")


@dataclass(frozen=True)
class AttackConfig:
    """Every setting of an attack (each field's ``help`` is its CLI help).

    Fields left ``None`` are decided by :meth:`resolved` from the preset and the robot.
    """

    robot: str = field(default="walker2d", metadata=_help("registered robot with a task"))
    register: tuple[str, ...] = field(
        default=(), metadata=_help("modules to import first that register robots (e.g. mypkg.robots)")
    )
    asset_root: str | None = field(
        default=None,
        metadata=_help(
            "folder of a robot read from its upstream repository (h1, h1-2, g1: a clone of "
            "unitreerobotics/unitree_rl_gym; default: $UNITREE_RL_GYM)"
        ),
    )
    missing_meshes: str = field(
        default="error",
        metadata=_help(
            "a mesh file the asset folder lacks: error names it; drop runs without the geoms that use it "
            "(a stand-in, recorded in the result as robot_stand_ins)"
        ),
    )
    policy: str | None = field(
        default=None,
        metadata=_help(
            "policy: a shipped name such as walker2d-v1, a policy file, torchscript:PATH, onnx:PATH, "
            "sb3:PATH[?vecnormalize=STATS.pkl] or an RL Zoo agent folder (default: the robot's current shipped policy)"
        ),
    )
    attack: str = field(
        default="length",
        metadata=_help(ATTACK_HELP),
    )
    eps: float = field(default=0.05, metadata=_help("bound of ||delta||_inf, in (0, 1)"))
    preset: str = field(default="quick", metadata=_help("quick (minutes) or paper (NP 14/26/38, G 100, M 50, R 100)"))
    optimizer: str = field(default="de", metadata=_help("de (Algorithm 1), cmaes or random"))
    strategy: str = field(
        default="corners",
        metadata=_help(
            "corners: a vertex stage (every part at +-eps: all 2^D vertices, or a structured sample) takes "
            "vertex-share of the budget, then the optimiser starts from the strongest vertices; paper: "
            "Algorithm 1 alone, every episode to the optimiser"
        ),
    )
    vertex_share: float = field(
        default=0.5, metadata=_help("corners: share of the search's episode budget for the vertex stage, in (0, 1)")
    )
    vertex_race: str = field(
        default="halving",
        metadata=_help(
            "corners: how the vertex stage spends its share: halving (successive halving: every vertex a few "
            "episodes, the stronger half more, ..., down to NP vertices measured on many; torchrl_abs.attack.race) "
            "or flat (every vertex the same episodes)"
        ),
    )
    vertex_episodes: int | None = field(
        default=None,
        metadata=_help(
            "corners: episodes per vertex, 1 to M; flat: every vertex's (default: as many as the share allows for "
            "every vertex, at most M); halving: at least this many in the first round (default 1)"
        ),
    )
    pop_size: int | None = field(default=None, metadata=_help("NP, candidates per generation (>= 4)"))
    generations: int | None = field(default=None, metadata=_help("generations after the initial population (>= 1)"))
    episodes: int | None = field(default=None, metadata=_help("M, episodes per fitness (>= 1)"))
    repeats: int | None = field(default=None, metadata=_help("R, repeats of the final M-episode evaluation (Eq. 9)"))
    mutation: tuple[float, ...] = field(default=(0.5, 1.0), metadata=_help("DE's F, or F_lo F_hi to dither"))
    crossover: float = field(default=0.7, metadata=_help("DE's CR, in [0, 1]"))
    bounds: str = field(default="resample", metadata=_help("DE box handling: resample or clip"))
    init: str = field(
        default="uniform",
        metadata=_help("DE's initial population: uniform in the box (Algorithm 1) or vertices (every part at +-eps)"),
    )
    target: str = field(default="reevaluate", metadata=_help("DE targets: reevaluate (Algorithm 1) or cached"))
    init_bodies: tuple[tuple[float, ...], ...] = field(
        default=(),
        metadata=_help(
            "deltas placed in DE's initial population, e.g. adversarial bodies found before "
            "(CLI: result.json files of attacks)"
        ),
    )
    crn: bool = field(default=True, metadata=_help("common random numbers: one seed row per generation"))
    select_top: int | None = field(
        default=None,
        metadata=_help("held-out selection: the k best distinct candidates re-evaluated (default ceil(NP/2); 0: off)"),
    )
    select_episodes: int | None = field(
        default=None, metadata=_help("episodes per candidate of the held-out selection (default 2 M)")
    )
    env: str = field(
        default="batched",
        metadata=_help(
            "where episodes run: batched (MultiBodyEnv), serial or parallel (TorchRL SerialEnv / ParallelEnv "
            "of Gymnasium workers with the MorphologyTransform; worlds = workers, parallel: at most one "
            "process per CPU, each exiting with the run)"
        ),
    )
    worlds: int = field(default=256, metadata=_help("worlds simulated at once (workers of serial / parallel)"))
    threads: int = field(default=0, metadata=_help("physics threads (0: all CPUs)"))
    max_episode_steps: int = field(default=1000, metadata=_help("episode length in env steps"))
    deterministic: bool = field(default=False, metadata=_help("act with the policy's mode instead of sampling"))
    seed: int = field(default=0, metadata=_help(f"seed of the search, an integer in [0, {MAX_SEED}]"))
    backend: str = field(default="local", metadata=_help("local, or ray (candidates split over Ray actors)"))
    ray_address: str | None = field(default=None, metadata=_help("Ray cluster address (default: a local Ray)"))
    ray_actors: int | None = field(default=None, metadata=_help("Ray actors (default: one per CPU of the cluster)"))
    render: bool = field(default=True, metadata=_help("pictures and the walking animation of the result"))
    render_steps: int = field(default=300, metadata=_help("env steps of the walking animation"))
    policy_sha256: str | None = field(default=None, metadata=_help("filled by preflight(): the policy file's digest"))
    robot_sha256: str | None = field(
        default=None, metadata=_help("filled by preflight(): a deploy-contract robot's files' digest")
    )

    def __post_init__(self):
        for name in ("policy", "asset_root"):  # a pathlib.Path is a path: kept as its text
            value = getattr(self, name)
            if isinstance(value, os.PathLike):
                object.__setattr__(self, name, os.fspath(value))

    # ------------------------------------------------------------------ dict form
    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["mutation"] = list(self.mutation)
        d["register"] = list(self.register)
        d["init_bodies"] = [list(b) for b in self.init_bodies]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, asset_root: str | None = None) -> AttackConfig:
        """A config from ``config.json`` (runs older than the held-out selection ran without it);
        ``asset_root``: where the robot's files are now, instead of where the run recorded them (a
        policy recorded under it, ``{asset_root}/...``, follows)."""
        known = {f.name for f in fields(cls)}
        data = dict(data)
        # adaptive M (tried, then dropped): runs of its time record max_episodes, equal to M when it was off
        legacy = data.pop("max_episodes", None)
        if legacy is not None and legacy != data.get("episodes"):
            raise ValueError(
                f"max_episodes {legacy} (adaptive M, no longer in the code) differs from episodes "
                f"{data.get('episodes')}: this run cannot be repeated by the current code"
            )
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown attack settings {unknown}")
        values = data  # a copy already
        values.setdefault("select_top", 0)
        values.setdefault("select_episodes", 0)
        values.setdefault("strategy", "paper")  # runs older than the vertex stage ran Algorithm 1 alone
        values.setdefault("vertex_race", "flat")  # runs older than the race gave every vertex the same episodes
        if values["strategy"] == "paper":
            values.setdefault("vertex_episodes", 0)
        values["register"] = tuple(values.get("register", ()))
        values["init_bodies"] = tuple(tuple(float(x) for x in b) for b in values.get("init_bodies", ()))
        m = values.get("mutation", (0.5, 1.0))
        values["mutation"] = tuple(m) if isinstance(m, list | tuple) else (float(m),)
        # paths recorded portably (io.portable): the asset root relative to the working directory,
        # the policy under it as {asset_root}/..., files of the working directory as ./...
        root = os.fspath(asset_root) if asset_root is not None else values.get("asset_root")
        if isinstance(root, str) and not os.path.isabs(root):
            values["asset_root"] = root = os.path.abspath(root)
        values["policy"] = expand_paths(values.get("policy"), root, what="policy")
        return cls(**values)

    def replace(self, **changes) -> AttackConfig:
        """A copy with ``changes``; it keeps this config's :attr:`space` when what the space is built from
        stays the same."""
        new = dataclasses.replace(self, **changes)
        space = self.__dict__.get(_SPACE)
        if space is not None and all(getattr(new, k) == getattr(self, k) for k in _SPACE_FROM):
            object.__setattr__(new, _SPACE, space)
        return new

    def __getstate__(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != _SPACE}  # a copy or pickle builds its own space

    @property
    def space(self):
        """The perturbation space of ``robot``, ``attack`` and ``eps``
        (:func:`~torchrl_abs.morphology.physics.perturbation_space`: a
        :class:`~torchrl_abs.morphology.BodyShapeSpace` for a shape attack), built once per config on first
        use (the robot must be registered) and kept out of the fields: not compared, not in
        :meth:`to_dict` nor ``config.json``."""
        space = self.__dict__.get(_SPACE)
        if space is None:
            space = _physics().perturbation_space(self.robot, self.attack, self.eps)
            object.__setattr__(self, _SPACE, space)
        return space

    # ------------------------------------------------------------------ derived
    @property
    def rounds(self) -> int:
        """ask/tell rounds of Algorithm 1 with this budget: DE evaluates its initial population
        first (the rounds of ``strategy="paper"``; ``plan(dim).rounds`` is what a run does)."""
        return self.generations + (1 if self.optimizer == "de" else 0)

    @property
    def episode_budget(self) -> int:
        """The search's episode budget: what Algorithm 1 spends with NP, G and M (every strategy
        stays within it; the held-out selection and the final evaluation come on top)."""
        init = self.pop_size if self.optimizer == "de" else 0
        return self.episodes * (init + self.generations * self.candidates_per_round())

    def plan(self, dim: int) -> SearchPlan:
        """How the search spends :attr:`episode_budget` on a box of ``dim`` parts (resolved config)."""
        M, budget = self.episodes, self.episode_budget
        if self.strategy == "paper":
            return SearchPlan(budget, 0, 0, self.generations, self.rounds)
        total_vertices = 2**dim if dim <= 62 else 2**62
        init = self.pop_size * M if self.optimizer == "de" else 0
        per_generation = self.candidates_per_round() * M
        # the vertex stage's share, leaving the optimiser at least one generation where it can
        share = min(int(self.vertex_share * budget), max(0, budget - init - per_generation))
        if self.vertex_race == "halving":
            count, race = self._race(total_vertices, share)
            spent = sum(n * e for n, e in race)
            per_round = M * (1 if self.crn else self.candidates_per_round())
            seed_rounds = max(1, math.ceil(sum(e for _, e in race) / per_round))
        else:
            each = self.vertex_episodes or max(1, min(M, share // total_vertices))
            count = int(min(total_vertices, max(2, share // each)))
            race, spent, seed_rounds = ((count, each),), count * each, 1
        left = budget - spent - init
        generations = max(0 if self.optimizer == "de" else 1, left // per_generation)
        rounds = 1 + generations + (1 if self.optimizer == "de" else 0)
        return SearchPlan(budget, count, race[0][1], generations, rounds, race, seed_rounds)

    def _race(self, total_vertices: int, share: int) -> tuple[int, tuple[tuple[int, int], ...]]:
        """The vertex race of ``vertex_race="halving"`` within ``share`` episodes
        (:func:`~torchrl_abs.attack.race.race_schedule`): the first round every vertex that fits half
        of it, at least ``vertex_episodes`` and at most M episodes each; the other half raced down
        to NP vertices, at most 4 M episodes for one."""
        first, M = self.vertex_episodes or 1, self.episodes
        race = race_schedule(
            total_vertices, share, keep=self.pop_size, first=first, most_first=max(first, M), most=max(first, 4 * M)
        )
        return race[0][0], race

    @property
    def de_kwargs(self) -> dict:
        if self.optimizer != "de":
            return {}
        return {
            "mutation": self.mutation[0] if len(self.mutation) == 1 else tuple(self.mutation),
            "crossover": self.crossover,
            "bounds": self.bounds,
            "init": self.init,
            "reevaluate_target": self.target == "reevaluate",
            "init_population": [list(b) for b in self.init_bodies] or None,
        }

    def candidates_per_round(self) -> int:
        """The most candidates one ask returns (DE re-evaluating its targets asks 2 NP)."""
        return self.pop_size * (2 if self.optimizer == "de" and self.target == "reevaluate" else 1)

    # ------------------------------------------------------------------ checks
    def check_settings(self) -> None:
        """The checks of :meth:`resolved` that need neither the robot registry nor MuJoCo: every field's
        type and every value that is checked on its own (a command line runs them before it loads
        anything heavy, so that ``--eps 2`` is refused at once). ValueError naming the setting."""
        self._check_types()
        if self.missing_meshes not in MISSING_MESHES:
            raise ValueError(f"missing-meshes must be one of {list(MISSING_MESHES)}, got {self.missing_meshes!r}")
        _check_real("eps", self.eps, lo=0.0, hi=1.0, open_lo=True, open_hi=True)
        if self.preset not in BUDGET_PRESETS:
            raise ValueError(f"preset must be one of {list(BUDGET_PRESETS)}, got {self.preset!r}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {list(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.target not in TARGETS:
            raise ValueError(f"target must be one of {list(TARGETS)}, got {self.target!r}")
        if self.bounds not in BOUNDS:
            raise ValueError(f"bounds must be one of {list(BOUNDS)}, got {self.bounds!r}")
        if self.init not in INITS:
            raise ValueError(f"init must be one of {list(INITS)}, got {self.init!r}")
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {list(STRATEGIES)}, got {self.strategy!r}")
        _check_real("vertex-share", self.vertex_share, lo=0.0, hi=1.0, open_lo=True, open_hi=True)
        if self.strategy == "paper" and self.vertex_episodes:
            raise ValueError("vertex-episodes sets the vertex stage of strategy 'corners': strategy 'paper' has none")
        if self.vertex_race not in RACES:
            raise ValueError(f"vertex-race must be one of {list(RACES)}, got {self.vertex_race!r}")
        if self.init != "uniform" and self.optimizer != "de":
            raise ValueError(f"init {self.init!r} sets DE's initial population: use it with optimizer 'de'")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {list(BACKENDS)}, got {self.backend!r}")
        if self.env not in ENVS:
            raise ValueError(f"env must be one of {list(ENVS)}, got {self.env!r}")
        if self.env != "batched" and self.backend == "ray":
            raise ValueError("backend 'ray' runs the batched env on every actor: use env 'batched' with it")
        mutation = tuple(self.mutation) if isinstance(self.mutation, list | tuple) else (self.mutation,)
        if len(mutation) not in (1, 2):
            raise ValueError(f"mutation takes one value (F) or two (F_lo F_hi), got {list(mutation)}")
        for F in mutation:
            _check_real("mutation", F, lo=0.0, hi=2.0)
        if len(mutation) == 2 and mutation[0] > mutation[1]:
            raise ValueError(f"mutation F_lo must be <= F_hi, got {list(mutation)}")
        _check_real("crossover", self.crossover, lo=0.0, hi=1.0)
        _check_int("seed", self.seed, lo=0, hi=MAX_SEED)
        if self.pop_size is not None:
            _check_int("pop_size", self.pop_size, lo=4, hi=100_000)
        for name in ("generations", "episodes", "repeats", "worlds", "max_episode_steps"):
            if getattr(self, name) is not None:
                _check_int(name, getattr(self, name), lo=1, hi=10**7)
        _check_int("threads", self.threads, lo=0, hi=4096)
        _check_int("render_steps", self.render_steps, lo=1, hi=10**6)

    def _check_types(self) -> None:
        """ValueError naming the first field whose value is not of its declared type (before any value
        is used: ``register="json"`` is a module name, not the modules ``j``, ``s``, ``o``, ``n``)."""
        for f in fields(self):
            value = getattr(self, f.name)
            kinds = [k.strip() for k in str(f.type).split("|")]
            if value is None and "None" in kinds:
                continue
            if not any(_is_kind(value, kind) for kind in kinds if kind != "None"):
                flag = f.name.replace("_", "-")
                want = " or ".join(_KIND_TEXT.get(k, k) for k in kinds)
                raise ValueError(f"{flag} must be {want}, got {type(value).__name__} {value!r}")

    def resolved(self) -> AttackConfig:
        """The concrete config: preset values filled in, every value and the seed streams checked
        (ValueError names the setting). Pure: it reads only the robot registry (the robot must be
        registered: :func:`~torchrl_abs.attack.preflight` registers one read from its upstream
        repository, and checks what depends on this machine)."""
        self.check_settings()
        _robots().get_task(self.robot)  # ValueError: the robots with a task, the provided ones, the closest
        _physics().attack_families(self.attack)  # ValueError naming the allowed names
        if self.env != "batched" and _robots().get_robot(self.robot).gym_id is None:
            raise ValueError(f"env {self.env!r} runs Gymnasium workers: robot {self.robot!r} has no Gymnasium id")
        mutation = tuple(self.mutation) if isinstance(self.mutation, list | tuple) else (self.mutation,)

        preset = BUDGET_PRESETS[self.preset]
        robot = _robots().get_robot(self.robot)
        pop = _first(self.pop_size, preset["pop_size"], robot.paper_pop_size)
        if pop is None:  # a registered robot without a paper population: 2 x the dimensions
            pop = max(8, 2 * self.space.dim)
        cfg = self.replace(
            mutation=mutation,
            pop_size=pop,
            generations=_first(self.generations, preset["generations"]),
            episodes=_first(self.episodes, preset["episodes"]),
            repeats=_first(self.repeats, preset["repeats"]),
        )
        _check_int("pop_size", cfg.pop_size, lo=4, hi=100_000)
        for name in ("generations", "episodes", "repeats", "worlds", "max_episode_steps"):
            _check_int(name, getattr(cfg, name), lo=1, hi=10**7)
        _check_int("threads", cfg.threads, lo=0, hi=4096)
        _check_int("render_steps", cfg.render_steps, lo=1, hi=10**6)
        if cfg.ray_actors is not None:
            _check_int("ray_actors", cfg.ray_actors, lo=1, hi=100_000)
        k = math.ceil(cfg.pop_size / 2) if cfg.select_top is None else cfg.select_top
        _check_int("select_top", k, lo=0, hi=100_000)
        m_val = 2 * cfg.episodes if cfg.select_episodes is None else cfg.select_episodes
        _check_int("select_episodes", m_val, lo=1 if k else 0, hi=10**7)
        cfg = cfg.replace(select_top=k, select_episodes=m_val if k else 0)
        if cfg.strategy == "paper":
            cfg = cfg.replace(vertex_episodes=0)
        else:
            if cfg.vertex_episodes is not None:
                _check_int("vertex_episodes", cfg.vertex_episodes, lo=1, hi=cfg.episodes)

            if cfg.vertex_race == "halving":  # the first round's least (the plan may give more)
                cfg = cfg.replace(vertex_episodes=cfg.vertex_episodes or 1)
            else:
                cfg = cfg.replace(vertex_episodes=cfg.plan(cfg.space.dim).vertex_episodes)
        cfg._check_init_bodies()
        cfg._check_seed_streams()
        return cfg

    def _check_init_bodies(self) -> None:
        if not self.init_bodies:
            return

        if self.optimizer != "de":
            raise ValueError(f"init-bodies seed DE's initial population: use optimizer 'de', not {self.optimizer!r}")
        if len(self.init_bodies) > self.pop_size:
            raise ValueError(f"init-bodies: {len(self.init_bodies)} bodies do not fit a population of {self.pop_size}")
        dim = self.space.dim
        for i, body in enumerate(self.init_bodies):
            try:
                values = [float(x) for x in body] if isinstance(body, list | tuple) else []
            except (TypeError, ValueError):  # complex or text entries
                values = []
            if len(values) != dim or not all(math.isfinite(x) for x in values):
                raise ValueError(f"init-bodies: body {i} must be {dim} finite {self.attack} deltas, got {body!r}")
            if max(abs(x) for x in values) > self.eps * (1 + 1e-9):
                raise ValueError(
                    f"init-bodies: body {i} lies outside the eps box (max |delta| "
                    f"{max(abs(x) for x in values):g} > eps {self.eps:g})"
                )

    def _check_seed_streams(self) -> None:
        per_round = self.episodes * (1 if self.crn else self.candidates_per_round())
        # strategy "corners": the vertex stage takes the first seed_rounds rounds' seeds, the optimiser's follow
        rounds = self.rounds + (self.plan(self.space.dim).seed_rounds if self.strategy != "paper" else 0)
        search_end = SEARCH_SEED_BASE + self.seed * SEED_STRIDE + rounds * per_round
        if search_end > FINAL_SEED_BASE:
            raise ValueError(
                f"the search needs {rounds * per_round} episode seeds from seed {self.seed}: more than its "
                f"stream holds; lower generations, episodes or seed, or keep crn on"
            )
        if self.repeats * self.episodes > VALIDATION_SEED_BASE - FINAL_SEED_BASE:
            raise ValueError(f"repeats x episodes ({self.repeats * self.episodes}) exceeds the final seed stream")


@dataclass(frozen=True)
class SearchPlan:
    """How a search spends its episode budget (:meth:`AttackConfig.plan`).

    Attributes:
        budget: the episode budget (Algorithm 1's NP, G, M).
        vertices: vertices of the box evaluated first (0: no vertex stage).
        vertex_episodes: episodes per vertex on common seeds (of the race's first round).
        generations: the optimiser's generations after its initial population.
        rounds: ask/tell rounds in all (the vertex stage is one).
        race: the vertex stage's rounds, ``((vertices, episodes each), ...)``: one round when flat.
        seed_rounds: rounds of the search's seed stream the vertex stage plays (the optimiser's follow).
    """

    budget: int
    vertices: int
    vertex_episodes: int
    generations: int
    rounds: int
    race: tuple[tuple[int, int], ...] = ()
    seed_rounds: int = 0


_KIND_TEXT = {
    "str": "a string",
    "int": "an integer",
    "float": "a number",
    "bool": "True or False",
    "None": "None",
    "tuple[str, ...]": "a list of strings",
    "tuple[float, ...]": "a list of numbers",
    "tuple[tuple[float, ...], ...]": "a list of lists of numbers",
}


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_kind(value, kind: str) -> bool:
    """Whether ``value`` is of the annotation ``kind`` (the config's own: str, int, float, bool, tuples)."""
    sequence = isinstance(value, list | tuple)
    if kind == "str":
        return isinstance(value, str)
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "float":
        return _is_number(value)
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "tuple[str, ...]":
        return sequence and all(isinstance(v, str) for v in value)
    if kind == "tuple[float, ...]":  # mutation: F alone is accepted too
        return _is_number(value) or (sequence and all(_is_number(v) for v in value))
    if kind == "tuple[tuple[float, ...], ...]":
        return sequence and all(isinstance(b, list | tuple) and all(_is_number(v) for v in b) for b in value)
    return True  # a type this check does not know: the value checks below decide


def _first(*values):
    """The first value that is not None (an explicit 0 stays 0, and is then checked)."""
    return next((v for v in values if v is not None), None)


def _check_int(name: str, value, *, lo: int, hi: int) -> None:
    flag = name.replace("_", "-")
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{flag} must be an integer in [{lo}, {hi}], got {value!r}")


def _check_real(name, value, *, lo, hi, open_lo=False, open_hi=False) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (lo < value if open_lo else lo <= value) and (value < hi if open_hi else value <= hi)
    if not ok:
        left, right = "(" if open_lo else "[", ")" if open_hi else "]"
        raise ValueError(f"{name} must be in {left}{lo:g}, {hi:g}{right}, got {value!r}")
