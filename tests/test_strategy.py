"""The default search (vertex stage, then the optimiser from the strongest vertices) and the
certificate over the box, on synthetic fitness functions whose worst body is known."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from torchrl_abs.attack import AttackConfig, run_attack
from torchrl_abs.attack.vertices import box_vertices, structured_vertices, vertex_sample
from torchrl_abs.certificate import certify, failure_lower_bound, failure_upper_bound
from torchrl_abs.morphology import BodyShapeSpace
from torchrl_abs.morphology.diagnostics import paired_parts
from torchrl_abs.seeds import CERTIFICATE_SEED_BASE

EPS = 0.05
#: the synthetic worst corner of the Walker2d length box (torso, right thigh/leg/foot, left thigh/leg/foot)
CORNER = torch.tensor([1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0], dtype=torch.float64)


class SyntheticEvaluator:
    """An evaluator of a known fitness f(delta): every episode returns f plus a small noise that
    depends only on the episode's seed (common seeds give common noise), and counts what it ran."""

    def __init__(self, f, noise: float = 0.0, eps: float = EPS):
        self.space = BodyShapeSpace("walker2d", "length", eps)
        self.f, self.noise = f, noise
        self.steps_simulated = 0
        self.episodes = 0
        self.seeds: list[torch.Tensor] = []

    def evaluate(self, deltas, episodes, seeds=None, progress=None):
        d = torch.as_tensor(self.space.validate(deltas, batch=True), dtype=torch.float64)
        N, M = len(d), int(episodes)
        seeds = torch.arange(M).expand(N, M) if seeds is None else torch.as_tensor(seeds)
        self.seeds.append(seeds.reshape(-1).clone())
        noise = self.noise * (((seeds * 2654435761) % 1000).double() / 1000 - 0.5)
        ret = self.f(d)[:, None] + noise
        self.episodes += N * M
        self.steps_simulated += N * M
        if progress is not None:
            progress(N * M)
        shape = (N, M)
        return TensorDict(
            {
                "return": ret,
                "length": torch.ones(shape, dtype=torch.int64),
                "fell": ret < 500,
                "unstable": torch.zeros(shape, dtype=torch.bool),
                "x_velocity": torch.zeros(shape, dtype=torch.float64),
            },
            batch_size=[N, M],
        )

    def close(self):
        pass


def corner_well(d: torch.Tensor) -> torch.Tensor:
    """1000 everywhere but in a narrow well at CORNER (100 there): uniform draws never see it."""
    return 1000 - 900 * torch.exp(-((d / EPS - CORNER) ** 2).sum(-1) / (2 * 0.3**2))


CENTRE = EPS * torch.tensor([0.4, -0.4, 0.2, 0.0, -0.2, 0.4, -0.4], dtype=torch.float64)


def interior_well(d: torch.Tensor) -> torch.Tensor:
    """A broad well inside the box (100 at CENTRE); the corners score about 1000."""
    return 1000 - 900 * torch.exp(-((d - CENTRE) ** 2).sum(-1) / (2 * (0.5 * EPS) ** 2))


def _attack(policy_file, evaluator, **kw):
    settings = dict(robot="walker2d", policy=str(policy_file), eps=EPS, render=False, repeats=2)
    settings.update(kw)
    return run_attack(AttackConfig(**settings), evaluator=evaluator)


def test_the_default_finds_the_worst_corner_that_algorithm_1_misses(policy_file):
    # the vertex race's first round takes half the stage's share: all 128 vertices fit it at G = 16
    budget = dict(pop_size=8, generations=16, episodes=2)
    ev = SyntheticEvaluator(corner_well)
    result = _attack(policy_file, ev, **budget)
    assert result.delta_best == (EPS * CORNER).tolist()
    assert result.attacked_reward["mean"] == pytest.approx(100.0)
    assert result.budget["stages"]["vertices"]["bodies"] == 128  # every vertex fits the budget
    assert result.budget["stages"]["vertices"]["best_delta"] == result.delta_best
    assert result.budget["stages"]["vertices"]["best_fitness"] == pytest.approx(100.0)
    paper = _attack(policy_file, SyntheticEvaluator(corner_well), strategy="paper", **budget)
    # the same budget, Algorithm 1 alone: a uniform start in 7 dimensions never comes near the well
    assert paper.search_best_fitness > 900 and paper.budget["episodes"] == paper.budget["limit_episodes"]
    assert result.budget["episodes"] <= paper.budget["episodes"]


