"""Ray backend: same results as the local evaluator, and survival of a killed actor."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import torch

from torchrl_abs.evaluation import Evaluator
from torchrl_abs.policies import load_policy

ray = pytest.importorskip("ray")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope="module")
def ray_local():
    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    yield
    ray.shutdown()


def _recipe():
    from torchrl_abs.cli import attack

    return attack


@pytest.mark.slow  # end to end in worker processes (the fast tier stays under 4 min)
def test_ray_evaluation_equals_local(ray_local, policy_file):
    from torchrl_abs.evaluation import RayEvaluator

    kwargs = dict(attack="length", eps=0.1, num_worlds=8, max_episode_steps=80)
    deltas = np.random.default_rng(0).uniform(-0.1, 0.1, size=(5, 7))
    seeds = torch.arange(15).reshape(5, 3)
    local = Evaluator("walker2d", load_policy(policy_file), **kwargs).evaluate(deltas, 3, seeds=seeds)
    remote_ev = RayEvaluator("walker2d", policy_file, num_actors=2, **kwargs)
    seen = []
    remote = remote_ev.evaluate(deltas, 3, seeds=seeds, progress=seen.append)
    assert sorted(seen) == seen and seen[-1] == 15 and len(seen) == 2  # one call per actor's share
    for key in local.keys():
        torch.testing.assert_close(remote[key], local[key], rtol=0, atol=0)
    assert remote_ev.steps_simulated == int(local["length"].sum())
    remote_ev.close()


class _DiesMidGeneration:
    """An actor that dies while evaluating its share (as a lost node or a killed process)."""

    def evaluate(self, *args):
        os._exit(1)


@pytest.mark.slow  # end to end in worker processes (the fast tier stays under 4 min)
def test_dead_actor_is_replaced_and_the_result_unchanged(ray_local, policy_file):
    from torchrl_abs.evaluation import RayEvaluator

    kwargs = dict(attack="length", eps=0.1, num_worlds=4, max_episode_steps=100)
    deltas = np.random.default_rng(2).uniform(-0.1, 0.1, size=(4, 7))
    seeds = torch.arange(12).reshape(4, 3)
    expected = Evaluator("walker2d", load_policy(policy_file), **kwargs).evaluate(deltas, 3, seeds=seeds)
    ev = RayEvaluator("walker2d", policy_file, num_actors=2, **kwargs)
    ray.kill(ev.actors[0])
    ev.actors[0] = ray.remote(num_cpus=1)(_DiesMidGeneration).remote()
    out = ev.evaluate(deltas, 3, seeds=seeds)
    assert ev.replaced == 1
    for key in expected.keys():
        torch.testing.assert_close(out[key], expected[key], rtol=0, atol=0)
    assert ev.evaluate(deltas, 3, seeds=seeds)["return"].equal(expected["return"])  # the new actor serves on
    ev.close()


@pytest.mark.slow  # end to end in worker processes (the fast tier stays under 4 min)
def test_actor_killed_by_ray_kill_mid_call(ray_local, policy_file):
    from torchrl_abs.evaluation import RayEvaluator

    kwargs = dict(attack="length", eps=0.1, num_worlds=2, max_episode_steps=50)
    ev = RayEvaluator("walker2d", policy_file, num_actors=1, **kwargs)
    deltas, seeds = np.zeros((2, 7)), torch.arange(40).reshape(2, 20)
    expected = Evaluator("walker2d", load_policy(policy_file), **kwargs).evaluate(deltas, 20, seeds=seeds)
    ref = ev.actors[0].evaluate.remote(deltas, 20, seeds.numpy())
    ray.kill(ev.actors[0], no_restart=True)  # killed with a call in flight
    with pytest.raises(ray.exceptions.RayActorError):
        ray.get(ref)
    out = ev.evaluate(deltas, 20, seeds=seeds)  # the evaluator replaces the dead actor
    assert ev.replaced == 1
    torch.testing.assert_close(out["return"], expected["return"], rtol=0, atol=0)
    ev.close()


@pytest.mark.slow  # end to end in worker processes (the fast tier stays under 4 min)
def test_attack_with_ray_backend_equals_local(ray_local, policy_file, tmp_path):
    recipe = _recipe()
    base = ["--policy", policy_file, "--pop-size", "5", "--generations", "2", "--episodes", "3", "--repeats", "2"]
    base += ["--max-episode-steps", "60", "--worlds", "8", "--no-render"]
    assert recipe.main([*base, "--out", str(tmp_path / "local")]) == 0
    assert recipe.main([*base, "--backend", "ray", "--ray-actors", "2", "--out", str(tmp_path / "ray")]) == 0
    a = json.loads((tmp_path / "local" / "result.json").read_text())
    b = json.loads((tmp_path / "ray" / "result.json").read_text())
    assert a["delta_best"] == b["delta_best"]
    for key in ("clean_reward", "attacked_reward", "random_reward"):
        assert a[key] == b[key]


def test_ray_backend_without_ray_is_refused(policy_file, tmp_path, capsys, monkeypatch):
    import torchrl_abs.attack.checks as dist  # where the preflight finds require_ray

    def missing():
        raise ImportError("the Ray backend needs Ray: pip install -e '.[ray]'")

    monkeypatch.setattr(dist, "require_ray", missing)
    out = tmp_path / "run"
    assert _recipe().main(["--policy", policy_file, "--backend", "ray", "--out", str(out)]) == 2
    assert "pip install -e '.[ray]'" in capsys.readouterr().err and not out.exists()
