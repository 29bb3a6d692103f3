"""Every choice list of the package's settings, in one place: the configs validate against these,
the command lines offer them, the docs name them.

Where episodes run (``env``), for the attack, evaluation and training alike:

- ``"batched"``: the project's batched env (:class:`~torchrl_abs.envs.MultiBodyEnv`), every world
  its own body, stepped in C threads;
- ``"serial"``: TorchRL ``GymEnv`` workers of the robot's Gymnasium task in this process
  (a ``SerialEnv``; one ``GymEnv`` when there is one world);
- ``"parallel"``: the same workers in subprocesses (a TorchRL ``ParallelEnv``).
"""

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
POLICY_PREFIXES = ("torchscript", "sb3")

__all__ = [
    "ATTACKS",
    "BACKENDS",
    "BOUNDS",
    "ENVS",
    "INITS",
    "MISSING_MESHES",
    "MORPHS",
    "MORPH_OPTIMIZERS",
    "NOISE_KINDS",
    "OPTIMIZERS",
    "POLICY_PREFIXES",
    "STRATEGIES",
    "TARGETS",
]
