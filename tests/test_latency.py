"""Latency: each action applied k control steps late, in the batched env (``max_latency``) and in
TorchRL's env stack (:class:`~torchrl_abs.envs.ActionDelay`), checked against a hand-run
Gymnasium episode that delays the actions itself."""

import gymnasium as gym
import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import Compose, GymEnv, TransformedEnv

from torchrl_abs.envs import ActionDelay, MorphologyTransform, MultiBodyEnv
from torchrl_abs.keys import LATENCY_KEY, SEED_KEY

STEPS = 40
SEED = 3


def _actions():
    return np.random.default_rng(0).uniform(-1, 1, (STEPS, 6))


def _gymnasium_rewards(k: int) -> np.ndarray:
    """Walker2d-v5 stepped by hand with the action sent k steps earlier (zero before the first)."""
    env = gym.make("Walker2d-v5")
    env.reset(seed=SEED)
    acts, rewards = _actions(), []
    for t in range(STEPS):
        _, r, term, _, _ = env.step(acts[t - k] if t >= k else np.zeros(6))
        rewards.append(r)
        assert not term
    env.close()
    return np.array(rewards)


def test_batched_env_applies_each_action_k_steps_late_as_a_hand_run_gymnasium_episode():
    ks = [0, 1, 2, 3]
    env = MultiBodyEnv("walker2d", len(ks), eps=0.05, max_latency=3)
    td = env.reset(TensorDict({LATENCY_KEY: torch.tensor(ks), SEED_KEY: torch.full((4,), SEED)}, batch_size=[4]))
    assert td[LATENCY_KEY].tolist() == ks
    acts, rewards = _actions(), []
    for t in range(STEPS):
        td["action"] = torch.tensor(acts[t], dtype=torch.float32).expand(4, 6).clone()
        td = env.step(td)
        rewards.append(td["next", "reward"][:, 0].numpy())
        # what the policy sent is what it observes as its last action, whatever the delay
        np.testing.assert_array_equal(env._last_action, td["action"].numpy())
        td = td["next"]
    rewards = np.array(rewards)
    for i, k in enumerate(ks):
        np.testing.assert_allclose(rewards[:, i], _gymnasium_rewards(k), rtol=1e-5, atol=1e-5)
    assert not np.allclose(rewards[:, 0], rewards[:, 2])  # the delay changes the episode


def test_batched_env_latency_is_kept_by_resets_without_one_and_its_queue_cleared():
    env = MultiBodyEnv("walker2d", 2, eps=0.05, max_latency=2)
    env.reset(TensorDict({LATENCY_KEY: torch.tensor([2, 1])}, batch_size=[2]))
    td = env.reset()
    td["action"] = torch.ones(2, 6)
    env.step(td)
    assert env.latency.tolist() == [2, 1]
    assert env._sent[:, 0].tolist() == [[1.0] * 6] * 2
    reset = TensorDict({"_reset": torch.tensor([[True], [False]]), LATENCY_KEY: torch.tensor([0, 0])}, batch_size=[2])
    env.reset(reset)
    assert env.latency.tolist() == [0, 1]  # world 1 was not reset: it keeps its delay and queue
    assert not env._sent[0].any() and env._sent[1, 0].tolist() == [1.0] * 6


def test_action_delay_transform_matches_the_hand_run_episode_and_keeps_the_sent_action():
    env = TransformedEnv(GymEnv("Walker2d-v5"), Compose(MorphologyTransform("walker2d", eps=0.05), ActionDelay(3)))
    for k in (0, 2):
        td = env.reset(TensorDict({LATENCY_KEY: torch.tensor(k), SEED_KEY: torch.tensor(SEED)}))
        acts, rewards = _actions(), []
        for t in range(STEPS):
            td["action"] = torch.tensor(acts[t])
            td = env.step(td)
            assert torch.equal(td["action"], torch.tensor(acts[t]))  # the rollout keeps what was sent
            rewards.append(td["next", "reward"].item())
            td = td["next"]
        np.testing.assert_allclose(rewards, _gymnasium_rewards(k), rtol=1e-6, atol=1e-6)
    env.close()