def test_the_default_finds_an_interior_minimum(policy_file):
    ev = SyntheticEvaluator(interior_well)
    result = _attack(policy_file, ev, pop_size=10, generations=30, episodes=1)
    plan = result.budget
    # the vertex race spends its share (half the budget), the optimiser the rest: 17 generations of 30
    assert plan["stages"]["vertices"]["bodies"] == 128 and plan["generations"] >= 15
    assert interior_well(torch.tensor([result.delta_best]))[0] < 1000 - 900 * 0.8
    # the vertices alone are nowhere near it: the optimiser found it
    assert float(interior_well(EPS * torch.as_tensor(box_vertices(7))).min()) > 900


def test_every_stage_s_episodes_are_counted(policy_file):
    ev = SyntheticEvaluator(corner_well, noise=50.0)
    result = _attack(policy_file, ev, pop_size=6, generations=4, episodes=3, repeats=3)
    b = result.budget
    stages = b["stages"]
    assert b["episodes"] == stages["vertices"]["episodes"] + stages["search"]["episodes"] <= b["limit_episodes"]
    assert b["limit_episodes"] == 3 * (6 + 4 * 12)
    assert b["total_episodes"] == sum(s["episodes"] for s in stages.values()) == ev.episodes
    # the vertex stage ran on common seeds of the search stream, apart from the selection's and final's
    vertex_seeds = ev.seeds[0]
    assert len(set(vertex_seeds.tolist())) == stages["vertices"]["episodes_each"]


def test_a_run_stopped_after_the_vertex_stage_resumes_to_the_same_result(policy_file, tmp_path):
    cfg = AttackConfig(robot="walker2d", policy=str(policy_file), eps=EPS, render=False, repeats=2)
    cfg = cfg.replace(pop_size=6, generations=4, episodes=2)
    full = run_attack(cfg, out=tmp_path / "full", evaluator=SyntheticEvaluator(corner_well, noise=80.0))

    class Stop(Exception):
        pass

    def stop_after_vertices(row):
        if row.get("stage") == "vertices":
            raise Stop

    with pytest.raises(Stop):
        run_attack(
            cfg,
            out=tmp_path / "killed",
            evaluator=SyntheticEvaluator(corner_well, noise=80.0),
            on_generation=stop_after_vertices,
        )
    state = torch.load(tmp_path / "killed" / "state.pt", weights_only=True)
    assert state["step"] == 1 and state["optimizer"] is None and "vertices" in state
    resumed = run_attack(
        cfg, out=tmp_path / "killed", resume=True, evaluator=SyntheticEvaluator(corner_well, noise=80.0)
    )
    assert resumed.delta_best == full.delta_best
    assert resumed.attacked_reward == full.attacked_reward
    assert resumed.budget["episodes"] == full.budget["episodes"]

    def rows(run):  # every column but the wall time
        return [line.rsplit(",", 1)[0] for line in (tmp_path / run / "history.csv").read_text().splitlines()]

    assert rows("killed") == rows("full") and rows("full")[1].startswith("vertices,-1,")


def test_cmaes_and_random_search_follow_the_vertex_stage(policy_file):
    for optimizer in ("cmaes", "random"):
        result = _attack(
            policy_file, SyntheticEvaluator(corner_well), optimizer=optimizer, pop_size=8, generations=32, episodes=2
        )  # their budget, NP G M = 512 episodes: the race's first round (half the share) holds every vertex
        assert np.allclose(result.delta_best, (EPS * CORNER).tolist(), rtol=0, atol=1e-3 * EPS), optimizer
        assert result.attacked_reward["mean"] == pytest.approx(100.0, abs=0.01)
        assert result.budget["generations"] >= 1


def test_paper_strategy_configs_and_old_configs_read_as_paper(policy_file):
    old = AttackConfig(policy=str(policy_file)).to_dict()
    for key in ("strategy", "vertex_share", "vertex_episodes"):
        old.pop(key)
    assert AttackConfig.from_dict(old).strategy == "paper"
    cfg = AttackConfig(policy=str(policy_file), strategy="paper", render=False).resolved()
    assert cfg.vertex_episodes == 0 and cfg.plan(7).vertices == 0 and cfg.plan(7).rounds == cfg.rounds
    with pytest.raises(ValueError, match="strategy must be one of"):
        AttackConfig(policy=str(policy_file), strategy="corner", render=False).resolved()
    with pytest.raises(ValueError, match=r"vertex-share must be in \(0, 1\)"):
        AttackConfig(policy=str(policy_file), vertex_share=1.0, render=False).resolved()
    with pytest.raises(ValueError, match=r"vertex-episodes must be an integer in \[1, 8\]"):
        AttackConfig(policy=str(policy_file), vertex_episodes=9, render=False).resolved()
    with pytest.raises(ValueError, match="strategy 'paper' has none"):
        AttackConfig(policy=str(policy_file), strategy="paper", vertex_episodes=2, render=False).resolved()


# ---------------------------------------------------------------- the vertices


