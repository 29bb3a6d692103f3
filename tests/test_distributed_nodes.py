"""A lost node: a simulated multi-node Ray cluster on this machine loses a node mid-generation."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
import torch

ray = pytest.importorskip("ray")

from torchrl_abs.evaluation import Evaluator  # noqa: E402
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
    from torchrl_abs.distributed import RayEvaluator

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