@pytest.mark.parametrize(
    "latency, match",
    [
        (torch.tensor([3, 0]), r"latency must be ints in \[0, max_latency = 2\]"),
        (torch.tensor([-1, 0]), "latency must be ints"),
        (torch.tensor([0.5, 0.0]), "latency must be ints"),
    ],
)
def test_bad_latencies_are_refused_naming_the_range(latency, match):
    env = MultiBodyEnv("walker2d", 2, eps=0.05, max_latency=2)
    with pytest.raises(ValueError, match=match):
        env.reset(TensorDict({LATENCY_KEY: latency}, batch_size=[2]))
    delay = TransformedEnv(GymEnv("Walker2d-v5"), ActionDelay(2))
    with pytest.raises(ValueError, match=match):
        delay.reset(TensorDict({LATENCY_KEY: latency[0]}))
    delay.close()


def test_latency_needs_an_env_made_for_it():
    with pytest.raises(ValueError, match="make the env with max_latency"):
        MultiBodyEnv("walker2d", 1, eps=0.05).reset(TensorDict({LATENCY_KEY: torch.tensor([1])}, batch_size=[1]))
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="max_latency must be an int"):
            ActionDelay(bad)
    with pytest.raises(ValueError, match="max_latency must be an int >= 0"):
        MultiBodyEnv("walker2d", 1, max_latency=-1)