def test_vertex_sample_enumerates_the_box_when_it_fits():
    names = BodyShapeSpace("walker2d", "length", EPS).names
    assert np.array_equal(vertex_sample(names, 128), box_vertices(7))
    assert np.array_equal(vertex_sample(names, 500), box_vertices(7))


def test_the_structured_sample_covers_every_pattern_of_each_pair_and_the_sides():
    names = BodyShapeSpace("humanoid", "thickness", EPS).names  # 17 parts: 2^17 vertices, sampled
    signs = vertex_sample(names, 300, seed=3)
    assert signs.shape == (300, 17) and len({tuple(v) for v in signs}) == 300
    assert set(np.unique(signs)) == {-1.0, 1.0}
    rows = {tuple(v) for v in signs}
    assert (1.0,) * 17 in rows and (-1.0,) * 17 in rows  # all longer, all shorter
    pairs = paired_parts(names)
    assert len(pairs) == 6
    for r, left in pairs:
        assert {(v[r], v[left]) for v in signs[: len(structured_vertices(names))]} == {
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        }
    right, lefts = [r for r, _ in pairs], [lft for _, lft in pairs]
    # one side longer, the other shorter
    assert any((v[right] == 1).all() and (v[lefts] == -1).all() for v in signs)
    assert any((v[right] == -1).all() and (v[lefts] == 1).all() for v in signs)
    assert np.array_equal(vertex_sample(names, 300, seed=3), signs)  # seeded


# ---------------------------------------------------------------- the certificate


@pytest.mark.parametrize(("n", "k"), [(299, 0), (299, 1), (299, 7), (50, 10), (10, 10), (1, 0), (1000, 3), (20, 19)])
@pytest.mark.parametrize("confidence", [0.95, 0.99])
def test_clopper_pearson_equals_scipy(n, k, confidence):
    beta = pytest.importorskip("scipy.stats").beta
    upper = 1.0 if k == n else float(beta.ppf(confidence, k + 1, n - k))
    lower = 0.0 if k == 0 else float(beta.ppf(1 - confidence, k, n - k + 1))
    assert failure_upper_bound(k, n, confidence) == pytest.approx(upper, abs=1e-9)
    assert failure_lower_bound(k, n, confidence) == pytest.approx(lower, abs=1e-9)


def test_no_failure_among_299_bodies_certifies_99_percent():
    assert 1 - failure_upper_bound(0, 299, 0.95) > 0.99
    assert 1 - failure_upper_bound(0, 298, 0.95) < 0.99


def test_the_certificate_counts_what_it_measured():
    # bodies whose torso is more than 0.8 eps longer lose 90%: about 10% of the box
    def f(d):
        return torch.where(d[:, 0] > 0.8 * EPS, 100.0, 1000.0).to(torch.float64)

    ev = SyntheticEvaluator(f)
    cert = certify(ev, 1000.0, bodies=299, episodes=3, seed=1)
    bodies = ev.space.sample(299, np.random.default_rng(10_007 + 1))
    failures = int((bodies[:, 0] > 0.8 * EPS).sum())
    assert cert["failures"] == failures == cert["falling_bodies"] and 10 < failures < 50
    assert cert["keep_share_lower"] == pytest.approx(1 - failure_upper_bound(failures, 299, 0.95))
    assert cert["worst"]["return"] == 100.0 and cert["quantiles"]["q00"] == 100.0
    assert ev.episodes == 299 * 3 and len(cert["returns"]) == 299
    seeds = ev.seeds[0]
    assert len(set(seeds.tolist())) == 299 * 3 and int(seeds.min()) >= CERTIFICATE_SEED_BASE
    assert "not about every body" in cert["statement"]
    json.dumps(cert)  # JSON-ready


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bodies": 0}, "bodies must be an integer >= 1"),
        ({"episodes": 1.5}, "episodes must be an integer >= 1"),
        ({"threshold": 0.0}, r"threshold must be in \(0, 1\]"),
        ({"confidence": 1.0}, r"confidence must be in \(0, 1\)"),
    ],
)
def test_certificate_settings_are_checked(kwargs, message):
    with pytest.raises(ValueError, match=message):
        certify(SyntheticEvaluator(corner_well), 1000.0, **kwargs)
    with pytest.raises(ValueError, match="clean_return must be a finite positive return"):
        certify(SyntheticEvaluator(corner_well), float("nan"))


def test_a_config_of_the_adaptive_m_days_reads_when_it_was_off(policy_file):
    cfg = AttackConfig(policy=str(policy_file)).to_dict()
    assert AttackConfig.from_dict({**cfg, "max_episodes": 8, "episodes": 8}).episodes == 8
    with pytest.raises(ValueError, match=r"max_episodes 20 .* differs from episodes 8"):
        AttackConfig.from_dict({**cfg, "max_episodes": 20, "episodes": 8})
