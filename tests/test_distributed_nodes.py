"""A lost node: a simulated multi-node Ray cluster on this machine (``ray.cluster_utils.Cluster``)
loses a node mid-generation; the generation completes, and an attack gives the local result."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import torch

pytestmark = pytest.mark.slow  # a simulated multi-node cluster per test, about 35 s: .ci/run runs this tier too

ray = pytest.importorskip("ray")

from torchrl_abs.attack import AttackConfig, run_attack  # noqa: E402
from torchrl_abs.evaluation import Evaluator, RayEvaluator  # noqa: E402
from torchrl_abs.policies import load_policy  # noqa: E402


@pytest.fixture
def cluster():
    from ray.cluster_utils import Cluster

    if ray.is_initialized():
        ray.shutdown()
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    workers = [c.add_node(num_cpus=1) for _ in range(2)]
    ray.init(address=c.address, log_to_driver=False)
    c.wait_for_nodes()
    yield c, workers
    ray.shutdown()
    c.shutdown()


def test_generation_completes_after_a_node_is_lost_with_the_local_result(cluster, policy_file):
    from torchrl_abs.evaluation import RayEvaluator

    c, workers = cluster
    kwargs = dict(attack="length", eps=0.1, num_worlds=4, max_episode_steps=400, terminate_when_unhealthy=False)
    deltas = np.random.default_rng(3).uniform(-0.1, 0.1, size=(6, 7))
    seeds = torch.arange(6 * 8).reshape(6, 8)
    expected = Evaluator("walker2d", load_policy(policy_file), **kwargs).evaluate(deltas, 8, seeds=seeds)
    ev = RayEvaluator("walker2d", policy_file, num_actors=3, **kwargs)
    ray.get([a.pid.remote() for a in ev.actors])  # every actor up, one per node
    out, errors = {}, []

    def run():
        try:
            out["td"] = ev.evaluate(deltas, 8, seeds=seeds)
        except Exception as e:  # reported below
            errors.append(e)

    thread = threading.Thread(target=run)
    thread.start()
    time.sleep(0.5)  # the generation is under way on all three nodes
    c.remove_node(workers[0])
    thread.join(timeout=300)
    assert not thread.is_alive() and not errors, errors
    assert ev.replaced >= 1 and len(ev.actors) == 2
    for key in expected.keys():
        torch.testing.assert_close(out["td"][key], expected[key], rtol=0, atol=0)
    ev.close()


class _RemoveNodeOnWait:
    """Stands in for the ``ray`` module inside a RayEvaluator: at the first ``ray.wait`` of the
    ``at``-th ``evaluate`` call (every share of that generation submitted, none collected), the
    node ``victim`` is removed from the cluster."""

    def __init__(self, cluster, victim, at: int):
        self.cluster, self.victim, self.at, self.calls, self.removed = cluster, victim, at, 0, False

    def __getattr__(self, name):
        return getattr(ray, name)

    def wait(self, *args, **kwargs):
        if self.calls == self.at and not self.removed:
            self.cluster.remove_node(self.victim)
            self.removed = True
        return ray.wait(*args, **kwargs)


def test_a_node_lost_mid_generation_leaves_the_attack_result_unchanged(cluster, policy_file):
    c, nodes = cluster
    cfg = AttackConfig(
        robot="walker2d", policy=str(policy_file), eps=0.1, pop_size=6, generations=3, episodes=4,
        repeats=2, max_episode_steps=200, worlds=8, render=False,
    )  # fmt: skip
    ev = RayEvaluator(
        "walker2d", str(policy_file), num_actors=3, attack="length", eps=0.1, num_worlds=8, max_episode_steps=200
    )
    on_node = {ray.get(a.node_id.remote()): a for a in ev.actors}
    assert len(on_node) == 3, "expected one actor per worker node"
    victim = next(n for n in nodes if n.node_id in on_node)
    proxy = _RemoveNodeOnWait(c, victim, at=2)
    ev._ray = proxy
    evaluate = ev.evaluate

    def counted(*args, **kwargs):
        proxy.calls += 1
        return evaluate(*args, **kwargs)

    ev.evaluate = counted
    remote = run_attack(cfg.replace(backend="ray"), evaluator=ev)
    assert proxy.removed and ev.replaced >= 1 and len(ev.actors) == 2
    local = run_attack(cfg)
    a, b = local.to_dict(), remote.to_dict()
    for key in ("delta_best", "clean_reward", "attacked_reward", "random_reward", "search_best_fitness"):
        assert a[key] == b[key], key
    assert a["selection"]["candidates"] == b["selection"]["candidates"]
