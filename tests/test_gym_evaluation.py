"""The TorchRL env-stack path: SerialEnv / ParallelEnv of Gymnasium workers with the MorphologyTransform."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from torchrl_abs.attack import AttackConfig, preflight, run_attack
from torchrl_abs.evaluation import Evaluator, GymEvaluator
from torchrl_abs.policies import load_policy


@pytest.mark.slow  # worker processes; the serial workers' test below runs in the fast tier
def test_parallel_env_workers_play_the_batched_envs_episodes():
    policy = load_policy("walker2d")
    deltas = torch.as_tensor(np.random.default_rng(0).uniform(-0.05, 0.05, (3, 7)))
    seeds = torch.arange(6).reshape(3, 2) + 40
    kwargs = dict(eps=0.05, max_episode_steps=150)
    batched = Evaluator("walker2d", policy, num_worlds=4, num_threads=1, **kwargs).evaluate(deltas, 2, seeds=seeds)
    gym = GymEvaluator("walker2d", policy, workers=2, parallel=True, **kwargs)
    try:
        out = gym.evaluate(deltas, 2, seeds=seeds)
    finally:
        gym.close()
    assert torch.equal(out["length"], batched["length"]) and torch.equal(out["fell"], batched["fell"])
    torch.testing.assert_close(out["return"], batched["return"], rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(out["x_velocity"], batched["x_velocity"], rtol=0, atol=1e-6)


def test_an_attack_on_serial_env_workers_gives_the_batched_result(policy_file):
    tiny = dict(pop_size=4, generations=1, episodes=2, repeats=2, max_episode_steps=60, render=False)
    a = run_attack(AttackConfig(policy=str(policy_file), worlds=8, **tiny))
    b = run_attack(AttackConfig(policy=str(policy_file), env="serial", worlds=3, **tiny))
    assert a.delta_best == b.delta_best
    for key in ("clean_reward", "attacked_reward", "random_reward"):
        np.testing.assert_allclose(getattr(a, key)["mean"], getattr(b, key)["mean"], rtol=1e-6)


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        (dict(robot="dmc-walker", env="parallel"), "has no Gymnasium id"),
        (dict(env="parallel", backend="ray"), "use env 'batched' with it"),
        (dict(env="threads"), "env must be one of"),
    ],
)
def test_env_settings_are_checked(policy_file, settings, message):
    with pytest.raises(ValueError, match=message):
        preflight(AttackConfig(render=False, **settings), policy=False)