# ---------------------------------------------------------------------------- latency as an attack family
def test_a_latency_coordinate_is_a_delay_in_equal_bins_and_changes_no_model_field():
    from torchrl_abs.morphology.physics import PerturbationSpace, perturbation_space

    space = perturbation_space("walker2d", "length,latency=3", 0.05)
    assert isinstance(space, PerturbationSpace) and space.dim == 8 and space.max_latency == 3
    assert space.names[-1] == "action latency" and space.families[-1] == "latency"
    grid = np.linspace(-0.05, 0.05, 8001)
    steps = [space.latency_steps([0.0] * 7 + [u]) for u in grid]
    assert steps[0] == steps[-1] == 3 and steps[len(grid) // 2] == 0  # the nominal 0 is no delay
    np.testing.assert_allclose(np.bincount(steps) / len(grid), 0.25, atol=1e-3)  # K + 1 equal bins of |u|
    nominal = BodyShapeSpace_model()
    for u in (-0.05, 0.0, 0.05):
        model = space.apply([0.0] * 7 + [u])
        np.testing.assert_array_equal(model.geom_size, nominal.geom_size)
        np.testing.assert_array_equal(model.body_mass, nominal.body_mass)
    assert space.table([0.0] * 7 + [0.05])[-1] | {} == {
        "part": "action latency",
        "family": "latency",
        "nominal": 0.0,
        "perturbed": 3.0,
        "delta_percent": None,
    }


def BodyShapeSpace_model():
    from torchrl_abs.morphology import BodyShapeSpace

    return BodyShapeSpace("walker2d", "length", 0.05).apply(np.zeros(7))


def test_a_family_with_its_own_bound_scales_its_box_coordinates():
    from torchrl_abs.morphology.physics import PhysicsSpace, perturbation_space

    space = perturbation_space("walker2d", "length,mass=0.2", 0.05)
    assert space.attack == "length,mass=0.2"
    u = np.concatenate([np.zeros(7), np.full(7, 0.05)])  # the mass coordinates at +eps: +20%
    np.testing.assert_allclose(space.changes(u)[7:], 0.2)
    mass = PhysicsSpace("walker2d", "mass", 0.2)
    np.testing.assert_array_equal(space.apply(u).body_mass, mass.apply(np.full(7, 0.2)).body_mass)
    assert [r["delta_percent"] for r in space.table(u)[7:9]] == pytest.approx([20.0, 20.0])
    alone = perturbation_space("walker2d", "mass=0.2", 0.05)  # one family, its own bound
    np.testing.assert_array_equal(alone.apply(np.full(7, -0.05)).body_mass, mass.apply(np.full(7, -0.2)).body_mass)


def test_the_batched_env_takes_each_worlds_delay_from_its_delta():
    env = MultiBodyEnv("walker2d", 2, attack="length,latency=3", eps=0.05)
    assert env.max_latency == 3
    delta = torch.zeros(2, 8, dtype=torch.float64)
    delta[:, -1] = torch.tensor([0.0, -0.03])  # k = 0 and k = floor(0.6 x 4) = 2
    td = env.reset(TensorDict({("morph", "delta"): delta, SEED_KEY: torch.full((2,), SEED)}, batch_size=[2]))
    assert env.latency.tolist() == [0, 2] and td["morph", "latency"].tolist() == [0, 2]
    acts, rewards = _actions(), []
    for t in range(STEPS):
        td["action"] = torch.tensor(acts[t], dtype=torch.float32).expand(2, 6).clone()
        td = env.step(td)
        rewards.append(td["next", "reward"][:, 0].numpy())
        td = td["next"]
    rewards = np.array(rewards)
    np.testing.assert_allclose(rewards[:, 0], _gymnasium_rewards(0), rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(rewards[:, 1], _gymnasium_rewards(2), rtol=1e-5, atol=1e-5)
    # the delay reported at reset comes back into the next reset in TorchRL's loops: the delta decides
    delta[:, -1] = torch.tensor([0.05, 0.0])
    env.reset(TensorDict({("morph", "delta"): delta, LATENCY_KEY: torch.tensor([1, 1])}, batch_size=[2]))
    assert env.latency.tolist() == [3, 0]


def test_gymnasium_workers_play_the_batched_envs_delayed_episodes():
    from torchrl_abs.evaluation import Evaluator, GymEvaluator
    from torchrl_abs.policies import load_policy

    policy = load_policy("walker2d")
    deltas = torch.as_tensor(np.random.default_rng(1).uniform(-0.05, 0.05, (2, 8)))
    deltas[:, -1] = torch.tensor([0.05, -0.03])  # delays of 2 and 1 control steps
    seeds = torch.tensor([[40], [41]])
    kwargs = dict(attack="length,latency=2", eps=0.05, max_episode_steps=80)
    batched = Evaluator("walker2d", policy, num_worlds=2, num_threads=1, **kwargs).evaluate(deltas, 1, seeds=seeds)
    with GymEvaluator("walker2d", policy, workers=2, parallel=False, **kwargs) as gym_ev:
        out = gym_ev.evaluate(deltas, 1, seeds=seeds)
    torch.testing.assert_close(out["return"], batched["return"], rtol=1e-5, atol=1e-4)
    plain = Evaluator("walker2d", policy, num_worlds=2, num_threads=1, eps=0.05, max_episode_steps=80)
    undelayed = plain.evaluate(deltas[:, :7], 1, seeds=seeds)["return"]
    assert not torch.allclose(undelayed, batched["return"])  # the delay changed the episodes


def test_a_latency_attack_needs_an_action_delay_beside_its_morphology_transform():
    env = TransformedEnv(GymEnv("Walker2d-v5"), MorphologyTransform("walker2d", attack="length,latency=2", eps=0.05))
    with pytest.raises(ValueError, match=r"compose it with ActionDelay\(2\)"):
        env.reset(TensorDict({("morph", "delta"): torch.zeros(8, dtype=torch.float64)}))
    env.close()


def test_the_report_table_names_families_and_the_delay_in_steps():
    from torchrl_abs.morphology.physics import perturbation_space
    from torchrl_abs.report import write_table

    space = perturbation_space("walker2d", "length,mass=0.2,latency=3", 0.05)
    u = np.concatenate([np.full(7, 0.05), np.full(7, -0.05), [0.05]])
    text = write_table(None, space.table(u), title="t")
    assert "| family | parameter | nominal | perturbed | delta (%) |" in text
    assert "| length | right thigh length | 0.45 | 0.4725 | +5.00 |" in text
    assert "| mass | torso mass |" in text and "| -20.00 |" in text
    assert "| latency | action latency | 0 steps | 3 steps | — |" in text
