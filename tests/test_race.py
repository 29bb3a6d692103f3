"""The vertex race (successive halving): its schedule, its ranking, and what it buys over the flat
vertex stage on a noisy fitness whose worst vertex is known; and the attack's use of it (seeds,
budget, resume, old runs)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import torch
from test_strategy import CORNER as CORNER_SIGNS
from test_strategy import EPS, SyntheticEvaluator, corner_well

from torchrl_abs.attack import AttackConfig, run_attack
from torchrl_abs.attack.race import race, race_schedule


@pytest.mark.parametrize(
    ("candidates", "budget", "keep", "first", "most_first", "most"),
    [
        (128, 672, 8, 1, 8, 32),  # Walker2d's box, the quick budget
        (4096, 672, 8, 1, 8, 32),  # a 12-part box (Ant, Humanoid)
        (16, 672, 8, 1, 8, 32),  # Hopper's box
        (128, 70350, 14, 1, 50, 200),  # the paper budget
        (128, 168, 8, 1, 2, 8),
        (128, 40, 8, 3, 3, 12),
        (2, 5, 8, 1, 1, 4),
    ],
)
def test_a_race_keeps_within_its_budget_and_halves_down_to_keep(candidates, budget, keep, first, most_first, most):
    rounds = race_schedule(candidates, budget, keep=keep, first=first, most_first=most_first, most=most)
    sizes, each = [n for n, _ in rounds], [e for _, e in rounds]
    # every candidate when they fit an equal share of the rounds, else as many as half the budget holds
    assert sizes[0] >= min(candidates, max(2, budget // 2 // first))
    assert sum(n * e for n, e in rounds) <= max(budget, 2 * first)
    assert first <= each[0] <= max(first, most_first)
    assert sum(each) <= max(most, first + len(rounds) - 1)  # the cap (every round plays at least one)
    assert all(a > b for a, b in itertools.pairwise(sizes))
    if len(rounds) > 1:
        assert sizes[-1] == min(keep, sizes[0] // 2)
        assert sizes[0] * each[0] <= budget // 2  # the first round: at most half the budget


def test_every_vertex_of_a_box_that_fits_plays_the_classic_schedule():
    # Karnin et al.: the rounds share the budget equally, each halving the bodies, doubling their episodes
    assert race_schedule(128, 672, keep=8, most_first=8, most=32) == ((128, 1), (64, 2), (32, 4), (16, 8), (8, 16))
    # a box too large for that: the first round holds as many as half the budget, the rest races them
    rounds = race_schedule(4096, 672, keep=8, most_first=8, most=32)
    assert rounds[0] == (336, 1) and rounds[-1][0] == 8 and sum(n * e for n, e in rounds[1:]) <= 336


def test_a_noiseless_race_ranks_every_body_by_its_value():
    values = np.random.default_rng(1).permutation(64).astype(float)

    def play(bodies, episodes, first):
        return np.repeat(values[bodies, None], episodes, axis=1)

    out = race(64, play, race_schedule(64, 400, keep=4))
    survivors = out["order"][:4]
    assert sorted(values[survivors].tolist()) == [0.0, 1.0, 2.0, 3.0]
    assert values[out["order"][0]] == 0.0
    assert out["played"][survivors].min() == out["played"].max()  # the survivors played every round
    assert np.all(out["mean"] == values)


def test_every_round_of_a_race_plays_new_episodes_on_the_same_seeds_for_all():
    calls = []

    def play(bodies, episodes, first):
        calls.append((len(bodies), episodes, first))
        return np.zeros((len(bodies), episodes))

    schedule = race_schedule(32, 200, keep=4)
    race(32, play, schedule)
    assert [(n, e) for n, e, _ in calls] == list(schedule)
    firsts = [f for _, _, f in calls]
    assert firsts == np.cumsum([0] + [e for _, e in schedule[:-1]]).tolist()  # consecutive, disjoint


#: the vertices of a Walker2d-like box, as measured on walker2d-robust-blind's length box at eps 0.05
#: (128 vertices x 32 episodes, benchmarks/vertex_race.py): the worst returns 1441, the next 1.20 x
#: as much, five within 1.5 x, the median 3.0 x; an episode's return spreads 27-57% of its mean
WORST, SPREAD = 1440.0, 0.45


def _noisy_walker(seed: int, n: int = 128) -> np.ndarray:
    """The mean returns of ``n`` vertices: one at WORST, the others ``3.3 - 2.1 u^3`` times it (u
    uniform: a thin tail down to 1.2 x, most near 3 x, as measured), shuffled."""
    rng = np.random.default_rng(seed)
    mean = (3.3 - 2.1 * rng.uniform(0, 1, n) ** 3) * WORST
    mean[0] = WORST
    return rng.permutation(mean)


def _episodes(mean: np.ndarray, rng: np.random.Generator):
    def play(bodies, episodes, first):
        mu = mean[np.asarray(bodies)][:, None]
        return np.maximum(0.0, rng.normal(mu, SPREAD * mu, (len(bodies), episodes)))

    return play


def test_the_race_finds_the_worst_vertex_of_a_noisy_walker_where_the_flat_stage_does_not():
    # the quick budget of the Walker2d length attack (2^7 vertices), both stages as the attack plans them
    cfg = AttackConfig(robot="walker2d", render=False).resolved()
    halving = cfg.plan(cfg.space.dim).race
    flat = cfg.replace(vertex_race="flat", vertex_episodes=None).resolved().plan(cfg.space.dim).race
    assert len(halving) > 1 and len(flat) == 1 and flat[0][0] == halving[0][0] == 128
    share = cfg.plan(7).budget // 2
    assert sum(n * e for n, e in halving) <= share and flat[0][1] == 5  # the same share, spent two ways
    found = {"halving": 0, "flat": 0}
    for seed in range(100):
        mean = _noisy_walker(seed)
        rng = np.random.default_rng(10_000 + seed)
        for name, schedule in (("halving", halving), ("flat", flat)):
            found[name] += int(race(128, _episodes(mean, rng), schedule)["order"][0]) == int(np.argmin(mean))
    assert found["halving"] >= 90, found
    assert found["flat"] <= 50, found  # the flat stage picks by noise


# ---------------------------------------------------------------- the attack's vertex race


def test_the_attack_races_the_vertices_on_new_seeds_each_round_before_the_optimiser(policy_file):
    cfg = AttackConfig(robot="walker2d", policy=str(policy_file), eps=EPS, render=False, repeats=2)
    cfg = cfg.replace(pop_size=8, generations=16, episodes=2).resolved()
    plan = cfg.plan(7)
    assert cfg.vertex_race == "halving" and len(plan.race) > 2 and plan.race[0][0] == 128
    ev = SyntheticEvaluator(corner_well, noise=60.0)
    result = run_attack(cfg, evaluator=ev)
    assert result.delta_best == (EPS * torch.as_tensor(CORNER_SIGNS)).tolist()
    stage = result.budget["stages"]["vertices"]
    assert stage["race"] == [list(r) for r in plan.race] and stage["bodies"] == 128
    assert stage["episodes"] == sum(n * e for n, e in plan.race)
    assert result.budget["total_episodes"] == ev.episodes
    race_seeds = [set(s.tolist()) for s in ev.seeds[: len(plan.race)]]
    for (n, e), played, seeds in zip(plan.race, ev.seeds, race_seeds, strict=False):
        assert len(played) == n * e and len(seeds) == e  # the round's seeds, common to its n bodies
    assert sum(len(s) for s in race_seeds) == len(set().union(*race_seeds))  # every round new seeds
    optimiser = set(ev.seeds[len(plan.race)].tolist())  # DE's initial population
    assert not optimiser & set().union(*race_seeds)


def test_runs_before_the_race_read_as_the_flat_stage_and_plan_as_it_did(policy_file):
    recorded = AttackConfig(policy=str(policy_file), strategy="corners", render=False).resolved().to_dict()
    recorded.pop("vertex_race")
    recorded["vertex_episodes"] = 5
    old = AttackConfig.from_dict(recorded)
    assert old.vertex_race == "flat" and old.resolved() == old.replace(vertex_race="flat")
    plan = old.plan(7)
    assert plan.race == ((128, 5),) and plan.seed_rounds == 1 and (plan.vertices, plan.vertex_episodes) == (128, 5)
    with pytest.raises(ValueError, match=r"vertex-race must be one of \['halving', 'flat'\], got 'fast'"):
        AttackConfig(policy=str(policy_file), vertex_race="fast", render=False).resolved()
