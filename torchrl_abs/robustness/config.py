"""The robustness protocol's settings: one typed config, its two budgets, and every check that needs
no robot.

    >>> from torchrl_abs.robustness import RobustnessConfig
    >>> cfg = RobustnessConfig(policies={"vanilla": "walker2d"}, quick=True).resolved()
    >>> cfg.pop_size, cfg.clean_episodes, cfg.certify_bodies, cfg.eps
    (8, 100, 299, (0.05, 0.1))

Each field's ``help`` is its command line's help (``recipes/robustness.py``, built from these fields
by :func:`torchrl_abs.cli.add_config_flags`). The module imports only the choice lists and the
attack's settings: the command line is built from it before anything heavy loads.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass, field

from torchrl_abs.attack.config import AttackConfig
from torchrl_abs.choices import ATTACK_HELP, MISSING_MESHES, STRATEGIES

__all__ = ["BUDGETS", "FULL", "QUICK", "RUN_KIND", "RobustnessConfig", "parse_policies"]

#: the kind recorded in the protocol's folder (other recipes refuse it, and it refuses theirs)
RUN_KIND = "robustness"

#: the budget of every measure, and the quick one (``quick=True``, ``--quick``)
FULL = {
    "pop_size": 14,
    "generations": 15,
    "episodes": 20,
    "repeats": 20,
    "clean_episodes": 500,
    "body_episodes": 200,
    "vertex_episodes": 2,
    "vertex_top": 8,
    "certify_bodies": 299,
    "certify_episodes": 8,
    "transfer_episodes": 50,
}
QUICK = {
    "pop_size": 8,
    "generations": 10,
    "episodes": 8,
    "repeats": 10,
    "clean_episodes": 100,
    "body_episodes": 50,
    "vertex_episodes": 2,
    "vertex_top": 4,
    "certify_bodies": 299,
    "certify_episodes": 2,
    "transfer_episodes": 10,
}
#: the settings that the budget decides when left ``None``
BUDGETS = tuple(FULL)


def _help(text: str) -> dict:
    return {"help": text}


def _budget(text: str):
    return field(default=None, metadata=_help(text))


@dataclass(frozen=True)
class RobustnessConfig:
    """Every setting of the robustness protocol (each field's ``help`` is its CLI help).

    ``policies`` maps a name (a folder under the protocol's folder) to a policy (a shipped name or
    a file, as :func:`~torchrl_abs.policies.load_policy` reads it); the first is the reference.
    Budget fields left ``None`` are decided by :meth:`resolved`: :data:`QUICK` with ``quick``, else
    :data:`FULL`.
    """

    policies: dict[str, str] = field(
        default_factory=dict,
        metadata=_help("a policy to compare (a shipped name or a file), repeated; the first is the reference"),
    )
    robot: str | None = field(
        default=None,
        metadata=_help("the robot (default: the policy files' own; needed for torchscript:, sb3: and onnx:)"),
    )
    register: tuple[str, ...] = field(default=(), metadata=_help("modules that register robots"))
    asset_root: str | None = field(
        default=None, metadata=_help("folder of a robot read from its upstream repository (h1, h1-2, g1)")
    )
    missing_meshes: str = field(
        default="error", metadata=_help("a mesh file the asset folder lacks: error names it; drop runs without it")
    )
    attack: str = field(default="length", metadata=_help(ATTACK_HELP))
    eps: tuple[float, ...] = field(default=(0.05, 0.1), metadata=_help("the eps boxes of the attacks"))
    quick: bool = field(
        default=False,
        metadata=_help(
            "the quick budget for every measure not given explicitly: "
            + ", ".join(f"--{k.replace('_', '-')} {v}" for k, v in QUICK.items())
        ),
    )
    pop_size: int | None = _budget("NP of the attacks")
    generations: int | None = _budget("generations of the attacks' budget")
    episodes: int | None = _budget("M, episodes per fitness of the attacks")
    repeats: int | None = _budget("R of the attacks' final evaluation")
    clean_episodes: int | None = _budget("episodes on the nominal body")
    body_episodes: int | None = _budget("episodes on the reference's adversarial body and on the worst vertex")
    vertex_episodes: int | None = _budget("episodes per vertex of the eps box in the vertex check, 0: no vertex check")
    vertex_top: int | None = _budget(
        "the worst vertices run again on --episodes (M) episodes before the worst is chosen"
    )
    certify_bodies: int | None = _budget("uniform bodies of the certificate over the box, 0: no certificate")
    certify_episodes: int | None = _budget("episodes per body of the certificate")
    transfer_episodes: int | None = _budget("episodes of the strongest body in plain Gymnasium, 0: no transfer")
    certify_threshold: float = field(
        default=0.5, metadata=_help("a certificate body fails below this share of the clean return")
    )
    strategy: str = field(
        default="corners",
        metadata=_help("the attacks' search: corners (vertex stage, then DE) or paper (Algorithm 1 alone)"),
    )
    pictures: bool = field(default=True, metadata=_help("a picture of the strongest body on each card"))
    max_episode_steps: int = field(default=1000, metadata=_help("episode length"))
    seed: int = field(default=0, metadata=_help("seed of the attacks"))
    render: bool = field(default=False, metadata=_help("pictures and animations of every attack"))

    def __post_init__(self):
        if isinstance(self.asset_root, os.PathLike):  # a pathlib.Path is a path: kept as its text
            object.__setattr__(self, "asset_root", os.fspath(self.asset_root))

    def replace(self, **changes) -> RobustnessConfig:
        return dataclasses.replace(self, **changes)

    @property
    def reference(self) -> str:
        """The name of the reference policy (the first)."""
        return next(iter(self.policies))

    def resolved(self) -> RobustnessConfig:
        """The concrete config: the budget filled in (:data:`QUICK` with ``quick``, else :data:`FULL`),
        every value checked (ValueError naming the setting). Pure: reads no robot, no file; the
        attacks' own settings are checked by :func:`~torchrl_abs.attack.preflight` when the
        protocol runs."""
        preset = QUICK if self.quick else FULL
        budget = {name: preset[name] if getattr(self, name) is None else getattr(self, name) for name in BUDGETS}
        cfg = self.replace(
            policies={k: os.fspath(v) if isinstance(v, os.PathLike) else v for k, v in dict(self.policies).items()},
            eps=tuple(self.eps) if isinstance(self.eps, Iterable) else (self.eps,),
            register=tuple(self.register),
            **budget,
        )
        cfg._check()
        return cfg

    def _check(self) -> None:
        if not self.policies:
            raise ValueError("policy: give at least one NAME=POLICY")
        for name, policy in self.policies.items():
            if not isinstance(name, str) or not name or os.sep in name or name in (".", ".."):
                raise ValueError(f"policy: a name is a folder name under --out, got {name!r}")
            if not isinstance(policy, str) or not policy:
                raise ValueError(f"policy: {name!r} needs a policy (a shipped name or a file), got {policy!r}")
        if not self.eps:
            raise ValueError("eps: give at least one eps box")
        for name in ("clean_episodes", "body_episodes", "max_episode_steps"):
            _check_int(name, getattr(self, name), 1, "")
        _check_int("vertex_episodes", self.vertex_episodes, 0, " (0: no vertex check)")
        _check_int("vertex_top", self.vertex_top, 1, "")
        for name in ("certify_bodies", "transfer_episodes"):
            _check_int(name, getattr(self, name), 0, " (0: none)")
        _check_int("certify_episodes", self.certify_episodes, 1, "")
        t = self.certify_threshold
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or not 0 < t <= 1:
            raise ValueError(f"certify-threshold must be in (0, 1], got {t}")
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {list(STRATEGIES)}, got {self.strategy!r}")
        if self.missing_meshes not in MISSING_MESHES:
            raise ValueError(f"missing-meshes must be one of {list(MISSING_MESHES)}, got {self.missing_meshes!r}")

    def attack_config(self, policy: str, eps: float, *, robot: str, asset_root: str | None) -> AttackConfig:
        """The fresh attack on ``policy`` at ``eps`` (resolved config): this protocol's budget, strategy and seed."""
        return AttackConfig(
            robot=robot,
            policy=policy,
            attack=self.attack,
            eps=eps,
            pop_size=self.pop_size,
            generations=self.generations,
            episodes=self.episodes,
            repeats=self.repeats,
            max_episode_steps=self.max_episode_steps,
            seed=self.seed,
            strategy=self.strategy,
            register=tuple(self.register),
            asset_root=asset_root,
            missing_meshes=self.missing_meshes,
            render=self.render,
        )


def _check_int(name: str, value, lo: int, what: str) -> None:
    """ValueError naming the flag unless ``value`` is an integer >= ``lo`` (``what``: what ``lo`` means)."""
    flag = name.replace("_", "-")
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{flag} must be an integer >= {lo}{what}, got {value!r}")
    if value < lo:
        raise ValueError(f"{flag} must be >= {lo}{what}, got {value}")


def parse_policies(items: Iterable[str]) -> dict[str, str]:
    """``NAME=POLICY`` items (the command line's ``--policy``) as ``{name: policy}``, in order."""
    policies = {}
    for item in items:
        name, sep, policy = item.partition("=")
        if not sep or not name or not policy:
            raise ValueError(f"policy must be NAME=POLICY (a shipped name or a file), got {item!r}")
        if name in policies:
            raise ValueError(f"policy: the name {name!r} is given twice")
        policies[name] = policy
    if not policies:
        raise ValueError("policy: give at least one NAME=POLICY")
    return policies
