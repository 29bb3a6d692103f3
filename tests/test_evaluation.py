"""Batched evaluation of candidates: exact per-episode reproducibility and the policy's own sampling."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import step_mdp

from torchrl_abs.envs import MultiBodyEnv
from torchrl_abs.evaluation import EpisodeNoise, Evaluator, confidence_interval, proportion_interval
from torchrl_abs.policies import PolicySpec, actor_normalizer, load_policy, make_actor, policy_digest


def _policy(robot="walker2d", obs_dim=17, act_dim=6, seed=0):
    torch.manual_seed(seed)
    actor = make_actor(PolicySpec(obs_dim, act_dim, (-1.0,) * act_dim, (1.0,) * act_dim))
    actor_normalizer(actor).update(torch.randn(200, obs_dim))
    actor.robot = robot
    return actor


def test_actions_follow_the_policy_distribution():
    policy = _policy()
    ev = Evaluator("walker2d", policy, num_worlds=2, max_episode_steps=10)
    obs = torch.randn(5, 17)
    td = policy.module[0](TensorDict({"observation": obs}, [5]))
    dist = policy.module[1].get_dist(td)
    torch.manual_seed(1)
    reference = dist.rsample()
    torch.manual_seed(1)
    ours = ev.actions(obs, torch.randn(5, 6))
    torch.testing.assert_close(ours, reference)
    ev.deterministic = True
    det = make_actor(
        policy.policy_spec if hasattr(policy, "policy_spec") else PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6)
    )
    det.load_state_dict(policy.state_dict())
    det_policy = make_actor(PolicySpec(17, 6, (-1.0,) * 6, (1.0,) * 6), deterministic=True)
    det_policy.load_state_dict(policy.state_dict())
    torch.testing.assert_close(
        ev.actions(obs, torch.zeros(5, 6)), det_policy(TensorDict({"observation": obs}, [5]))["action"]
    )


def _manual_episode(policy, delta, seed, steps):
    """One episode on a single-world env with the same seeds: the reference."""
    env = MultiBodyEnv("walker2d", num_worlds=1, eps=0.1, max_episode_steps=steps)
    reset = env.reset_with_delta(torch.as_tensor(delta[None]))
    reset["episode_seed"] = torch.tensor([seed])
    td = env.reset(reset)
    noise = EpisodeNoise(steps, env.nu).table(seed)
    ev = Evaluator("walker2d", policy, num_worlds=1, eps=0.1, max_episode_steps=steps)
    total, t = 0.0, 0
    while True:
        td["action"] = ev.actions(td["observation"], noise[t : t + 1])
        td = env.step(td)
        total += float(td["next", "reward"])
        t += 1
        if td["next", "done"].any():
            return total, t
        td = step_mdp(td)


def test_results_do_not_depend_on_batching_and_match_a_single_episode():
    """Every episode is determined by its body and seed, bit for bit, whatever the batch."""
    policy = _policy()
    deltas = np.array([[0.0] * 7, [0.1] * 7, [-0.1] * 7])
    seeds = torch.tensor([[3, 4], [3, 5], [6, 4]])
    results = []
    for B in (1, 4, 16):
        ev = Evaluator("walker2d", policy, num_worlds=B, eps=0.1, max_episode_steps=60)
        results.append(ev.evaluate(deltas, 2, seeds=seeds))
        ev.close()
    for r in results[1:]:
        torch.testing.assert_close(r["return"], results[0]["return"], rtol=0, atol=0)
        torch.testing.assert_close(r["length"], results[0]["length"])
    ev = Evaluator("walker2d", policy, num_worlds=4, eps=0.1, max_episode_steps=60)
    torch.testing.assert_close(ev.evaluate(deltas, 2, seeds=seeds)["return"], results[1]["return"], rtol=0, atol=0)
    ret, length = _manual_episode(policy, deltas[1], 5, 60)
    assert results[0]["return"][1, 1].item() == pytest.approx(ret, abs=1e-9)
    assert results[0]["length"][1, 1].item() == length


def test_bodies_in_flight_are_bounded_and_released():
    """A robot whose compiled bodies are large (the Unitree H1-2: 145 MB each) runs at most
    ``max_bodies`` distinct bodies at once, the other worlds waiting on the nominal model; the
    episodes are the same, bit for bit, and a world left without work gives its body back."""
    policy = _policy()
    rng = np.random.default_rng(0)
    deltas = rng.uniform(-0.1, 0.1, size=(7, 7))
    seeds = torch.arange(21).reshape(7, 3)
    free = Evaluator("walker2d", policy, num_worlds=8, eps=0.1, max_episode_steps=30)
    assert free.max_bodies is None or free.max_bodies > 7  # small models: no limit reached
    expected = free.evaluate(deltas, 3, seeds=seeds)
    capped = Evaluator("walker2d", policy, num_worlds=8, eps=0.1, max_episode_steps=30)
    capped.max_bodies = 2
    seen = []

    def on_step(env, td):
        running = ~torch.as_tensor(env._done)
        seen.append({tuple(d) for d in env.delta[running.numpy()].round(12).tolist()})

    got = capped.evaluate(deltas, 3, seeds=seeds, on_step=on_step)
    torch.testing.assert_close(got["return"], expected["return"], rtol=0, atol=0)
    assert torch.equal(got["length"], expected["length"])
    assert max(len(s) for s in seen) <= 2 and max(len(s) for s in seen[:5]) == 2
    # every world is back on the nominal model: no candidate's compiled body is held
    assert np.array_equal(capped.env.delta, np.zeros((8, 7)))
    nominal = capped.env._nominal_model
    assert all(
        m is nominal or (m.nbuffer == nominal.nbuffer and np.array_equal(m.body_pos, nominal.body_pos))
        for m in capped.env.worlds.models
    )


def test_common_random_numbers_and_fields():
    policy = _policy()
    ev = Evaluator("walker2d", policy, num_worlds=8, eps=0.1, max_episode_steps=40)
    out = ev.evaluate(np.zeros((3, 7)), 4)  # the same body three times, default seeds 0..3 each
    assert out.batch_size == (3, 4)
    torch.testing.assert_close(out["return"][0], out["return"][1], rtol=0, atol=0)
    assert set(out.keys()) == {"return", "length", "fell", "unstable", "x_velocity"}
    assert (out["length"] <= 40).all() and (out["fell"] == (out["length"] < 40)).all()
    assert ev.steps_simulated == int(out["length"].sum())
    distinct = ev.evaluate(np.zeros((1, 7)), 4, seeds=torch.tensor([[10, 11, 12, 13]]))
    assert not torch.equal(distinct["return"][0], out["return"][0])


def test_progress_counts_every_episode_once():
    ev = Evaluator("walker2d", _policy(), num_worlds=4, eps=0.1, max_episode_steps=30)
    seen = []
    ev.evaluate(np.zeros((3, 7)), 5, progress=seen.append)  # 15 episodes on 4 worlds
    assert seen == sorted(seen) and seen[-1] == 15 and len(seen) >= 4


def test_deterministic_policy_is_noise_free():
    policy = _policy()
    ev = Evaluator("walker2d", policy, num_worlds=4, eps=0.1, deterministic=True, max_episode_steps=30)
    a = ev.evaluate(np.zeros((1, 7)), 2, seeds=torch.tensor([[1, 1]]))
    torch.testing.assert_close(a["return"][0, 0], a["return"][0, 1])


def test_bad_inputs():
    policy = _policy()
    ev = Evaluator("walker2d", policy, num_worlds=2, eps=0.05, max_episode_steps=10)
    with pytest.raises(ValueError, match=r"\|delta\| <= eps"):
        ev.evaluate(np.full((1, 7), 0.2), 1)
    with pytest.raises(ValueError, match="episodes must be >= 1"):
        ev.evaluate(np.zeros((1, 7)), 0)
    with pytest.raises(ValueError, match="seeds must have shape"):
        ev.evaluate(np.zeros((2, 7)), 2, seeds=torch.zeros(2, 3, dtype=torch.int64))
    with pytest.raises(ValueError, match="policy is for robot 'ant'"):
        Evaluator("walker2d", _policy(robot="ant"), num_worlds=2)


def test_confidence_interval():
    rng = np.random.default_rng(0)
    x = rng.normal(10.0, 2.0, size=400)
    mean, lo, hi = confidence_interval(x)
    assert lo < mean < hi and hi - lo == pytest.approx(2 * 1.959964 * x.std(ddof=1) / 20, rel=1e-6)
    assert confidence_interval([3.0]) == (3.0, 3.0, 3.0)


@pytest.mark.parametrize("k,n", [(0, 50), (3, 50), (33, 500), (50, 50), (1, 1), (7, 13)])
def test_proportion_interval_is_scipys_wilson_interval(k, n):
    from scipy.stats import binomtest

    ref = binomtest(k, n).proportion_ci(0.95, method="wilson")
    rate, lo, hi = proportion_interval(k, n)
    assert rate == k / n
    np.testing.assert_allclose([lo, hi], [ref.low, ref.high], rtol=1e-9, atol=1e-12)


def test_proportion_interval_rejects_impossible_counts():
    for k, n in [(-1, 5), (6, 5), (0, 0)]:
        with pytest.raises(ValueError, match="successes <= trials"):
            proportion_interval(k, n)


def _evaluate_recipe():
    from torchrl_abs.cli import evaluate

    return evaluate


def test_evaluate_recipe_reports_falls_with_their_interval(policy_file, tmp_path, capsys):
    out = tmp_path / "eval.json"
    argv = ["--policy", str(policy_file), "--episodes", "6", "--worlds", "4", "--max-episode-steps", "80"]
    assert _evaluate_recipe().main([*argv, "--json", str(out)]) == 0
    s = json.loads(out.read_text())
    ep = s["per_episode"]
    assert s["episodes"] == len(ep["returns"]) == 6  # two batches of 4 worlds, the last one cut to 2
    # a fall is an episode that ended before the time limit
    assert ep["falls"] == [n < 80 for n in ep["lengths"]]
    assert s["falls"] == sum(ep["falls"]) and s["fall_rate"] == s["falls"] / 6
    assert s["fall_rate_ci95"][0] <= s["fall_rate"] <= s["fall_rate_ci95"][1]
    assert s["return_ci95"][0] <= s["return_mean"] <= s["return_ci95"][1]
    assert np.isclose(s["return_mean"], np.mean(ep["returns"]))
    assert s["policy_sha256"] == policy_digest(policy_file)
    assert f"falls {s['falls']}/6" in capsys.readouterr().out
    # the same seed gives the same episodes
    again = tmp_path / "again.json"
    assert _evaluate_recipe().main([*argv, "--json", str(again)]) == 0
    assert json.loads(again.read_text())["per_episode"] == ep


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--episodes", "0"], "episodes must be >= 1"),
        (["--worlds", "0"], "worlds must be >= 1"),
        (["--seed", "-1"], "seed must be an integer in [0,"),
        (["--episodes", "100000", "--worlds", "100000", "--max-episode-steps", "100000"], "more than 80% of the"),
    ],
)
def test_evaluate_recipe_rejects_bad_arguments(policy_file, capsys, extra, message):
    assert _evaluate_recipe().main(["--policy", str(policy_file), *extra]) == 2
    assert message in capsys.readouterr().err


def test_evaluate_recipe_rejects_a_missing_policy(tmp_path, capsys):
    assert _evaluate_recipe().main(["--policy", str(tmp_path / "nope.pt")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_evaluate_recipe_runs_on_an_attacks_body(policy_file, tmp_path):
    """--body RESULT: the episodes run on the attack's delta_best, equal to the Evaluator's own."""
    delta = [0.05, -0.05, 0.03, -0.02, 0.05, 0.0, -0.04]
    result = {"robot": "walker2d", "attack": "thickness", "eps": 0.05, "delta_best": delta, "parts": list("abcdefg")}
    (tmp_path / "attack").mkdir()
    (tmp_path / "attack" / "result.json").write_text(json.dumps(result))
    argv = ["--policy", str(policy_file), "--episodes", "4", "--max-episode-steps", "60", "--seed", "7"]
    out = tmp_path / "eval.json"
    assert _evaluate_recipe().main([*argv, "--body", str(tmp_path / "attack"), "--json", str(out)]) == 0
    s = json.loads(out.read_text())
    assert s["body"]["delta"] == delta and s["body"]["attack"] == "thickness"
    ev = Evaluator("walker2d", load_policy(str(policy_file)), attack="thickness", eps=0.05, num_worlds=4)
    seeds = (7 + torch.arange(4)).reshape(1, 4)
    ref = ev.evaluate(torch.tensor([delta], dtype=torch.float64), 4, seeds=seeds)[0]
    np.testing.assert_array_equal(s["per_episode"]["returns"], ref["return"].numpy())
    clean = tmp_path / "clean.json"
    assert _evaluate_recipe().main([*argv, "--json", str(clean)]) == 0
    assert json.loads(clean.read_text())["per_episode"]["returns"] != s["per_episode"]["returns"]


@pytest.mark.parametrize(
    ("result", "message"),
    [
        (None, "no attack result at"),
        ({"robot": "ant", "attack": "length", "eps": 0.05, "delta_best": [0.0] * 8, "parts": []}, "a body of 'ant'"),
        ({"robot": "walker2d", "eps": 0.05}, "is not an attack's result.json"),
        ({"robot": "walker2d", "attack": "length", "eps": 0.05, "delta_best": [0.2] * 7, "parts": []}, "delta"),
    ],
)
def test_evaluate_recipe_rejects_a_bad_body(policy_file, tmp_path, capsys, result, message):
    path = tmp_path / "result.json"
    if result is not None:
        path.write_text(json.dumps(result))
    argv = ["--policy", str(policy_file), "--episodes", "2", "--max-episode-steps", "20", "--body", str(path)]
    assert _evaluate_recipe().main(argv) == 2
    assert message in capsys.readouterr().err
