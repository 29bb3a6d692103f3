"""Every stream of episode seeds, in one place, with the reason it is apart from the others.

An episode's seed fixes its initial state and (for the project's own policies) its action noise,
so two evaluations on the same seeds compare bodies on the same episodes (common random numbers),
and two evaluations on disjoint seeds are independent samples. Each run below draws from its own
range; the bounds on the run seeds keep the ranges from overlapping.

The attack (:mod:`torchrl_abs.attack`), for run seed ``s``:

- the search, from :data:`SEARCH_SEED_BASE` + ``s`` x :data:`SEED_STRIDE`: each generation
  new episodes, so that DE does not overfit a fixed set;
- the final evaluation, from :data:`FINAL_SEED_BASE`, the same for every run: the clean body of
  two runs is evaluated on the same episodes, so their rows compare;
- the held-out selection, from :data:`VALIDATION_SEED_BASE` + ``s``: episodes the search never
  saw, so the selected body is not the luckiest of many;
- the certificate, from :data:`CERTIFICATE_SEED_BASE` + ``s`` x :data:`CERTIFICATE_SEED_STRIDE`.

Training (:mod:`torchrl_abs.training`), for run seed ``s``: the periodic evaluation plays
``s`` + :data:`EVAL_SEED_OFFSET` (the same episodes each time, so the curve compares), the final
one ``s`` + :data:`FINAL_SEED_OFFSET` (:data:`EVALUATE_SEED` for seed 0: the episodes
``recipes/evaluate.py`` plays by default), the body sampler ``s`` + :data:`MORPH_SEED_OFFSET`,
the in-training vertex sweeps :data:`VERTEX_SWEEP_SEED` onwards.

The robustness card (:mod:`torchrl_abs.robustness`): the clean and strongest-body
evaluations play :data:`EVALUATE_SEED` onwards (evaluate.py's episodes), the choice of the worst
vertex :data:`VERTEX_SELECTION_SEED` onwards and its second look :data:`VERTEX_RECHECK_SEED`
onwards, so the vertex is judged on episodes it was not chosen on.
"""

#: the attack's search episodes start here (offset by the run seed x SEED_STRIDE and the round)
SEARCH_SEED_BASE = 1_000_000
#: the attack's final evaluation episodes (the same for every run)
FINAL_SEED_BASE = 1_000_000_000
#: the held-out selection's episodes (offset by the run seed)
VALIDATION_SEED_BASE = 2_000_000_000
#: the search's offset per unit of the run seed (a prime, so runs do not share rounds)
SEED_STRIDE = 100_003
#: the largest run seed of an attack: keeps its search below FINAL_SEED_BASE
ATTACK_MAX_SEED = 8_999
#: the certificate's bodies: body i, episode j of run seed s plays base + s x stride + i x M + j
CERTIFICATE_SEED_BASE = 3_000_000_000
CERTIFICATE_SEED_STRIDE = 10_000_000

#: training's periodic evaluation (run seed + this)
EVAL_SEED_OFFSET = 10_000
#: training's final evaluation (run seed + this)
FINAL_SEED_OFFSET = 20_000
#: training's body sampler, ``--morph`` (run seed + this)
MORPH_SEED_OFFSET = 30_000
#: the largest training run seed: keeps run seed + MORPH_SEED_OFFSET within a 31-bit seed
TRAINING_MAX_SEED = 2**31 - 1 - MORPH_SEED_OFFSET
#: training's vertex sweeps (``--morph-optimizer vertices``): sweep k plays this + k x M + (0 .. M-1)
VERTEX_SWEEP_SEED = 1_000_000
#: the seed of the k-th in-training attack: (run seed x this + k) mod (ATTACK_MAX_SEED + 1)
TRAINING_ATTACK_SEED_FACTOR = 1009

#: recipes/evaluate.py's first episode (episode i plays this + i): training's final evaluation of seed 0
EVALUATE_SEED = FINAL_SEED_OFFSET
#: the robustness card's choice of the worst vertex
VERTEX_SELECTION_SEED = 40_000
#: the robustness card's second look at the worst few vertices
VERTEX_RECHECK_SEED = 50_000

__all__ = [
    "ATTACK_MAX_SEED",
    "CERTIFICATE_SEED_BASE",
    "CERTIFICATE_SEED_STRIDE",
    "EVALUATE_SEED",
    "EVAL_SEED_OFFSET",
    "FINAL_SEED_BASE",
    "FINAL_SEED_OFFSET",
    "MORPH_SEED_OFFSET",
    "SEARCH_SEED_BASE",
    "SEED_STRIDE",
    "TRAINING_ATTACK_SEED_FACTOR",
    "TRAINING_MAX_SEED",
    "VALIDATION_SEED_BASE",
    "VERTEX_RECHECK_SEED",
    "VERTEX_SELECTION_SEED",
    "VERTEX_SWEEP_SEED",
]
