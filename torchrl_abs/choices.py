"""Every choice list of the package's settings, in one place: the configs validate against these,
the command lines offer them, the docs name them.

Where episodes run (``env``), for the attack, evaluation and training alike:

- ``"batched"``: the project's batched env (:class:`~torchrl_abs.envs.MultiBodyEnv`), every world
  its own body, stepped in C threads;
- ``"serial"``: TorchRL ``GymEnv`` workers of the robot's Gymnasium task in this process
  (a ``SerialEnv``; one ``GymEnv`` when there is one world);
- ``"parallel"``: the same workers in subprocesses (a TorchRL ``ParallelEnv``).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable

#: what a body-shape attack changes: part lengths, part thicknesses, or both at once
ATTACKS = ("length", "thickness", "both")
#: the help of every ``--attack``: the names :func:`torchrl_abs.morphology.physics.parse_attack` takes
ATTACK_HELP = (
    "what delta changes: length, thickness or both (the parts' shape); a physical family: mass, com, friction, "
    "damping, armature, frictionloss, actuator; several comma-separated (length,mass,friction), each with its "
    "own bound if given (length,mass=0.2: masses within 1 +- 0.2 of theirs); latency=K: each action k in 0..K control "
    "steps late"
)
#: where episodes run (module docstring)
ENVS = ("batched", "serial", "parallel")
#: where the attack's evaluations run: this machine, or a Ray cluster
BACKENDS = ("local", "ray")
#: the attack's optimisers (:mod:`torchrl_abs.evolution`)
OPTIMIZERS = ("de", "random", "cmaes")
#: how the search spends its budget: "corners" (the default) looks at the vertices of the box first,
#: then runs the optimiser seeded from the strongest of them; "paper" is Algorithm 1 alone, as
#: published (uniform initial population, every episode to DE)
STRATEGIES = ("corners", "paper")
#: how the vertex stage spends its share: successive halving, or every vertex the same episodes
RACES = ("halving", "flat")
#: the initial population of DE: uniform in the box, or the box's vertices first
INITS = ("uniform", "vertices")
#: what DE does with a mutant outside the box: draw it again, or clip it to the box
BOUNDS = ("resample", "clip")
#: the fitness DE keeps for its current population: evaluated again each generation, or cached
TARGETS = ("reevaluate", "cached")
#: the bodies robust training plays: the nominal one, uniform in the box, or attacked ones
MORPHS = ("none", "uniform", "adversarial")
#: how robust training finds its adversarial bodies
MORPH_OPTIMIZERS = ("de", "cmaes", "vertices")
#: what a run does with a mesh file its MJCF names but the folder lacks (:mod:`torchrl_abs.mjcf`)
MISSING_MESHES = ("error", "drop")
#: where a policy's action noise comes from (:mod:`torchrl_abs.policies.adapters`)
NOISE_KINDS = ("episode", "own", "none")
#: prefixes of policy names that are not the project's own files
POLICY_PREFIXES = ("torchscript", "sb3", "onnx")
#: the families of physical parameters an attack can change (:mod:`torchrl_abs.morphology.physics`)
PHYSICS_FAMILIES = ("mass", "com", "friction", "damping", "armature", "frictionloss", "actuator")
#: the task-level family: each action applied k control steps late (not a model field)
LATENCY = "latency"


def not_one_of(what: str, name: object, known: Iterable[str], *, also: dict[str, Iterable[str]] | None = None) -> str:
    """The message for a ``name`` that is none of the ``known`` ones: ``"robot must be one of
    [...], got 'walkr2d' (did you mean 'walker2d'?)"``. ``also``: more names a user may give, by
    how they are had (e.g. the robots read from their upstream repository); the closest of all
    names is suggested when one is close."""
    known = list(known)
    text = f"{what} must be one of {known}"
    for how, names in (also or {}).items():
        text += f" or {list(names)} ({how})"
    text += f", got {name!r}"
    everything = [*known, *(n for names in (also or {}).values() for n in names)]
    close = difflib.get_close_matches(name, everything, n=1) if isinstance(name, str) else []
    return text + (f" (did you mean {close[0]!r}?)" if close else "")


__all__ = [
    "ATTACKS",
    "BACKENDS",
    "BOUNDS",
    "ENVS",
    "INITS",
    "LATENCY",
    "MISSING_MESHES",
    "MORPHS",
    "MORPH_OPTIMIZERS",
    "NOISE_KINDS",
    "OPTIMIZERS",
    "PHYSICS_FAMILIES",
    "POLICY_PREFIXES",
    "STRATEGIES",
    "TARGETS",
    "not_one_of",
]
