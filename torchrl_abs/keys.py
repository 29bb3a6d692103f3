"""The TensorDict keys that more than one module reads or writes: their one home.

=================  ===========================================================================
``DELTA_KEY``      ``("morph", "delta")``: a world's body perturbation, set at reset; the batched
                   env and the morphology transform rebuild the body from it, the body sampler
                   of robust training writes it
``LATENCY_KEY``    ``("morph", "latency")``: a world's action delay in control steps (int), set at
                   reset; the batched env and :class:`~torchrl_abs.envs.ActionDelay` apply each
                   action that many steps late
``SEED_KEY``       ``"episode_seed"``: the seed an episode was reset with (its initial state
                   and, for the project's own policies, its action noise)
=================  ===========================================================================
"""

DELTA_KEY = ("morph", "delta")
LATENCY_KEY = ("morph", "latency")
SEED_KEY = "episode_seed"

__all__ = ["DELTA_KEY", "LATENCY_KEY", "SEED_KEY"]
