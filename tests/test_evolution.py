"""DE (Algorithm 1) unit tests, the scipy oracle, and the baselines' ask/tell contract."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from torchrl_abs.evolution import CMAES, DifferentialEvolution, RandomSearch, make_optimizer


def sphere(x):
    return (x**2).sum(-1)


def rastrigin(x):
    lib = np if isinstance(x, np.ndarray) else torch
    return 10 * x.shape[-1] + (x**2 - 10 * lib.cos(2 * np.pi * x)).sum(-1)


def _run(opt, f, generations):
    while opt.generation < generations:
        cand = opt.ask()
        opt.tell(cand.set("fitness", f(cand["delta"])))
    return opt


def test_initial_population_is_uniform_in_the_box_and_seeded():
    a, b = DifferentialEvolution(4, 0.05, 50, seed=3), DifferentialEvolution(4, 0.05, 50, seed=3)
    torch.testing.assert_close(a.ask()["delta"], b.ask()["delta"])
    d = a.ask()["delta"]
    assert d.shape == (50, 4) and d.abs().max() <= 0.05 and d.std() > 0.02
    assert not torch.equal(d, DifferentialEvolution(4, 0.05, 50, seed=4).ask()["delta"])


def test_init_population_seeds_the_first_individuals_and_keeps_the_rest():
    known = torch.tensor([[0.05, -0.05, 0.0, 0.02], [0.01, 0.0, -0.03, 0.05]], dtype=torch.float64)
    plain = DifferentialEvolution(4, 0.05, 8, seed=3).ask()["delta"]
    seeded = DifferentialEvolution(4, 0.05, 8, seed=3, init_population=known).ask()["delta"]
    torch.testing.assert_close(seeded[:2], known, rtol=0, atol=0)
    torch.testing.assert_close(seeded[2:], plain[2:], rtol=0, atol=0)  # the same random stream otherwise
    opt = _run(DifferentialEvolution(4, 0.05, 8, seed=3, init_population=known[:1]), lambda d: -(d @ known[0]), 0)
    torch.testing.assert_close(opt.best_delta, known[0], rtol=0, atol=0)  # the known optimum found at round 0
    for bad, match in [
        (torch.zeros(9, 4), "K <= pop_size 8"),
        (torch.zeros(2, 3), r"must be \(K, 4\)"),
        (torch.full((1, 4), 0.06), "must lie in the box"),
        (torch.full((1, 4), float("nan")), "must lie in the box"),
    ]:
        with pytest.raises(ValueError, match=match):
            DifferentialEvolution(4, 0.05, 8, init_population=bad)


def test_mutation_indices_are_distinct():
    de = DifferentialEvolution(3, 1.0, 5, seed=0)
    i = torch.arange(5)
    for _ in range(500):
        r1, r2 = de._distinct_pairs()
        assert ((r1 != i) & (r2 != i) & (r1 != r2)).all()
        assert (r1 >= 0).all() and (r2 < 5).all()
    # every valid pair appears
    seen = set()
    for _ in range(2000):
        r1, r2 = de._distinct_pairs()
        seen.add((int(r1[0]), int(r2[0])))
    assert seen == {(a, b) for a in range(1, 5) for b in range(1, 5) if a != b}


def test_mutation_is_best_plus_scaled_difference():
    de = DifferentialEvolution(2, 10.0, 4, seed=0)
    de.population = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], dtype=torch.float64)
    de.best_delta = torch.tensor([5.0, 5.0], dtype=torch.float64)
    state = de._gen.get_state()
    r1, r2 = de._distinct_pairs()
    de._gen.set_state(state)
    v = de.mutate(0.5)
    torch.testing.assert_close(v, de.best_delta + 0.5 * (de.population[r1] - de.population[r2]))


def test_crossover_always_takes_j_r():
    de = DifferentialEvolution(6, 1.0, 8, crossover=0.0, seed=0)
    mutants = torch.full((8, 6), 7.0, dtype=torch.float64)
    for _ in range(50):
        u = de.cross(mutants)
        assert ((u == 7.0).sum(1) == 1).all()  # CR = 0: exactly the forced component
    de.crossover = 1.0
    assert (de.cross(mutants) == 7.0).all()


def test_crossover_rate_is_cr():
    de = DifferentialEvolution(50, 1.0, 200, crossover=0.7, seed=1)
    u = de.cross(torch.full((200, 50), 7.0, dtype=torch.float64))
    rate = (u == 7.0).double().mean().item()
    assert abs(rate - (0.7 + 0.3 / 50)) < 0.02


def test_bounds_resample_and_clip():
    de = DifferentialEvolution(3, 0.1, 4, seed=0)
    t = torch.tensor([[0.5, -0.05, -0.3]] * 4, dtype=torch.float64)
    r = de.enforce_bounds(t)
    assert r.abs().max() <= 0.1 and (r[:, 1] == -0.05).all() and (r[:, 0] != 0.1).all()
    de.bounds = "clip"
    torch.testing.assert_close(de.enforce_bounds(t)[0], torch.tensor([0.1, -0.05, -0.1], dtype=torch.float64))


def test_selection_is_greedy_with_ties_accepted():
    de = DifferentialEvolution(2, 1.0, 4, seed=0, reevaluate_target=False)
    init = de.ask()
    de.tell(init.set("fitness", torch.tensor([4.0, 3.0, 2.0, 1.0])))
    assert de.best_fitness == 1.0
    trials = de.ask()
    assert trials.batch_size == (4,) and trials["is_trial"].all()
    de.tell(trials.set("fitness", torch.tensor([4.0, 5.0, 0.5, 1.0])))  # tie, worse, better, tie
    torch.testing.assert_close(de.population[0], trials["delta"][0])  # tie accepted (<=)
    torch.testing.assert_close(de.population[1], init["delta"][1])  # worse rejected
    torch.testing.assert_close(de.fitness, torch.tensor([4.0, 3.0, 0.5, 1.0], dtype=torch.float64))
    assert de.best_fitness == 0.5
    torch.testing.assert_close(de.best_delta, trials["delta"][2])


def test_reevaluated_targets_replace_their_fitness():
    de = DifferentialEvolution(2, 1.0, 4, seed=0, reevaluate_target=True)
    de.tell(de.ask().set("fitness", torch.tensor([4.0, 3.0, 2.0, 1.0])))
    cand = de.ask()
    assert cand.batch_size == (8,) and cand["is_trial"][:4].all() and not cand["is_trial"][4:].any()
    torch.testing.assert_close(cand["delta"][4:], de.population)
    # trials all 3.0; targets re-evaluated as 9, 9, 1, 9: trials 0, 1, 3 accepted
    de.tell(cand.set("fitness", torch.tensor([3.0, 3.0, 3.0, 3.0, 9.0, 9.0, 1.0, 9.0])))
    torch.testing.assert_close(de.fitness, torch.tensor([3.0, 3.0, 1.0, 3.0], dtype=torch.float64))
    assert de.generation == 1 and de.evaluations == 12


def test_dithered_f_is_drawn_per_generation_in_range():
    de = DifferentialEvolution(2, 1.0, 6, seed=0)
    fs = set()
    for _ in range(20):
        cand = de.ask()
        de.tell(cand.set("fitness", sphere(cand["delta"])))
        if de.generation:
            fs.add(de.last_F)
    assert len(fs) == 20 - 1 and all(0.5 <= f <= 1.0 for f in fs)


def test_ask_twice_returns_the_same_and_tell_checks_candidates():
    de = DifferentialEvolution(2, 1.0, 4, seed=0)
    a, b = de.ask(), de.ask()
    torch.testing.assert_close(a["delta"], b["delta"])
    with pytest.raises(ValueError, match="fitness"):
        de.tell(a)
    a["delta"] += 1
    with pytest.raises(ValueError, match="not the ones"):
        de.tell(a.set("fitness", torch.zeros(4)))
    with pytest.raises(ValueError, match="finite"):
        de.tell(b.set("fitness", torch.tensor([0.0, float("nan"), 0.0, 0.0])))


def test_state_round_trip_continues_identically():
    a = _run(DifferentialEvolution(3, 1.0, 8, seed=5), sphere, 5)
    b = DifferentialEvolution(3, 1.0, 8, seed=99)
    b.load_state_dict(a.state_dict())
    _run(a, sphere, 12)
    _run(b, sphere, 12)
    torch.testing.assert_close(a.population, b.population)
    assert a.best_fitness == b.best_fitness


def test_vertices_init_is_the_uniform_draw_pushed_to_its_nearest_vertex():
    eps = 0.05
    uniform = DifferentialEvolution(7, eps, 16, seed=3)
    vertices = DifferentialEvolution(7, eps, 16, seed=3, init="vertices")
    assert set(vertices.population.flatten().tolist()) == {-eps, eps}
    torch.testing.assert_close(vertices.population, torch.where(uniform.population < 0, -eps, eps).double())
    # the same random stream afterwards: the first trials are drawn alike (the populations differ)
    assert torch.equal(uniform._gen.get_state(), vertices._gen.get_state())
    # known bodies still replace the first individuals
    known = torch.full((1, 7), 0.01, dtype=torch.float64)
    seeded = DifferentialEvolution(7, eps, 16, seed=3, init="vertices", init_population=known)
    torch.testing.assert_close(seeded.population[0], known[0])
    torch.testing.assert_close(seeded.population[1:], vertices.population[1:])
    # and it searches: the corner minimum of a linear function is found from vertices at once
    de = _run(DifferentialEvolution(3, eps, 8, seed=0, init="vertices"), lambda x: x.sum(-1), 1)
    assert de.best_fitness <= -eps  # at least one vertex with more minus than plus signs


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pop_size": 3}, "pop_size must be >= 4"),
        ({"crossover": 1.5}, "crossover must be in"),
        ({"mutation": 3.0}, "mutation must be in"),
        ({"mutation": (0.9, 0.5)}, "mutation"),
        ({"bounds": "reflect"}, "bounds must be one of"),
        ({"init": "corners"}, "init must be one of"),
        ({"eps": 0.0}, "eps must be > 0"),
    ],
)
def test_bad_de_arguments(kwargs, match):
    args = {"dim": 3, "eps": 0.1, "pop_size": 8, **kwargs}
    with pytest.raises(ValueError, match=match):
        DifferentialEvolution(**args)


# ---------------------------------------------------------------------- the scipy oracle
@pytest.mark.parametrize(("name", "f", "eps"), [("sphere", sphere, 5.0), ("rastrigin", rastrigin, 5.12)])
def test_de_matches_scipy_best1bin_at_equal_budget(name, f, eps):
    """Batched DE equals scipy's best1bin with updating='deferred' (the batch-evaluation mode):
    same NP, CR, dithered F, random init, no polish, same number of evaluations."""
    from scipy.optimize import differential_evolution

    D, NP, G = 5, 20, 60
    ours, theirs = [], []
    for seed in range(10):
        de = _run(DifferentialEvolution(D, eps, NP, seed=seed, reevaluate_target=False), f, G)
        r = differential_evolution(
            lambda x: float(f(np.asarray(x))),
            [(-eps, eps)] * D,
            strategy="best1bin",
            maxiter=G,
            popsize=NP // D,
            tol=0,
            polish=False,
            init="random",
            seed=seed,
            recombination=0.7,
            mutation=(0.5, 1.0),
            updating="deferred",
        )
        assert r.nfev == de.evaluations == NP * (G + 1)
        ours.append(de.best_fitness)
        theirs.append(r.fun)
    if name == "sphere":  # both converge geometrically: compare orders of magnitude
        assert abs(np.median(np.log10(ours)) - np.median(np.log10(theirs))) < 1.0
        assert max(ours) < 1e-3
    else:  # multimodal: the mean final fitness over seeds within 50% of each other
        assert np.mean(ours) < 1.5 * np.mean(theirs) and np.mean(theirs) < 1.5 * np.mean(ours)


# ---------------------------------------------------------------------- baselines
@pytest.mark.parametrize("name", ["de", "random", "cmaes"])
def test_every_optimizer_improves_on_sphere_and_stays_in_the_box(name):
    opt = make_optimizer(name, 4, 1.0, 10, seed=0)
    first = opt.ask()
    first_best = float(sphere(first["delta"]).min())
    while opt.generation < 15:
        cand = opt.ask()
        assert cand["delta"].abs().max() <= 1.0 + 1e-12
        opt.tell(cand.set("fitness", sphere(cand["delta"])))
    assert opt.best_fitness <= first_best
    assert opt.best_delta.shape == (4,)


@pytest.mark.parametrize("cls", [RandomSearch, CMAES])
def test_baseline_state_round_trip(cls):
    a = cls(3, 1.0, 6, seed=2)
    _run(a, sphere, 4)
    b = cls(3, 1.0, 6, seed=2)
    b.load_state_dict(a.state_dict())
    torch.testing.assert_close(a.ask()["delta"], b.ask()["delta"])


def test_unknown_optimizer():
    with pytest.raises(ValueError, match=r"optimizer must be one of \['de', 'random', 'cmaes'\]"):
        make_optimizer("pso", 3, 0.1, 8)
